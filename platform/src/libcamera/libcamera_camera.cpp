#include "signloc/platform/libcamera_camera.hpp"

#include <sys/mman.h>

#include <libcamera/libcamera.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "signloc/platform/clock.hpp"

namespace signloc::platform {
namespace {

namespace lc = libcamera;

PixelFormat fromLibcamera(const lc::PixelFormat& f) {
  if (f == lc::formats::R8) return PixelFormat::kGrey;
  if (f == lc::formats::YUYV) return PixelFormat::kYuyv;
  if (f == lc::formats::UYVY) return PixelFormat::kUyvy;
  if (f == lc::formats::NV12 || f == lc::formats::NV21) return PixelFormat::kNv12;
  if (f == lc::formats::YUV420) return PixelFormat::kYuv420;
  // DRM fourccs name the little-endian word: RGB888 is B, G, R in memory.
  if (f == lc::formats::RGB888) return PixelFormat::kBgr24;
  if (f == lc::formats::BGR888) return PixelFormat::kRgb24;
  return PixelFormat::kAuto;
}

constexpr PixelFormat kPreference[] = {
    PixelFormat::kGrey,   PixelFormat::kYuyv,  PixelFormat::kUyvy, PixelFormat::kNv12,
    PixelFormat::kYuv420, PixelFormat::kRgb24, PixelFormat::kBgr24};

class LibcameraCamera final : public Camera {
 public:
  ~LibcameraCamera() override { close(); }

  DeviceStatus open(const CameraConfig& config) override {
    close();
    if (parked_) return DeviceStatus::error(ENODEV, parked_message_);
    config_ = config;
    if (config.width <= 0 || config.height <= 0 || config.width > limits::kMaxImageWidth ||
        config.height > limits::kMaxImageHeight)
      return DeviceStatus::error(EINVAL,
                                 name() + ": requested size outside 1..SIGNLOC_MAX_IMAGE_*");
    // A frame takes up to exposure + frame duration; a stall timeout below that would declare a
    // healthy camera lost.
    const std::int64_t frame_ms = std::int64_t{config.exposure_us} / 1000 +
                                  (config.fps > 0 ? 1000 / config.fps : 0);
    if (config.stall_timeout_ms > 0 && config.stall_timeout_ms <= frame_ms)
      return DeviceStatus::error(EINVAL, name() + ": stall_timeout_ms " +
                                             std::to_string(config.stall_timeout_ms) +
                                             " must exceed the frame time (" +
                                             std::to_string(frame_ms) + " ms)");
    DeviceStatus s = openAndConfigure();
    if (!s) teardown();
    return s;
  }

  DeviceStatus start() override {
    if (parked_) return DeviceStatus::error(ENODEV, parked_message_);
    if (!camera_) return DeviceStatus::error(EBADF, name() + ": start() before open()");
    want_streaming_ = true;
    DeviceStatus s = startStreaming();
    if (!s) want_streaming_ = false;
    return s;
  }

  DeviceStatus next(int timeout_ms, CameraFrame& frame) override {
    if (parked_) {
      std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
      return DeviceStatus::error(ENODEV, parked_message_);
    }
    if (!want_streaming_)
      return DeviceStatus::error(EINVAL, name() + ": next() while not streaming");
    if (disconnected_.load()) return lost("libcamera reported the camera disconnected");
    if (gone_) return tryReopen(timeout_ms);
    requeueHeld();
    lc::Request* request = nullptr;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      if (!cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                        [&] { return !completed_.empty() || disconnected_.load(); })) {
        ++stats_.timeouts;
        const std::int64_t silent_ns = monotonicNowNs() - last_completion_ns_;
        if (config_.stall_timeout_ms > 0 &&
            silent_ns > std::int64_t{config_.stall_timeout_ms} * 1000000) {
          lock.unlock();
          return park("no request completed for " + std::to_string(silent_ns / 1000000) +
                      " ms: stalled or unplugged");
        }
        return DeviceStatus::error(
            ETIMEDOUT, name() + ": no frame within " + std::to_string(timeout_ms) + " ms");
      }
      if (completed_.empty()) return DeviceStatus::error(EAGAIN, name() + ": disconnect pending");
      request = completed_.front();
      completed_.pop_front();
    }
    last_completion_ns_ = monotonicNowNs();
    held_ = request;
    if (request->status() != lc::Request::RequestComplete)
      return DeviceStatus::error(EAGAIN, name() + ": request cancelled");
    lc::FrameBuffer* buffer = request->findBuffer(stream_);
    const lc::FrameMetadata& md = buffer->metadata();
    if (md.status != lc::FrameMetadata::FrameSuccess) {
      ++stats_.error_buffers;
      return DeviceStatus::error(EIO, name() + ": frame error");
    }
    const auto it = mappings_.find(buffer);
    if (it == mappings_.end()) return DeviceStatus::error(EIO, name() + ": unmapped buffer");
    frame.sequence = md.sequence;
    frame.dropped_before = sequence_.onFrame(md.sequence);
    // Request metadata: the sensor's start-of-exposure stamp and the exposure and gain the
    // sensor actually used (pipelines without them: buffer timestamp, 0 = not reported).
    const lc::ControlList& meta = request->metadata();
    const std::optional<std::int64_t> sensor_ns = meta.get(lc::controls::SensorTimestamp);
    frame.timestamp_ns = sensor_ns ? *sensor_ns : static_cast<std::int64_t>(md.timestamp);
    const std::optional<std::int32_t> exposure = meta.get(lc::controls::ExposureTime);
    frame.exposure_us = exposure ? *exposure : 0;
    const std::optional<float> gain = meta.get(lc::controls::AnalogueGain);
    frame.analogue_gain = gain ? *gain : 0.0f;
    frame.source_format = format_;
    const std::uint8_t* px = it->second.plane0;
    const std::size_t size = it->second.plane0_length;
    if (hasLumaPlane(format_)) {
      // R8, or the Y plane of NV12 / YUV420: a view of the buffer, held until the next call.
      if (!lumaView(format_, px, size, stride_, config_.width, config_.height, frame.image))
        return DeviceStatus::error(EIO, name() + ": short frame (" + std::to_string(size) +
                                            " bytes, stride " + std::to_string(stride_) + ")");
    } else {
      MutableGrayView out(gray_.data(), config_.width, config_.height);
      if (!convertToGray(format_, px, size, stride_, out))
        return DeviceStatus::error(EIO, name() + ": frame conversion failed");
      frame.image = out;
    }
    frame.dequeued_ns = monotonicNowNs();
    ++stats_.frames;
    return DeviceStatus::success();
  }

  void stop() override {
    want_streaming_ = false;
    stopStreaming();
  }

  void close() override {
    want_streaming_ = false;
    teardown();
  }

  CameraStats stats() const override {
    CameraStats s = stats_.snapshot();
    s.dropped = sequence_.dropped();
    return s;
  }
  std::string describe() const override { return description_ + controls_note_; }

 private:
  struct Mapping {
    void* base = MAP_FAILED;
    std::size_t length = 0;
    const std::uint8_t* plane0 = nullptr;
    std::size_t plane0_length = 0;
  };

  std::string name() const {
    return "libcamera " + (config_.device.empty() ? std::string("(first camera)") : config_.device);
  }

  DeviceStatus openAndConfigure() {
    manager_ = std::make_unique<lc::CameraManager>();
    if (const int r = manager_->start(); r < 0)
      return DeviceStatus::fromErrno(-r, name() + ": CameraManager::start");
    if (config_.device.empty()) {
      if (!manager_->cameras().empty()) camera_ = manager_->cameras().front();
    } else {
      camera_ = manager_->get(config_.device);
    }
    if (!camera_)
      return DeviceStatus::error(ENODEV, name() + ": no such camera (" +
                                             std::to_string(manager_->cameras().size()) +
                                             " cameras found)");
    if (const int r = camera_->acquire(); r < 0) {
      camera_.reset();
      return DeviceStatus::fromErrno(-r, name() + ": acquire (in use?)");
    }
    acquired_ = true;
    camera_->disconnected.connect(this, &LibcameraCamera::onDisconnected);
    camera_->requestCompleted.connect(this, &LibcameraCamera::onRequestCompleted);

    cam_config_ = camera_->generateConfiguration({lc::StreamRole::Viewfinder});
    if (!cam_config_ || cam_config_->empty())
      return DeviceStatus::error(EINVAL, name() + ": no viewfinder configuration");
    lc::StreamConfiguration& sc = cam_config_->at(0);
    const std::vector<lc::PixelFormat> offered = sc.formats().pixelformats();
    std::string offered_list;
    for (const lc::PixelFormat& f : offered)
      offered_list += (offered_list.empty() ? "" : ",") + f.toString();
    lc::PixelFormat chosen;
    for (PixelFormat want : kPreference) {
      if (config_.format != PixelFormat::kAuto && want != config_.format) continue;
      for (const lc::PixelFormat& f : offered)
        if (!chosen.isValid() && fromLibcamera(f) == want) chosen = f;
    }
    if (!chosen.isValid())
      return DeviceStatus::error(EINVAL,
                                 name() + ": no usable format (offers " + offered_list + ")");
    sc.pixelFormat = chosen;
    sc.size = lc::Size(static_cast<unsigned>(config_.width), static_cast<unsigned>(config_.height));
    sc.bufferCount = static_cast<unsigned>(config_.buffers);
    if (cam_config_->validate() == lc::CameraConfiguration::Invalid)
      return DeviceStatus::error(EINVAL, name() + ": configuration invalid");
    if (sc.pixelFormat != chosen || sc.size.width != static_cast<unsigned>(config_.width) ||
        sc.size.height != static_cast<unsigned>(config_.height))
      return DeviceStatus::error(
          EINVAL, name() + ": camera adjusted the configuration to " + sc.toString());
    if (const int r = camera_->configure(cam_config_.get()); r < 0)
      return DeviceStatus::fromErrno(-r, name() + ": configure");
    stream_ = sc.stream();
    stride_ = sc.stride;
    format_ = fromLibcamera(chosen);
    if (stride_ < minBytesPerLine(format_, config_.width))
      stride_ = minBytesPerLine(format_, config_.width);

    allocator_ = std::make_unique<lc::FrameBufferAllocator>(camera_);
    if (allocator_->allocate(stream_) < 0)
      return DeviceStatus::error(ENOMEM, name() + ": cannot allocate frame buffers");
    for (const std::unique_ptr<lc::FrameBuffer>& b : allocator_->buffers(stream_)) {
      const lc::FrameBuffer::Plane& p0 = b->planes()[0];
      std::size_t length = 0;
      for (const lc::FrameBuffer::Plane& p : b->planes())
        if (p.fd.get() == p0.fd.get()) length = std::max<std::size_t>(length, p.offset + p.length);
      void* base = mmap(nullptr, length, PROT_READ, MAP_SHARED, p0.fd.get(), 0);
      if (base == MAP_FAILED) return DeviceStatus::fromErrno(errno, name() + ": mmap");
      Mapping m;
      m.base = base;
      m.length = length;
      m.plane0 = static_cast<const std::uint8_t*>(base) + p0.offset;
      m.plane0_length = p0.length;
      mappings_[b.get()] = m;
    }
    gray_.assign(static_cast<std::size_t>(config_.width) * static_cast<std::size_t>(config_.height),
                 0);
    description_ = name() + " (" + camera_->id() + "): " + sc.toString() + " stride " +
                   std::to_string(stride_) + ", " +
                   std::to_string(allocator_->buffers(stream_).size()) + " buffers (offers " +
                   offered_list + ")";
    return DeviceStatus::success();
  }

  DeviceStatus startStreaming() {
    requests_.clear();
    for (const std::unique_ptr<lc::FrameBuffer>& b : allocator_->buffers(stream_)) {
      std::unique_ptr<lc::Request> r = camera_->createRequest();
      if (!r || r->addBuffer(stream_, b.get()) < 0)
        return DeviceStatus::error(ENOMEM, name() + ": cannot create requests");
      requests_.push_back(std::move(r));
    }
    lc::ControlList controls(lc::controls::controls);
    if (DeviceStatus c = startControls(controls); !c) return c;
    if (const int r = camera_->start(&controls); r < 0)
      return DeviceStatus::fromErrno(-r, name() + ": start");
    streaming_ = true;
    last_completion_ns_ = monotonicNowNs();
    sequence_.reset();
    for (std::unique_ptr<lc::Request>& r : requests_)
      if (const int q = camera_->queueRequest(r.get()); q < 0)
        return DeviceStatus::fromErrno(-q, name() + ": queueRequest");
    return DeviceStatus::success();
  }

  // The controls of camera.fps / exposure_us / analogue_gain, each only when the camera lists
  // it (Camera::controls()); asking for a manual exposure or gain the camera cannot take is an
  // error naming the control, an unsupported frame duration only a note in describe().
  DeviceStatus startControls(lc::ControlList& controls) {
    const lc::ControlInfoMap& info = camera_->controls();
    const auto has = [&](const lc::ControlId& id) { return info.find(&id) != info.end(); };
    controls_note_.clear();
    if (config_.fps > 0) {
      const std::int64_t frame_us = 1000000 / config_.fps;
      if (has(lc::controls::FrameDurationLimits))
        controls.set(lc::controls::FrameDurationLimits,
                     lc::Span<const std::int64_t, 2>({frame_us, frame_us}));
      else
        controls_note_ += ", no FrameDurationLimits control (rate is the pipeline's)";
    }
    if (config_.exposure_us > 0) {
      if (!has(lc::controls::ExposureTime))
        return DeviceStatus::error(EINVAL, name() + ": camera.exposure_us is set but the camera "
                                                    "has no ExposureTime control");
      if (has(lc::controls::AeEnable)) controls.set(lc::controls::AeEnable, false);
      controls.set(lc::controls::ExposureTime, static_cast<std::int32_t>(config_.exposure_us));
      controls_note_ += ", exposure " + std::to_string(config_.exposure_us) + " us";
    } else if (has(lc::controls::AeEnable)) {
      controls.set(lc::controls::AeEnable, true);
      controls_note_ += ", auto exposure";
    } else {
      controls_note_ += ", no exposure control";
    }
    if (config_.analogue_gain > 0.0) {
      if (!has(lc::controls::AnalogueGain))
        return DeviceStatus::error(EINVAL, name() + ": camera.analogue_gain is set but the camera "
                                                    "has no AnalogueGain control");
      controls.set(lc::controls::AnalogueGain, static_cast<float>(config_.analogue_gain));
      controls_note_ += ", analogue gain " + std::to_string(config_.analogue_gain);
    }
    return DeviceStatus::success();
  }

  void requeueHeld() {
    if (held_ == nullptr) return;
    held_->reuse(lc::Request::ReuseBuffers);
    if (streaming_) (void)camera_->queueRequest(held_);
    held_ = nullptr;
  }

  void stopStreaming() {
    if (parked_) {
      abandon();
      return;
    }
    if (camera_ && streaming_) (void)camera_->stop();  // completes every request (cancelled)
    streaming_ = false;
    held_ = nullptr;
    std::lock_guard<std::mutex> lock(mutex_);
    completed_.clear();
  }

  void teardown() {
    if (parked_) {
      abandon();
      return;
    }
    stopStreaming();
    requests_.clear();
    for (auto& [buffer, m] : mappings_)
      if (m.base != MAP_FAILED) munmap(m.base, m.length);
    mappings_.clear();
    if (allocator_ && stream_ != nullptr) (void)allocator_->free(stream_);
    allocator_.reset();
    cam_config_.reset();
    stream_ = nullptr;
    if (camera_) {
      camera_->requestCompleted.disconnect(this);
      camera_->disconnected.disconnect(this);
      if (acquired_) (void)camera_->release();
    }
    acquired_ = false;
    camera_.reset();
    if (manager_) manager_->stop();
    manager_.reset();
  }

  DeviceStatus lost(const std::string& why) {
    ++stats_.disconnects;
    teardown();
    disconnected_.store(false);
    gone_ = true;
    next_reopen_ns_ = monotonicNowNs() + std::int64_t{config_.reopen_interval_ms} * 1000000;
    return DeviceStatus::error(ENODEV, name() + ": camera disappeared (" + why +
                                           "); will reopen when it returns");
  }

  // A camera whose requests stopped completing is abandoned, not stopped: when its device has
  // vanished, libcamera 0.0.3 cannot stop it (V4L2 STREAMOFF fails, the queued buffers are never
  // returned, and PipelineHandler::stop() aborts the process on its "queuedRequests_.empty()"
  // assertion), and a second CameraManager in the process, or the returning device's camera with
  // the same id, is fatal too. So every libcamera object stays alive and untouched until the
  // process ends (close() and the destructor release them without calling into libcamera), and
  // next() reports -ENODEV: the camera comes back by restarting the process (signlocd.service:
  // Restart=on-failure).
  DeviceStatus park(const std::string& why) {
    ++stats_.disconnects;
    parked_ = true;
    // Ends libcamera's event thread, so the returning device's hot-plug events are not handled
    // by pipeline handlers that still hold the lost camera (which crashes libcamera 0.0.3).
    if (camera_) {
      camera_->requestCompleted.disconnect(this);
      camera_->disconnected.disconnect(this);
    }
    if (manager_) manager_->stop();
    parked_message_ = name() + ": camera lost (" + why +
                      "); libcamera cannot stop or reopen it in this process: restart to reopen";
    return DeviceStatus::error(ENODEV, parked_message_);
  }

  // The libcamera objects of a parked camera, released without destruction (see park()).
  void abandon() {
    (void)new std::shared_ptr<lc::Camera>(std::move(camera_));
    (void)allocator_.release();
    (void)manager_.release();
    (void)cam_config_.release();
    for (std::unique_ptr<lc::Request>& r : requests_) (void)r.release();
    requests_.clear();
    mappings_.clear();  // the dmabuf mappings stay: the pipeline may still write to them
    stream_ = nullptr;
    held_ = nullptr;
    streaming_ = false;
  }

  DeviceStatus tryReopen(int timeout_ms) {
    const std::int64_t now = monotonicNowNs();
    if (now < next_reopen_ns_) {
      const std::int64_t wait_ns =
          std::min(next_reopen_ns_ - now, std::int64_t{timeout_ms} * 1000000);
      std::this_thread::sleep_for(std::chrono::nanoseconds(wait_ns));
      if (monotonicNowNs() < next_reopen_ns_)
        return DeviceStatus::error(ENODEV, name() + ": camera is gone; waiting to reopen");
    }
    next_reopen_ns_ = monotonicNowNs() + std::int64_t{config_.reopen_interval_ms} * 1000000;
    DeviceStatus s = openAndConfigure();
    if (s) s = startStreaming();
    if (!s) {
      teardown();
      return DeviceStatus::error(ENODEV, name() + ": camera is gone (reopen: " + s.message + ")");
    }
    gone_ = false;
    ++stats_.reopens;
    return DeviceStatus::error(EAGAIN, name() + ": reopened, streaming again");
  }

  // libcamera's internal thread.
  void onRequestCompleted(lc::Request* request) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      completed_.push_back(request);
    }
    cv_.notify_one();
  }
  void onDisconnected() {
    disconnected_.store(true);
    cv_.notify_one();
  }

  CameraConfig config_{};
  std::unique_ptr<lc::CameraManager> manager_;
  std::shared_ptr<lc::Camera> camera_;
  bool acquired_ = false;
  std::unique_ptr<lc::CameraConfiguration> cam_config_;
  std::unique_ptr<lc::FrameBufferAllocator> allocator_;
  lc::Stream* stream_ = nullptr;
  std::vector<std::unique_ptr<lc::Request>> requests_;
  std::map<const lc::FrameBuffer*, Mapping> mappings_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<lc::Request*> completed_;
  lc::Request* held_ = nullptr;
  std::atomic<bool> disconnected_{false};
  bool gone_ = false;
  bool parked_ = false;  ///< lost while streaming and abandoned: see park()
  std::string parked_message_;
  bool want_streaming_ = false;
  bool streaming_ = false;
  PixelFormat format_ = PixelFormat::kAuto;
  std::size_t stride_ = 0;
  std::vector<std::uint8_t> gray_;
  std::string description_;
  std::string controls_note_;  ///< the controls set at start(), appended to describe()
  SequenceTracker sequence_;
  CameraCounters stats_;
  std::int64_t next_reopen_ns_ = 0;
  std::int64_t last_completion_ns_ = 0;  ///< when next() last took a completed request (or start)
};

}  // namespace

std::unique_ptr<Camera> makeLibcameraCamera() {
  return std::make_unique<LibcameraCamera>();
}

}  // namespace signloc::platform
