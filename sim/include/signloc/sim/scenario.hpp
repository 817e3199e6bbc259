// A simulation scenario (data/scenarios/*.yaml): the area, the route, the robot and its sensors.
// Documented field by field in docs/recording.md ("Scenario files") and in paper-5.yaml.
//
// Frames: map {M} (x east, y north, z up, metres), robot {R} (x forward, y left, z up),
// camera body (ROS camera_link: x forward, y left, z up) mounted on {R} by `camera.extrinsics`;
// the optical frame (x right, y down, z forward) follows from it by the fixed ROS rotation.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "signloc/sim/camera_defects.hpp"
#include "signloc/sim/ground_camera.hpp"

namespace signloc::sim {

struct ControlPoint {
  std::string name;
  double x_m = 0.0;
  double y_m = 0.0;
};

/// A sign in the map: {E} origin at (x, y, z) and yaw = the direction its face (+z of {E}) looks,
/// counter-clockwise from the map's x axis.
struct SignPlacement {
  double x_m = 0.0;
  double y_m = 0.0;
  double z_m = 0.0;
  double yaw_rad = 0.0;
};

/// How the robot drives the route: turn in place toward the next point, drive straight, stop.
struct MotionSpec {
  double max_speed_mps = 0.6;
  double min_cruise_speed_mps = 0.3;  ///< each segment's cruise speed is drawn in [min, max]
  double speed_wobble_mps = 0.05;     ///< sinusoidal variation of the cruise speed
  double speed_wobble_period_s = 7.0;
  double accel_mps2 = 0.3;
  double turn_rate_radps = 0.6;
  double turn_accel_radps2 = 1.0;
  double dwell_s = 1.5;           ///< stop over each control point; the button is pressed mid-stop
  double start_dwell_s = 2.0;     ///< stop at the first point before leaving
  double sample_rate_hz = 200.0;  ///< internal integration rate of the ground truth
};

/// Differential-drive robot: the TRUE parameters (the simulation) and the NOMINAL ones that
/// robot.yaml hands to localize (a calibrated-but-imperfect robot, so odometry drifts).
struct RobotSpec {
  double wheel_radius_left_m = 0.11;
  double wheel_radius_right_m = 0.11;
  double track_width_m = 0.4;
  double nominal_wheel_radius_m = 0.11;
  double nominal_track_width_m = 0.4;
  std::int64_t ticks_per_revolution = 2048;
  double ticks_rate_hz = 50.0;
  /// Odometry noise figures written to robot.yaml for the filter (the sim does not use them).
  double odometry_v_sigma_mps = 0.02;
  double odometry_omega_sigma_radps = 0.03;
};

/// A wheel slip episode: over [start_s, start_s + duration_s] each wheel turns (1 + slip) times
/// what the ground motion needs (slip >= 0: spinning; the robot itself moves as planned).
struct SlipEpisode {
  double start_s = 0.0;
  double duration_s = 0.0;
  double left = 0.0;
  double right = 0.0;
};

struct SlipSpec {
  std::vector<SlipEpisode> episodes;  ///< fixed episodes
  double random_rate_per_min = 0.0;   ///< plus random ones (Poisson), drawn from the seed
  double random_min_duration_s = 0.5;
  double random_max_duration_s = 2.0;
  double random_max_slip = 0.3;
};

/// The kidnapped robot (Thrun et al. 2005, §8.3.5): after its stop at path[after_path_index]
/// the robot is lifted and put down at (x_m, y_m) facing yaw_rad, where it waits put_down_s and
/// then drives on to path[after_path_index + 1]. The wheels and the visual odometry do not see
/// the carrying (the pose jumps in the ground truth only).
struct KidnapSpec {
  bool enabled = false;
  int after_path_index = 0;
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double put_down_s = 1.0;
};

/// Visual odometry (Machado & Pereira 2006): immune to wheel slip, noisy from the robot's
/// vertical motion. v = v_true * (1 + bump) + N(0, v_sigma); omega = omega_true + N(0, sigma).
/// `bump` is a first-order Gauss-Markov process (std bump_fraction, correlation bump_tau_s).
struct VisualOdometrySpec {
  double rate_hz = 10.0;
  double v_sigma_mps = 0.01;
  double omega_sigma_radps = 0.01;
  double bump_fraction = 0.05;
  double bump_tau_s = 0.5;
};

/// Pinhole + plumb_bob camera (OpenCV / ROS camera_info convention), mounted on the robot.
struct CameraSpec {
  int width = 640;
  int height = 480;
  double rate_hz = 5.0;
  double fx = 500.0, fy = 500.0, cx = 319.5, cy = 239.5;
  std::array<double, 5> distortion{};  ///< k1, k2, p1, p2, k3
  /// Pose of the camera body frame (ROS camera_link: x forward, y left, z up) in {R}. Positive
  /// pitch tilts the camera down (right-handed about y = left).
  double x_m = 0.0, y_m = 0.0, z_m = 0.5;
  double roll_rad = 0.0, pitch_rad = 0.0, yaw_rad = 0.0;
  double max_range_m = 15.0;  ///< signs farther than this are not handed to the renderer
};

struct Scenario {
  std::string name;
  std::string source;  ///< the file it was read from
  std::uint64_t seed = 1;
  std::vector<ControlPoint> control_points;
  std::vector<std::string> path;  ///< control point names, in driving order
  std::vector<SignPlacement> signs;
  MotionSpec motion;
  RobotSpec robot;
  SlipSpec slip;
  KidnapSpec kidnap;
  VisualOdometrySpec visual_odometry;
  CameraSpec camera;
  CameraDefectsSpec camera_defects;  ///< docs/camera-defects.md; disabled = ideal camera
  SceneSpec scene;                   ///< light, occluders, distractors (docs/camera-defects.md)
  GroundCameraSpec ground_camera;  ///< optional section `ground_camera` (enabled when present)
  double groundtruth_rate_hz = 50.0;

  /// Index of the control point called `name`, or -1.
  int controlPointIndex(const std::string& name) const;
};

/// Result of loading: `error` empty on success, else one sentence naming the file, the field
/// (e.g. "motion.max_speed_mps") and its line.
struct ScenarioResult {
  Scenario scenario;
  std::string error;
  bool ok() const { return error.empty(); }
};

ScenarioResult loadScenario(const std::string& path);
/// Parses YAML text; `source` names it in messages.
ScenarioResult parseScenario(const std::string& yaml_text, const std::string& source);

}  // namespace signloc::sim
