#include "signloc/platform/v4l2_camera.hpp"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>
#include <vector>

#include "signloc/platform/clock.hpp"

namespace signloc::platform {

std::uint32_t toV4l2Fourcc(PixelFormat format) noexcept {
  switch (format) {
    case PixelFormat::kGrey:
      return V4L2_PIX_FMT_GREY;
    case PixelFormat::kYuyv:
      return V4L2_PIX_FMT_YUYV;
    case PixelFormat::kUyvy:
      return V4L2_PIX_FMT_UYVY;
    case PixelFormat::kNv12:
      return V4L2_PIX_FMT_NV12;
    case PixelFormat::kYuv420:
      return V4L2_PIX_FMT_YUV420;
    case PixelFormat::kRgb24:
      return V4L2_PIX_FMT_RGB24;
    case PixelFormat::kBgr24:
      return V4L2_PIX_FMT_BGR24;
    case PixelFormat::kAuto:
      break;
  }
  return 0;
}

PixelFormat fromV4l2Fourcc(std::uint32_t fourcc) noexcept {
  switch (fourcc) {
    case V4L2_PIX_FMT_GREY:
      return PixelFormat::kGrey;
    case V4L2_PIX_FMT_YUYV:
      return PixelFormat::kYuyv;
    case V4L2_PIX_FMT_UYVY:
      return PixelFormat::kUyvy;
    case V4L2_PIX_FMT_NV12:
    case V4L2_PIX_FMT_NV21:
      return PixelFormat::kNv12;
    case V4L2_PIX_FMT_YUV420:
    case V4L2_PIX_FMT_YVU420:
      return PixelFormat::kYuv420;
    case V4L2_PIX_FMT_RGB24:
      return PixelFormat::kRgb24;
    case V4L2_PIX_FMT_BGR24:
      return PixelFormat::kBgr24;
    default:
      break;
  }
  return PixelFormat::kAuto;
}

namespace {

int xioctl(int fd, unsigned long request, void* arg) {
  int r;
  do {
    r = ioctl(fd, request, arg);
  } while (r < 0 && errno == EINTR);
  return r;
}

std::string fourccString(std::uint32_t f) {
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((f >> (8 * i)) & 0x7f);  // bit 31: big-endian variant
    s += (c >= 0x20 && c < 0x7f) ? c : '?';
  }
  if (f & (1u << 31)) s += "-BE";
  return s;
}

// Preference when the configuration says "auto": no conversion first, then cheap luma copies.
constexpr PixelFormat kPreference[] = {
    PixelFormat::kGrey,   PixelFormat::kYuyv,  PixelFormat::kUyvy, PixelFormat::kNv12,
    PixelFormat::kYuv420, PixelFormat::kRgb24, PixelFormat::kBgr24};

class V4l2Camera final : public Camera {
 public:
  ~V4l2Camera() override { close(); }

  DeviceStatus open(const CameraConfig& config) override {
    close();
    config_ = config;
    if (config.width <= 0 || config.height <= 0 || config.width > limits::kMaxImageWidth ||
        config.height > limits::kMaxImageHeight)
      return DeviceStatus::error(EINVAL, config.device + ": requested size " +
                                             std::to_string(config.width) + "x" +
                                             std::to_string(config.height) +
                                             " is outside 1..SIGNLOC_MAX_IMAGE_WIDTH/HEIGHT");
    if (config.buffers < 2 || config.buffers > kMaxBuffers)
      return DeviceStatus::error(
          EINVAL, config.device + ": buffers must be 2.." + std::to_string(kMaxBuffers));
    DeviceStatus s = openAndConfigure();
    if (!s) closeDevice();
    return s;
  }

  DeviceStatus start() override {
    if (fd_ < 0) return DeviceStatus::error(EBADF, config_.device + ": start() before open()");
    want_streaming_ = true;
    DeviceStatus s = startStreaming();
    if (!s) want_streaming_ = false;
    return s;
  }

  DeviceStatus next(int timeout_ms, CameraFrame& frame) override {
    if (!want_streaming_)
      return DeviceStatus::error(EINVAL, config_.device + ": next() while not streaming");
    if (fd_ < 0 || !streaming_) return tryReopen(timeout_ms);
    DeviceStatus s = requeueHeld();
    if (!s) return s;

    const std::int64_t deadline = monotonicNowNs() + std::int64_t{timeout_ms} * 1000000;
    for (;;) {
      const std::int64_t left_ns = deadline - monotonicNowNs();
      const int wait_ms = left_ns <= 0 ? 0 : static_cast<int>((left_ns + 999999) / 1000000);
      pollfd p{fd_, POLLIN, 0};
      const int r = poll(&p, 1, wait_ms);
      if (r < 0) {
        if (errno == EINTR) continue;
        return DeviceStatus::fromErrno(errno, config_.device + ": poll");
      }
      if (r == 0) {
        ++stats_.timeouts;
        return DeviceStatus::error(
            ETIMEDOUT, config_.device + ": no frame within " + std::to_string(timeout_ms) + " ms");
      }
      v4l2_buffer b{};
      b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b.memory = V4L2_MEMORY_MMAP;
      if (xioctl(fd_, VIDIOC_DQBUF, &b) < 0) {
        const int err = errno;
        if (err == EAGAIN) {
          if (p.revents & (POLLERR | POLLHUP)) return disconnected(err);
          continue;
        }
        if (err == ENODEV || err == EIO || err == EPIPE) return disconnected(err);
        return DeviceStatus::fromErrno(err, config_.device + ": VIDIOC_DQBUF");
      }
      if (b.index >= buffers_.size()) {
        return DeviceStatus::error(EIO, config_.device + ": driver returned buffer index " +
                                            std::to_string(b.index) + " out of range");
      }
      if (b.flags & V4L2_BUF_FLAG_ERROR) {
        ++stats_.error_buffers;
        if (xioctl(fd_, VIDIOC_QBUF, &b) < 0) return disconnected(errno);
        continue;
      }
      return deliver(b, frame);
    }
  }

  void stop() override {
    want_streaming_ = false;
    stopStreaming();
  }

  void close() override {
    want_streaming_ = false;
    closeDevice();
  }

  CameraStats stats() const override {
    CameraStats s = stats_.snapshot();
    s.dropped = sequence_.dropped();
    return s;
  }

  std::string describe() const override { return description_; }

 private:
  static constexpr int kMaxBuffers = 32;
  struct Buffer {
    void* data = MAP_FAILED;
    std::size_t length = 0;
  };

  DeviceStatus openAndConfigure() {
    const std::string& dev = config_.device;
    fd_ = ::open(dev.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0) return DeviceStatus::fromErrno(errno, dev + ": open");

    v4l2_capability cap{};
    if (xioctl(fd_, VIDIOC_QUERYCAP, &cap) < 0)
      return DeviceStatus::fromErrno(errno, dev + ": VIDIOC_QUERYCAP (not a V4L2 device?)");
    const std::uint32_t caps =
        (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE))
      return DeviceStatus::error(ENOTSUP, dev + ": not a video capture device");
    if (!(caps & V4L2_CAP_STREAMING))
      return DeviceStatus::error(ENOTSUP, dev + ": does not support streaming I/O");
    card_ = reinterpret_cast<const char*>(cap.card);

    // ENUM_FMT: what the device offers, in its order.
    std::vector<std::uint32_t> offered;
    for (std::uint32_t i = 0;; ++i) {
      v4l2_fmtdesc d{};
      d.index = i;
      d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      if (xioctl(fd_, VIDIOC_ENUM_FMT, &d) < 0) break;
      offered.push_back(d.pixelformat);
    }
    std::string offered_list;
    for (std::uint32_t f : offered)
      offered_list += (offered_list.empty() ? "" : ",") + fourccString(f);

    std::uint32_t fourcc = 0;
    if (config_.format != PixelFormat::kAuto) {
      const std::uint32_t want = toV4l2Fourcc(config_.format);
      for (std::uint32_t f : offered)
        if (f == want) fourcc = f;
      if (fourcc == 0)
        return DeviceStatus::error(EINVAL, dev + ": format " + toString(config_.format) +
                                               " not offered (device offers " + offered_list + ")");
    } else {
      for (PixelFormat pf : kPreference) {
        for (std::uint32_t f : offered) {
          if (fromV4l2Fourcc(f) == pf && fourcc == 0) fourcc = f;
        }
      }
      if (fourcc == 0)
        return DeviceStatus::error(EINVAL, dev + ": none of the formats it offers (" +
                                               offered_list + ") can be converted to gray");
    }

    v4l2_format f{};
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    f.fmt.pix.width = static_cast<std::uint32_t>(config_.width);
    f.fmt.pix.height = static_cast<std::uint32_t>(config_.height);
    f.fmt.pix.pixelformat = fourcc;
    f.fmt.pix.field = V4L2_FIELD_NONE;
    if (xioctl(fd_, VIDIOC_S_FMT, &f) < 0)
      return DeviceStatus::fromErrno(errno, dev + ": VIDIOC_S_FMT");
    if (f.fmt.pix.width != static_cast<std::uint32_t>(config_.width) ||
        f.fmt.pix.height != static_cast<std::uint32_t>(config_.height) ||
        f.fmt.pix.pixelformat != fourcc)
      return DeviceStatus::error(
          EINVAL, dev + ": driver changed the format to " + fourccString(f.fmt.pix.pixelformat) +
                      " " + std::to_string(f.fmt.pix.width) + "x" +
                      std::to_string(f.fmt.pix.height) + " (asked " + fourccString(fourcc) + " " +
                      std::to_string(config_.width) + "x" + std::to_string(config_.height) + ")");
    format_ = fromV4l2Fourcc(fourcc);
    bytes_per_line_ = f.fmt.pix.bytesperline;
    if (bytes_per_line_ < minBytesPerLine(format_, config_.width))
      bytes_per_line_ = minBytesPerLine(format_, config_.width);

    std::string interval = "default rate";
    v4l2_streamparm sp{};
    sp.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (config_.fps > 0 && xioctl(fd_, VIDIOC_G_PARM, &sp) == 0 &&
        (sp.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
      sp.parm.capture.timeperframe.numerator = 1;
      sp.parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(config_.fps);
      if (xioctl(fd_, VIDIOC_S_PARM, &sp) < 0)
        return DeviceStatus::fromErrno(errno, dev + ": VIDIOC_S_PARM");
      interval = std::to_string(sp.parm.capture.timeperframe.numerator) + "/" +
                 std::to_string(sp.parm.capture.timeperframe.denominator) + " s";
    }

    gray_.assign(static_cast<std::size_t>(config_.width) * static_cast<std::size_t>(config_.height),
                 0);
    description_ = dev + " " + card_ + ": " + fourccString(fourcc) + " " +
                   std::to_string(config_.width) + "x" + std::to_string(config_.height) + " bpl " +
                   std::to_string(bytes_per_line_) + ", " + interval + ", " +
                   std::to_string(config_.buffers) + " buffers (offered " + offered_list + ")";
    return DeviceStatus::success();
  }

  DeviceStatus startStreaming() {
    const std::string& dev = config_.device;
    v4l2_requestbuffers rb{};
    rb.count = static_cast<std::uint32_t>(config_.buffers);
    rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    rb.memory = V4L2_MEMORY_MMAP;
    if (xioctl(fd_, VIDIOC_REQBUFS, &rb) < 0)
      return DeviceStatus::fromErrno(errno, dev + ": VIDIOC_REQBUFS");
    if (rb.count < 2)
      return DeviceStatus::error(ENOMEM, dev + ": driver granted fewer than 2 buffers");
    buffers_.assign(rb.count, Buffer{});
    for (std::uint32_t i = 0; i < rb.count; ++i) {
      v4l2_buffer b{};
      b.type = rb.type;
      b.memory = rb.memory;
      b.index = i;
      if (xioctl(fd_, VIDIOC_QUERYBUF, &b) < 0) return failStart(errno, "VIDIOC_QUERYBUF");
      void* p = mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
      if (p == MAP_FAILED) return failStart(errno, "mmap");
      buffers_[i].data = p;
      buffers_[i].length = b.length;
      if (xioctl(fd_, VIDIOC_QBUF, &b) < 0) return failStart(errno, "VIDIOC_QBUF");
    }
    if (DeviceStatus e = applyExposure(); !e) {
      releaseBuffers();
      return e;
    }
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(fd_, VIDIOC_STREAMON, &type) < 0) return failStart(errno, "VIDIOC_STREAMON");
    streaming_ = true;
    held_ = -1;
    sequence_.reset();
    return DeviceStatus::success();
  }

  // Manual exposure (config exposure_us > 0): V4L2_CID_EXPOSURE_AUTO = manual, then
  // V4L2_CID_EXPOSURE_ABSOLUTE (100 us units); the value the driver keeps is read back and
  // reported with every frame. Automatic exposure: left to the driver, frames report 0 (V4L2
  // reports no per-frame exposure).
  DeviceStatus applyExposure() {
    exposure_us_ = 0;
    if (config_.exposure_us <= 0) return DeviceStatus::success();
    const std::string& dev = config_.device;
    v4l2_control c{};
    c.id = V4L2_CID_EXPOSURE_AUTO;
    c.value = V4L2_EXPOSURE_MANUAL;
    if (xioctl(fd_, VIDIOC_S_CTRL, &c) < 0 && errno != EINVAL)
      return DeviceStatus::fromErrno(errno, dev + ": VIDIOC_S_CTRL exposure_auto = manual");
    c.id = V4L2_CID_EXPOSURE_ABSOLUTE;
    c.value = (config_.exposure_us + 50) / 100;
    if (xioctl(fd_, VIDIOC_S_CTRL, &c) < 0) {
      if (errno == EINVAL)
        return DeviceStatus::error(EINVAL, dev + ": camera.exposure_us is set but the driver has "
                                                 "no exposure_time_absolute control");
      return DeviceStatus::fromErrno(errno, dev + ": VIDIOC_S_CTRL exposure_time_absolute");
    }
    if (xioctl(fd_, VIDIOC_G_CTRL, &c) == 0) exposure_us_ = c.value * 100;
    return DeviceStatus::success();
  }

  DeviceStatus failStart(int err, const char* what) {
    DeviceStatus s = DeviceStatus::fromErrno(err, config_.device + ": " + what);
    releaseBuffers();
    return s;
  }

  // STREAMOFF dequeues every buffer in the driver; then unmap and free them (REQBUFS 0).
  void stopStreaming() {
    if (fd_ >= 0 && streaming_) {
      int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      (void)xioctl(fd_, VIDIOC_STREAMOFF, &type);
    }
    streaming_ = false;
    held_ = -1;
    releaseBuffers();
  }

  void releaseBuffers() {
    for (Buffer& b : buffers_)
      if (b.data != MAP_FAILED) munmap(b.data, b.length);
    const bool had = !buffers_.empty();
    buffers_.clear();
    if (fd_ >= 0 && had) {
      v4l2_requestbuffers rb{};
      rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      rb.memory = V4L2_MEMORY_MMAP;
      (void)xioctl(fd_, VIDIOC_REQBUFS, &rb);  // count 0: free (fails harmlessly after unplug)
    }
  }

  void closeDevice() {
    stopStreaming();
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

  DeviceStatus requeueHeld() {
    if (held_ < 0) return DeviceStatus::success();
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = static_cast<std::uint32_t>(held_);
    held_ = -1;
    if (xioctl(fd_, VIDIOC_QBUF, &b) < 0) {
      const int err = errno;
      if (err == ENODEV || err == EIO) return disconnected(err);
      return DeviceStatus::fromErrno(err, config_.device + ": VIDIOC_QBUF");
    }
    return DeviceStatus::success();
  }

  DeviceStatus deliver(v4l2_buffer& b, CameraFrame& frame) {
    const Buffer& buf = buffers_[b.index];
    std::size_t used = b.bytesused != 0 ? b.bytesused : buf.length;
    if (used > buf.length) used = buf.length;
    const auto* px = static_cast<const std::uint8_t*>(buf.data);
    frame.source_format = format_;
    frame.sequence = b.sequence;
    frame.dropped_before = sequence_.onFrame(b.sequence);
    if ((b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
      frame.timestamp_ns = v4l2TimestampNs(b.timestamp.tv_sec, b.timestamp.tv_usec);
    } else {
      frame.timestamp_ns = monotonicNowNs();  // driver without monotonic stamps: dequeue time
    }
    const std::size_t needed = bytes_per_line_ * static_cast<std::size_t>(config_.height - 1) +
                               minBytesPerLine(format_, config_.width);
    if (used < needed) {
      ++stats_.error_buffers;
      (void)xioctl(fd_, VIDIOC_QBUF, &b);
      return DeviceStatus::error(EIO, config_.device + ": short frame (" + std::to_string(used) +
                                          " bytes, need " + std::to_string(needed) + ")");
    }
    frame.exposure_us = exposure_us_;
    frame.analogue_gain = 0.0f;
    if (lumaView(format_, px, used, bytes_per_line_, config_.width, config_.height, frame.image)) {
      // In place (GREY, or the Y plane of NV12 / YU12): the buffer stays dequeued until the next
      // call.
      held_ = static_cast<int>(b.index);
    } else {
      MutableGrayView out(gray_.data(), config_.width, config_.height);
      const bool converted = convertToGray(format_, px, used, bytes_per_line_, out);
      if (xioctl(fd_, VIDIOC_QBUF, &b) < 0) {
        const int err = errno;
        if (err == ENODEV || err == EIO) return disconnected(err);
        return DeviceStatus::fromErrno(err, config_.device + ": VIDIOC_QBUF");
      }
      if (!converted) return DeviceStatus::error(EIO, config_.device + ": frame conversion failed");
      frame.image = out;
    }
    frame.dequeued_ns = monotonicNowNs();
    ++stats_.frames;
    return DeviceStatus::success();
  }

  DeviceStatus disconnected(int err) {
    ++stats_.disconnects;
    closeDevice();  // unmaps every buffer and closes the fd, so nothing leaks while it is gone
    next_reopen_ns_ = monotonicNowNs() + std::int64_t{config_.reopen_interval_ms} * 1000000;
    return DeviceStatus::error(ENODEV, config_.device + ": device disappeared (" +
                                           std::strerror(err) + "); will reopen when it returns");
  }

  DeviceStatus tryReopen(int timeout_ms) {
    const std::int64_t now = monotonicNowNs();
    if (now < next_reopen_ns_) {
      const std::int64_t wait_ns = next_reopen_ns_ - now;
      const std::int64_t max_ns = std::int64_t{timeout_ms} * 1000000;
      std::this_thread::sleep_for(std::chrono::nanoseconds(wait_ns < max_ns ? wait_ns : max_ns));
      if (monotonicNowNs() < next_reopen_ns_)
        return DeviceStatus::error(ENODEV, config_.device + ": device is gone; waiting to reopen");
    }
    next_reopen_ns_ = monotonicNowNs() + std::int64_t{config_.reopen_interval_ms} * 1000000;
    DeviceStatus s = openAndConfigure();
    if (s) s = startStreaming();
    if (!s) {
      closeDevice();
      return DeviceStatus::error(ENODEV,
                                 config_.device + ": device is gone (reopen: " + s.message + ")");
    }
    ++stats_.reopens;
    return DeviceStatus::error(EAGAIN, config_.device + ": reopened, streaming again");
  }

  CameraConfig config_{};
  int fd_ = -1;
  bool want_streaming_ = false;
  bool streaming_ = false;
  int held_ = -1;
  PixelFormat format_ = PixelFormat::kAuto;
  std::size_t bytes_per_line_ = 0;
  std::int32_t exposure_us_ = 0;  ///< manual exposure read back from the driver; 0 = unknown
  std::vector<Buffer> buffers_;
  std::vector<std::uint8_t> gray_;
  std::string card_;
  std::string description_;
  SequenceTracker sequence_;
  CameraCounters stats_;
  std::int64_t next_reopen_ns_ = 0;
};

}  // namespace

std::unique_ptr<Camera> makeV4l2Camera() {
  return std::make_unique<V4l2Camera>();
}

}  // namespace signloc::platform
