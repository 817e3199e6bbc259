// Online mapping of the signs (core's FastSlam, signloc/slam/fastslam.hpp) wired like the
// localization pipeline (localizer.hpp) for both users: `signloc slam --online` (a recording)
// and signlocd's `localization: mode: slam` (live or replayed):
//   wheel ticks -> WheelOdometry -> OdometryCalibrator (online fit against visual odometry)
//   -> OdometrySelector (slip switch) -> FastSlam::predictDt;
//   each camera frame -> Detector (SIFT -> perceptron -> blob/corners -> NCC -> P3P) -> each
//   detection's upright P3P solutions in {R} (camera extrinsics from robot.yaml)
//   -> FastSlam::observe (which sign each detection shows);
//   the raw wheel steps, the visual odometry's steps while slipping and the detections to
//   smoother_max_range_m -> SlamSmoother (keyframe graph); map() smooths the filter's exported
//   map with it (where the signs are).
// The map frame is robot.yaml's initial_pose (the start pose; required). No map file is read.
// The large objects (detector, FastSlam, SlamSmoother) are allocated once in configure(); the
// per-sample calls do not allocate.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "signloc/detector/detector.hpp"
#include "signloc/filter/odometry.hpp"
#include "signloc/filter/odometry_calibration.hpp"
#include "signloc/geometry/pose.hpp"
#include "signloc/image.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/profiling.hpp"
#include "signloc/slam/fastslam.hpp"
#include "signloc/slam/slam_smoother.hpp"

namespace signloc::firmware {

/// The files the mapper is configured from (every error names one of them).
struct SlamMapperFiles {
  std::string calib;    ///< calib.yaml: camera intrinsics
  std::string robot;    ///< robot.yaml: wheels, odometry noise, camera extrinsics, start pose
  std::string spec;     ///< the sign spec YAML
  std::string weights;  ///< the perceptron weights
};

struct SlamMapperOptions {
  /// Core tuning (fastslam.hpp); num_particles, seed and the motion noise are set from the
  /// fields below.
  FastSlamConfig slam{};
  int particles = 300;
  std::uint64_t seed = 1;
  /// Prediction noise = robot.yaml's odometry sigmas x noise_scale (at least 0.01 each). 1, not
  /// the localizer's 2: wider clouds made noisier maps (paper-5 seed 1: scale 4 worst sign
  /// 0.95 m, scale 1 0.16 m at 500 particles).
  double noise_scale = 1.0;
  /// Predict with the wheel odometry calibrated online against the visual odometry.
  bool calibrate_odometry = true;
  /// The slip switch's acceleration allowance (localizer.hpp's localizerSlipConfig): turn starts
  /// and ends stay on the wheels. Without it the lagging visual odometry takes over there and
  /// each turn in place gains and then loses a few degrees, which the signs seen mid-turn absorb
  /// into the particles' heading (paper-5 seed 3: +3 deg at the turn at 120-126 s).
  bool slip_acceleration_allowance = true;
  /// P3P solutions whose sign is tilted more than this from upright are dropped (localize's
  /// off-ground gate).
  double max_tilt_rad = 0.25;
  /// map() smooths the filter's map with the keyframe graph (slam_smoother.hpp): the filter
  /// decides which sign each detection shows, the graph of the whole drive so far places them.
  /// Off: the heaviest particle's map as it is.
  bool smooth = true;
  /// The smoother's odometry takes its distance from the calibration's b0, b1 too (fitted to
  /// the visual odometry, whose correlated speed error then sets the map's scale); off: from
  /// robot.yaml's wheel radii, the heading from the calibration (the offline graph's default).
  bool smooth_calibrated_distance = false;
  /// Detections farther than this (camera to sign) stay out of the smoother. Farther than the
  /// filter's 8 m: the graph weighs each by its range (paper-5 and campus-12 worst sign 0.06 m
  /// with 16 m, 0.19 m with 8 m).
  double smoother_max_range_m = 16.0;
  /// The smoother's tuning; its camera position is set from robot.yaml.
  SlamSmootherConfig smoother{};
};

struct SlamMapperCounters {
  std::size_t frames = 0;
  std::size_t detections = 0;          ///< detections with at least one upright solution
  std::size_t rejected_solutions = 0;  ///< solutions not upright
  std::size_t wheel_readings = 0;
  std::size_t predictions = 0;
  std::size_t size_mismatch_frames = 0;  ///< frames whose size differs from calib.yaml's
  std::size_t smooth_failures = 0;       ///< map() calls that kept the filter's map (reason logged
                                         ///< in last_smooth_error)
};

class SlamMapper {
 public:
  SlamMapper();
  ~SlamMapper();
  SlamMapper(const SlamMapper&) = delete;
  SlamMapper& operator=(const SlamMapper&) = delete;

  /// Loads the files and configures detector, odometry and FastSlam (particles at robot.yaml's
  /// initial_pose). Returns "" or one sentence naming the file or option and the problem.
  std::string configure(const SlamMapperFiles& files, const SlamMapperOptions& options,
                        PerfRegistry* perf);
  /// Cumulative encoder counts at stamp_ns; true when the particles were predicted.
  bool onWheelTicks(std::int64_t stamp_ns, std::int64_t left_ticks, std::int64_t right_ticks);
  /// Visual odometry: the slip switch's and the wheel calibration's reference.
  void onVisualOdometry(std::int64_t stamp_ns, double v_mps, double omega_radps);
  /// One gray camera frame: detections -> FastSlam::observe. Returns the detections used.
  std::size_t onFrame(std::int64_t stamp_ns, GrayView image);

  /// The heaviest particle's map in localize's format (ids 0.., observations, covariance),
  /// smoothed by the keyframe graph unless options.smooth is off or the smoother fails (then
  /// counted, its reason in lastSmoothError(), and the filter's map is returned).
  platform::SignMap map();
  /// Signs in the filter's exported map (the heaviest particle's seen often enough), unsmoothed:
  /// cheap, for status lines.
  std::size_t filterSignCount() const;
  /// The particles' weighted mean pose.
  Pose2 pose() const { return slam_->meanPose(); }
  const FastSlam& slam() const { return *slam_; }
  const SlamSmoother& smoother() const { return *smoother_; }
  /// "" after a successful smoothing (or none yet), else why map() kept the filter's map.
  const std::string& lastSmoothError() const { return last_smooth_error_; }
  const SlamMapperCounters& counters() const { return counters_; }
  const platform::RobotDescription& robot() const { return robot_; }
  int calibrationWidth() const { return camera_.width; }
  int calibrationHeight() const { return camera_.height; }

 private:
  SlamMapperOptions options_{};
  platform::RobotDescription robot_;
  std::unique_ptr<Detector> detector_;
  DetectorCamera camera_{};
  std::unique_ptr<FixedVector<Detection, limits::kMaxDetectionsPerFrame>> found_;
  std::unique_ptr<FastSlam> slam_;
  std::unique_ptr<SlamSmoother> smoother_;
  std::string last_smooth_error_;
  PerfCounter* smooth_perf_ = nullptr;  ///< "slam.smooth": each map()'s smoothing
  WheelOdometry wheel_;
  OdometrySelector selector_;
  OdometryCalibrator calibrator_;
  CameraExtrinsics extrinsics_{};
  SlamMapperCounters counters_;
  bool configured_ = false;
};

}  // namespace signloc::firmware
