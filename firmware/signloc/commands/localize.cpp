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

#include <Eigen/LU>

#include "localizer.hpp"
#include "replay_common.hpp"
#include "result_mcap.hpp"
#include "signloc/platform/recording.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/sim/replay.hpp"
#include "tool.hpp"

namespace signloc::tool {

namespace {

/// Particles of a global start unless --particles says otherwise (docs/global-localization.md).
constexpr int kGlobalParticles = 3000;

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
  std::string init = "pose";  ///< pose | global (--init)
  std::string region;         ///< "x0,y0,x1,y1" (--region), empty = derived from the map
  bool particles_given = false;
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

/// "x0,y0,x1,y1" -> region; "" or an error naming --region.
std::string parseRegion(const std::string& text, Region2* out) {
  double v[4];
  char tail = 0;
  if (std::sscanf(text.c_str(), "%lf,%lf,%lf,%lf%c", &v[0], &v[1], &v[2], &v[3], &tail) != 4)
    return "--region: expected x0,y0,x1,y1 in metres, got '" + text + "'";
  *out = Region2{std::min(v[0], v[2]), std::min(v[1], v[3]), std::max(v[0], v[2]),
                 std::max(v[1], v[3])};
  for (double x : v)
    if (!std::isfinite(x)) return "--region: every coordinate must be finite";
  if (!(out->max_x_m > out->min_x_m) || !(out->max_y_m > out->min_y_m))
    return "--region: the region must have x0 != x1 and y0 != y1";
  return "";
}

/// OUT/estimates.csv: a header, then t, x, y, yaw, the 3x3 covariance row-major, state, modes.
struct EstimateRow {
  double t_s = 0.0;
  firmware::LocalizerEstimate e;
};
std::string writeEstimates(const std::string& path, const std::vector<EstimateRow>& rows) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return path + ": cannot write";
  std::fprintf(f,
               "t_s,x_m,y_m,yaw_rad,c_xx,c_xy,c_xt,c_yx,c_yy,c_yt,c_tx,c_ty,c_tt,state,modes\n");
  for (const EstimateRow& r : rows) {
    std::fprintf(f, "%.6f,%.6f,%.6f,%.6f", r.t_s, r.e.pose.x_m, r.e.pose.y_m, r.e.pose.yaw_rad);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) std::fprintf(f, ",%.9g", r.e.covariance(i, j));
    std::fprintf(f, ",%s,%zu\n", firmware::toString(r.e.state), r.e.modes);
  }
  const bool ok = std::fflush(f) == 0 && std::ferror(f) == 0;
  return std::fclose(f) == 0 && ok ? "" : path + ": write failed";
}

/// NEES e^T C^-1 e of one estimate against the truth (e = x, y, wrapped yaw); NaN when C is
/// singular.
double neesOf(const firmware::LocalizerEstimate& e, const Pose2& truth) {
  const Eigen::Vector3d d(e.pose.x_m - truth.x_m, e.pose.y_m - truth.y_m,
                          wrapAngle(e.pose.yaw_rad - truth.yaw_rad));
  const Eigen::Matrix3d& c = e.covariance;
  if (!(c.determinant() > 1e-30)) return std::nan("");
  return d.dot(c.inverse() * d);
}

int runLocalize(ToolContext& ctx, const LocalizeOptions& o) {
  // ---- Inputs (every error names its file). The pipeline itself is firmware/localizer.
  firmware::LocalizerOptions lo = o.pipeline;
  lo.seed = static_cast<std::uint64_t>(o.seed);
  if (o.init != "pose" && o.init != "global") {
    std::fprintf(stderr, "localize: --init: expected pose or global, got '%s'\n", o.init.c_str());
    return kExitBadInput;
  }
  lo.global_init = o.init == "global";
  if (lo.frame_budget_ms > 0.0 && !(lo.frame_budget_reserve_ms < lo.frame_budget_ms)) {
    std::fprintf(stderr,
                 "localize: --frame-budget-reserve-ms: %g must be less than --frame-budget-ms (%g)\n",
                 lo.frame_budget_reserve_ms, lo.frame_budget_ms);
    return kExitBadInput;
  }
  if (!o.region.empty()) {
    const std::string e = parseRegion(o.region, &lo.region);
    if (!e.empty()) {
      std::fprintf(stderr, "localize: %s\n", e.c_str());
      return kExitBadInput;
    }
    lo.has_region = true;
  }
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
  // A global start has more hypotheses to carry (one per sign): more particles by default.
  if (loc->globalStart() && !o.particles_given && lo.particles < kGlobalParticles) {
    lo.particles = kGlobalParticles;
    err = loc->configure({o.map, o.calib, o.robot, o.spec, o.weights}, lo, nullptr);
    if (!err.empty()) {
      std::fprintf(stderr, "localize: %s\n", err.c_str());
      return kExitBadInput;
    }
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
  std::vector<EstimateRow> estimates;
  std::vector<std::string> warnings;
  std::uint64_t last_stamp_ns = 0;  // the end of the replay (the result's closing log lines)
  const auto record = [&](double t_s) {
    EstimateRow row;
    row.t_s = t_s;
    if (!loc->estimateWithCovariance(&row.e)) return;
    trajectory.push_back({t_s, row.e.pose});
    estimates.push_back(row);
    if (fox) fox->writeEstimate(ev.stamp_ns, row.e.pose);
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
          record(t_s);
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
        if (std::string w = loc->takeWarning(); !w.empty()) {
          std::fprintf(stderr, "localize: warning at t=%.1f s: %s\n", t_s, w.c_str());
          warnings.push_back(w);
          if (fox) fox->writeLog(ev.stamp_ns, foxglove::LogLevel::kWarning, w);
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
  // The odometry baseline starts at robot.yaml's start pose, or at the truth's first pose when
  // robot.yaml has none (a global start; the baseline then knows more than the filter).
  const Pose2 odo_start = robot.has_initial_pose || truth.empty() ? robot.initial_pose
                                                                  : truth.front().pose;
  const std::vector<platform::StampedPose> odo =
      sim::deadReckonWheelTicks(ticks, robot, odo_start);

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
  {
    sim::ErrorBand band{"filter 2-sigma (position)", "#cc2222", {}, {}};
    double next_t = -1.0;
    for (const EstimateRow& r : estimates) {
      if (r.t_s < next_t) continue;
      next_t = r.t_s + 0.5;
      band.t_s.push_back(r.t_s);
      band.upper_m.push_back(
          2.0 * std::sqrt(std::max(0.0, r.e.covariance(0, 0) + r.e.covariance(1, 1))));
    }
    fig8.bands.push_back(band);
  }
  if (err.empty() && !truth.empty())
    err = writeDetectionChecks(o.out_dir + "/detections.csv", checks);
  if (err.empty()) err = writeEstimates(o.out_dir + "/estimates.csv", estimates);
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
  {
    std::size_t by_state[4] = {0, 0, 0, 0};
    for (const EstimateRow& r : estimates) ++by_state[static_cast<int>(r.e.state)];
    std::printf(
        "  start: %s; final state %s (%zu mode(s)); estimates initializing %zu, ambiguous %zu, "
        "tracking %zu, lost %zu; %zu reset(s) from a detection, %zu detection(s) gated\n",
        loc->globalStart() ? "global" : "robot.yaml's initial_pose", firmware::toString(loc->state()),
        loc->modeCount(), by_state[0], by_state[1], by_state[2], by_state[3], lc.resets, lc.gated);
    std::printf("  residuals: %s\n", loc->residuals().summary().c_str());
    std::printf("  %s\n", loc->signOffsets().summary().c_str());
    for (const std::string& w : warnings) std::printf("  warning: %s\n", w.c_str());
    if (!truth.empty()) {
      double sum = 0.0;
      std::size_t n = 0;
      for (const EstimateRow& r : estimates) {
        if (r.e.state != firmware::LocalizerState::kTracking) continue;
        const double e = neesOf(r.e, sim::poseAt(truth, r.t_s));
        if (!std::isfinite(e)) continue;
        sum += e;
        ++n;
      }
      if (n > 0)
        std::printf("  NEES (x, y, yaw vs ground truth, tracking estimates): mean %.2f over %zu "
                    "(expected 3; consistent within [1.5, 6])\n",
                    sum / static_cast<double>(n), n);
    }
  }
  std::printf(
      "  wrote %s/trajectory.tum, estimates.csv, odometry.tum, control_points.csv, fig7.svg, "
      "fig8.svg\n",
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
  cmd->add_option("--particles", o.pipeline.particles,
                  "Number of particles (default 1000; 3000 with a global start)")
      ->check(CLI::Range(1, 20000))
      ->each([](const std::string&) { o.particles_given = true; });
  cmd->add_option("--adapt-gain", o.pipeline.adapt_gain,
                  "Adaptive correction sigmas: gain on the innovations' robust spread (0 = off)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--adapt-max", o.pipeline.adapt_max_factor,
                  "Adaptive correction sigmas: at most this x the configured sigmas")
      ->check(CLI::Range(1.0, 100.0));
  cmd->add_option("--map-yaw-gain", o.pipeline.sign_offsets.gain,
                  "Per-sign yaw corrections of map.yaml: gain on the heading innovations (0 = off)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--init", o.init,
                  "Start: pose (robot.yaml's initial_pose) or global (anywhere in the region, "
                  "any heading; also when robot.yaml has no initial_pose)");
  cmd->add_option("--region", o.region,
                  "Global start region x0,y0,x1,y1 [m] (default: where the map's signs can be "
                  "seen from)");
  cmd->add_option("--frame-budget-ms", o.pipeline.frame_budget_ms,
                  "Detector frame budget [ms]: bounded work per stage, what it skipped in the "
                  "profile (0 = unbounded; docs/realtime.md)")
      ->check(CLI::Range(0.0, 10000.0));
  cmd->add_option("--frame-budget-reserve-ms", o.pipeline.frame_budget_reserve_ms,
                  "Under --frame-budget-ms, the time a verification step must end before the "
                  "budget [ms] (less than the budget; docs/realtime.md)")
      ->check(CLI::Range(0.0, 10000.0));
  cmd->add_option("--blur-refine", o.pipeline.blur_refine,
                  "Detector: fit the quad and smear of a smeared E (1, default) or not (0)")
      ->check(CLI::IsMember({"0", "1"}));
  cmd->add_option("--noise-scale", o.pipeline.noise_scale,
                  "Prediction noise = this x robot.yaml's odometry sigmas");
  cmd->add_flag("--slip-allowance", o.pipeline.slip_acceleration_allowance,
                "Slip switch: the wheel - visual difference the robot's acceleration explains "
                "is no slip (fewer false switches; the covariance then too wide: "
                "docs/global-localization.md)");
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
