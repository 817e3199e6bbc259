// Replay backends: a recording (docs/recording.md, e.g. `signloc simulate`'s DIR/log.mcap)
// played as if its sensors were live, through the same sensor threads, queues and merger as
// the V4L2 / gpiod backends. This is how signlocd runs (and is tested) without hardware.
//
// Time: all replay sensors share one ReplayTimeline. A message stamped `log_ns` becomes due at
// CLOCK_MONOTONIC  origin_ns + (log_ns - first_log_ns) / speed  and is delivered (stamped with
// that monotonic time, as a live sensor stamps its samples) once it is due, so the recording
// plays at its own pace (speed 1) or faster. sensorNs() maps a monotonic stamp back to the
// recording's time base, which is what the localizer and the recorder must see (velocities
// from ticks / time would otherwise be scaled by the speed).
//
// Wheels: /odometry/wheel_ticks carries both wheels; encoder index 0 of onboard.yaml plays the
// left wheel, index 1 the right (the order the MCAP recorder writes them in). Every recorded
// message is one reading, never batched with the next (published even when the count did not
// change, as the recording has it).
// Each sensor reads the file with its own RecordingReader, keeping only its topic's messages;
// the readers decode chunks one at a time in the timeline's shared McapChunkScratch (memory:
// one chunk's bytes, plus what each sensor keeps of it).
// At the end of the recording a sensor reports nothing more (timeouts) and counts as finished.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "signloc/platform/camera.hpp"
#include "signloc/platform/device_status.hpp"
#include "signloc/platform/encoder.hpp"
#include "signloc/platform/mcap_reader.hpp"
#include "signloc/platform/replay_faults.hpp"
#include "signloc/platform/sensor_threads.hpp"

namespace signloc::platform {

struct ReplayConfig {
  std::string path;    ///< the recording (.mcap)
  double speed = 1.0;  ///< 1 = the recorded pace; 2 = twice as fast, ...
  /// Delay between creating the timeline and the recording's first message (lets the threads
  /// start before the first sample is due).
  std::int64_t lead_ns = 200'000'000;
  /// Play the recording again and again (soak runs): each pass is stamped one recording span
  /// (last - first stamp + loop_gap_ns) after the previous one and the wheel counts continue
  /// from where the previous pass ended, so the sensors look like one endless drive.
  bool loop = false;
  std::int64_t loop_gap_ns = 100'000'000;
  ReplayFaultPlan faults{};  ///< injected sensor faults (tests); default: none
};

class ReplayTimeline final : public StampMapper {
 public:
  /// Opens `config.path` to find the recording's first stamp. Errors name the file.
  static DeviceStatus create(const ReplayConfig& config, std::shared_ptr<ReplayTimeline>& out);

  const ReplayConfig& config() const noexcept { return config_; }
  /// The first message is due lead_ns from now (a start held back, e.g. until a live-stream
  /// client subscribed); only before any sensor thread runs.
  void restartClock() noexcept;
  /// CLOCK_MONOTONIC time at which a message stamped log_ns is due.
  std::int64_t dueNs(std::uint64_t log_ns) const noexcept;
  /// The recording's time base for a monotonic stamp produced by dueNs().
  std::int64_t sensorNs(std::int64_t mono_ns) const noexcept override;
  /// Seconds of recording time since its first message (the fault plan's clock).
  double recordingS(std::uint64_t log_ns) const noexcept;
  /// Stamp offset of one more pass of a looped recording (0 when not looping).
  std::uint64_t loopSpanNs() const noexcept { return loop_span_ns_; }
  /// Replay sensors register when opened and report when their stream ended.
  void addSensor() noexcept { sensors_.fetch_add(1); }
  void sensorFinished() noexcept;
  bool allFinished() const noexcept;
  /// CLOCK_MONOTONIC when the last sensor finished (0 while any is still playing).
  std::int64_t finishedNs() const noexcept { return finished_at_ns_.load(); }
  /// The chunk decoding buffers the sensors' readers share.
  const std::shared_ptr<McapChunkScratch>& chunkScratch() const noexcept { return scratch_; }

 private:
  ReplayConfig config_;
  std::uint64_t first_log_ns_ = 0;
  std::uint64_t loop_span_ns_ = 0;
  std::int64_t origin_ns_ = 0;
  std::atomic<int> sensors_{0};
  std::atomic<int> finished_{0};
  std::atomic<std::int64_t> finished_at_ns_{0};
  std::shared_ptr<McapChunkScratch> scratch_ = std::make_shared<McapChunkScratch>();
};

/// Plays /camera/image. open() checks that the frames have the configured size.
std::unique_ptr<Camera> makeReplayCamera(std::shared_ptr<ReplayTimeline> timeline);
/// Plays /camera/ground/image (the ground-facing camera), likewise.
std::unique_ptr<Camera> makeReplayGroundCamera(std::shared_ptr<ReplayTimeline> timeline);
/// Plays one wheel of /odometry/wheel_ticks (wheel 0 = left, 1 = right).
std::unique_ptr<Encoder> makeReplayEncoder(std::shared_ptr<ReplayTimeline> timeline, int wheel);
/// Plays /odometry/visual (call open() first).
std::unique_ptr<VisualOdometrySource> makeReplayVisualOdometry(
    std::shared_ptr<ReplayTimeline> timeline);

}  // namespace signloc::platform
