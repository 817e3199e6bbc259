// Offline replay functions shared by `signloc odometry` and `signloc localize`: wheel-tick dead
// reckoning, errors at control points, and the paper-style plots (Fig. 7 paths, Fig. 8 errors)
// as self-contained SVG files.
#pragma once

#include <string>
#include <vector>

#include "signloc/platform/recording.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/types.hpp"

namespace signloc::sim {

/// One step of that dead reckoning: `pose` moved by the wheel travel between two tick messages.
Pose2 advanceDeadReckoning(const Pose2& pose, const platform::WheelTicks& from,
                           const platform::WheelTicks& to, const platform::RobotDescription& robot);

/// Differential-drive dead reckoning from cumulative wheel ticks (robot.yaml geometry), starting
/// at `start` at the first tick message; one pose per tick message (midpoint integration).
std::vector<platform::StampedPose> deadReckonWheelTicks(
    const std::vector<platform::WheelTicks>& ticks, const platform::RobotDescription& robot,
    const Pose2& start);

/// The trajectory's pose at t_s (linear interpolation; clamped to its ends). Empty -> start.
Pose2 poseAt(const std::vector<platform::StampedPose>& trajectory, double t_s);

/// Distance between each control point's surveyed position and the trajectory at its time.
std::vector<double> errorsAtControlPoints(const std::vector<platform::StampedPose>& trajectory,
                                          const std::vector<platform::ControlPointRecord>& points);

struct PlotPath {
  std::string label;   ///< legend text, e.g. "odometry (wheel)"
  std::string colour;  ///< SVG colour, e.g. "#555555"
  std::vector<platform::StampedPose> poses;
  bool dashed = false;
};

struct Fig7Data {
  std::string title;
  std::vector<PlotPath> paths;
  std::vector<platform::MapSign> signs;                      ///< drawn as their {B} x/y axes
  std::vector<platform::ControlPointRecord> control_points;  ///< surveyed points + press times
  std::vector<double> detection_times_s;  ///< marks on paths[detection_path] at these times
  int detection_path = -1;
};

struct ErrorSeries {
  std::string label;
  std::string colour;
  std::vector<double> t_s;      ///< one per control point
  std::vector<double> error_m;  ///< same length
  std::vector<std::string> names;
};

/// A shaded band from 0 to upper_m over time (e.g. the estimate's 2-sigma position radius).
struct ErrorBand {
  std::string label;
  std::string colour;
  std::vector<double> t_s;
  std::vector<double> upper_m;  ///< same length
};

struct Fig8Data {
  std::string title;
  std::vector<ErrorSeries> series;
  std::vector<ErrorBand> bands;  ///< drawn under the series
  std::vector<double> detection_times_s;  ///< ticks on the time axis
};

/// Writes the plots; "" on success or a sentence naming the file. Axes: "x [m]" / "y [m]"
/// (equal scale) and "time [s]" / "error [m]".
std::string writeFig7Svg(const std::string& path, const Fig7Data& data);
std::string writeFig8Svg(const std::string& path, const Fig8Data& data);

}  // namespace signloc::sim
