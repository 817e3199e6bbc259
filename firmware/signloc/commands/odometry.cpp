// `signloc odometry LOG --robot ROBOT.yaml [--control-points CSV] [--map MAP.yaml]
//  [--ground-truth TUM] -o OUT` — the odometry-only baseline of a recording: dead reckoning from
// the wheel ticks alone (no visual odometry, no signs), written as OUT/odometry.tum, with the
// error at each control point (OUT/odometry_errors.csv) and paper-style plots OUT/fig7.svg
// (paths, signs, control points) and OUT/fig8.svg (error over time).
#include <cstdio>
#include <string>
#include <vector>

#include "replay_common.hpp"
#include "signloc/platform/recording.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/sim/replay.hpp"
#include "tool.hpp"

namespace signloc::tool {

namespace {

struct OdometryOptions {
  std::string log, robot, map, control_points, ground_truth, out_dir;
};

int runOdometry(ToolContext& ctx, const OdometryOptions& o) {
  platform::RobotDescription robot;
  std::string err = platform::loadRobotDescription(o.robot, &robot);
  platform::SignMap map;
  std::vector<platform::ControlPointRecord> cps;
  std::vector<platform::StampedPose> truth;
  if (err.empty() && !o.map.empty()) err = platform::loadSignMap(o.map, &map);
  if (err.empty() && !o.control_points.empty())
    err = platform::loadControlPoints(o.control_points, &cps);
  if (err.empty() && !o.ground_truth.empty()) err = platform::loadTum(o.ground_truth, &truth);
  if (!err.empty()) {
    std::fprintf(stderr, "odometry: %s\n", err.c_str());
    return kExitBadInput;
  }
  platform::RecordingReader reader;
  const platform::McapResult opened = reader.open(o.log);
  if (!opened.ok()) {
    std::fprintf(stderr, "odometry: %s\n", opened.error.c_str());
    return kExitBadInput;
  }
  PerfCounter* c_read = ctx.perf->add("odometry.read_log", PerfKind::kElapsed);
  std::vector<platform::WheelTicks> ticks;
  {
    PerfScope scope(c_read);
    platform::RecordingEvent ev;
    while (reader.next(&ev))
      if (ev.kind == platform::RecordingEvent::Kind::kWheelTicks) ticks.push_back(ev.ticks);
  }
  for (const std::string& i : reader.issues())
    std::fprintf(stderr, "odometry: warning: %s\n", i.c_str());
  if (ticks.size() < 2) {
    std::fprintf(stderr, "odometry: %s: fewer than two wheel-tick messages\n", o.log.c_str());
    return kExitBadInput;
  }
  const std::vector<platform::StampedPose> odo =
      sim::deadReckonWheelTicks(ticks, robot, robot.initial_pose);

  err = makeOutputDir(o.out_dir);
  if (!err.empty()) {
    std::fprintf(stderr, "odometry: %s\n", err.c_str());
    return kExitFailure;
  }
  err = platform::writeTum(o.out_dir + "/odometry.tum", odo);
  const std::vector<ErrorColumn> columns = {
      {"error_odometry_m", sim::errorsAtControlPoints(odo, cps)}};
  if (err.empty() && !cps.empty())
    err = writeControlPointErrors(o.out_dir + "/odometry_errors.csv", cps, columns);
  sim::Fig7Data fig7;
  fig7.title = "Paths: wheel odometry only" + std::string(truth.empty() ? "" : " and ground truth");
  if (!truth.empty()) fig7.paths.push_back({"ground truth", "#3366cc", truth, true});
  fig7.paths.push_back({"wheel odometry", "#555555", odo, false});
  fig7.signs = map.signs;
  fig7.control_points = cps;
  sim::Fig8Data fig8;
  fig8.title = "Error at the control points";
  fig8.series.push_back(errorSeries("wheel odometry", "#555555", cps, columns[0].error_m));
  if (err.empty()) err = sim::writeFig7Svg(o.out_dir + "/fig7.svg", fig7);
  if (err.empty()) err = sim::writeFig8Svg(o.out_dir + "/fig8.svg", fig8);
  if (!err.empty()) {
    std::fprintf(stderr, "odometry: %s\n", err.c_str());
    return kExitFailure;
  }
  std::printf("odometry: %zu wheel-tick messages, %.1f s, from %s\n", ticks.size(),
              odo.back().t_s - odo.front().t_s, o.log.c_str());
  if (!cps.empty()) printControlPointErrors(cps, columns);
  std::printf("  wrote %s/odometry.tum%s, fig7.svg, fig8.svg\n", o.out_dir.c_str(),
              cps.empty() ? "" : ", odometry_errors.csv");
  return reader.issues().empty() ? kExitOk : kExitFailure;
}

}  // namespace

void registerOdometryCommand(CLI::App& app, ToolContext& ctx) {
  auto* cmd = app.add_subcommand(
      "odometry", "Odometry-only baseline of a recording: dead reckoning from the wheel ticks");
  static OdometryOptions o;
  cmd->add_option("log", o.log, "Recording (.mcap)")->required();
  cmd->add_option("--robot", o.robot, "robot.yaml (wheels, encoders, start pose)")->required();
  cmd->add_option("--map", o.map, "map.yaml (signs, for the plot)");
  cmd->add_option("--control-points", o.control_points, "control_points.csv (name,t,x,y)");
  cmd->add_option("--ground-truth", o.ground_truth, "groundtruth.tum (for the plot)");
  cmd->add_option("-o,--out", o.out_dir, "Output directory")->required();
  cmd->callback([&ctx] { ctx.exit_code = runOdometry(ctx, o); });
}

}  // namespace signloc::tool
