// signlocd's `localization: mode: slam`: the online SLAM (firmware::SlamMapper over core's
// FastSlam) fed from the daemon's merged sensor stream instead of the localizer. No map is read:
// the map is built from robot.yaml's start pose and written to `localization.map` in localize's
// format every map_period_s of sensor time, on SIGTERM / SIGINT and at the end of a replay.
// Every write is crash-safe (writeFileAtomically): a reader, or a power cut, sees the previous
// complete map or the new complete one, never a torn file.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "signloc/image.hpp"
#include "signloc/platform/onboard_config.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/platform/sensor_threads.hpp"
#include "signloc/profiling.hpp"
#include "slam_mapper.hpp"

namespace signloc::firmware {

/// Writes `map` to `path` crash-safe: path + ".tmp" is written and fsync'ed, renamed over
/// `path`, and the directory fsync'ed. "" or a sentence naming the file and the failure.
std::string writeSignMapAtomically(const std::string& path, const platform::SignMap& map);

class SlamMode {
 public:
  /// Configures the mapper from the localization section (calib, robot, sign, weights,
  /// particles, seed, noise_scale, odometry_calibration, wheel_period_ms); "" or the error.
  std::string configure(const platform::OnboardLocalization& config, PerfRegistry* perf);
  /// One merged sample in sensor time; `image` (its pool slot) is read for kFrame samples only.
  void onSample(const platform::SensorSample& sample, GrayView image);
  /// Appends " | slam ..." and a newline to the current status line.
  void printStatus() const;
  /// Feeds the pending wheel reading, writes the final map and prints a summary; false when the
  /// map could not be written (the message is printed).
  bool finish();
  int calibrationWidth() const { return mapper_->calibrationWidth(); }
  int calibrationHeight() const { return mapper_->calibrationHeight(); }

 private:
  void feedWheels();
  bool writeMap(const char* why);

  platform::OnboardLocalization config_{};
  std::unique_ptr<SlamMapper> mapper_;
  // Wheel readings: the encoders publish separately; both counts are fed as one reading once
  // the stream moved past their time, at most one per wheel_period_ms (signlocd's localizer
  // does the same).
  std::int64_t left_ = 0, right_ = 0;
  std::int64_t wheel_t_ns_ = INT64_MIN;
  std::int64_t fed_ns_ = INT64_MIN / 2;
  bool pending_ = false;
  std::int64_t last_sensor_ns_ = 0;
  std::int64_t next_write_ns_ = INT64_MIN;
  std::size_t writes_ = 0;
  std::string last_error_;
  std::string last_smooth_error_;  ///< the smoother's last reason to keep the filter's map
  std::size_t written_signs_ = 0;  ///< signs in the last map written
};

}  // namespace signloc::firmware
