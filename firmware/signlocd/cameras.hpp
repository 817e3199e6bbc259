// signlocd's cameras: every `cameras:` entry of onboard.yaml (or the single `camera:` section)
// with its backend, its frame pool and its own capture thread (platform CameraThread). Each
// thread publishes into its own queue; the main loop merges them with the encoders' in
// timestamp order and tells the sources apart by SensorSample::source (CameraSet::source(): the
// first camera 0, the others after the encoders' 1..E and the replayed visual odometry's E + 1,
// so that the per-source stamp checks never mix two sensors). Role `signs` frames go to the detector (Localizer::onFrame). A role `ground` camera
// computes the core's ground visual odometry in its own capture thread
// (platform::GroundOdometryProcessor) and publishes only the accepted (v, omega) estimates as
// kVisualOdometry samples, which the loop feeds to the slip switch and the wheel calibration
// exactly as in `signloc localize --visual-odometry computed`: a slow loop delays them in the
// queue but loses no ground frame.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "localizer.hpp"
#include "recorder_guard.hpp"
#include "signloc/platform/camera.hpp"
#include "signloc/platform/onboard_config.hpp"
#include "signloc/platform/recorder.hpp"
#include "signloc/platform/replay_source.hpp"
#include "signloc/platform/sensor_threads.hpp"

namespace signloc::firmware {

/// One camera as signlocd runs it.
struct CameraUnit {
  platform::OnboardCamera config;
  std::unique_ptr<platform::Camera> camera;
  std::unique_ptr<platform::FramePool> pool;
  std::unique_ptr<platform::CameraThread> thread;
  /// A ground camera's visual odometry (attachGroundOdometry); null: frames go to the loop.
  std::unique_ptr<platform::GroundOdometryProcessor> odometry;
  std::uint64_t frames = 0;  ///< frames the main loop consumed
  std::uint64_t frames_at_last_status = 0;
  std::string last_message;  ///< the thread's last message already printed
};

/// signlocd's exit status when a camera stayed unavailable beyond its max_unavailable_s
/// (CameraSet::unavailableTooLong): non-zero, so systemd's Restart=on-failure restarts it.
inline constexpr int kExitCameraUnavailable = 3;

class CameraSet {
 public:
  /// Creates, opens and starts every camera (no thread yet); prints one line per camera.
  /// Returns "" or the message, with *exit_code 2 (configuration: backend not built) or 1
  /// (device).
  std::string open(const platform::OnboardConfig& config, const std::string& config_path,
                   const std::shared_ptr<platform::ReplayTimeline>& replay, int* exit_code);
  /// Gives every ground camera its visual odometry (before start()); `replay` (null: live) maps
  /// the stamps to the recording's time and must outlive the cameras. "" or the message.
  std::string attachGroundOdometry(const odometry::GroundVoConfig& config,
                                   const platform::ReplayTimeline* replay);
  /// Ground-camera frames the capture threads' visual odometry processed, and how many of them
  /// gave an estimate.
  std::uint64_t groundOdometryFrames() const;
  std::uint64_t groundOdometryEstimates() const;
  /// Adds every camera's queue to `merger` (sources source(i)) and starts the threads.
  void start(platform::TimeOrderedMerger& merger);
  std::size_t size() const noexcept { return units_.size(); }
  CameraUnit& unit(std::size_t i) { return units_[i]; }
  /// The unit a frame sample came from (nullptr for an unknown source).
  CameraUnit* ofSample(const platform::SensorSample& s) {
    const std::size_t i = s.source == 0             ? 0
                          : s.source > first_other_ ? s.source - first_other_
                                                    : units_.size();
    return i < units_.size() ? &units_[i] : nullptr;
  }
  /// SensorSample::source of camera `index`: 0, then E + 2, E + 3, ... with E encoders (the
  /// configuration keeps cameras + encoders + 1 within TimeOrderedMerger::kMaxSources).
  std::uint8_t source(std::size_t index) const {
    return index == 0 ? 0 : static_cast<std::uint8_t>(first_other_ + index);
  }
  /// Whether every capture thread finished a bounded wait within max_age_ns.
  bool alive(std::int64_t now_ns, std::int64_t max_age_ns) const;
  /// The threads' scheduling / error messages not printed yet, one line each.
  void printMessages(const char* prefix);
  /// The cameras' part of the status line: per camera its rate over dt_s, frames, drops
  /// (sequence gaps, no free pool slot, queue full), disconnects and reopens; a ground camera's
  /// visual odometry adds its estimates, rejected frames and dropped-frame intervals.
  void printStatus(double dt_s);
  /// "" or the exit message when a camera with max_unavailable_s > 0 has been unavailable
  /// (-ENODEV: gone, or parked by the libcamera backend) for longer than that at now_ns.
  std::string unavailableTooLong(std::int64_t now_ns) const;
  /// "name: describe()" of every camera, joined by "; ".
  std::string describe() const;
  /// Stops the threads, then the streams; closes the devices.
  void stop();

 private:
  std::vector<CameraUnit> units_;
  std::size_t first_other_ = 1;  ///< source(1) - 1: the encoders' and replayed VO's sources
};

/// The cameras against the localizer's files: the signs camera's size must be calib.yaml's,
/// a ground camera needs robot.yaml's ground_camera block of the same size. "" or the message
/// naming the configuration, the field and both values.
std::string checkCamerasAgainstLocalizer(const platform::OnboardConfig& config,
                                         const std::string& config_path,
                                         const Localizer& localizer);

}  // namespace signloc::firmware
