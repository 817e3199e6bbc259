// signlocd's cameras: every `cameras:` entry of onboard.yaml (or the single `camera:` section)
// with its backend, its frame pool and its own capture thread (platform CameraThread). Each
// thread publishes into its own queue; the main loop merges them with the encoders' in
// timestamp order and tells the frames apart by SensorSample::source (= the camera's index
// here). Role `signs` frames go to the detector (Localizer::onFrame), role `ground` frames to
// the core's ground visual odometry (Localizer::onGroundFrame), whose accepted estimates feed the
// slip switch and the wheel calibration exactly as in `signloc localize --visual-odometry
// computed`.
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
  /// Adds every camera's queue to `merger` (sources 0..size()-1) and starts the threads.
  void start(platform::TimeOrderedMerger& merger);
  std::size_t size() const noexcept { return units_.size(); }
  CameraUnit& unit(std::size_t i) { return units_[i]; }
  /// The unit a frame sample came from (nullptr for an unknown source).
  CameraUnit* ofSample(const platform::SensorSample& s) {
    return s.source < units_.size() ? &units_[s.source] : nullptr;
  }
  /// Whether every capture thread finished a bounded wait within max_age_ns.
  bool alive(std::int64_t now_ns, std::int64_t max_age_ns) const;
  /// The threads' scheduling / error messages not printed yet, one line each.
  void printMessages(const char* prefix);
  /// The cameras' part of the status line: per camera its rate over dt_s, frames, drops
  /// (sequence gaps, no free pool slot, queue full), disconnects and reopens.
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
};

/// The cameras against the localizer's files: the signs camera's size must be calib.yaml's,
/// a ground camera needs robot.yaml's ground_camera block of the same size. "" or the message
/// naming the configuration, the field and both values.
std::string checkCamerasAgainstLocalizer(const platform::OnboardConfig& config,
                                         const std::string& config_path,
                                         const Localizer& localizer);

/// A ground-camera frame at t_ns (sensor time): the core's visual odometry; an accepted estimate
/// is fed to the filter by the localizer and handed to the recorder as a /odometry/visual
/// sample. Returns whether the frame gave an estimate.
bool onGroundFrame(Localizer& localizer, std::int64_t t_ns, GrayView image,
                   GuardedRecorder& recorder);

}  // namespace signloc::firmware
