// Sensor threads: one thread per sensor (camera, each wheel encoder) publishes time-stamped
// samples into its own lock-free single-producer/single-consumer queue; the localization loop
// (one consumer thread) merges all queues in timestamp order (TimeOrderedMerger).
//
// Frames are large, so they travel through a FramePool: fixed gray slots allocated at init; the
// camera thread fills a free slot and publishes its index, the consumer hands the slot back with
// release() when it is done. No allocation after start. Every overflow (queue full, no free
// slot) is counted.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "signloc/concurrency/spsc_queue.hpp"
#include "signloc/image.hpp"
#include "signloc/odometry/ground_visual_odometry.hpp"
#include "signloc/platform/camera.hpp"
#include "signloc/platform/device_status.hpp"
#include "signloc/platform/encoder.hpp"

namespace signloc::platform {

/// Scheduling of a sensor thread. fifo_priority 0 = normal (SCHED_OTHER); 1..99 = SCHED_FIFO.
/// cpu < 0 = any CPU.
struct ThreadPolicy {
  int fifo_priority = 0;
  int cpu = -1;
};

/// Applies `policy` to the calling thread. On failure (typically EPERM without CAP_SYS_NICE or
/// an RLIMIT_RTPRIO) returns a status explaining what was not applied and how to permit it; the
/// thread keeps running with its previous scheduling.
DeviceStatus applyThreadPolicy(const ThreadPolicy& policy, const std::string& thread_name);

enum class SampleKind : std::uint8_t { kFrame = 0, kEncoder = 1, kVisualOdometry = 2 };

/// One time-stamped sample (trivially copyable: it travels through lock-free queues).
struct SensorSample {
  SampleKind kind = SampleKind::kFrame;
  std::uint8_t source = 0;        ///< index of the producing sensor
  std::int64_t t_ns = 0;          ///< sensor time (buffer / newest edge), CLOCK_MONOTONIC
  std::int64_t published_ns = 0;  ///< when the sensor thread pushed it
  // kFrame
  std::uint32_t slot = 0;  ///< FramePool slot holding the gray image
  std::uint32_t sequence = 0;
  std::uint32_t dropped_before = 0;
  std::int32_t exposure_us = 0;  ///< exposure the sensor used (CameraFrame::exposure_us); 0 = unknown
  float analogue_gain = 0.0f;    ///< CameraFrame::analogue_gain; 0 = unknown
  // kEncoder
  std::int64_t ticks = 0;
  std::uint64_t edges = 0;
  std::uint32_t glitches = 0;
  std::int8_t direction = 0;
  // kVisualOdometry: robot velocities over the sensor's last interval
  double v_mps = 0.0;
  double omega_radps = 0.0;
};

inline constexpr std::size_t kSampleQueueSlots = 256;
using SampleQueue = concurrency::SpscQueue<SensorSample, kSampleQueueSlots>;

/// Fixed gray frame slots shared by one camera thread (acquire) and the consumer (release).
class FramePool {
 public:
  static constexpr std::size_t kMaxSlots = 32;
  FramePool(std::size_t slots, int width, int height);
  std::size_t slots() const noexcept { return buffers_.size(); }
  MutableGrayView view(std::uint32_t slot) noexcept;
  GrayView view(std::uint32_t slot) const noexcept;
  bool acquire(std::uint32_t& slot) noexcept { return free_.tryPop(slot); }  ///< camera thread
  void release(std::uint32_t slot) noexcept { (void)free_.tryPush(slot); }   ///< consumer thread

 private:
  int width_;
  int height_;
  std::vector<std::vector<std::uint8_t>> buffers_;
  concurrency::SpscQueue<std::uint32_t, kMaxSlots + 1> free_;
};

/// Counters of a sensor thread (atomics: read from any thread).
struct SensorThreadStats {
  std::atomic<std::uint64_t> samples{0};       ///< pushed into the queue
  std::atomic<std::uint64_t> queue_full{0};    ///< samples lost because the queue was full
  std::atomic<std::uint64_t> no_free_slot{0};  ///< frames lost because the consumer held every slot
  std::atomic<std::uint64_t> errors{0};        ///< device errors (timeouts excluded)
  /// CLOCK_MONOTONIC ns at which the thread last finished a bounded wait (0: not started). A
  /// live thread refreshes it at least every ~100 ms; signlocd's watchdog reads it.
  std::atomic<std::int64_t> heartbeat_ns{0};
};

class SensorThread {
 public:
  virtual ~SensorThread();
  /// Starts the thread; `policy` is applied inside it (a failure is logged via lastMessage()).
  void start(const ThreadPolicy& policy);
  void requestStop() noexcept { stop_.store(true, std::memory_order_relaxed); }
  void join();
  SampleQueue& queue() noexcept { return queue_; }
  const SensorThreadStats& stats() const noexcept { return stats_; }
  const std::string& name() const noexcept { return name_; }
  /// The most recent error or policy message ("" if none).
  std::string lastMessage() const;
  /// How many messages were set so far: a caller polling lastMessage() copies (allocates) only
  /// when this changed.
  std::uint64_t messageCount() const noexcept {
    return message_count_.load(std::memory_order_acquire);
  }
  /// Whether the thread runs and finished a bounded wait within `max_age_ns` before `now_ns`.
  bool alive(std::int64_t now_ns, std::int64_t max_age_ns) const noexcept {
    const std::int64_t beat = stats_.heartbeat_ns.load(std::memory_order_relaxed);
    return beat != 0 && now_ns - beat <= max_age_ns && !finished_.load(std::memory_order_relaxed);
  }

 protected:
  SensorThread(std::string name, std::uint8_t source) : name_(std::move(name)), source_(source) {}
  virtual void step() = 0;  ///< one bounded wait (<= ~100 ms) for the sensor
  void setMessage(const std::string& m);
  bool publish(const SensorSample& s) noexcept;
  /// s of a bounded wait: true when a sample came; a device error (not a timeout) is counted
  /// and becomes lastMessage().
  bool sampleArrived(const DeviceStatus& s);

  std::string name_;
  std::uint8_t source_;
  SensorThreadStats stats_;

 private:
  void run(ThreadPolicy policy);
  SampleQueue queue_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> finished_{false};  ///< run() returned
  std::thread thread_;
  mutable std::mutex message_mutex_;
  std::string message_;
  std::atomic<std::uint64_t> message_count_{0};
};

/// Work a CameraThread does on every frame in its own thread instead of publishing the frame
/// (a ground camera's visual odometry): the pixels never leave the capture thread, only the
/// small sample process() fills is published, so a slow consumer loses no frames.
class FrameProcessor {
 public:
  virtual ~FrameProcessor() = default;
  /// Runs on the capture thread for every frame (`frame.image` is valid during the call); must
  /// neither block nor allocate. Fills `out` (kind, t_ns, payload; the thread sets source and
  /// published_ns) and returns whether to publish it.
  virtual bool process(const CameraFrame& frame, SensorSample& out) noexcept = 0;
};

/// Maps a CLOCK_MONOTONIC stamp to the time base a sensor's intervals are measured in (a
/// replay plays its recording faster: ReplayTimeline).
class StampMapper {
 public:
  virtual ~StampMapper() = default;
  virtual std::int64_t sensorNs(std::int64_t mono_ns) const noexcept = 0;
};

/// A ground camera's visual odometry inside its capture thread: every frame goes through the
/// core's GroundVisualOdometry (docs/visual-odometry.md); an accepted estimate is published as a
/// kVisualOdometry sample (v, omega over [previous frame, this frame], stamped with the frame's
/// CLOCK_MONOTONIC time), a rejected frame publishes nothing and is counted by its verdict: the
/// slip switch then falls back to the wheels. Heap-free per frame; the counters are atomics
/// (read from any thread), everything else belongs to the capture thread once it started.
class GroundOdometryProcessor final : public FrameProcessor {
 public:
  using Verdict = odometry::GroundVoVerdict;
  static constexpr std::size_t kVerdicts = 8;  ///< kOk .. kInconsistent
  GroundOdometryProcessor();
  ~GroundOdometryProcessor() override;
  /// Validates and applies the configuration (robot.yaml's ground_camera block). `stamps`
  /// (may be null: live) maps the frames' stamps to the recording's time base, in which the
  /// intervals are measured (a replay at 2x would otherwise double the velocities); it must
  /// outlive the processor.
  [[nodiscard]] Status configure(const odometry::GroundVoConfig& config,
                                 const StampMapper* stamps) noexcept;
  bool process(const CameraFrame& frame, SensorSample& out) noexcept override;
  std::uint64_t frames() const noexcept { return frames_.load(std::memory_order_relaxed); }
  /// Frames that gave `verdict` (kOk: published estimates).
  std::uint64_t count(Verdict verdict) const noexcept {
    return counts_[static_cast<std::size_t>(verdict)].load(std::memory_order_relaxed);
  }
  /// Intervals longer than drop_factor x the previous one (dropped frames, estimated across).
  std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

 private:
  std::unique_ptr<odometry::GroundVisualOdometry> vo_;  ///< ~140 KB: on the heap, made once
  const StampMapper* stamps_ = nullptr;
  std::atomic<std::uint64_t> frames_{0};
  std::array<std::atomic<std::uint64_t>, kVerdicts> counts_{};
  std::atomic<std::uint64_t> dropped_{0};
};

/// Streams a started Camera into a FramePool + queue, or, with a FrameProcessor, publishes
/// what the processor makes of each frame (the pool is then not used).
class CameraThread final : public SensorThread {
 public:
  CameraThread(std::string name, std::uint8_t source, Camera& camera, FramePool& pool,
               FrameProcessor* processor = nullptr);
  ~CameraThread() override;
  /// CLOCK_MONOTONIC ns since which the camera reports itself gone (-ENODEV: unplugged and not
  /// reopened yet, or parked by the libcamera backend); 0 while it delivers frames or merely
  /// times out. Any thread may read it.
  std::int64_t unavailableSinceNs() const noexcept {
    return unavailable_since_ns_.load(std::memory_order_relaxed);
  }

 private:
  void step() override;
  Camera& camera_;
  std::atomic<std::int64_t> unavailable_since_ns_{0};
  FramePool& pool_;
  FrameProcessor* processor_;  ///< null: frames are published through the pool
  std::int64_t spare_ = -1;  ///< a slot acquired but not published (reused for the next frame)
};

/// Polls an open Encoder and publishes its counts after every batch of edges.
class EncoderThread final : public SensorThread {
 public:
  EncoderThread(std::string name, std::uint8_t source, Encoder& encoder);
  ~EncoderThread() override;
  /// Latest reading (copied under a lock after every poll).
  EncoderReading reading() const;

 private:
  void step() override;
  Encoder& encoder_;
  mutable std::mutex reading_mutex_;
  EncoderReading reading_{};
};

/// One visual odometry output (robot linear / angular velocity over its last interval).
struct VisualOdometryReading {
  std::int64_t t_ns = 0;  ///< CLOCK_MONOTONIC, end of the interval
  double v_mps = 0.0;
  double omega_radps = 0.0;
};

/// A visual odometry sensor (today only the replay backend, replay_source.hpp, implements it).
class VisualOdometrySource {
 public:
  virtual ~VisualOdometrySource() = default;
  virtual DeviceStatus open() = 0;
  /// Waits up to timeout_ms for the next output; -ETIMEDOUT when none came.
  virtual DeviceStatus next(int timeout_ms, VisualOdometryReading& out) = 0;
  virtual std::string describe() const = 0;
};

/// Publishes a VisualOdometrySource's outputs.
class VisualOdometryThread final : public SensorThread {
 public:
  VisualOdometryThread(std::string name, std::uint8_t source, VisualOdometrySource& vo);
  ~VisualOdometryThread() override;

 private:
  void step() override;
  VisualOdometrySource& vo_;
};

/// Merges several SampleQueues into one stream in non-decreasing t_ns (consumer thread only).
/// A head sample is released when every other source has a queued sample (so nothing earlier can
/// still arrive from it) or when it is older than `hold_ns` (a silent source must not stall the
/// others). A sample that arrives later than hold_ns and is older than one already released is
/// still delivered and counted in outOfOrder(). A head stamped more than hold_ns after now_ns
/// (a jumped clock) is released at once, out of order and counted so.
class TimeOrderedMerger {
 public:
  static constexpr std::size_t kMaxSources = 8;
  explicit TimeOrderedMerger(std::int64_t hold_ns) : hold_ns_(hold_ns) {}
  bool addSource(SampleQueue* queue) noexcept;
  bool next(SensorSample& out, std::int64_t now_ns) noexcept;
  std::uint64_t outOfOrder() const noexcept { return out_of_order_; }

 private:
  std::int64_t hold_ns_;
  SampleQueue* sources_[kMaxSources] = {};
  std::size_t count_ = 0;
  std::int64_t last_released_ns_ = INT64_MIN;
  std::uint64_t out_of_order_ = 0;
};

}  // namespace signloc::platform
