// `signloc visual-odometry LOG --robot ROBOT [--ground-truth TUM] [--control-points CSV]
//  [--visual-odometry computed|recorded] -o OUT` — the odometry sources of a recording against
// its ground truth, without signs: dead reckoning from
//   wheels   the wheel ticks alone (robot.yaml's nominal geometry),
//   visual   the visual odometry alone (computed by the core's ground visual odometry from
//            /camera/ground/image, or the recorded /odometry/visual),
//   fused    what the particle filter predicts with: wheels calibrated online against the visual
//            odometry, switched to the visual odometry while the slip switch says "slipping"
//            (the localizer's OdometryCalibrator + OdometrySelector, same settings),
// each with its path-length error (% of the distance), its heading drift (degrees per 10 m) and
// its position errors at the control points, and the slip switch against the truth (the wheels
// slip where they and the ground truth disagree by > 5 mm or 5 mrad over 0.1 s): its episodes
// with no true slip in them or the 0.5 s before (false), and the true slip episodes it caught,
// with the delay. Writes OUT/{wheels,visual,fused}.tum.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "localizer.hpp"
#include "replay_common.hpp"
#include "signloc/filter/odometry.hpp"
#include "signloc/filter/odometry_calibration.hpp"
#include "signloc/odometry/ground_visual_odometry.hpp"
#include "signloc/platform/recording.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/sim/replay.hpp"
#include "tool.hpp"

namespace signloc::tool {

namespace {

struct VoEvalOptions {
  std::string log, robot, control_points, ground_truth, out_dir;
  std::string visual_odometry = "computed";
};

/// Unicycle dead reckoning over velocity samples, with the path length and unwrapped heading.
class DeadReckoning {
 public:
  explicit DeadReckoning(const Pose2& start) : pose_(start), heading_rad_(start.yaw_rad) {}
  void step(double t_s, double v_mps, double omega_radps, double dt_s) {
    const double mid = heading_rad_ + 0.5 * omega_radps * dt_s;
    pose_.x_m += v_mps * dt_s * std::cos(mid);
    pose_.y_m += v_mps * dt_s * std::sin(mid);
    heading_rad_ += omega_radps * dt_s;
    pose_.yaw_rad = wrapAngle(heading_rad_);
    path_m_ += std::fabs(v_mps) * dt_s;
    trajectory_.push_back({t_s, pose_});
  }
  const std::vector<platform::StampedPose>& trajectory() const { return trajectory_; }
  double pathM() const { return path_m_; }
  double headingRad() const { return heading_rad_; }

 private:
  Pose2 pose_;
  double heading_rad_;
  double path_m_ = 0.0;
  std::vector<platform::StampedPose> trajectory_;
};

/// The slip switch scored against the ground truth, one wheel step at a time.
class SlipScore {
 public:
  explicit SlipScore(const std::vector<platform::StampedPose>& truth) : truth_(truth) {}
  /// A wheel step (calibrated velocities over dt_s ending at t_s) and the switch's state.
  void step(double t_s, double dt_s, const VelocitySample& wheel, bool flagged) {
    const Pose2 a = sim::poseAt(truth_, t_s - dt_s), b = sim::poseAt(truth_, t_s);
    const double mid = a.yaw_rad + 0.5 * wrapAngle(b.yaw_rad - a.yaw_rad);
    const double ds = (b.x_m - a.x_m) * std::cos(mid) + (b.y_m - a.y_m) * std::sin(mid);
    recent_.push_back({t_s, wheel.v_mps * dt_s - ds,
                       wheel.omega_radps * dt_s - wrapAngle(b.yaw_rad - a.yaw_rad)});
    while (recent_.front().t_s <= t_s - 0.1 + 1e-9) recent_.erase(recent_.begin());
    double em = 0.0, er = 0.0;
    for (const Residual& r : recent_) {
      em += r.m;
      er += r.rad;
    }
    const bool slipping = std::fabs(em) > 0.005 || std::fabs(er) > 0.005;
    steps_.push_back({t_s, dt_s, slipping, flagged});
  }
  void print() const {
    // Runs of flagged and of truly slipping steps (true runs merged across gaps < 0.5 s).
    struct Run {
      double start_s, end_s;
    };
    std::vector<Run> flags, slips;
    double flagged_s = 0.0;
    for (std::size_t i = 0; i < steps_.size(); ++i) {
      const Step& s = steps_[i];
      if (s.flagged) flagged_s += s.dt_s;
      if (s.flagged && (i == 0 || !steps_[i - 1].flagged)) flags.push_back({s.t_s, s.t_s});
      if (s.flagged) flags.back().end_s = s.t_s;
      if (s.slipping) {
        if (slips.empty() || s.t_s - slips.back().end_s >= 0.5) slips.push_back({s.t_s, s.t_s});
        slips.back().end_s = s.t_s;
      }
    }
    std::size_t false_n = 0, caught = 0;
    double false_s = 0.0, delay_sum = 0.0, delay_max = 0.0;
    for (const Run& f : flags) {
      bool any = false;
      for (const Run& r : slips) any = any || (r.start_s <= f.end_s && r.end_s >= f.start_s - 0.5);
      if (!any) {
        ++false_n;
        false_s += f.end_s - f.start_s + 0.02;
      }
    }
    for (const Run& r : slips) {
      double first = -1.0;
      for (const Step& s : steps_)
        if (s.flagged && s.t_s >= r.start_s - 0.1 && s.t_s <= r.end_s) {
          first = s.t_s;
          break;
        }
      if (first < 0.0) continue;
      ++caught;
      const double delay = std::fmax(0.0, first - r.start_s);
      delay_sum += delay;
      delay_max = std::fmax(delay_max, delay);
    }
    std::printf(
        "  slip switch: flagged %.1f s in %zu episodes; false (no true slip): %zu episodes, %.1f s; "
        "true slips caught %zu of %zu, delay mean %.3f s, max %.3f s\n",
        flagged_s, flags.size(), false_n, false_s, caught, slips.size(),
        caught ? delay_sum / static_cast<double>(caught) : 0.0, delay_max);
  }

 private:
  struct Residual {
    double t_s, m, rad;
  };
  struct Step {
    double t_s, dt_s;
    bool slipping, flagged;
  };
  const std::vector<platform::StampedPose>& truth_;
  std::vector<Residual> recent_;
  std::vector<Step> steps_;
};

int runVoEval(ToolContext& ctx, const VoEvalOptions& o) {
  platform::RobotDescription robot;
  std::string err = platform::loadRobotDescription(o.robot, &robot);
  std::vector<platform::ControlPointRecord> cps;
  std::vector<platform::StampedPose> truth;
  const std::string cp_path = orBesideLog(o.control_points, o.log, "control_points.csv");
  const std::string gt_path = orBesideLog(o.ground_truth, o.log, "groundtruth.tum");
  if (err.empty()) err = platform::loadControlPoints(cp_path, &cps);
  if (err.empty()) err = platform::loadTum(gt_path, &truth);
  const bool computed = o.visual_odometry == "computed";
  if (err.empty() && computed && !robot.has_ground_camera)
    err = o.robot + ": no ground_camera block (needed by --visual-odometry computed)";
  auto ground = std::make_unique<odometry::GroundVisualOdometry>();
  if (err.empty() && computed) {
    const Status s = ground->configure(firmware::groundVoConfigOf(robot));
    if (!s) err = o.robot + ": ground_camera: " + s.message();
  }
  if (err.empty() && truth.size() < 2) err = gt_path + ": fewer than two poses";
  if (!err.empty()) {
    std::fprintf(stderr, "visual-odometry: %s\n", err.c_str());
    return kExitBadInput;
  }
  platform::RecordingReader reader;
  const platform::McapResult opened = reader.open(o.log);
  if (!opened.ok()) {
    std::fprintf(stderr, "visual-odometry: %s\n", opened.error.c_str());
    return kExitBadInput;
  }
  const DiffDriveParams dd = firmware::diffDriveParamsOf(robot);
  WheelOdometry wheel;
  OdometrySelector selector;
  OdometryCalibrator calibrator;
  if (!wheel.configure(dd) || !selector.configure(firmware::localizerSlipConfig(), 200000000) ||
      !calibrator.configure(OdometryCalibrationConfig{})) {
    std::fprintf(stderr, "visual-odometry: %s: invalid wheel geometry\n", o.robot.c_str());
    return kExitBadInput;
  }
  const Pose2 start = truth.front().pose;
  DeadReckoning dr_wheel(start), dr_visual(start), dr_fused(start);
  SlipScore slip_score(truth);
  PerfCounter* c_vo = ctx.perf->add("visual_odometry.frame", PerfKind::kElapsed);
  std::size_t frames = 0, used = 0, visual_steps = 0;
  double prev_vo_s = -1.0;
  platform::RecordingEvent ev;
  const auto onVisual = [&](const VelocitySample& s, double dt_s) {
    dr_visual.step(static_cast<double>(s.stamp_ns) * 1e-9, s.v_mps, s.omega_radps, dt_s);
    calibrator.onVisual(s, selector.detector().slipping());
    selector.onVisual(s);
  };
  while (reader.next(&ev)) {
    const double t_s = static_cast<double>(ev.stamp_ns) * 1e-9;
    if (ev.kind == platform::RecordingEvent::Kind::kGroundFrame && computed) {
      ++frames;
      odometry::GroundVoEstimate e;
      {
        PerfScope scope(c_vo);
        e = ground->update(ev.frame.view(), static_cast<std::int64_t>(ev.stamp_ns));
      }
      if (e.ok()) {
        ++used;
        onVisual(e.velocity, e.dt_s);
      }
    } else if (ev.kind == platform::RecordingEvent::Kind::kVisualOdometry && !computed) {
      const VelocitySample s{ev.vo.v_mps, ev.vo.omega_radps,
                             static_cast<std::int64_t>(ev.vo.stamp_ns)};
      if (prev_vo_s >= 0.0) onVisual(s, t_s - prev_vo_s);
      prev_vo_s = t_s;
    } else if (ev.kind == platform::RecordingEvent::Kind::kWheelTicks) {
      const auto v = wheel.update(ev.ticks.left_ticks, ev.ticks.right_ticks,
                                  static_cast<std::int64_t>(ev.ticks.stamp_ns));
      if (!v.isOk()) continue;
      dr_wheel.step(t_s, v.value().v_mps, v.value().omega_radps, wheel.lastIntervalS());
      calibrator.onWheel(v.value());
      const VelocitySample calibrated = calibrator.apply(v.value());
      const OdometryChoice c = selector.select(calibrated);
      if (c.source == OdometrySource::kVisual) ++visual_steps;
      slip_score.step(t_s, wheel.lastIntervalS(), calibrated, c.slipping);
      dr_fused.step(t_s, c.velocity.v_mps, c.velocity.omega_radps, wheel.lastIntervalS());
    }
  }
  for (const std::string& i : reader.issues())
    std::fprintf(stderr, "visual-odometry: warning: %s\n", i.c_str());
  if (dr_wheel.trajectory().empty() || dr_visual.trajectory().empty()) {
    std::fprintf(stderr, "visual-odometry: %s: no wheel ticks or no visual odometry\n",
                 o.log.c_str());
    return kExitBadInput;
  }
  // Ground truth: path length and unwrapped heading change.
  double truth_path_m = 0.0, truth_heading_rad = truth.front().pose.yaw_rad;
  for (std::size_t i = 1; i < truth.size(); ++i) {
    const Pose2& a = truth[i - 1].pose;
    const Pose2& b = truth[i].pose;
    const double step = std::hypot(b.x_m - a.x_m, b.y_m - a.y_m);
    if (step < 1.0) truth_path_m += step;  // a kidnap's jump is no driving
    truth_heading_rad += wrapAngle(b.yaw_rad - a.yaw_rad);
  }
  err = makeOutputDir(o.out_dir);
  if (err.empty()) err = platform::writeTum(o.out_dir + "/wheels.tum", dr_wheel.trajectory());
  if (err.empty()) err = platform::writeTum(o.out_dir + "/visual.tum", dr_visual.trajectory());
  if (err.empty()) err = platform::writeTum(o.out_dir + "/fused.tum", dr_fused.trajectory());
  if (!err.empty()) {
    std::fprintf(stderr, "visual-odometry: %s\n", err.c_str());
    return kExitFailure;
  }
  std::printf("visual-odometry: %s: %.1f m driven, heading turned %.1f deg in total\n",
              o.log.c_str(), truth_path_m,
              (truth_heading_rad - truth.front().pose.yaw_rad) * 180.0 / 3.14159265358979);
  if (computed)
    std::printf(
        "  computed from %zu ground-camera frames: %zu used; rejected: %llu textureless, %llu "
        "weak peak, %llu too fast, %llu inconsistent, %llu gap; %llu dropped frame(s) bridged\n",
        frames, used,
        static_cast<unsigned long long>(ground->count(odometry::GroundVoVerdict::kTextureless)),
        static_cast<unsigned long long>(ground->count(odometry::GroundVoVerdict::kWeakPeak)),
        static_cast<unsigned long long>(ground->count(odometry::GroundVoVerdict::kTooFast)),
        static_cast<unsigned long long>(ground->count(odometry::GroundVoVerdict::kInconsistent)),
        static_cast<unsigned long long>(ground->count(odometry::GroundVoVerdict::kGap)),
        static_cast<unsigned long long>(ground->droppedFrameCount()));
  else
    std::printf("  recorded %s\n", platform::kTopicVisualOdometry);
  std::printf("  fused: %zu of the wheel steps predicted with the visual odometry (slip)\n",
              visual_steps);
  slip_score.print();
  std::printf("  %-8s %12s %18s %14s %14s\n", "source", "path err %", "heading deg/10m",
              "cp mean m", "cp max m");
  const struct {
    const char* name;
    const DeadReckoning* dr;
  } rows[] = {{"wheels", &dr_wheel}, {"visual", &dr_visual}, {"fused", &dr_fused}};
  for (const auto& r : rows) {
    const std::vector<double> e = sim::errorsAtControlPoints(r.dr->trajectory(), cps);
    double mean = 0.0, mx = 0.0;
    for (double x : e) {
      mean += x / static_cast<double>(e.size());
      mx = std::fmax(mx, x);
    }
    const double path_pct = 100.0 * (r.dr->pathM() - truth_path_m) / truth_path_m;
    const double heading = (r.dr->headingRad() - truth_heading_rad) * 180.0 / 3.14159265358979 /
                           (truth_path_m / 10.0);
    std::printf("  %-8s %+12.3f %+18.3f %14.3f %14.3f\n", r.name, path_pct, heading, mean, mx);
  }
  return reader.issues().empty() ? kExitOk : kExitFailure;
}

}  // namespace

void registerVisualOdometryCommand(CLI::App& app, ToolContext& ctx) {
  auto* cmd = app.add_subcommand(
      "visual-odometry",
      "Odometry sources of a recording vs its ground truth: wheels, visual, fused (no signs)");
  static VoEvalOptions o;
  cmd->add_option("log", o.log, "Recording (.mcap)")->required();
  cmd->add_option("--robot", o.robot, "robot.yaml (wheels, ground_camera)")->required();
  cmd->add_option("--control-points", o.control_points,
                  "control_points.csv (default: beside LOG)");
  cmd->add_option("--ground-truth", o.ground_truth, "groundtruth.tum (default: beside LOG)");
  cmd->add_option("--visual-odometry", o.visual_odometry,
                  "computed (from /camera/ground/image) or recorded (/odometry/visual)")
      ->check(CLI::IsMember({"computed", "recorded"}));
  cmd->add_option("-o,--out", o.out_dir, "Output directory")->required();
  cmd->callback([&ctx] { ctx.exit_code = runVoEval(ctx, o); });
}

}  // namespace signloc::tool
