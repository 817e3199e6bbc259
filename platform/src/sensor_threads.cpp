#include "signloc/platform/sensor_threads.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "signloc/platform/clock.hpp"

namespace signloc::platform {

DeviceStatus applyThreadPolicy(const ThreadPolicy& policy, const std::string& thread_name) {
  std::string problems;
  int first_err = 0;
  if (policy.fifo_priority > 0) {
    sched_param p{};
    p.sched_priority = policy.fifo_priority;
    const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
    if (err != 0) {
      first_err = err;
      problems = "SCHED_FIFO priority " + std::to_string(policy.fifo_priority) + " not applied (" +
                 std::strerror(err) + ")";
      if (err == EPERM)
        problems +=
            ": run as root, grant CAP_SYS_NICE, or raise RLIMIT_RTPRIO (systemd "
            "LimitRTPRIO=)";
    }
  }
  if (policy.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<unsigned>(policy.cpu), &set);
    const int err = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (err != 0) {
      if (first_err == 0) first_err = err;
      problems += std::string(problems.empty() ? "" : "; ") + "CPU affinity " +
                  std::to_string(policy.cpu) + " not applied (" + std::strerror(err) + ")";
    }
  }
  if (first_err == 0) return DeviceStatus::success();
  return DeviceStatus::error(first_err,
                             thread_name + ": " + problems + "; continuing with normal scheduling");
}

FramePool::FramePool(std::size_t slots, int width, int height) : width_(width), height_(height) {
  if (slots > kMaxSlots) slots = kMaxSlots;
  buffers_.resize(slots);
  for (std::size_t i = 0; i < slots; ++i) {
    buffers_[i].assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), 0);
    (void)free_.tryPush(static_cast<std::uint32_t>(i));
  }
}

MutableGrayView FramePool::view(std::uint32_t slot) noexcept {
  return MutableGrayView(buffers_[slot].data(), width_, height_);
}
GrayView FramePool::view(std::uint32_t slot) const noexcept {
  return GrayView(buffers_[slot].data(), width_, height_);
}

SensorThread::~SensorThread() {
  requestStop();
  join();
}

void SensorThread::start(const ThreadPolicy& policy) {
  stop_.store(false);
  thread_ = std::thread([this, policy] { run(policy); });
}

void SensorThread::join() {
  if (thread_.joinable()) thread_.join();
}

void SensorThread::run(ThreadPolicy policy) {
  pthread_setname_np(pthread_self(), name_.substr(0, 15).c_str());
  const DeviceStatus s = applyThreadPolicy(policy, name_);
  if (!s) setMessage(s.message);
  while (!stop_.load(std::memory_order_relaxed)) {
    stats_.heartbeat_ns.store(monotonicNowNs(), std::memory_order_relaxed);
    step();
  }
  finished_.store(true, std::memory_order_relaxed);
}

std::string SensorThread::lastMessage() const {
  std::lock_guard<std::mutex> lock(message_mutex_);
  return message_;
}

void SensorThread::setMessage(const std::string& m) {
  std::lock_guard<std::mutex> lock(message_mutex_);
  message_ = m;
  message_count_.fetch_add(1, std::memory_order_release);
}

bool SensorThread::sampleArrived(const DeviceStatus& s) {
  if (s) return true;
  if (s.code != -ETIMEDOUT) {
    stats_.errors.fetch_add(1, std::memory_order_relaxed);
    setMessage(s.message);
  }
  return false;
}

bool SensorThread::publish(const SensorSample& s) noexcept {
  if (!queue_.tryPush(s)) {
    stats_.queue_full.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  stats_.samples.fetch_add(1, std::memory_order_relaxed);
  return true;
}

CameraThread::CameraThread(std::string name, std::uint8_t source, Camera& camera, FramePool& pool,
                           FrameProcessor* processor)
    : SensorThread(std::move(name), source), camera_(camera), pool_(pool), processor_(processor) {}

CameraThread::~CameraThread() {
  requestStop();
  join();
}

void CameraThread::step() {
  CameraFrame f;
  const DeviceStatus s = camera_.next(100, f);
  if (s.code == -ENODEV) {
    if (unavailable_since_ns_.load(std::memory_order_relaxed) == 0)
      unavailable_since_ns_.store(monotonicNowNs(), std::memory_order_relaxed);
  } else if (s.code != -ETIMEDOUT) {
    unavailable_since_ns_.store(0, std::memory_order_relaxed);  // a frame, or "reopened"
  }
  if (!sampleArrived(s)) return;
  if (processor_ != nullptr) {
    SensorSample out;
    if (!processor_->process(f, out)) return;
    out.source = source_;
    out.published_ns = monotonicNowNs();
    (void)publish(out);
    return;
  }
  // The pool's free list is filled by the consumer only (SPSC); a slot this thread could not
  // publish is kept as its spare instead of being handed back.
  std::uint32_t slot = 0;
  if (spare_ >= 0) {
    slot = static_cast<std::uint32_t>(spare_);
    spare_ = -1;
  } else if (!pool_.acquire(slot)) {
    stats_.no_free_slot.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  MutableGrayView dst = pool_.view(slot);
  if (dst.width != f.image.width || dst.height != f.image.height) {
    spare_ = slot;
    stats_.errors.fetch_add(1, std::memory_order_relaxed);
    setMessage(name_ + ": frame size differs from the frame pool");
    return;
  }
  for (int v = 0; v < dst.height; ++v) {
    const std::uint8_t* in = f.image.row(v);
    std::uint8_t* out = dst.row(v);
    for (int u = 0; u < dst.width; ++u) out[u] = in[u];
  }
  SensorSample sample;
  sample.kind = SampleKind::kFrame;
  sample.source = source_;
  sample.t_ns = f.timestamp_ns;
  sample.slot = slot;
  sample.sequence = f.sequence;
  sample.dropped_before = f.dropped_before;
  sample.exposure_us = f.exposure_us;
  sample.analogue_gain = f.analogue_gain;
  sample.published_ns = monotonicNowNs();
  if (!publish(sample)) spare_ = slot;
}

GroundOdometryProcessor::GroundOdometryProcessor()
    : vo_(std::make_unique<odometry::GroundVisualOdometry>()) {}

GroundOdometryProcessor::~GroundOdometryProcessor() = default;

Status GroundOdometryProcessor::configure(const odometry::GroundVoConfig& config,
                                          const StampMapper* stamps) noexcept {
  stamps_ = stamps;
  return vo_->configure(config);
}

bool GroundOdometryProcessor::process(const CameraFrame& frame, SensorSample& out) noexcept {
  const std::int64_t sensor_ns =
      stamps_ != nullptr ? stamps_->sensorNs(frame.timestamp_ns) : frame.timestamp_ns;
  const odometry::GroundVoEstimate e = vo_->update(frame.image, sensor_ns);
  frames_.fetch_add(1, std::memory_order_relaxed);
  counts_[static_cast<std::size_t>(e.verdict)].fetch_add(1, std::memory_order_relaxed);
  if (e.after_drop) dropped_.fetch_add(1, std::memory_order_relaxed);
  if (!e.ok()) return false;
  out.kind = SampleKind::kVisualOdometry;
  out.t_ns = frame.timestamp_ns;
  out.sequence = frame.sequence;
  out.dropped_before = frame.dropped_before;
  out.v_mps = e.velocity.v_mps;
  out.omega_radps = e.velocity.omega_radps;
  return true;
}

EncoderThread::EncoderThread(std::string name, std::uint8_t source, Encoder& encoder)
    : SensorThread(std::move(name), source), encoder_(encoder) {}

EncoderThread::~EncoderThread() {
  requestStop();
  join();
}

EncoderReading EncoderThread::reading() const {
  std::lock_guard<std::mutex> lock(reading_mutex_);
  return reading_;
}

void EncoderThread::step() {
  int edges = 0;
  const DeviceStatus s = encoder_.poll(100, edges);
  if (!s) {
    stats_.errors.fetch_add(1, std::memory_order_relaxed);
    setMessage(s.message);
    return;
  }
  const EncoderReading r = encoder_.reading();
  {
    std::lock_guard<std::mutex> lock(reading_mutex_);
    reading_ = r;  // also after batches of direction-line events only (events_read moves)
  }
  if (edges == 0) return;
  SensorSample sample;
  sample.kind = SampleKind::kEncoder;
  sample.source = source_;
  sample.t_ns = r.counts.last_edge_ns;
  sample.ticks = r.counts.ticks;
  sample.edges = r.counts.edges;
  sample.glitches = r.counts.glitches;
  sample.direction = r.counts.direction;
  sample.published_ns = monotonicNowNs();
  (void)publish(sample);
}

VisualOdometryThread::VisualOdometryThread(std::string name, std::uint8_t source,
                                           VisualOdometrySource& vo)
    : SensorThread(std::move(name), source), vo_(vo) {}

VisualOdometryThread::~VisualOdometryThread() {
  requestStop();
  join();
}

void VisualOdometryThread::step() {
  VisualOdometryReading r;
  const DeviceStatus s = vo_.next(100, r);
  if (!sampleArrived(s)) return;
  SensorSample sample;
  sample.kind = SampleKind::kVisualOdometry;
  sample.source = source_;
  sample.t_ns = r.t_ns;
  sample.v_mps = r.v_mps;
  sample.omega_radps = r.omega_radps;
  sample.published_ns = monotonicNowNs();
  (void)publish(sample);
}

bool TimeOrderedMerger::addSource(SampleQueue* queue) noexcept {
  if (queue == nullptr || count_ >= kMaxSources) return false;
  sources_[count_++] = queue;
  return true;
}

bool TimeOrderedMerger::next(SensorSample& out, std::int64_t now_ns) noexcept {
  std::size_t best = kMaxSources;
  std::int64_t best_t = 0;
  bool all_have_samples = true;
  for (std::size_t i = 0; i < count_; ++i) {
    const SensorSample* head = sources_[i]->peek();
    if (head == nullptr) {
      all_have_samples = false;
      continue;
    }
    // A head stamped more than hold_ns in the future (a jumped clock) goes at once: ordered by
    // its stamp it would hold back its queue until the clock reached it (overflowing it).
    if (head->t_ns - now_ns > hold_ns_) {
      (void)sources_[i]->tryPop(out);
      ++out_of_order_;
      return true;
    }
    if (best == kMaxSources || head->t_ns < best_t) {
      best = i;
      best_t = head->t_ns;
    }
  }
  if (best == kMaxSources) return false;
  if (!all_have_samples && now_ns - best_t < hold_ns_) return false;
  (void)sources_[best]->tryPop(out);
  if (out.t_ns < last_released_ns_)
    ++out_of_order_;
  else
    last_released_ns_ = out.t_ns;
  return true;
}

}  // namespace signloc::platform
