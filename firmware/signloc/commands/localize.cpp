// `signloc localize LOG --map MAP --calib CALIB --robot ROBOT [--seed S] -o OUT` — replays a
// recording through the real pipeline, as the paper processed its recordings off-line (§5.1).
// The pipeline (odometry calibration + slip switch -> predict; frames -> detector -> P3P ->
// correct, augmented MCL) is firmware/localizer/localizer.hpp, shared with signlocd's live loop;
// this command adds the offline diagnostics (checks vs ground truth, kidnap report, plots).
// Writes OUT/trajectory.tum (the filter's estimate: the mode cluster's mean), OUT/odometry.tum
// (wheel-tick dead reckoning only, as `signloc odometry`), OUT/control_points.csv
// (name,t,error_filter_m,error_odometry_m), OUT/fig7.svg and OUT/fig8.svg; with --mcap FILE also
// the inputs and results for Foxglove (firmware/foxglove/result_mcap.hpp, docs/foxglove.md).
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

#include "localizer.hpp"
#include "replay_common.hpp"
#include "result_mcap.hpp"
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
  std::string mcap;            ///< Foxglove result MCAP ("" = none)
  int mcap_particles = foxglove::ResultMcapOptions{}.max_particles;
  std::string spec = kSourceDirSignSpec;
  std::string weights = kSourceDirPerceptron;
  long long seed = 1;
  bool no_progress = false;
  /// Where /odometry/visual comes from: "computed" (the core's ground visual odometry on the
  /// log's /camera/ground/image frames, robot.yaml's ground_camera), "recorded" (the log's
  /// /odometry/visual messages) or "auto" (computed when the log has ground frames and
  /// robot.yaml a ground camera, else recorded).
  std::string visual_odometry = "auto";
  /// The pipeline's tuning (defaults and meaning: firmware/localizer/localizer.hpp; signlocd's
  /// onboard.yaml `localization:` sets the same). Its seed comes from `seed`.
  firmware::LocalizerOptions pipeline;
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
  // ---- Inputs (every error names its file). The pipeline itself is firmware/localizer.
  firmware::LocalizerOptions lo = o.pipeline;
  lo.seed = static_cast<std::uint64_t>(o.seed);
  auto loc = std::make_unique<firmware::Localizer>();
  std::string err = loc->configure({o.map, o.calib, o.robot, o.spec, o.weights}, lo, ctx.perf);
  const platform::RobotDescription& robot = loc->robot();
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
  platform::RecordingReader reader;
  const platform::McapResult opened = reader.open(o.log);
  if (!opened.ok()) {
    std::fprintf(stderr, "localize: %s\n", opened.error.c_str());
    return kExitBadInput;
  }

  // Optional Foxglove result (inputs + results on well-known schemas).
  std::unique_ptr<foxglove::ResultMcapWriter> fox;
  if (!o.mcap.empty()) {
    foxglove::ResultScene scene;
    scene.signs = loc->map().signs;
    scene.extrinsics = loc->extrinsics();
    scene.robot = robot;
    err = platform::loadCameraCalibration(o.calib, &scene.calibration);
    foxglove::ResultMcapOptions fo;
    fo.max_particles = o.mcap_particles;
    fo.log_name = "signloc localize";
    fox = std::make_unique<foxglove::ResultMcapWriter>();
    const std::string parent = std::filesystem::path(o.mcap).parent_path().string();
    if (err.empty() && !parent.empty()) err = makeOutputDir(parent);
    if (err.empty()) err = fox->open(o.mcap, scene, fo);
    if (!err.empty()) {
      std::fprintf(stderr, "localize: %s\n", err.c_str());
      return kExitFailure;
    }
  }

  bool computed_vo = false;
  if (o.visual_odometry == "computed") {
    if (!loc->hasGroundCamera()) {
      std::fprintf(stderr,
                   "localize: --visual-odometry computed: %s has no ground_camera block\n",
                   o.robot.c_str());
      return kExitBadInput;
    }
    computed_vo = true;
  } else if (o.visual_odometry == "auto") {
    computed_vo = loc->hasGroundCamera() &&
                  reader.mcap().channelByTopic(platform::kTopicGroundImage) != nullptr;
  }
  PerfCounter* c_ground = ctx.perf->add("localize.ground_vo", PerfKind::kElapsed);
  PerfCounter* c_decode = ctx.perf->add("localize.read_log", PerfKind::kElapsed);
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
  // Every detection the filter used: its time (Fig. 8 ticks) and, with a ground truth, its
  // check (the estimate before / after it comes from the localizer's hook).
  loc->setDetectionObserver([&](const firmware::DetectionReport& r) {
    const double t_s = static_cast<double>(r.stamp_ns) * 1e-9;
    detection_times_s.push_back(t_s);
    if (fox && r.detection != nullptr) fox->addDetection(*r.detection);
    if (truth.empty()) return;
    const Pose2 gt = sim::poseAt(truth, t_s);
    DetectionCheck c;
    c.t_s = t_s;
    checkDetection(loc->beacons(), r.solutions.data(), r.solutions.size(), gt, &c);
    c.error_before_m = std::hypot(r.before.x_m - gt.x_m, r.before.y_m - gt.y_m);
    c.error_after_m = std::hypot(r.after.x_m - gt.x_m, r.after.y_m - gt.y_m);
    checks.push_back(c);
  });
  platform::RecordingEvent ev;
  std::uint64_t last_stamp_ns = 0;  // the end of the replay (the result's closing log lines)
  const auto record = [&](double t_s) {
    FilterEstimate est;
    if (!loc->estimate(&est)) return;
    trajectory.push_back({t_s, est.mode.pose});
    if (fox) fox->writeEstimate(ev.stamp_ns, est.mode.pose);
  };
  for (;;) {
    bool got;
    {
      PerfScope scope(c_decode);
      got = reader.next(&ev);
    }
    if (!got) break;
    const double t_s = static_cast<double>(ev.stamp_ns) * 1e-9;
    last_stamp_ns = std::max(last_stamp_ns, ev.stamp_ns);
    if (fox) fox->writeInput(ev);
    switch (ev.kind) {
      case platform::RecordingEvent::Kind::kWheelTicks:
        ticks.push_back(ev.ticks);
        if (loc->onWheelTicks(static_cast<std::int64_t>(ev.ticks.stamp_ns), ev.ticks.left_ticks,
                              ev.ticks.right_ticks))
          record(t_s);
        else if (trajectory.empty())
          trajectory.push_back({t_s, robot.initial_pose});
        break;
      case platform::RecordingEvent::Kind::kVisualOdometry:
        if (!computed_vo)
          loc->onVisualOdometry(static_cast<std::int64_t>(ev.vo.stamp_ns), ev.vo.v_mps,
                                ev.vo.omega_radps);
        break;
      case platform::RecordingEvent::Kind::kGroundFrame:
        if (computed_vo) {
          PerfScope scope(c_ground);
          (void)loc->onGroundFrame(static_cast<std::int64_t>(ev.stamp_ns), ev.frame.view());
        }
        break;
      case platform::RecordingEvent::Kind::kFrame:
        (void)loc->onFrame(static_cast<std::int64_t>(ev.stamp_ns), ev.frame.view(),
                           {0, ev.frame.exposure_us, ev.frame.analogue_gain});
        record(t_s);
        if (fox) {
          fox->writeFrameResults(ev.stamp_ns);
          fox->writeParticles(ev.stamp_ns, loc->filter());
        }
        break;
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
          if (fox) fox->writeLog(ev.stamp_ns, foxglove::LogLevel::kInfo, "control point " + c.name);
        } else if (have_cp_file) {
          const std::string w = "control point '" + c.name + "' is not in " + cp_path;
          std::fprintf(stderr, "localize: warning: %s\n", w.c_str());
          if (fox) fox->writeLog(ev.stamp_ns, foxglove::LogLevel::kWarning, w);
        }
        break;
      }
      case platform::RecordingEvent::Kind::kGroundTruth:
        if (fox)
          fox->writeTruth(ev.stamp_ns,
                          Pose2{ev.ground_truth.x_m, ev.ground_truth.y_m, ev.ground_truth.yaw_rad});
        break;
    }
    progress.update(t_s, loc->counters().detections);
  }
  progress.done();
  const std::vector<std::string> issues = reader.issues();
  for (const std::string& i : issues) std::fprintf(stderr, "localize: warning: %s\n", i.c_str());
  if (fox) {
    for (const std::string& i : issues)
      fox->writeLog(last_stamp_ns, foxglove::LogLevel::kWarning, i);
    err = fox->close();
    if (!err.empty()) {
      std::fprintf(stderr, "localize: %s\n", err.c_str());
      return kExitFailure;
    }
  }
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
  fig7.signs = loc->map().signs;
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

  const FilterCounters& fcnt = loc->filterCounters();
  const firmware::LocalizerCounters& lc = loc->counters();
  std::printf(
      "localize: %s: %zu frames, %zu sign detections (%zu P3P solutions used, %zu "
      "rejected as off the ground), %zu corrections, %zu resamples, %zu visual-odometry "
      "steps (slip), %llu predictions\n",
      o.log.c_str(), lc.frames, lc.detections, lc.solutions_used, lc.rejected_solutions,
      lc.corrections, lc.resamples, lc.visual_steps,
      static_cast<unsigned long long>(fcnt.predictions));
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
  if (computed_vo) {
    const odometry::GroundVisualOdometry& g = *loc->groundVisualOdometry();
    std::printf(
        "  visual odometry: computed from %zu ground-camera frames, %zu used; rejected: %llu "
        "textureless, %llu weak peak, %llu too fast, %llu inconsistent, %llu gap, %llu bad; "
        "%llu dropped frame(s) bridged\n",
        lc.ground_frames, lc.ground_vo_used,
        static_cast<unsigned long long>(g.count(odometry::GroundVoVerdict::kTextureless)),
        static_cast<unsigned long long>(g.count(odometry::GroundVoVerdict::kWeakPeak)),
        static_cast<unsigned long long>(g.count(odometry::GroundVoVerdict::kTooFast)),
        static_cast<unsigned long long>(g.count(odometry::GroundVoVerdict::kInconsistent)),
        static_cast<unsigned long long>(g.count(odometry::GroundVoVerdict::kGap)),
        static_cast<unsigned long long>(g.count(odometry::GroundVoVerdict::kBadFrame)),
        static_cast<unsigned long long>(g.droppedFrameCount()));
  } else {
    std::printf("  visual odometry: recorded (%s)\n", platform::kTopicVisualOdometry);
  }
  const OdometryCalibrator& calibrator = loc->odometryCalibrator();
  const OdometryCalibration& k = calibrator.calibration();
  std::printf(
      "  odometry calibration (%s; %llu pairs, %llu rejected): v = %.4f v_w %+.4f w_w, "
      "w = %+.4f v_w + %.4f w_w\n",
      o.pipeline.calibrate_odometry ? "applied" : "not applied",
      static_cast<unsigned long long>(calibrator.pairsUsed()),
      static_cast<unsigned long long>(calibrator.pairsRejected()), k.b0, k.b1, k.a0, k.a1);
  std::printf("  wrote %s/trajectory.tum, odometry.tum, control_points.csv, fig7.svg, fig8.svg\n",
              o.out_dir.c_str());
  if (fox)
    std::printf("  wrote %s (%llu messages; Foxglove: docs/foxglove.md)\n", o.mcap.c_str(),
                static_cast<unsigned long long>(fox->messageCount()));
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
  cmd->add_option("--particles", o.pipeline.particles, "Number of particles")
      ->check(CLI::Range(1, 20000));
  cmd->add_option("--noise-scale", o.pipeline.noise_scale,
                  "Prediction noise = this x robot.yaml's odometry sigmas");
  cmd->add_option(
      "--alpha-slow", o.pipeline.alpha_slow,
      "Augmented MCL: slow average rate of the likelihood (default 0.05; 0 = no injection)");
  cmd->add_option("--alpha-fast", o.pipeline.alpha_fast,
                  "Augmented MCL: fast average rate (> slow)");
  cmd->add_option("--unseen-likelihood", o.pipeline.unseen_likelihood,
                  "Negative information: weight factor per frame for a particle that should see "
                  "a sign the frame does not show (1 = off)")
      ->check(CLI::Range(1e-6, 1.0));
  cmd->add_option("--unseen-range", o.pipeline.unseen_range_m,
                  "Negative information: the detector's sure range [m]");
  cmd->add_option("--kidnap-sigma", o.pipeline.kidnap_sigma_m,
                  "Augmented MCL: prior on where a kidnapped robot is put down, sigma [m] around "
                  "its last unimodal belief (0 = uniform over the detection's poses)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--inject-after", o.pipeline.inject_after_collapses,
                  "Augmented MCL: inject only after this many consecutive collapsed detections")
      ->check(CLI::Range(1, 100));
  cmd->add_option("--sigma-range", o.pipeline.sigma_range_m, "Correction: range sigma [m]");
  cmd->add_option("--sigma-bearing", o.pipeline.sigma_bearing_rad,
                  "Correction: bearing sigma [rad]");
  cmd->add_option("--sigma-heading", o.pipeline.sigma_heading_rad,
                  "Correction: heading sigma [rad]");
  cmd->add_option("--control-points", o.control_points,
                  "Surveyed control points name,t,x,y (default: control_points.csv beside LOG)");
  cmd->add_option("--ground-truth", o.ground_truth,
                  "Ground truth TUM for the plot (default: groundtruth.tum beside LOG)");
  cmd->add_option("--mcap", o.mcap,
                  "Also write the inputs and results as an MCAP file for Foxglove "
                  "(docs/foxglove.md)");
  cmd->add_option("--mcap-particles", o.mcap_particles,
                  "--mcap: at most this many particles per cloud message (decimated)")
      ->check(CLI::Range(1, 20000));
  cmd->add_option("--sign", o.spec, "Sign spec YAML");
  cmd->add_option("--weights", o.weights, "Perceptron weights file");
  cmd->add_flag("--no-progress", o.no_progress, "No progress bar on stderr");
  cmd->add_option("--visual-odometry", o.visual_odometry,
                  "Visual odometry: computed (from /camera/ground/image with robot.yaml's "
                  "ground_camera), recorded (/odometry/visual) or auto (computed when both exist)")
      ->check(CLI::IsMember({"auto", "computed", "recorded"}));
  cmd->add_flag("!--no-odometry-calibration", o.pipeline.calibrate_odometry,
                "Predict with the nominal wheel odometry (no online fit against visual odometry)");
  cmd->callback([&ctx] { ctx.exit_code = runLocalize(ctx, o); });
}

}  // namespace signloc::tool
