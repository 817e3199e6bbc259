// `signloc slam LOG --calib calib.yaml --robot robot.yaml -o OUT/ [--compare TRUE_MAP.yaml]` —
// maps the identical signs from one drive, without a map or known poses (docs/slam.md).
//
// One pass over the log: the wheel ticks and the visual odometry are kept as velocity samples,
// every camera frame goes through the detector and each detection keeps its upright P3P
// solutions as sign poses in the robot frame (the off-ground gate of localize and map). Then:
//   1. odometry: the wheel-to-visual calibration (OdometryCalibrator) is fitted over the whole
//      drive, and the drive is dead-reckoned once more with that final calibration (distance
//      from robot.yaml's wheel radii unless --calibrated-distance) and the slip switch
//      (OdometrySelector), from robot.yaml's initial_pose (the map frame);
//   2. keyframes: the frames with a detection, plus one every 0.3 m / 0.15 rad of motion;
//   3. sim::runSignSlam (sign_slam.hpp): the pose graph, the P3P max-mixture, the association
//      of tracks to signs by hypothesis tests over the whole graph, phantoms dropped;
//   4. outputs: OUT/map.yaml (localize's format + observations + covariance), OUT/trajectory.tum
//      (every wheel sample: its keyframe's optimised pose composed with the odometry since),
//      OUT/odometry.tum (the calibrated dead reckoning) and OUT/fig7.svg.
// With --compare, each true sign's error against the mapped sign nearest to it, duplicates
// (two mapped signs within 1 m of one true sign) and phantoms (a mapped sign 1 m from every
// true one); targets 0.10 m and 2 degrees.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "replay_common.hpp"
#include "signloc/filter/odometry.hpp"
#include "signloc/filter/odometry_calibration.hpp"
#include "signloc/geometry/pose.hpp"
#include "signloc/platform/recording.hpp"
#include "signloc/sim/sign_slam.hpp"
#include "slam_online.hpp"
#include "tool.hpp"

namespace signloc::tool {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = 180.0 / kPi;

struct SlamOptions {
  std::string log, calib, robot, out_dir, compare;
  std::string spec = kSourceDirSignSpec;
  std::string weights = kSourceDirPerceptron;
  int min_observations = 5;
  bool verbose = false;  ///< print every track's association decision
  double association_gate = sim::SignSlamConfig{}.association_gate;
  int iterations = sim::SignSlamConfig{}.iterations;
  double keyframe_step_m = 0.3;     ///< a keyframe at least every this much driving ...
  double keyframe_turn_rad = 0.15;  ///< ... or turning
  double target_m = 0.10, target_deg = 2.0;  ///< --compare's verdict
  /// Multiply the odometry / observation sigmas of sim::SignSlamConfig (tuning, docs/slam.md).
  double odometry_sigma_scale = 1.0;
  double observation_sigma_scale = 1.0;
  /// > 0: the graph estimates the systematic odometry error with priors of this scale
  /// (sim::SignSlamConfig::estimateOdometryBias); 0: held at zero.
  double odometry_bias_prior_scale = 0.0;
  /// > 0: the graph estimates the distance scale s alone (sim::SignSlamConfig's
  /// odom_scale_prior_sigma) with a zero-mean prior of this sigma (dimensionless); 0: held at
  /// zero. Off: with the ranges uncorrected (--range-bias 0) the signs pull it to +0.2..+0.4 %
  /// on campus-12 (docs/slam.md).
  double odometry_scale_prior_sigma = 0.0;
  /// > 0: the graph estimates the heading drift per metre k alone (sim::SignSlamConfig's
  /// odom_heading_per_m_prior_sigma), prior sigma in rad/m; 0: held at zero.
  double odometry_heading_prior_sigma = 0.0;
  /// Dead-reckon distance with the calibration's distance factor b0 (v = b0 v_w + b1 w_w).
  /// Off: b0 = 1, robot.yaml's wheel radii set the distance and so the map's scale; the
  /// calibration's b1, a0, a1 still apply. b0 is fitted to the visual odometry's speed, whose
  /// correlated error leaves it 0.2..0.6 % off over a drive and the map inherits it
  /// (docs/slam.md).
  bool calibrated_distance = false;
  /// Prior sigma (1/m) of the apparent-size range bias q the graph estimates
  /// (sim::SignSlamConfig::obs_range_bias_prior_sigma_per_m); 0: held at range_bias_per_m.
  double range_bias_prior_sigma_per_m = sim::SignSlamConfig{}.obs_range_bias_prior_sigma_per_m;
  /// The apparent-size range bias q the observations are corrected by (1/m; prior mean when
  /// estimated; sim::SignSlamConfig::obs_range_bias_per_m).
  double range_bias_per_m = sim::SignSlamConfig{}.obs_range_bias_per_m;
  /// Correlation time of the visual odometry's errors, s (the simulator's bump time constant):
  /// the keyframe steps the slip switch dead-reckoned on it get robot.yaml's visual sigmas
  /// times sqrt(this) per sqrt(s) (sim::SignSlamConfig::odom_visual_sigma_*); 0: the wheels'
  /// noise model only.
  double visual_correlation_s = 0.5;
};

/// A velocity sample of the log: wheel (with its interval) or visual.
struct OdometrySample {
  bool wheel = true;
  VelocitySample v;
  double interval_s = 0.0;  ///< wheel only
};

struct FrameRecord {
  double t_s = 0.0;
  std::vector<sim::SignObservation> detections;  ///< keyframe index filled later
};

/// Dead reckoning with the whole drive's calibration: pass 1 fits it (online, as localize does,
/// its final value is the fit over every pair), pass 2 integrates with it (its distance factor
/// b0 only when `calibrated_distance`; SlamOptions::calibrated_distance).
/// `visual_s` (per pose): seconds dead-reckoned on the visual odometry since the start.
std::vector<platform::StampedPose> calibratedOdometry(const std::vector<OdometrySample>& samples,
                                                      const Pose2& start, bool calibrated_distance,
                                                      OdometryCalibration* fitted,
                                                      std::vector<double>* visual_s) {
  const SlipConfig slip = firmware::localizerSlipConfig(true);
  OdometryCalibrator cal;
  OdometrySelector sel;
  (void)cal.configure(OdometryCalibrationConfig{});
  (void)sel.configure(slip, 200000000);
  for (const OdometrySample& s : samples) {
    if (s.wheel) {
      cal.onWheel(s.v);
      (void)sel.select(cal.apply(s.v));
    } else {
      cal.onVisual(s.v, sel.detector().slipping());
      sel.onVisual(s.v);
    }
  }
  *fitted = cal.calibration();
  const double distance_factor = calibrated_distance ? fitted->b0 : 1.0;
  OdometrySelector sel2;
  (void)sel2.configure(slip, 200000000);
  std::vector<platform::StampedPose> out;
  Pose2 p = start;
  bool first = true;
  for (const OdometrySample& s : samples) {
    if (!s.wheel) {
      sel2.onVisual(s.v);
      continue;
    }
    VelocitySample w = s.v;
    w.v_mps = distance_factor * s.v.v_mps + fitted->b1 * s.v.omega_radps;
    w.omega_radps = fitted->a0 * s.v.v_mps + fitted->a1 * s.v.omega_radps;
    const OdometryChoice c = sel2.select(w);
    const double t_s = static_cast<double>(s.v.stamp_ns) * 1e-9;
    if (first) {
      out.push_back({t_s - s.interval_s, p});
      visual_s->push_back(0.0);
      first = false;
    }
    const double dt = s.interval_s;
    const double mid = p.yaw_rad + 0.5 * c.velocity.omega_radps * dt;
    p.x_m += c.velocity.v_mps * dt * std::cos(mid);
    p.y_m += c.velocity.v_mps * dt * std::sin(mid);
    p.yaw_rad = wrapAngle(p.yaw_rad + c.velocity.omega_radps * dt);
    out.push_back({t_s, p});
    visual_s->push_back(visual_s->back() + (c.source == OdometrySource::kVisual ? dt : 0.0));
  }
  return out;
}

/// Prints each true sign's error; true when every true sign is mapped once within the targets
/// and no mapped sign is a phantom.
bool compareMaps(const platform::SignMap& truth, const platform::SignMap& mapped,
                 const SlamOptions& o) {
  bool ok = true;
  double worst_m = 0.0, worst_deg = 0.0;
  std::vector<int> claimed(mapped.signs.size(), 0);
  for (std::size_t i = 0; i < truth.signs.size(); ++i) {
    const platform::MapSign& t = truth.signs[i];
    int best = -1, near = 0;
    double best_d = 1e300;
    for (std::size_t k = 0; k < mapped.signs.size(); ++k) {
      const double d = std::hypot(mapped.signs[k].x_m - t.x_m, mapped.signs[k].y_m - t.y_m);
      if (d <= 1.0) {
        ++near;
        ++claimed[k];
      }
      if (d < best_d) {
        best_d = d;
        best = static_cast<int>(k);
      }
    }
    if (best < 0 || best_d > 1.0) {
      std::printf("  true sign %zu (%.2f, %.2f m, %.1f deg): NOT mapped (no sign within 1 m)\n", i,
                  t.x_m, t.y_m, t.yaw_rad * kDeg);
      ok = false;
      continue;
    }
    const platform::MapSign& m = mapped.signs[static_cast<std::size_t>(best)];
    const double e_m = std::hypot(m.x_m - t.x_m, m.y_m - t.y_m, m.z_m - t.z_m);
    const double e_deg = std::fabs(wrapAngle(m.yaw_rad - t.yaw_rad)) * kDeg;
    std::printf(
        "  true sign %zu (%.2f, %.2f m, %.1f deg): mapped as sign %d, error %.3f m, %.2f deg, "
        "%lld observations%s\n",
        i, t.x_m, t.y_m, t.yaw_rad * kDeg, m.id, e_m, e_deg,
        static_cast<long long>(m.observations), near > 1 ? " (DUPLICATE: two within 1 m)" : "");
    if (near > 1) ok = false;
    worst_m = std::max(worst_m, e_m);
    worst_deg = std::max(worst_deg, e_deg);
  }
  std::size_t phantoms = 0;
  for (std::size_t k = 0; k < mapped.signs.size(); ++k)
    if (claimed[k] == 0) {
      ++phantoms;
      std::printf("  mapped sign %d (%.2f, %.2f m): PHANTOM (no true sign within 1 m)\n",
                  mapped.signs[k].id, mapped.signs[k].x_m, mapped.signs[k].y_m);
    }
  ok = ok && phantoms == 0 && worst_m <= o.target_m && worst_deg <= o.target_deg;
  std::printf(
      "  against %s: %zu true, %zu mapped, %zu phantoms; worst %.3f m, %.2f deg (target %.2f m, "
      "%.1f deg, each sign once): %s\n",
      o.compare.c_str(), truth.signs.size(), mapped.signs.size(), phantoms, worst_m, worst_deg,
      o.target_m, o.target_deg, ok ? "met" : "NOT met");
  return ok;
}

int runSlam(ToolContext& ctx, const SlamOptions& o) {
  platform::RobotDescription robot;
  const std::string robot_path = orBesideLog(o.robot, o.log, "robot.yaml");
  std::string err = platform::loadRobotDescription(robot_path, &robot);
  platform::SignMap truth;
  if (err.empty() && !o.compare.empty()) err = platform::loadSignMap(o.compare, &truth);
  std::unique_ptr<Detector> detector;
  if (err.empty())
    detector =
        makeDetector(orBesideLog(o.calib, o.log, "calib.yaml"), o.spec, o.weights, ctx.perf, &err);
  WheelOdometry wheel;
  if (err.empty()) {
    if (!wheel.configure(firmware::diffDriveParamsOf(robot))) err = robot_path + ": invalid wheel geometry";
  }
  platform::RecordingReader reader;
  if (err.empty()) {
    const platform::McapResult opened = reader.open(o.log);
    if (!opened.ok()) err = opened.error;
  }
  if (!err.empty()) {
    std::fprintf(stderr, "slam: %s\n", err.c_str());
    return kExitBadInput;
  }
  if (onlineSlamRequested()) {  // --online: the core's FastSLAM over the log (slam_online.hpp)
    platform::SignMap mapped;
    const int rc = runOnlineSlam(
        ctx, o.log, {orBesideLog(o.calib, o.log, "calib.yaml"), robot_path, o.spec, o.weights},
        o.out_dir, &mapped);
    SlamOptions online = o;
    online.target_m = 0.20;
    online.target_deg = 3.0;
    if (rc != kExitOk || o.compare.empty()) return rc;
    return compareMaps(truth, mapped, online) ? kExitOk : kExitFailure;
  }
  const CameraExtrinsics extr = CameraExtrinsics::fromMounting(
      robot.camera_x_m, robot.camera_y_m, robot.camera_z_m, robot.camera_yaw_rad,
      robot.camera_pitch_rad, robot.camera_roll_rad);

  // ---- One pass over the log.
  auto found = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
  std::vector<OdometrySample> samples;
  std::vector<FrameRecord> frames;
  std::size_t detections = 0, tilted = 0;
  double t_first_s = 0.0, t_last_s = 0.0;
  platform::RecordingEvent ev;
  while (reader.next(&ev)) {
    const double t_s = static_cast<double>(ev.stamp_ns) * 1e-9;
    if (samples.empty() && frames.empty()) t_first_s = t_s;
    t_last_s = std::max(t_last_s, t_s);
    if (ev.kind == platform::RecordingEvent::Kind::kWheelTicks) {
      const auto v = wheel.update(ev.ticks.left_ticks, ev.ticks.right_ticks,
                                  static_cast<std::int64_t>(ev.ticks.stamp_ns));
      if (v.isOk()) samples.push_back({true, v.value(), wheel.lastIntervalS()});
    } else if (ev.kind == platform::RecordingEvent::Kind::kVisualOdometry) {
      if (std::isfinite(ev.vo.v_mps) && std::isfinite(ev.vo.omega_radps))
        samples.push_back(
            {false, {ev.vo.v_mps, ev.vo.omega_radps, static_cast<std::int64_t>(ev.vo.stamp_ns)},
             0.0});
    } else if (ev.kind == platform::RecordingEvent::Kind::kFrame) {
      FrameRecord fr;
      fr.t_s = t_s;
      if (detector->detect(ev.frame.view(), *found)) {
        for (const Detection& d : *found) {
          sim::SignObservation ob;
          ob.camera_x_m = robot.camera_x_m;
          ob.camera_y_m = robot.camera_y_m;
          for (const SignInRobotFrame& e : uprightSignsInRobot(d, extr, &tilted)) {
            ob.solutions.push_back({e.x_m, e.y_m, e.z_m, e.yaw_rad});
            ob.range_m = e.range_m;
          }
          if (!ob.solutions.empty()) {
            fr.detections.push_back(ob);
            ++detections;
          }
        }
      }
      frames.push_back(fr);
    }
  }
  const std::vector<std::string> issues = reader.issues();
  for (const std::string& i : issues) std::fprintf(stderr, "slam: warning: %s\n", i.c_str());
  std::size_t wheel_samples = 0;
  for (const OdometrySample& s : samples) wheel_samples += s.wheel ? 1 : 0;
  if (wheel_samples < 2) {
    std::fprintf(stderr, "slam: %s: fewer than two readable wheel-tick messages\n",
                 o.log.c_str());
    return kExitBadInput;
  }

  // ---- Odometry and keyframes.
  OdometryCalibration fitted;
  std::vector<double> odo_visual_s;
  const std::vector<platform::StampedPose> odo = calibratedOdometry(
      samples, robot.initial_pose, o.calibrated_distance, &fitted, &odo_visual_s);
  auto visualSecondsAt = [&](double t_s) {  // odo_visual_s at t_s, linear between poses
    const auto it = std::lower_bound(odo.begin(), odo.end(), t_s,
                                     [](const platform::StampedPose& a, double t) { return a.t_s < t; });
    if (it == odo.begin()) return odo_visual_s.front();
    if (it == odo.end()) return odo_visual_s.back();
    const auto i = static_cast<std::size_t>(it - odo.begin());
    const double span = odo[i].t_s - odo[i - 1].t_s;
    const double f = span > 0.0 ? (t_s - odo[i - 1].t_s) / span : 1.0;
    return odo_visual_s[i - 1] + f * (odo_visual_s[i] - odo_visual_s[i - 1]);
  };
  std::vector<Pose2> kf_odo{odo.front().pose};
  std::vector<double> kf_t{odo.front().t_s};
  std::vector<sim::SignObservation> observations;
  for (const FrameRecord& fr : frames) {
    if (fr.t_s < kf_t.back()) continue;  // before the odometry starts
    const Pose2 p = sim::poseAt(odo, fr.t_s);
    const double moved_m = std::hypot(p.x_m - kf_odo.back().x_m, p.y_m - kf_odo.back().y_m);
    const double turned_rad = std::fabs(wrapAngle(p.yaw_rad - kf_odo.back().yaw_rad));
    if (fr.detections.empty() && moved_m < o.keyframe_step_m && turned_rad < o.keyframe_turn_rad)
      continue;
    if (fr.t_s > kf_t.back()) {
      kf_odo.push_back(p);
      kf_t.push_back(fr.t_s);
    }
    for (sim::SignObservation ob : fr.detections) {
      ob.keyframe = kf_odo.size() - 1;
      observations.push_back(ob);
    }
  }

  std::vector<double> step_visual_s;
  for (std::size_t i = 0; i + 1 < kf_t.size(); ++i)
    step_visual_s.push_back(visualSecondsAt(kf_t[i + 1]) - visualSecondsAt(kf_t[i]));
  sim::SignSlamConfig cfg;
  cfg.odom_visual_sigma_xy_per_sqrt_s =
      robot.visual_odometry_v_sigma_mps * std::sqrt(o.visual_correlation_s);
  cfg.odom_visual_sigma_yaw_per_sqrt_s =
      robot.visual_odometry_omega_sigma_radps * std::sqrt(o.visual_correlation_s);
  cfg.min_sign_observations = static_cast<std::size_t>(o.min_observations);
  cfg.association_gate = o.association_gate;
  cfg.iterations = o.iterations;
  cfg.scaleSigmas(o.odometry_sigma_scale, o.observation_sigma_scale);
  if (o.odometry_bias_prior_scale > 0.0) cfg.estimateOdometryBias(o.odometry_bias_prior_scale);
  if (o.odometry_scale_prior_sigma > 0.0) cfg.odom_scale_prior_sigma = o.odometry_scale_prior_sigma;
  cfg.obs_range_bias_prior_sigma_per_m = o.range_bias_prior_sigma_per_m;
  cfg.obs_range_bias_per_m = o.range_bias_per_m;
  if (o.odometry_heading_prior_sigma > 0.0)
    cfg.odom_heading_per_m_prior_sigma = o.odometry_heading_prior_sigma;
  sim::SignSlamResult res;
  err = sim::runSignSlam(kf_odo, kf_t, robot.initial_pose, observations, cfg, &res, step_visual_s);
  if (!err.empty()) {
    std::fprintf(stderr, "slam: %s: %s\n", o.log.c_str(), err.c_str());
    return kExitFailure;
  }

  // ---- Outputs.
  platform::SignMap out;
  for (std::size_t i = 0; i < res.signs.size(); ++i) {
    const sim::SlamSign& s = res.signs[i];
    platform::MapSign m;
    m.id = static_cast<int>(i);
    m.x_m = s.x_m;
    m.y_m = s.y_m;
    m.z_m = s.z_m;
    m.yaw_rad = s.yaw_rad;
    m.observations = static_cast<std::int64_t>(s.observations);
    m.has_covariance = true;
    std::copy(std::begin(s.covariance), std::end(s.covariance), m.covariance.begin());
    out.signs.push_back(m);
  }
  std::vector<platform::StampedPose> trajectory;
  std::size_t k = 0;
  for (const platform::StampedPose& sp : odo) {
    while (k + 1 < kf_t.size() && kf_t[k + 1] <= sp.t_s) ++k;
    trajectory.push_back(
        {sp.t_s, compose(res.keyframes[k], compose(inverse(kf_odo[k]), sp.pose))});
  }
  err = makeOutputDir(o.out_dir);
  if (err.empty()) err = platform::writeSignMap(o.out_dir + "/map.yaml", out);
  if (err.empty()) err = platform::writeTum(o.out_dir + "/trajectory.tum", trajectory);
  if (err.empty()) err = platform::writeTum(o.out_dir + "/odometry.tum", odo);
  if (err.empty()) {
    sim::Fig7Data fig;
    fig.title = "signloc slam: " + o.log;
    fig.paths.push_back({"odometry (calibrated, slip switch)", "#888888", odo, true});
    fig.paths.push_back({"slam trajectory", "#1f77b4", trajectory, false});
    fig.signs = out.signs;
    for (const sim::SignObservation& ob : observations) fig.detection_times_s.push_back(kf_t[ob.keyframe]);
    fig.detection_path = 1;
    err = sim::writeFig7Svg(o.out_dir + "/fig7.svg", fig);
  }
  if (!err.empty()) {
    std::fprintf(stderr, "slam: %s\n", err.c_str());
    return kExitFailure;
  }
  std::printf(
      "slam: %s: %.1f s of drive, %zu frames, %zu sign detections (%zu P3P solutions not "
      "upright), %zu keyframes; odometry calibration v = %.4f v_w %+.4f w_w, w = %+.4f v_w + "
      "%.4f w_w (distance factor %s)\n",
      o.log.c_str(), t_last_s - t_first_s, frames.size(), detections, tilted, kf_odo.size(),
      fitted.b0, fitted.b1, fitted.a0, fitted.a1,
      o.calibrated_distance ? "applied" : "not applied: robot.yaml's wheel radii");
  std::printf(
      "  %zu tracks (%zu shorter than %zu dropped, %zu ambiguous left out), %zu re-observations of "
      "a mapped sign, %zu "
      "signs (%zu merged, %zu with < %d observations dropped), %zu outlier observations, %zu "
      "solves, final cost %.1f\n",
      res.tracks, res.tracks_dropped, cfg.min_track_detections, res.tracks_ambiguous,
      res.loop_closures,
      res.signs.size(), res.signs_merged, res.signs_dropped, o.min_observations, res.outliers,
      res.optimisations, res.final_cost);
  if (o.odometry_bias_prior_scale > 0.0 || o.odometry_scale_prior_sigma > 0.0 ||
      o.odometry_heading_prior_sigma > 0.0)
    std::printf(
        "  systematic odometry error: distance scale %+.4f +- %.4f, turn scale %+.4f +- %.4f, "
        "heading %+.5f +- %.5f rad/m\n",
        res.odom_scale, res.odom_scale_sigma, res.odom_turn_scale, res.odom_turn_scale_sigma,
        res.odom_heading_per_m, res.odom_heading_per_m_sigma);
  std::printf("  range bias (range read 1 + q r times too far): q %+.6f +- %.6f 1/m (%s)\n",
              res.range_bias_per_m, res.range_bias_per_m_sigma,
              o.range_bias_prior_sigma_per_m > 0.0 ? "estimated" : "held");
  if (o.verbose)
    for (const sim::TrackDecision& d : res.decisions)
      std::printf("  track ending %.1f s, %zu detections: best known sign %d, cost +%.1f -> %s %d\n",
                  d.t_s, d.detections, d.best_known, d.cost_increase,
                  d.ambiguous ? "AMBIGUOUS, left out; sign" : "sign", d.sign);
  for (const platform::MapSign& s : out.signs)
    std::printf(
        "  sign %d: x %.3f m, y %.3f m, z %.3f m, yaw %.2f deg, sigma %.3f m / %.2f deg, %lld "
        "observations\n",
        s.id, s.x_m, s.y_m, s.z_m, s.yaw_rad * kDeg,
        std::sqrt(std::max(0.0, s.covariance[0] + s.covariance[4])),
        std::sqrt(std::max(0.0, s.covariance[8])) * kDeg, static_cast<long long>(s.observations));
  int status = issues.empty() ? kExitOk : kExitFailure;
  if (!o.compare.empty() && !compareMaps(truth, out, o)) status = kExitFailure;
  std::printf("  wrote %s/{map.yaml,trajectory.tum,odometry.tum,fig7.svg}\n", o.out_dir.c_str());
  return status;
}

}  // namespace

void registerSlamCommand(CLI::App& app, ToolContext& ctx) {
  auto* cmd = app.add_subcommand(
      "slam", "Map the identical signs from one drive, without a map or known poses (SLAM)");
  static SlamOptions o;
  cmd->add_option("log", o.log, "Recording (.mcap)")->required();
  cmd->add_option("-o,--out", o.out_dir, "Output directory (map.yaml, trajectory.tum, fig7.svg)")
      ->required();
  cmd->add_option("--calib", o.calib, "calib.yaml (default: beside LOG)");
  cmd->add_option("--robot", o.robot,
                  "robot.yaml: wheels, noise, extrinsics, start pose = map frame (default: beside "
                  "LOG)");
  cmd->add_option("--compare", o.compare,
                  "A true map.yaml: print each sign's error, duplicates and phantoms");
  cmd->add_option("--min-observations", o.min_observations,
                  "Fewest detections that make a sign (fewer: a phantom, dropped)")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--odometry-sigma-scale", o.odometry_sigma_scale,
                  "Scale of the odometry factors' sigmas")
      ->check(CLI::Range(0.01, 100.0));
  cmd->add_option("--observation-sigma-scale", o.observation_sigma_scale,
                  "Scale of the sign observations' sigmas")
      ->check(CLI::Range(0.01, 100.0));
  cmd->add_option("--association-gate", o.association_gate,
                  "Largest cost increase that still joins a track to a mapped sign")
      ->check(CLI::Range(0.0, 1e9));
  cmd->add_option("--odometry-bias", o.odometry_bias_prior_scale,
                  "Estimate the systematic odometry error (distance scale, turn scale, heading "
                  "per metre) with priors of this scale x (2 %, 3 %, 0.02 rad/m); 0: off")
      ->check(CLI::Range(0.0, 100.0));
  cmd->add_option("--odometry-scale-sigma", o.odometry_scale_prior_sigma,
                  "Estimate the odometry's distance scale alone, with a prior of this sigma "
                  "(e.g. 0.01 = 1 %); 0: the dead-reckoned distance as it is")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--odometry-heading-sigma", o.odometry_heading_prior_sigma,
                  "Estimate the odometry's heading drift per metre alone, with a prior of this "
                  "sigma (rad/m); 0: the calibrated heading as it is")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_flag("--calibrated-distance", o.calibrated_distance,
                "Dead-reckon distance with the wheel-to-visual calibration's distance factor "
                "(default: robot.yaml's wheel radii; the calibration's turn terms apply either way)");
  cmd->add_option("--visual-correlation-s", o.visual_correlation_s,
                  "Correlation time of the visual odometry's errors: the steps dead-reckoned on "
                  "it get robot.yaml's visual sigmas x sqrt(this) per sqrt(s); 0: off")
      ->check(CLI::Range(0.0, 100.0));
  cmd->add_option("--range-bias", o.range_bias_per_m,
                  "Apparent-size range bias q: a range r reads (1 + q r) times too far (1/m; "
                  "0: ranges as measured)")
      ->check(CLI::Range(-0.01, 0.01));
  cmd->add_option("--range-bias-sigma", o.range_bias_prior_sigma_per_m,
                  "Estimate the apparent-size range bias q (a range r read (1 + q r) times too far) "
                  "with a prior of this sigma about --range-bias, 1/m; 0: held at --range-bias")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--iterations", o.iterations, "Gauss-Newton iterations per hypothesis")
      ->check(CLI::Range(1, 1000));
  cmd->add_flag("-v,--verbose", o.verbose, "Print each track's association decision");
  addOnlineSlamOptions(cmd);
  cmd->add_option("--sign", o.spec, "Sign spec YAML");
  cmd->add_option("--weights", o.weights, "Perceptron weights file");
  cmd->callback([&ctx] { ctx.exit_code = runSlam(ctx, o); });
}

}  // namespace signloc::tool
