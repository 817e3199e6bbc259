// The small files around a recording (formats in docs/recording.md):
//   map.yaml            the signs' poses in the map
//   calib.yaml          camera intrinsics, ROS camera_info YAML (plumb_bob)
//   robot.yaml          wheel/encoder geometry, odometry noise, camera extrinsics, start pose
//   *.tum               trajectories, TUM format "t x y z qx qy qz qw" (seconds, metres)
//   control_points.csv  "name,t,x,y" (seconds, metres)
// Every loader returns "" on success or one sentence naming the file, the field and the problem.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "signloc/types.hpp"

namespace signloc::platform {

/// One sign: {E} origin (x, y, z) in the map and yaw = the direction its face looks.
struct MapSign {
  int id = 0;
  double x_m = 0.0, y_m = 0.0, z_m = 0.0, yaw_rad = 0.0;
  /// Optional (a map `signloc slam` built; localize ignores both): how many detections the
  /// sign's pose rests on, and its covariance over (x_m, y_m, yaw_rad), row-major, m^2 / m rad /
  /// rad^2. 0 / has_covariance false when the file has none.
  std::int64_t observations = 0;
  bool has_covariance = false;
  std::array<double, 9> covariance{};
};

struct SignMap {
  std::string frame_id = "map";
  std::vector<MapSign> signs;
};

/// ROS camera_info YAML (camera_calibration_parsers), plumb_bob only.
struct CameraCalibration {
  std::string camera_name = "camera";
  int width = 0, height = 0;
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  std::array<double, 5> distortion{};  ///< k1, k2, p1, p2, k3
};

/// What localize needs to know about the robot.
struct RobotDescription {
  double wheel_radius_left_m = 0.0;
  double wheel_radius_right_m = 0.0;
  double track_width_m = 0.0;
  std::int64_t ticks_per_revolution = 0;
  /// Width of the recorded tick counters, bits (`wheels.tick_counter_bits`, optional, 2..64,
  /// default 64): counts are differenced modulo 2^bits (DiffDriveParams::counter_bits). Read
  /// only: writeRobotDescription omits it (the simulator's counters are 64-bit totals).
  int tick_counter_bits = 64;
  double odometry_v_sigma_mps = 0.0;  ///< wheel odometry noise (filter prediction)
  double odometry_omega_sigma_radps = 0.0;
  double visual_odometry_v_sigma_mps = 0.0;
  double visual_odometry_omega_sigma_radps = 0.0;
  /// Camera body frame (x forward, y left, z up) in the robot frame; optical frame from it by
  /// the ROS camera_link -> optical rotation. Positive pitch = tilted down.
  double camera_x_m = 0.0, camera_y_m = 0.0, camera_z_m = 0.0;
  double camera_roll_rad = 0.0, camera_pitch_rad = 0.0, camera_yaw_rad = 0.0;
  Pose2 initial_pose;  ///< where the run starts (the filter starts all particles there)
  /// Optional `ground_camera:` block: the downward visual-odometry camera (pinhole) and its
  /// mounting (odometry/ground_visual_odometry.hpp's GroundCameraModel, same frames).
  bool has_ground_camera = false;
  int ground_width = 0, ground_height = 0;
  double ground_fx = 0.0, ground_fy = 0.0, ground_cx = 0.0, ground_cy = 0.0;
  double ground_x_m = 0.0, ground_y_m = 0.0, ground_height_m = 0.0, ground_yaw_rad = 0.0;
  double ground_height_sigma_m = 0.0;  ///< std of the height about height_m (bumps)
  /// False when robot.yaml has no `initial_pose`: the start is unknown and the localizer starts
  /// globally (docs/global-localization.md); initial_pose is then (0, 0, 0) and unused.
  bool has_initial_pose = true;
};

struct StampedPose {
  double t_s = 0.0;
  Pose2 pose;
};

struct ControlPointRecord {
  std::string name;
  double t_s = 0.0;
  double x_m = 0.0, y_m = 0.0;
};

std::string writeSignMap(const std::string& path, const SignMap& map);
std::string loadSignMap(const std::string& path, SignMap* map);
std::string writeCameraCalibration(const std::string& path, const CameraCalibration& calib);
std::string loadCameraCalibration(const std::string& path, CameraCalibration* calib);
std::string writeRobotDescription(const std::string& path, const RobotDescription& robot);
std::string loadRobotDescription(const std::string& path, RobotDescription* robot);

/// TUM trajectory (planar poses: z = 0, rotation about z).
std::string writeTum(const std::string& path, const std::vector<StampedPose>& poses);
std::string loadTum(const std::string& path, std::vector<StampedPose>* poses);
std::string writeControlPoints(const std::string& path,
                               const std::vector<ControlPointRecord>& points);
std::string loadControlPoints(const std::string& path, std::vector<ControlPointRecord>* points);

}  // namespace signloc::platform
