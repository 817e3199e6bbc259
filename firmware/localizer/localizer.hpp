// The localization pipeline of the paper, wired once for both users: `signloc localize` (a
// recording, offline) and `signlocd` (live sensor threads, or a replayed recording):
//   wheel ticks -> WheelOdometry -> OdometrySelector (slip switch, fed by visual odometry)
//   -> ParticleFilter::predict;
//   each camera frame -> Detector (SIFT -> perceptron -> blob/corners -> NCC -> P3P) -> each P3P
//   solution -> robot pose in the sign's frame {B} (camera extrinsics from robot.yaml) ->
//   PolarPose -> ParticleFilter::correct against every beacon of the map -> ESS resampling.
// Inputs must arrive in non-decreasing sensor time (nanoseconds; the recording's stamps, or
// CLOCK_MONOTONIC live). The large objects (detector, filter) are allocated once in
// configure(); the per-sample calls do not allocate.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "signloc/detector/detector.hpp"
#include "signloc/filter/odometry.hpp"
#include "signloc/filter/particle_filter.hpp"
#include "signloc/geometry/pose.hpp"
#include "signloc/image.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/profiling.hpp"
#include "signloc/types.hpp"

namespace signloc::firmware {

/// The files the pipeline is configured from (every error names one of them).
struct LocalizerFiles {
  std::string map;      ///< map.yaml: the signs' poses
  std::string calib;    ///< calib.yaml: camera intrinsics (ROS camera_info)
  std::string robot;    ///< robot.yaml: wheels, odometry noise, camera extrinsics, start pose
  std::string spec;     ///< the sign spec YAML (data/signs/parking-e.yaml)
  std::string weights;  ///< the perceptron weights (data/detector/perceptron.txt)
};

/// Filter tuning (defaults = `signloc localize`'s; see docs/localize.md for the measurements).
struct LocalizerOptions {
  std::uint64_t seed = 1;
  int particles = 1000;
  /// Prediction noise = robot.yaml's odometry sigmas x noise_scale (the filter integrates at the
  /// ticks' rate, ~50 Hz; per-step noise of the sensor's size would not cover the drift).
  double noise_scale = 20.0;
  double sigma_range_m = ParticleFilterConfig{}.sigma_range_m;
  double sigma_bearing_rad = ParticleFilterConfig{}.sigma_bearing_rad;
  double sigma_heading_rad = ParticleFilterConfig{}.sigma_heading_rad;
};

/// Counts of what the pipeline did (for the summary and signlocd's status line).
struct LocalizerCounters {
  std::size_t frames = 0;
  std::size_t detections = 0;          ///< detections with at least one plausible P3P solution
  std::size_t solutions_used = 0;      ///< P3P solutions the applied corrections used
  std::size_t rejected_solutions = 0;  ///< solutions putting the robot off the ground / tilted
  std::size_t corrections = 0;
  std::size_t resamples = 0;
  std::size_t visual_steps = 0;    ///< predictions from visual odometry (slip detected)
  std::size_t wheel_readings = 0;  ///< wheel tick readings fed
  std::size_t predictions = 0;     ///< readings that moved the filter (first one: none)
};

class Localizer {
 public:
  Localizer();
  ~Localizer();
  Localizer(const Localizer&) = delete;
  Localizer& operator=(const Localizer&) = delete;

  /// Loads the files and configures detector, odometry and filter (particles at robot.yaml's
  /// start pose). Returns "" or one sentence naming the file and the problem. `perf` (may be
  /// null) receives the detector's and filter's stage counters plus "localize.frame".
  std::string configure(const LocalizerFiles& files, const LocalizerOptions& options,
                        PerfRegistry* perf);

  /// Cumulative encoder counts of both wheels at stamp_ns. Returns true when the filter was
  /// predicted (false for the first reading, or when the interval was rejected).
  bool onWheelTicks(std::int64_t stamp_ns, std::int64_t left_ticks, std::int64_t right_ticks);
  /// Visual odometry (robot v, omega over its last interval): the slip switch's reference.
  void onVisualOdometry(std::int64_t stamp_ns, double v_mps, double omega_radps);
  /// One gray camera frame: detections -> corrections. Returns the number of detections used.
  std::size_t onFrame(std::int64_t stamp_ns, GrayView image);

  /// The filter's current belief (mode = heaviest cluster; mean = all particles).
  bool estimate(FilterEstimate* out);
  const LocalizerCounters& counters() const { return counters_; }
  const FilterCounters& filterCounters() const;
  const platform::RobotDescription& robot() const { return robot_; }
  const platform::SignMap& map() const { return map_; }

 private:
  platform::RobotDescription robot_;
  platform::SignMap map_;
  std::unique_ptr<Detector> detector_;
  std::unique_ptr<FixedVector<Detection, limits::kMaxDetectionsPerFrame>> found_;
  std::unique_ptr<ParticleFilter> pf_;
  WheelOdometry wheel_;
  OdometrySelector selector_;
  CameraExtrinsics extrinsics_{};
  std::vector<Pose2> beacons_;
  double sign_height_m_ = 0.0;
  PerfCounter* c_frame_ = nullptr;
  LocalizerCounters counters_;
  bool configured_ = false;
};

}  // namespace signloc::firmware
