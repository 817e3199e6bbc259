// Functions shared by the replay subcommands (`odometry`, `localize`, `map`): inputs beside a log,
// the detector built from its three files (localizer.hpp), control-point error tables and
// series, output dirs.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "localizer.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/profiling.hpp"
#include "signloc/sim/replay.hpp"
#include "signloc/types.hpp"

namespace signloc::tool {

/// `name` in the directory of `log` (e.g. control_points.csv, groundtruth.tum).
std::string besideLog(const std::string& log, const char* name);
/// `path` if given, else `name` beside the log.
std::string orBesideLog(const std::string& path, const std::string& log, const char* name);

/// The detector from its three files (firmware/localizer: the same construction as the
/// localization pipeline's).
using firmware::makeDetector;

/// One P3P solution of a sign detection as the sign's pose in the robot frame.
struct SignInRobotFrame {
  double x_m = 0.0, y_m = 0.0, z_m = 0.0;
  double yaw_rad = 0.0;  ///< direction the sign's face looks, robot frame
  double range_m = 0.0;  ///< camera to sign
};
/// The detection's solutions that stand upright (the sign's y_E axis within 0.25 rad of the
/// vertical: localize's off-ground gate), in the robot frame through the camera extrinsics;
/// `*not_upright` is incremented once per solution dropped.
std::vector<SignInRobotFrame> uprightSignsInRobot(const Detection& detection,
                                                  const CameraExtrinsics& extrinsics,
                                                  std::size_t* not_upright);

/// Creates `dir` (and parents); "" or a sentence naming it.
std::string makeOutputDir(const std::string& dir);

/// One column of a control-point error table.
struct ErrorColumn {
  std::string name;  ///< CSV header and table heading, e.g. "error_filter_m"
  std::vector<double> error_m;
};

/// Writes "name,t,<columns...>" (one row per point); "" or a sentence naming the file.
std::string writeControlPointErrors(const std::string& path,
                                    const std::vector<platform::ControlPointRecord>& points,
                                    const std::vector<ErrorColumn>& columns);
/// Prints the same as an aligned table on stdout (two-space indent).
void printControlPointErrors(const std::vector<platform::ControlPointRecord>& points,
                             const std::vector<ErrorColumn>& columns);
/// A Fig. 8 series: the errors at the points' times.
sim::ErrorSeries errorSeries(const std::string& label, const std::string& colour,
                             const std::vector<platform::ControlPointRecord>& points,
                             const std::vector<double>& error_m);

/// One sign detection checked against the ground truth (localize's detections.csv): the
/// (sign, P3P solution) pair nearest the truth and its errors in the paper's polar coordinates,
/// and the filter's position error just before and after the correction.
struct DetectionCheck {
  double t_s = 0.0;
  int sign = -1;         ///< map index of the sign that best explains the detection
  double range_m = 0.0;  ///< true range to it
  std::size_t solutions = 0;
  int best_solution = -1;  ///< index into the solutions (sorted by p3 reprojection)
  double dr_m = 0.0, dbearing_rad = 0.0, dheading_rad = 0.0;
  double error_before_m = 0.0, error_after_m = 0.0;
};

/// Fills sign .. dheading_rad of `out` from the solutions (robot in {B}) and the true pose.
void checkDetection(const std::vector<Pose2>& beacons, const PolarPose* solutions,
                    std::size_t count, const Pose2& truth, DetectionCheck* out);
std::string writeDetectionChecks(const std::string& path, const std::vector<DetectionCheck>& rows);

/// The kidnapping seen in a ground truth: the first step faster than 5 m/s (a pose jump).
/// Recovery is counted in sign detections after the jump: `detections` = the first one after
/// which the filter's error is < threshold_m; `stable_detections` = the first one from which the
/// filter's trajectory (every recorded estimate) stays < threshold_m to the end of the run.
struct KidnapRecovery {
  bool kidnapped = false;
  double t_s = 0.0;     ///< when the pose jumped
  double jump_m = 0.0;  ///< how far
  int detections = -1;  ///< -1: never
  double recovered_t_s = 0.0;
  int stable_detections = -1;
  double stable_t_s = 0.0;
};
KidnapRecovery kidnapRecovery(const std::vector<platform::StampedPose>& truth,
                              const std::vector<platform::StampedPose>& trajectory,
                              const std::vector<DetectionCheck>& detections, double threshold_m);

}  // namespace signloc::tool
