#include "signloc/platform/replay_source.hpp"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <thread>

#include "signloc/platform/clock.hpp"
#include "signloc/platform/recording.hpp"

namespace signloc::platform {

DeviceStatus ReplayTimeline::create(const ReplayConfig& config,
                                    std::shared_ptr<ReplayTimeline>& out) {
  if (!(config.speed > 0.0) || !std::isfinite(config.speed))
    return DeviceStatus::error(EINVAL, config.path + ": replay speed must be > 0");
  RecordingReader reader;
  const McapResult r = reader.open(config.path);
  if (!r.ok()) return DeviceStatus::error(ENOENT, "replay: " + r.error);
  RecordingEvent ev;
  if (!reader.next(&ev))
    return DeviceStatus::error(ENODATA, "replay: " + config.path + ": no readable messages");
  auto t = std::make_shared<ReplayTimeline>();
  t->config_ = config;
  t->first_log_ns_ = ev.stamp_ns;
  t->origin_ns_ = monotonicNowNs() + config.lead_ns;
  out = std::move(t);
  return DeviceStatus::success();
}

std::int64_t ReplayTimeline::dueNs(std::uint64_t log_ns) const noexcept {
  const double dt_ns = static_cast<double>(static_cast<std::int64_t>(log_ns - first_log_ns_));
  return origin_ns_ + static_cast<std::int64_t>(std::llround(dt_ns / config_.speed));
}

std::int64_t ReplayTimeline::sensorNs(std::int64_t mono_ns) const noexcept {
  const double dt_ns = static_cast<double>(mono_ns - origin_ns_) * config_.speed;
  return static_cast<std::int64_t>(first_log_ns_) + static_cast<std::int64_t>(std::llround(dt_ns));
}

void ReplayTimeline::sensorFinished() noexcept {
  if (finished_.fetch_add(1) + 1 == sensors_.load()) finished_at_ns_.store(monotonicNowNs());
}

bool ReplayTimeline::allFinished() const noexcept {
  return sensors_.load() > 0 && finished_.load() >= sensors_.load();
}

namespace {

/// One topic of the recording, delivered at its due time.
class ReplayStream {
 public:
  ReplayStream(std::shared_ptr<ReplayTimeline> timeline, RecordingEvent::Kind kind)
      : timeline_(std::move(timeline)), kind_(kind) {}

  DeviceStatus open() {
    close();
    const McapResult r = reader_.open(timeline_->config().path);
    if (!r.ok()) return DeviceStatus::error(ENOENT, "replay: " + r.error);
    open_ = true;
    timeline_->addSensor();
    return DeviceStatus::success();
  }
  void close() {
    if (open_ && !finished_) timeline_->sensorFinished();
    open_ = false;
    finished_ = false;
    have_ = false;
  }
  /// Reads ahead to the next message of this stream (false at the end of the recording).
  bool peek() {
    if (have_) return true;
    if (!open_ || finished_) return false;
    while (reader_.next(&ev_)) {
      if (ev_.kind == kind_) return have_ = true;
    }
    finished_ = true;
    timeline_->sensorFinished();
    return false;
  }
  /// Waits up to timeout_ms for the next message to be due. true: event() is due (consumed by
  /// take()); false: nothing due within the timeout (or the end of the recording).
  bool waitDue(int timeout_ms) {
    const std::int64_t now = monotonicNowNs();
    const std::int64_t limit = now + static_cast<std::int64_t>(timeout_ms) * 1'000'000;
    if (!peek()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
      return false;
    }
    const std::int64_t due = timeline_->dueNs(ev_.stamp_ns);
    if (due > limit) {
      std::this_thread::sleep_for(std::chrono::nanoseconds(limit - now));
      return false;
    }
    if (due > now) std::this_thread::sleep_for(std::chrono::nanoseconds(due - now));
    return true;
  }
  const RecordingEvent& event() const { return ev_; }
  std::int64_t dueOfEvent() const { return timeline_->dueNs(ev_.stamp_ns); }
  void take() { have_ = false; }
  bool finished() const { return finished_; }
  const std::string& path() const { return timeline_->config().path; }

 private:
  std::shared_ptr<ReplayTimeline> timeline_;
  RecordingEvent::Kind kind_;
  RecordingReader reader_;
  RecordingEvent ev_;
  bool open_ = false, have_ = false, finished_ = false;
};

class ReplayCamera final : public Camera {
 public:
  ReplayCamera(std::shared_ptr<ReplayTimeline> t, RecordingEvent::Kind kind)
      : stream_(std::move(t), kind), topic_(kind == RecordingEvent::Kind::kGroundFrame
                                               ? kTopicGroundImage
                                               : kTopicCameraImage) {}
  DeviceStatus open(const CameraConfig& config) override {
    if (DeviceStatus s = stream_.open(); !s) return s;
    if (stream_.peek()) {
      const GrayFrame& f = stream_.event().frame;
      if (f.width != config.width || f.height != config.height) {
        const std::string msg = "replay: " + stream_.path() + ": frames are " +
                                std::to_string(f.width) + "x" + std::to_string(f.height) +
                                " but camera.width x camera.height is " +
                                std::to_string(config.width) + "x" + std::to_string(config.height) +
                                " (" + topic_ + ")";
        stream_.close();
        return DeviceStatus::error(EINVAL, msg);
      }
      size_ = std::to_string(f.width) + "x" + std::to_string(f.height);
    } else if (std::string(topic_) == kTopicGroundImage) {
      // A ground camera without frames would leave the visual odometry silently off.
      stream_.close();
      return DeviceStatus::error(ENODATA, "replay: " + stream_.path() + ": no " + topic_ +
                                              " frames (a recording without a ground camera)");
    }
    return DeviceStatus::success();
  }
  DeviceStatus start() override { return DeviceStatus::success(); }
  DeviceStatus next(int timeout_ms, CameraFrame& frame) override {
    if (delivered_) {
      stream_.take();  // the previous frame's pixels were valid until this call
      delivered_ = false;
    }
    if (!stream_.waitDue(timeout_ms)) {
      ++stats_.timeouts;
      return DeviceStatus::error(ETIMEDOUT, "replay: " + stream_.path() + ": no frame due");
    }
    const RecordingEvent& ev = stream_.event();
    frame.image = ev.frame.view();
    frame.timestamp_ns = stream_.dueOfEvent();
    frame.dequeued_ns = monotonicNowNs();
    frame.sequence = sequence_++;
    frame.dropped_before = 0;
    frame.source_format = PixelFormat::kGrey;
    frame.exposure_us = ev.frame.exposure_us;  // as recorded (/camera/exposure), 0 = unknown
    frame.analogue_gain = ev.frame.analogue_gain;
    delivered_ = true;
    ++stats_.frames;
    return DeviceStatus::success();
  }
  void stop() override {}
  void close() override { stream_.close(); }
  CameraStats stats() const override { return stats_.snapshot(); }
  std::string describe() const override {
    return "replay of " + stream_.path() + " " + topic_ + " (" +
           (size_.empty() ? "no frames" : size_) + ")";
  }

 private:
  ReplayStream stream_;
  const char* topic_;
  CameraCounters stats_;
  std::string size_;
  std::uint32_t sequence_ = 0;
  bool delivered_ = false;
};

class ReplayEncoder final : public Encoder {
 public:
  ReplayEncoder(std::shared_ptr<ReplayTimeline> t, int wheel)
      : stream_(std::move(t), RecordingEvent::Kind::kWheelTicks), wheel_(wheel) {}
  DeviceStatus open(const EncoderConfig& config) override {
    name_ = config.name;
    reading_ = {};
    have_previous_ = false;
    return stream_.open();
  }
  DeviceStatus poll(int timeout_ms, int& edges_decoded) override {
    edges_decoded = 0;
    if (!stream_.waitDue(timeout_ms)) return DeviceStatus::success();
    // One recorded message per reading, never batched (a late thread catches up with
    // back-to-back polls): the localizer pairs the two wheels' samples by timestamp.
    {
      const WheelTicks& w = stream_.event().ticks;
      const std::int64_t ticks = wheel_ == 0 ? w.left_ticks : w.right_ticks;
      const std::int64_t delta = have_previous_ ? ticks - reading_.counts.ticks : 0;
      reading_.counts.edges += static_cast<std::uint64_t>(std::llabs(delta));
      if (delta != 0) reading_.counts.direction = delta > 0 ? 1 : -1;
      reading_.counts.ticks = ticks;
      reading_.counts.last_edge_ns = stream_.dueOfEvent();
      reading_.read_ns = monotonicNowNs();
      ++reading_.events_read;
      have_previous_ = true;
      ++edges_decoded;
      stream_.take();
    }
    return DeviceStatus::success();
  }
  EncoderReading reading() const override { return reading_; }
  void close() override { stream_.close(); }
  std::string describe() const override {
    return name_ + ": replay of " + stream_.path() + " (" + (wheel_ == 0 ? "left" : "right") +
           " wheel ticks)";
  }

 private:
  ReplayStream stream_;
  int wheel_;
  std::string name_;
  EncoderReading reading_{};
  bool have_previous_ = false;
};

class ReplayVisualOdometry final : public VisualOdometrySource {
 public:
  explicit ReplayVisualOdometry(std::shared_ptr<ReplayTimeline> t)
      : stream_(std::move(t), RecordingEvent::Kind::kVisualOdometry) {}
  DeviceStatus open() override { return stream_.open(); }
  DeviceStatus next(int timeout_ms, VisualOdometryReading& out) override {
    if (!stream_.waitDue(timeout_ms))
      return DeviceStatus::error(ETIMEDOUT,
                                 "replay: " + stream_.path() + ": no visual odometry due");
    out.t_ns = stream_.dueOfEvent();
    out.v_mps = stream_.event().vo.v_mps;
    out.omega_radps = stream_.event().vo.omega_radps;
    stream_.take();
    return DeviceStatus::success();
  }
  std::string describe() const override { return "visual odometry: replay of " + stream_.path(); }

 private:
  ReplayStream stream_;
};

}  // namespace

std::unique_ptr<Camera> makeReplayCamera(std::shared_ptr<ReplayTimeline> timeline) {
  return std::make_unique<ReplayCamera>(std::move(timeline), RecordingEvent::Kind::kFrame);
}

std::unique_ptr<Camera> makeReplayGroundCamera(std::shared_ptr<ReplayTimeline> timeline) {
  return std::make_unique<ReplayCamera>(std::move(timeline), RecordingEvent::Kind::kGroundFrame);
}

std::unique_ptr<Encoder> makeReplayEncoder(std::shared_ptr<ReplayTimeline> timeline, int wheel) {
  return std::make_unique<ReplayEncoder>(std::move(timeline), wheel);
}

std::unique_ptr<VisualOdometrySource> makeReplayVisualOdometry(
    std::shared_ptr<ReplayTimeline> timeline) {
  return std::make_unique<ReplayVisualOdometry>(std::move(timeline));
}

}  // namespace signloc::platform
