#include "signloc/platform/replay_source.hpp"

#include <algorithm>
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
  auto t = std::make_shared<ReplayTimeline>();
  RecordingReader reader;
  reader.shareScratch(t->scratch_);
  const McapResult r = reader.open(config.path);
  if (!r.ok()) return DeviceStatus::error(ENOENT, "replay: " + r.error);
  RecordingEvent ev;
  if (!reader.next(&ev))
    return DeviceStatus::error(ENODATA, "replay: " + config.path + ": no readable messages");
  t->config_ = config;
  t->first_log_ns_ = ev.stamp_ns;
  if (config.loop) {  // one pass of the recording: its last stamp
    std::uint64_t last_ns = ev.stamp_ns;
    while (reader.next(&ev)) last_ns = std::max(last_ns, ev.stamp_ns);
    t->loop_span_ns_ = last_ns - t->first_log_ns_ + static_cast<std::uint64_t>(config.loop_gap_ns);
  }
  t->origin_ns_ = monotonicNowNs() + config.lead_ns;
  out = std::move(t);
  return DeviceStatus::success();
}

void ReplayTimeline::restartClock() noexcept {
  origin_ns_ = monotonicNowNs() + config_.lead_ns;
}

std::int64_t ReplayTimeline::dueNs(std::uint64_t log_ns) const noexcept {
  const double dt_ns = static_cast<double>(static_cast<std::int64_t>(log_ns - first_log_ns_));
  return origin_ns_ + static_cast<std::int64_t>(std::llround(dt_ns / config_.speed));
}

std::int64_t ReplayTimeline::sensorNs(std::int64_t mono_ns) const noexcept {
  const double dt_ns = static_cast<double>(mono_ns - origin_ns_) * config_.speed;
  return static_cast<std::int64_t>(first_log_ns_) + static_cast<std::int64_t>(std::llround(dt_ns));
}

double ReplayTimeline::recordingS(std::uint64_t log_ns) const noexcept {
  return static_cast<double>(static_cast<std::int64_t>(log_ns - first_log_ns_)) / 1e9;
}

void ReplayTimeline::sensorFinished() noexcept {
  if (finished_.fetch_add(1) + 1 == sensors_.load()) finished_at_ns_.store(monotonicNowNs());
}

bool ReplayTimeline::allFinished() const noexcept {
  return sensors_.load() > 0 && finished_.load() >= sensors_.load();
}

namespace {

/// The topics a stream of `kind` reads (a camera's exposure annotates its frames).
std::vector<std::string> topicsOf(RecordingEvent::Kind kind) {
  switch (kind) {
    case RecordingEvent::Kind::kFrame:
      return {kTopicCameraImage, kTopicCameraExposure};
    case RecordingEvent::Kind::kGroundFrame:
      return {kTopicGroundImage};
    case RecordingEvent::Kind::kWheelTicks:
      return {kTopicWheelTicks};
    case RecordingEvent::Kind::kVisualOdometry:
      return {kTopicVisualOdometry};
    default:
      return {};  // every topic
  }
}

/// One topic of the recording, delivered at its due time.
class ReplayStream {
 public:
  ReplayStream(std::shared_ptr<ReplayTimeline> timeline, RecordingEvent::Kind kind)
      : timeline_(std::move(timeline)), kind_(kind) {}

  DeviceStatus open() {
    close();
    reader_.shareScratch(timeline_->chunkScratch());
    reader_.setTopicFilter(topicsOf(kind_));
    // A frame's pixels stay in the reader's message buffer until take() lets it read on.
    reader_.setFramesInPlace(true);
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
    for (;;) {
      while (reader_.next(&ev_)) {
        if (ev_.kind != kind_) continue;
        ev_.stamp_ns += loop_offset_ns_;  // this pass's stamps follow the previous pass's
        return have_ = true;
      }
      if (timeline_->loopSpanNs() == 0 || !passed_one_) break;
      reader_.rewind();
      loop_offset_ns_ += timeline_->loopSpanNs();
      ++loops_;
      passed_one_ = false;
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
  void take() {
    have_ = false;
    passed_one_ = true;
  }
  /// Passes of a looped recording completed before the current event.
  std::uint64_t loops() const { return loops_; }
  /// Recording time of the current event (the fault plan's clock).
  double eventS() const { return timeline_->recordingS(ev_.stamp_ns); }
  const ReplayFaultPlan& faults() const { return timeline_->config().faults; }
  double speed() const { return timeline_->config().speed; }
  bool finished() const { return finished_; }
  const std::string& path() const { return timeline_->config().path; }

 private:
  std::shared_ptr<ReplayTimeline> timeline_;
  RecordingEvent::Kind kind_;
  RecordingReader reader_;
  RecordingEvent ev_;
  std::uint64_t loop_offset_ns_ = 0, loops_ = 0;
  bool open_ = false, have_ = false, finished_ = false;
  bool passed_one_ = false;  ///< a message of this pass was taken (an empty topic never loops)
};

class ReplayCamera final : public Camera {
 public:
  ReplayCamera(std::shared_ptr<ReplayTimeline> t, RecordingEvent::Kind kind)
      : stream_(std::move(t), kind),
        topic_(kind == RecordingEvent::Kind::kGroundFrame ? kTopicGroundImage : kTopicCameraImage) {
  }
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
      if (unplugged_)
        return DeviceStatus::error(ENODEV, "replay: " + stream_.path() + ": camera unplugged");
      ++stats_.timeouts;
      // Short enough for std::string's inline buffer: a timeout allocates nothing (the sensor
      // thread does not show timeout messages; describe() names the recording).
      return DeviceStatus::error(ETIMEDOUT, "no frame due");
    }
    if (const DeviceStatus f = injectFault(); !f) return f;
    const RecordingEvent& ev = stream_.event();
    frame.image = ev.frame.view();
    frame.timestamp_ns = stream_.dueOfEvent();
    frame.dequeued_ns = monotonicNowNs();
    frame.sequence = sequence_++;
    frame.dropped_before = 0;
    frame.source_format = PixelFormat::kGrey;
    frame.exposure_us = ev.frame.exposure_us;  // as recorded (/camera/exposure), 0 = unknown
    frame.analogue_gain = ev.frame.analogue_gain;
    const int nonfinite_every = stream_.faults().nonfinite_every;
    if (nonfinite_every > 0 && (stats_.frames.load() + 1) % nonfinite_every == 0)
      frame.analogue_gain = static_cast<float>(nonfiniteValue(1));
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
  /// The fault plan at the due frame: an unplug or a stall loses it (-ENODEV / -ETIMEDOUT);
  /// the first frame after an unplug reports the reopen (-EAGAIN) and is delivered next call.
  DeviceStatus injectFault() {
    const double t_s = stream_.eventS();
    const ReplayFaultPlan& plan = stream_.faults();
    if (cameraUnpluggedAt(plan, t_s)) {
      stream_.take();
      if (!unplugged_) ++stats_.disconnects;
      unplugged_ = true;
      return DeviceStatus::error(ENODEV, "replay: " + stream_.path() + ": camera unplugged");
    }
    if (unplugged_) {
      unplugged_ = false;
      ++stats_.reopens;
      sequence_ = 0;  // a reopened device restarts its sequence numbers
      return DeviceStatus::error(EAGAIN, "replay: " + stream_.path() + ": camera reopened");
    }
    if (cameraStalledAt(plan, t_s)) {
      stream_.take();
      ++stats_.timeouts;
      return DeviceStatus::error(ETIMEDOUT, "replay: " + stream_.path() + ": camera stalled");
    }
    return DeviceStatus::success();
  }

  ReplayStream stream_;
  const char* topic_;
  CameraCounters stats_;
  std::string size_;
  bool unplugged_ = false;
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
      const std::int64_t raw = wheel_ == 0 ? w.left_ticks : w.right_ticks;
      if (stream_.loops() != loops_seen_) {  // a new pass continues the previous pass's count
        loop_ticks_ += last_raw_ - first_raw_;
        loops_seen_ = stream_.loops();
      }
      if (!have_first_) first_raw_ = raw;
      have_first_ = true;
      last_raw_ = raw;
      const ReplayFaultPlan& plan = stream_.faults();
      const double t_s = stream_.eventS();
      if (encoderStoppedAt(plan, wheel_, t_s)) {  // a stopped encoder publishes nothing
        stream_.take();
        return DeviceStatus::success();
      }
      const std::int64_t ticks = tickRegister(plan, raw + loop_ticks_);
      // Edges and direction from the true step (a wrapped register still moved a little).
      const std::int64_t delta = have_previous_ ? raw + loop_ticks_ - previous_total_ : 0;
      previous_total_ = raw + loop_ticks_;
      reading_.counts.edges += static_cast<std::uint64_t>(std::llabs(delta));
      if (delta != 0) reading_.counts.direction = delta > 0 ? 1 : -1;
      reading_.counts.ticks = ticks;
      std::int64_t stamp = stream_.dueOfEvent();
      if (wheel_ == 0) {
        const bool jump = plan.stamp_jump_s != 0.0 && !jumped_ && t_s >= plan.stamp_jump_at_s;
        jumped_ = jumped_ || jump;
        stamp = encoderStamp(plan, reading_.events_read + 1, stamp, reading_.counts.last_edge_ns,
                             jump, stream_.speed());
      }
      reading_.counts.last_edge_ns = stamp;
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
  // Looped replay: the count continues across passes (loop_ticks_ added to the recorded one).
  std::int64_t first_raw_ = 0, last_raw_ = 0, loop_ticks_ = 0, previous_total_ = 0;
  std::uint64_t loops_seen_ = 0;
  bool have_first_ = false;
  bool jumped_ = false;
};

class ReplayVisualOdometry final : public VisualOdometrySource {
 public:
  explicit ReplayVisualOdometry(std::shared_ptr<ReplayTimeline> t)
      : stream_(std::move(t), RecordingEvent::Kind::kVisualOdometry) {}
  DeviceStatus open() override { return stream_.open(); }
  DeviceStatus next(int timeout_ms, VisualOdometryReading& out) override {
    if (!stream_.waitDue(timeout_ms))
      return DeviceStatus::error(ETIMEDOUT, "no VO due");  // inline: no allocation
    out.t_ns = stream_.dueOfEvent();
    out.v_mps = stream_.event().vo.v_mps;
    out.omega_radps = stream_.event().vo.omega_radps;
    ++samples_;
    const int every = stream_.faults().nonfinite_every;
    if (every > 0 && samples_ % static_cast<std::uint64_t>(every) == 0) {
      const double bad = nonfiniteValue(samples_ / static_cast<std::uint64_t>(every));
      ((samples_ / static_cast<std::uint64_t>(every)) % 2 == 0 ? out.v_mps : out.omega_radps) = bad;
    }
    stream_.take();
    return DeviceStatus::success();
  }
  std::string describe() const override { return "visual odometry: replay of " + stream_.path(); }

 private:
  ReplayStream stream_;
  std::uint64_t samples_ = 0;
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
