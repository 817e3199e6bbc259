// `signloc localize LOG --map MAP --calib CALIB --robot ROBOT [--seed S] -o OUT` — replays a
// recording through the real pipeline, as the paper processed its recordings off-line (§5.1):
//   wheel ticks -> WheelOdometry; visual odometry -> OdometrySelector (slip switch) -> predict;
//   each camera frame -> Detector (SIFT -> perceptron -> blob/corners -> NCC -> P3P) -> each P3P
//   solution -> robot pose in the sign's frame {B} (camera extrinsics from robot.yaml) ->
//   PolarPose -> ParticleFilter::correct against every beacon of the map -> ESS resampling.
// Writes OUT/trajectory.tum (the filter's estimate: the mode cluster's mean), OUT/odometry.tum
// (wheel-tick dead reckoning only, as `signloc odometry`), OUT/control_points.csv
// (name,t,error_filter_m,error_odometry_m), OUT/fig7.svg and OUT/fig8.svg.
// Control points: the names and times are the log's /events/control_point messages; their
// surveyed positions come from control_points.csv next to the log (or --control-points).
// A damaged log is reported (stderr) and its readable part replayed; exit 1 then.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "replay_common.hpp"
#include "signloc/detector/detector.hpp"
#include "signloc/filter/odometry.hpp"
#include "signloc/filter/odometry_calibration.hpp"
#include "signloc/filter/particle_filter.hpp"
#include "signloc/geometry/pose.hpp"
#include "signloc/platform/recording.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/sim/replay.hpp"
#include "tool.hpp"

namespace signloc::tool {

namespace {

struct LocalizeOptions {
  std::string log, map, calib, robot, out_dir;
  std::string control_points;  ///< default: control_points.csv next to the log
  std::string ground_truth;    ///< default: groundtruth.tum next to the log (plot only)
  std::string spec = kSourceDirSignSpec;
  std::string weights = kSourceDirPerceptron;
  long long seed = 1;
  int particles = 1000;
  double noise_scale = 2.0;
  double sigma_range_m = ParticleFilterConfig{}.sigma_range_m;
  double sigma_bearing_rad = ParticleFilterConfig{}.sigma_bearing_rad;
  double sigma_heading_rad = ParticleFilterConfig{}.sigma_heading_rad;
  bool no_progress = false;
  bool calibrate_odometry = true;
  double alpha_slow = 0.0;  ///< augmented MCL (0 = off); see the filter's config
  double alpha_fast = 0.0;
};

/// Progress on stderr: a bar redrawn with \r when stderr is a terminal, otherwise nothing.
class Progress {
 public:
  Progress(double total_s, bool enabled) : total_s_(total_s), on_(enabled && isatty(2) == 1) {}
  void update(double t_s, std::size_t detections) {
    if (!on_ || total_s_ <= 0.0) return;
    const int pct = static_cast<int>(std::min(100.0, 100.0 * t_s / total_s_));
    if (pct == last_) return;
    last_ = pct;
    char bar[41];
    for (int i = 0; i < 40; ++i) bar[i] = i < pct * 40 / 100 ? '#' : '.';
    bar[40] = '\0';
    std::fprintf(stderr, "\rlocalize [%s] %3d%%  t=%.0f s  detections %zu", bar, pct, t_s,
                 detections);
    std::fflush(stderr);
  }
  void done() {
    if (on_ && last_ >= 0) std::fprintf(stderr, "\n");
  }

 private:
  double total_s_;
  bool on_;
  int last_ = -1;
};

int runLocalize(ToolContext& ctx, const LocalizeOptions& o) {
  // ---- Inputs (every error names its file).
  platform::RobotDescription robot;
  platform::SignMap map;
  std::string err = platform::loadRobotDescription(o.robot, &robot);
  if (err.empty()) err = platform::loadSignMap(o.map, &map);
  if (err.empty() && map.signs.empty()) err = o.map + ": the map has no signs";
  const std::string cp_path = orBesideLog(o.control_points, o.log, "control_points.csv");
  std::vector<platform::ControlPointRecord> surveyed;
  const bool have_cp_file = std::filesystem::exists(cp_path);
  if (err.empty() && (have_cp_file || !o.control_points.empty()))
    err = platform::loadControlPoints(cp_path, &surveyed);
  const std::string gt_path = orBesideLog(o.ground_truth, o.log, "groundtruth.tum");
  std::vector<platform::StampedPose> truth;
  if (err.empty() && (std::filesystem::exists(gt_path) || !o.ground_truth.empty()))
    err = platform::loadTum(gt_path, &truth);
  if (!err.empty()) {
    std::fprintf(stderr, "localize: %s\n", err.c_str());
    return kExitBadInput;
  }
  std::unique_ptr<Detector> detector = makeDetector(o.calib, o.spec, o.weights, ctx.perf, &err);
  if (!detector) {
    std::fprintf(stderr, "localize: %s\n", err.c_str());
    return kExitBadInput;
  }
  platform::RecordingReader reader;
  const platform::McapResult opened = reader.open(o.log);
  if (!opened.ok()) {
    std::fprintf(stderr, "localize: %s\n", opened.error.c_str());
    return kExitBadInput;
  }

  // ---- Pipeline objects (large ones on the heap, created once).
  auto found = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
  auto pf = std::make_unique<ParticleFilter>();
  ParticleFilterConfig fc;
  fc.num_particles = static_cast<std::size_t>(std::max(1, o.particles));
  fc.seed = static_cast<std::uint64_t>(o.seed);
  // The filter's prediction noise: robot.yaml's sigmas x noise_scale (default 2). The filter
  // predicts at the ticks' rate (50 Hz) with the CALIBRATED wheel odometry (below); before that
  // calibration existed, a scale of 20 was needed to cover the nominal geometry's systematic
  // drift, which made the cloud (and its mode) wander metres between detections. Measured on
  // paper-5 seed 1 with calibration: scale 1 / 2 / 3 / 5 / 20 -> mean 0.14 / 0.10 / 0.11 /
  // 0.14 / 0.36 m, max 0.35 / 0.26 / 0.49 / 0.65 / 1.28 m (docs/localize.md).
  fc.wheel_noise = {std::max(0.01, o.noise_scale * robot.odometry_v_sigma_mps),
                    std::max(0.01, o.noise_scale * robot.odometry_omega_sigma_radps)};
  fc.visual_noise = {std::max(0.01, o.noise_scale * robot.visual_odometry_v_sigma_mps),
                     std::max(0.01, o.noise_scale * robot.visual_odometry_omega_sigma_radps)};
  fc.sigma_range_m = o.sigma_range_m;
  fc.sigma_bearing_rad = o.sigma_bearing_rad;
  fc.sigma_heading_rad = o.sigma_heading_rad;
  fc.likelihood_floor = 0.01;  // an outlier detection never wipes out the right particles
  // Augmented MCL (kidnapping): random particles over the area the signs surround.
  fc.alpha_slow = o.alpha_slow;
  fc.alpha_fast = o.alpha_fast;
  if (!map.signs.empty()) {
    fc.injection_region = {map.signs[0].x_m, map.signs[0].y_m, map.signs[0].x_m, map.signs[0].y_m};
    for (const platform::MapSign& s : map.signs) {
      fc.injection_region.min_x_m = std::min(fc.injection_region.min_x_m, s.x_m);
      fc.injection_region.min_y_m = std::min(fc.injection_region.min_y_m, s.y_m);
      fc.injection_region.max_x_m = std::max(fc.injection_region.max_x_m, s.x_m);
      fc.injection_region.max_y_m = std::max(fc.injection_region.max_y_m, s.y_m);
    }
  }
  {
    const Status s = pf->configure(fc);
    if (!s) {
      std::fprintf(stderr, "localize: filter: %s\n", s.message());
      return kExitBadInput;
    }
  }
  pf->attachProfiling(ctx.perf);
  if (!pf->initAtPose(robot.initial_pose, 0.05, 0.02)) {
    std::fprintf(stderr, "localize: %s: bad initial pose\n", o.robot.c_str());
    return kExitBadInput;
  }
  WheelOdometry wheel;
  DiffDriveParams dd;
  dd.ticks_per_rev = static_cast<double>(robot.ticks_per_revolution);
  dd.left_wheel_radius_m = robot.wheel_radius_left_m;
  dd.right_wheel_radius_m = robot.wheel_radius_right_m;
  dd.track_width_m = robot.track_width_m;
  OdometrySelector selector;
  // Slip switch thresholds: below the defaults so that a one-sided slip of 30 % at 0.3 m/s
  // (omega residual ~0.18 rad/s) is caught; the residual noise at 50 Hz ticks + 10 Hz visual
  // odometry is ~0.03 m/s and ~0.04 rad/s (1 tick quantisation), and a false switch only costs
  // the visual odometry's (similar) noise.
  SlipConfig slip;
  slip.enter_v_mps = 0.08;
  slip.enter_omega_radps = 0.10;
  slip.exit_v_mps = 0.04;
  slip.exit_omega_radps = 0.05;
  slip.enter_samples = 2;
  slip.exit_samples = 10;
  // The wheel odometry's systematic error (nominal radii / track) is fitted online against the
  // visual odometry (filter/odometry_calibration.hpp); the filter predicts with the calibrated
  // wheel velocities. --no-odometry-calibration: the nominal ones (the paper's plain policy).
  OdometryCalibrator calibrator;
  if (!wheel.configure(dd) || !selector.configure(slip, 200000000) ||
      !calibrator.configure(OdometryCalibrationConfig{})) {
    std::fprintf(stderr, "localize: %s: invalid wheel geometry\n", o.robot.c_str());
    return kExitBadInput;
  }
  const CameraExtrinsics extr = CameraExtrinsics::fromMounting(
      robot.camera_x_m, robot.camera_y_m, robot.camera_z_m, robot.camera_yaw_rad,
      robot.camera_pitch_rad, robot.camera_roll_rad);
  std::vector<Pose2> beacons;
  double sign_height_m = 0.0;
  for (const platform::MapSign& s : map.signs) {
    beacons.push_back(SignPose{s.x_m, s.y_m, s.z_m, s.yaw_rad}.mapFromBeacon());
    sign_height_m += s.z_m / static_cast<double>(map.signs.size());
  }
  // The signs are identical and unlabelled: a detection cannot say which one it is, so one
  // height is used for the conversion (the map's mean; the simulator's signs share it).

  PerfCounter* c_decode = ctx.perf->add("localize.read_log", PerfKind::kElapsed);
  PerfCounter* c_frame = ctx.perf->add("localize.frame", PerfKind::kElapsed);
  // The bar's end: the last ground-truth or surveyed time when known (else no bar).
  double total_s = truth.empty() ? 0.0 : truth.back().t_s;
  for (const platform::ControlPointRecord& c : surveyed) total_s = std::max(total_s, c.t_s);
  Progress progress(total_s, !o.no_progress);

  // ---- Replay in timestamp order.
  std::vector<platform::WheelTicks> ticks;
  std::vector<platform::StampedPose> trajectory;
  std::vector<platform::ControlPointRecord> cps;
  std::vector<double> detection_times_s;
  // Per-detection checks against the ground truth, when known (OUT/detections.csv).
  std::vector<DetectionCheck> checks;
  std::vector<Pose2> injection_poses;
  std::size_t frames = 0, detections = 0, solutions_used = 0, rejected_solutions = 0;
  std::size_t corrections = 0, resamples = 0, visual_steps = 0;
  platform::RecordingEvent ev;
  const auto record = [&](double t_s) {
    FilterEstimate est;
    if (pf->estimate(&est)) trajectory.push_back({t_s, refinedMode(*pf, est.mode.pose)});
  };
  for (;;) {
    bool got;
    {
      PerfScope scope(c_decode);
      got = reader.next(&ev);
    }
    if (!got) break;
    const double t_s = static_cast<double>(ev.stamp_ns) * 1e-9;
    switch (ev.kind) {
      case platform::RecordingEvent::Kind::kWheelTicks: {
        ticks.push_back(ev.ticks);
        const auto v = wheel.update(ev.ticks.left_ticks, ev.ticks.right_ticks,
                                    static_cast<std::int64_t>(ev.ticks.stamp_ns));
        if (!v.isOk()) {
          if (trajectory.empty()) trajectory.push_back({t_s, robot.initial_pose});
          break;
        }
        calibrator.onWheel(v.value());
        const OdometryChoice c =
            selector.select(o.calibrate_odometry ? calibrator.apply(v.value()) : v.value());
        if (c.source == OdometrySource::kVisual) ++visual_steps;
        (void)pf->predict(c.velocity, c.source);  // rejected steps are counted by the filter
        record(t_s);
        break;
      }
      case platform::RecordingEvent::Kind::kVisualOdometry: {
        const VelocitySample vo{ev.vo.v_mps, ev.vo.omega_radps,
                                static_cast<std::int64_t>(ev.vo.stamp_ns)};
        calibrator.onVisual(vo, selector.detector().slipping());
        selector.onVisual(vo);
        break;
      }
      case platform::RecordingEvent::Kind::kFrame: {
        PerfScope scope(c_frame);
        ++frames;
        if (!detector->detect(ev.frame.view(), *found)) break;
        for (const Detection& d : *found) {
          FixedVector<PolarPose, limits::kMaxP3PSolutions> sols;
          FixedVector<Pose2, limits::kMaxP3PSolutions> in_beacon;  // the same, as poses in {B}
          for (int k = 0; k < d.pose.count; ++k) {
            const PoseSolution& p = d.pose.solutions[static_cast<std::size_t>(k)];
            const RobotInBeacon rb = robotInBeacon(CameraPose{p.R, p.t}, sign_height_m, extr);
            // A solution that puts the robot off the ground or tilted is geometrically wrong.
            if (!std::isfinite(rb.pose.x_m) || std::fabs(rb.height_m) > 0.25 ||
                rb.tilt_rad > 0.25) {
              ++rejected_solutions;
              continue;
            }
            (void)sols.push_back(toPolar(rb.pose));
            (void)in_beacon.push_back(rb.pose);
          }
          if (sols.empty()) continue;
          ++detections;
          detection_times_s.push_back(t_s);
          FilterEstimate before{};
          (void)pf->estimate(&before);
          const Pose2 est_before = refinedMode(*pf, before.mode.pose);
          const auto r = pf->correct(Span<const Pose2>(beacons.data(), beacons.size()),
                                     Span<const PolarPose>(sols.data(), sols.size()));
          if (r.isOk() && r.value().applied) {
            ++corrections;
            solutions_used += r.value().solutions_used;
          }
          if (fc.alpha_slow > 0.0) {
            // Augmented MCL injects from the poses this detection allows (every sign x every
            // solution, inside the area), not uniformly (particle_filter.hpp).
            injection_poses.clear();
            for (const Pose2& b : beacons)
              for (const Pose2& p : in_beacon) {
                const Pose2 m = compose(b, p);
                const Region2& a = fc.injection_region;
                if (m.x_m >= a.min_x_m && m.x_m <= a.max_x_m && m.y_m >= a.min_y_m &&
                    m.y_m <= a.max_y_m)
                  injection_poses.push_back(m);
              }
            (void)pf->setInjectionPoses(
                Span<const Pose2>(injection_poses.data(), injection_poses.size()), 0.2, 0.05);
          }
          if (pf->resampleIfNeeded()) ++resamples;
          if (!truth.empty()) {
            const Pose2 gt = sim::poseAt(truth, t_s);
            FilterEstimate after{};
            (void)pf->estimate(&after);
            const Pose2 est_after = refinedMode(*pf, after.mode.pose);
            DetectionCheck c;
            c.t_s = t_s;
            checkDetection(beacons, sols.data(), sols.size(), gt, &c);
            c.error_before_m = std::hypot(est_before.x_m - gt.x_m, est_before.y_m - gt.y_m);
            c.error_after_m = std::hypot(est_after.x_m - gt.x_m, est_after.y_m - gt.y_m);
            checks.push_back(c);
          }
        }
        record(t_s);
        break;
      }
      case platform::RecordingEvent::Kind::kControlPoint: {
        platform::ControlPointRecord c;
        c.name = ev.control_point.name;
        c.t_s = t_s;
        bool known = false;
        for (const platform::ControlPointRecord& s : surveyed)
          if (s.name == c.name) {
            c.x_m = s.x_m;
            c.y_m = s.y_m;
            known = true;
            break;
          }
        if (known) {
          cps.push_back(c);
        } else if (have_cp_file) {
          std::fprintf(stderr, "localize: warning: control point '%s' is not in %s\n",
                       c.name.c_str(), cp_path.c_str());
        }
        break;
      }
      case platform::RecordingEvent::Kind::kGroundTruth:
        break;
    }
    progress.update(t_s, detections);
  }
  progress.done();
  const std::vector<std::string> issues = reader.issues();
  for (const std::string& i : issues) std::fprintf(stderr, "localize: warning: %s\n", i.c_str());
  if (ticks.size() < 2 || trajectory.empty()) {
    std::fprintf(stderr, "localize: %s: fewer than two readable wheel-tick messages\n",
                 o.log.c_str());
    return kExitBadInput;
  }
  const std::vector<platform::StampedPose> odo =
      sim::deadReckonWheelTicks(ticks, robot, robot.initial_pose);

  // ---- Outputs.
  err = makeOutputDir(o.out_dir);
  if (!err.empty()) {
    std::fprintf(stderr, "localize: %s\n", err.c_str());
    return kExitFailure;
  }
  err = platform::writeTum(o.out_dir + "/trajectory.tum", trajectory);
  if (err.empty()) err = platform::writeTum(o.out_dir + "/odometry.tum", odo);
  const std::vector<double> e_pf = sim::errorsAtControlPoints(trajectory, cps);
  const std::vector<double> e_odo = sim::errorsAtControlPoints(odo, cps);
  const std::vector<ErrorColumn> columns = {{"error_filter_m", e_pf}, {"error_odometry_m", e_odo}};
  if (err.empty()) err = writeControlPointErrors(o.out_dir + "/control_points.csv", cps, columns);
  sim::Fig7Data fig7;
  fig7.title = "Paths: particle filter, wheel odometry" +
               std::string(truth.empty() ? "" : ", ground truth") + "; + = sign detection";
  if (!truth.empty()) fig7.paths.push_back({"ground truth", "#3366cc", truth, true});
  fig7.paths.push_back({"wheel odometry", "#555555", odo, false});
  fig7.paths.push_back({"particle filter", "#cc2222", trajectory, false});
  fig7.detection_path = static_cast<int>(fig7.paths.size()) - 1;
  fig7.detection_times_s = detection_times_s;
  fig7.signs = map.signs;
  fig7.control_points = cps;
  sim::Fig8Data fig8;
  fig8.title = "Error at the control points (ticks: sign detections)";
  fig8.series = {errorSeries("wheel odometry", "#555555", cps, e_odo),
                 errorSeries("particle filter", "#cc2222", cps, e_pf)};
  fig8.detection_times_s = detection_times_s;
  if (err.empty() && !truth.empty())
    err = writeDetectionChecks(o.out_dir + "/detections.csv", checks);
  if (err.empty()) err = sim::writeFig7Svg(o.out_dir + "/fig7.svg", fig7);
  if (err.empty()) err = sim::writeFig8Svg(o.out_dir + "/fig8.svg", fig8);
  if (!err.empty()) {
    std::fprintf(stderr, "localize: %s\n", err.c_str());
    return kExitFailure;
  }

  const FilterCounters& fcnt = pf->counters();
  std::printf(
      "localize: %s: %zu frames, %zu sign detections (%zu P3P solutions used, %zu "
      "rejected as off the ground), %zu corrections, %zu resamples, %zu visual-odometry "
      "steps (slip), %llu predictions\n",
      o.log.c_str(), frames, detections, solutions_used, rejected_solutions, corrections, resamples,
      visual_steps, static_cast<unsigned long long>(fcnt.predictions));
  if (!have_cp_file && o.control_points.empty())
    std::printf("  no %s: no errors at control points\n", cp_path.c_str());
  if (!cps.empty()) {
    printControlPointErrors(cps, columns);
    double sum = 0.0, mx = 0.0;
    for (double e : e_pf) {
      sum += e;
      mx = std::max(mx, e);
    }
    std::printf(
        "  filter error: mean %.3f m, max %.3f m; odometry error at the last point %.3f m\n",
        sum / static_cast<double>(cps.size()), mx, e_odo.back());
  }
  const KidnapRecovery kid = kidnapRecovery(truth, trajectory, checks, 0.4);
  if (kid.kidnapped)
    std::printf(
        "  kidnap at t=%.2f s (the true pose jumps %.2f m): filter error < 0.4 m after %d "
        "sign detection(s) (t=%.2f s), stays < 0.4 m from detection %d (t=%.2f s); "
        "-1 = never\n",
        kid.t_s, kid.jump_m, kid.detections, kid.recovered_t_s, kid.stable_detections,
        kid.stable_t_s);
  const OdometryCalibration& k = calibrator.calibration();
  std::printf(
      "  odometry calibration (%s; %llu pairs, %llu rejected): v = %.4f v_w %+.4f w_w, "
      "w = %+.4f v_w + %.4f w_w\n",
      o.calibrate_odometry ? "applied" : "not applied",
      static_cast<unsigned long long>(calibrator.pairsUsed()),
      static_cast<unsigned long long>(calibrator.pairsRejected()), k.b0, k.b1, k.a0, k.a1);
  std::printf("  wrote %s/trajectory.tum, odometry.tum, control_points.csv, fig7.svg, fig8.svg\n",
              o.out_dir.c_str());
  if (!issues.empty())
    std::printf("  the log is damaged (%zu issue(s), see stderr); its readable part was replayed\n",
                issues.size());
  return issues.empty() ? kExitOk : kExitFailure;
}

}  // namespace

void registerLocalizeCommand(CLI::App& app, ToolContext& ctx) {
  auto* cmd = app.add_subcommand(
      "localize", "Replay a recording: detector -> P3P -> particle filter, errors and plots");
  static LocalizeOptions o;
  cmd->add_option("log", o.log, "Recording (.mcap)")->required();
  cmd->add_option("--map", o.map, "map.yaml (the signs' poses)")->required();
  cmd->add_option("--calib", o.calib, "calib.yaml (camera intrinsics)")->required();
  cmd->add_option("--robot", o.robot, "robot.yaml (wheels, noise, extrinsics, start)")->required();
  cmd->add_option("-o,--out", o.out_dir, "Output directory")->required();
  cmd->add_option("--seed", o.seed, "Filter random seed")->check(CLI::NonNegativeNumber);
  cmd->add_option("--particles", o.particles, "Number of particles")->check(CLI::Range(1, 20000));
  cmd->add_option("--noise-scale", o.noise_scale,
                  "Prediction noise = this x robot.yaml's odometry sigmas");
  cmd->add_option("--alpha-slow", o.alpha_slow,
                  "Augmented MCL: slow average rate of the likelihood (0 = no injection)");
  cmd->add_option("--alpha-fast", o.alpha_fast, "Augmented MCL: fast average rate (> slow)");
  cmd->add_option("--sigma-range", o.sigma_range_m, "Correction: range sigma [m]");
  cmd->add_option("--sigma-bearing", o.sigma_bearing_rad, "Correction: bearing sigma [rad]");
  cmd->add_option("--sigma-heading", o.sigma_heading_rad, "Correction: heading sigma [rad]");
  cmd->add_option("--control-points", o.control_points,
                  "Surveyed control points name,t,x,y (default: control_points.csv beside LOG)");
  cmd->add_option("--ground-truth", o.ground_truth,
                  "Ground truth TUM for the plot (default: groundtruth.tum beside LOG)");
  cmd->add_option("--sign", o.spec, "Sign spec YAML");
  cmd->add_option("--weights", o.weights, "Perceptron weights file");
  cmd->add_flag("--no-progress", o.no_progress, "No progress bar on stderr");
  cmd->add_flag("!--no-odometry-calibration", o.calibrate_odometry,
                "Predict with the nominal wheel odometry (no online fit against visual odometry)");
  cmd->callback([&ctx] { ctx.exit_code = runLocalize(ctx, o); });
}

}  // namespace signloc::tool
