// `signloc localize LOG --map MAP --calib CALIB --robot ROBOT [--seed S] -o OUT` — replays a
// recording through the real pipeline, as the paper processed its recordings off-line (§5.1).
// The pipeline (odometry + slip switch -> predict; frames -> detector -> P3P -> correct) is
// firmware/localizer/localizer.hpp, shared with signlocd's live loop.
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

#include "localizer.hpp"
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
  double noise_scale = 20.0;
  double sigma_range_m = ParticleFilterConfig{}.sigma_range_m;
  double sigma_bearing_rad = ParticleFilterConfig{}.sigma_bearing_rad;
  double sigma_heading_rad = ParticleFilterConfig{}.sigma_heading_rad;
  bool no_progress = false;
};

std::string besideLog(const std::string& log, const char* name) {
  const std::filesystem::path p = std::filesystem::path(log).parent_path() / name;
  return p.string();
}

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
  firmware::LocalizerOptions lo;
  lo.seed = static_cast<std::uint64_t>(o.seed);
  lo.particles = o.particles;
  lo.noise_scale = o.noise_scale;
  lo.sigma_range_m = o.sigma_range_m;
  lo.sigma_bearing_rad = o.sigma_bearing_rad;
  lo.sigma_heading_rad = o.sigma_heading_rad;
  auto loc = std::make_unique<firmware::Localizer>();
  std::string err = loc->configure({o.map, o.calib, o.robot, o.spec, o.weights}, lo, ctx.perf);
  const platform::RobotDescription& robot = loc->robot();
  const platform::SignMap& map = loc->map();
  const std::string cp_path =
      o.control_points.empty() ? besideLog(o.log, "control_points.csv") : o.control_points;
  std::vector<platform::ControlPointRecord> surveyed;
  const bool have_cp_file = std::filesystem::exists(cp_path);
  if (err.empty() && (have_cp_file || !o.control_points.empty()))
    err = platform::loadControlPoints(cp_path, &surveyed);
  const std::string gt_path =
      o.ground_truth.empty() ? besideLog(o.log, "groundtruth.tum") : o.ground_truth;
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
  platform::RecordingEvent ev;
  const auto record = [&](double t_s) {
    FilterEstimate est;
    if (loc->estimate(&est)) trajectory.push_back({t_s, est.mode.pose});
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
      case platform::RecordingEvent::Kind::kWheelTicks:
        ticks.push_back(ev.ticks);
        if (loc->onWheelTicks(static_cast<std::int64_t>(ev.ticks.stamp_ns), ev.ticks.left_ticks,
                              ev.ticks.right_ticks))
          record(t_s);
        else if (trajectory.empty())
          trajectory.push_back({t_s, robot.initial_pose});
        break;
      case platform::RecordingEvent::Kind::kVisualOdometry:
        loc->onVisualOdometry(static_cast<std::int64_t>(ev.vo.stamp_ns), ev.vo.v_mps,
                              ev.vo.omega_radps);
        break;
      case platform::RecordingEvent::Kind::kFrame:
        if (loc->onFrame(static_cast<std::int64_t>(ev.stamp_ns), ev.frame.view()) > 0)
          detection_times_s.push_back(t_s);
        record(t_s);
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
        } else if (have_cp_file) {
          std::fprintf(stderr, "localize: warning: control point '%s' is not in %s\n",
                       c.name.c_str(), cp_path.c_str());
        }
        break;
      }
      case platform::RecordingEvent::Kind::kGroundTruth:
        break;
    }
    progress.update(t_s, loc->counters().detections);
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
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "localize: %s: cannot create the output directory: %s\n",
                 o.out_dir.c_str(), ec.message().c_str());
    return kExitFailure;
  }
  err = platform::writeTum(o.out_dir + "/trajectory.tum", trajectory);
  if (err.empty()) err = platform::writeTum(o.out_dir + "/odometry.tum", odo);
  const std::vector<double> e_pf = sim::errorsAtControlPoints(trajectory, cps);
  const std::vector<double> e_odo = sim::errorsAtControlPoints(odo, cps);
  if (err.empty()) {
    const std::string path = o.out_dir + "/control_points.csv";
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (!f) {
      err = path + ": cannot create";
    } else {
      std::fprintf(f, "name,t,error_filter_m,error_odometry_m\n");
      for (std::size_t i = 0; i < cps.size(); ++i)
        std::fprintf(f, "%s,%.3f,%.4f,%.4f\n", cps[i].name.c_str(), cps[i].t_s, e_pf[i], e_odo[i]);
      if (std::fclose(f) != 0) err = path + ": write failed";
    }
  }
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
  sim::ErrorSeries s_pf{"particle filter", "#cc2222", {}, e_pf, {}};
  sim::ErrorSeries s_odo{"wheel odometry", "#555555", {}, e_odo, {}};
  for (const platform::ControlPointRecord& c : cps) {
    s_pf.t_s.push_back(c.t_s);
    s_pf.names.push_back(c.name);
  }
  s_odo.t_s = s_pf.t_s;
  s_odo.names = s_pf.names;
  fig8.series = {s_odo, s_pf};
  fig8.detection_times_s = detection_times_s;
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
    std::printf("  %-6s %9s %16s %18s\n", "point", "t_s", "error_filter_m", "error_odometry_m");
    double sum = 0.0, mx = 0.0;
    for (std::size_t i = 0; i < cps.size(); ++i) {
      std::printf("  %-6s %9.2f %16.3f %18.3f\n", cps[i].name.c_str(), cps[i].t_s, e_pf[i],
                  e_odo[i]);
      sum += e_pf[i];
      mx = std::max(mx, e_pf[i]);
    }
    std::printf(
        "  filter error: mean %.3f m, max %.3f m; odometry error at the last point %.3f m\n",
        sum / static_cast<double>(cps.size()), mx, e_odo.back());
  }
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
  cmd->callback([&ctx] { ctx.exit_code = runLocalize(ctx, o); });
}

}  // namespace signloc::tool
