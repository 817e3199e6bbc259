// The scenario simulator: ground truth, wheel ticks (with slip), visual odometry, control-point
// button presses and, for every camera frame, the camera pose relative to each sign.
// Deterministic: the same scenario and seed give the same output, bit for bit, on one platform
// (own Gaussian sampler on std::mt19937_64; separate streams per sensor, so changing one
// sensor's rate does not change another's noise). Across architectures the random draws are the
// same but libm's log/cos may differ in the last bit: measured x86-64 vs armhf on
// tests/data/sim/short.yaml, ground truth identical, one visual-odometry value 1 ulp apart.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "signloc/platform/recording.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/sim/frame_renderer.hpp"
#include "signloc/sim/scenario.hpp"
#include "signloc/types.hpp"

namespace signloc::sim {

/// Ground truth at the integration rate. s_m = distance driven (cumulative), theta_rad =
/// unwrapped heading; wheel angles include slip.
struct TruthSample {
  double t_s = 0.0;
  Pose2 pose;  ///< yaw wrapped to (-pi, pi]
  double v_mps = 0.0;
  double omega_radps = 0.0;
  double s_m = 0.0;
  double theta_rad = 0.0;
  double wheel_left_rad = 0.0;
  double wheel_right_rad = 0.0;
  /// Cumulative heading change from being carried (kidnap), which the odometry does not see:
  /// the odometric heading is theta_rad - carried_rad.
  double carried_rad = 0.0;
};

struct ControlPointHit {
  std::string name;
  std::uint64_t stamp_ns = 0;
  double x_m = 0.0;  ///< the surveyed point (not the robot): errors are measured against it
  double y_m = 0.0;
};

struct FrameSample {
  std::uint64_t stamp_ns = 0;  ///< as the camera driver stamps it (camera_defects.timing)
  double exposure_start_s = 0.0;  ///< true start of row 0's exposure
  Pose2 robot;
  Eigen::Isometry3d T_map_cam = Eigen::Isometry3d::Identity();  ///< optical frame in {M}
  std::vector<SignInCamera> signs;
};

struct SimulationResult {
  std::vector<TruthSample> truth;
  std::vector<platform::GroundTruthPose> groundtruth;  ///< at scenario.groundtruth_rate_hz
  std::vector<platform::WheelTicks> ticks;
  std::vector<platform::VisualOdometry> visual_odometry;
  std::vector<ControlPointHit> control_points;
  std::vector<FrameSample> frames;
  std::vector<GroundFrameSample> ground_frames;  ///< scenario.ground_camera (empty: none)
  std::vector<SlipEpisode> slip_episodes;  ///< fixed + random, as applied
  double duration_s = 0.0;
  double distance_m = 0.0;
  double kidnap_t_s = -1.0;  ///< when the robot was carried (< 0: never)
};

SimulationResult simulate(const Scenario& scenario, std::uint64_t seed);

/// Camera optical frame in {R} from the scenario's extrinsics.
Eigen::Isometry3d robotToCamera(const CameraSpec& camera);
/// Sign frame {E} in {M}: x = right as seen facing the sign, y = up, z = the face's normal.
Eigen::Isometry3d signToMap(const SignPlacement& sign);
/// Signs the camera at T_map_cam can see (in front, facing it, within range), with their poses.
std::vector<SignInCamera> signsInView(const Scenario& scenario, const Eigen::Isometry3d& T_map_cam);
CameraIntrinsics intrinsicsOf(const CameraSpec& camera);
/// True robot pose and camera optical frame in {M} at time t_s of a run (linear interpolation of
/// its ground truth).
TruthSample truthAtTime(const Scenario& scenario, const SimulationResult& run, double t_s);
Eigen::Isometry3d cameraPoseAt(const Scenario& scenario, const SimulationResult& run, double t_s);

/// What `signloc localize` reads beside a simulated run: the scenario's signs (map.yaml), its
/// camera (calib.yaml) and the NOMINAL robot (robot.yaml: nominal wheel radius and track, the
/// noise figures, the camera extrinsics) starting at `initial_pose`.
struct RunDescription {
  platform::SignMap map;
  platform::CameraCalibration calib;
  platform::RobotDescription robot;
};
RunDescription runDescriptionOf(const Scenario& scenario, const Pose2& initial_pose);

}  // namespace signloc::sim
