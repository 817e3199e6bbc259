// Camera interface of the platform layer: a stream of 8-bit gray frames with CLOCK_MONOTONIC
// timestamps, sequence numbers and dropped-frame counts. Backends: V4L2 (v4l2_camera.hpp),
// libcamera (libcamera_camera.hpp, build option SIGNLOC_WITH_LIBCAMERA) and a null camera for
// boards without one.
//
// Threading: one thread owns a Camera and calls every method. Errors are DeviceStatus values
// (code -errno, message naming the device); a Camera never throws and never aborts.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "signloc/image.hpp"
#include "signloc/platform/device_status.hpp"
#include "signloc/platform/pixel_format.hpp"

namespace signloc::platform {

struct CameraConfig {
  std::string device = "/dev/video0";  ///< V4L2 node, or libcamera camera id ("" = first)
  int width = 640;                     ///< pixels; the device must accept exactly this size
  int height = 480;
  int fps = 30;     ///< requested frame rate (the driver may clamp it; see describe())
  int buffers = 4;  ///< MMAP buffers in flight
  PixelFormat format = PixelFormat::kAuto;
  int reopen_interval_ms = 200;  ///< after an unplug, how often next() tries to reopen
  /// libcamera: no request completed for this long while streaming = the camera is lost (torn
  /// down, then reopened like an unplug). Pipeline handlers that do not watch their media device
  /// for removal (libcamera's Vimc handler) report an unplug only this way. V4L2 ignores it.
  int stall_timeout_ms = 2000;
  /// Exposure time, microseconds; 0 = automatic exposure (the camera's AE). Also bounded by the
  /// frame duration 1/fps. libcamera: controls::ExposureTime with AeEnable off; V4L2:
  /// V4L2_CID_EXPOSURE_ABSOLUTE (100 us units) with V4L2_CID_EXPOSURE_AUTO = manual.
  int exposure_us = 0;
  /// Analogue gain (1.0 = unity); 0 = automatic. libcamera: controls::AnalogueGain (manual
  /// exposure only); V4L2: not set (drivers name and scale their gain controls differently).
  double analogue_gain = 0.0;
};

struct CameraFrame {
  GrayView image;  ///< valid until the next call of next(), stop() or close()
  std::int64_t timestamp_ns =
      0;  ///< CLOCK_MONOTONIC, start of exposure/readout as the driver stamps it
  std::int64_t dequeued_ns = 0;      ///< CLOCK_MONOTONIC when the backend had the gray image ready
  std::uint32_t sequence = 0;        ///< driver sequence number (restarts after a reopen)
  std::uint32_t dropped_before = 0;  ///< frames lost between the previous frame and this one
  PixelFormat source_format = PixelFormat::kAuto;
  /// Exposure time the sensor actually used for this frame, microseconds; 0 = not reported
  /// (libcamera: request metadata ExposureTime; V4L2: the exposure control read at start, when
  /// the driver has one).
  std::int32_t exposure_us = 0;
  float analogue_gain = 0.0f;  ///< gain actually used (request metadata AnalogueGain); 0 = not reported
};

struct CameraStats {
  std::uint64_t frames = 0;         ///< frames delivered
  std::uint64_t dropped = 0;        ///< sequence gaps, summed
  std::uint64_t error_buffers = 0;  ///< buffers the driver flagged as corrupt (skipped)
  std::uint64_t disconnects = 0;    ///< times the device disappeared (ENODEV)
  std::uint64_t reopens = 0;        ///< successful reopens after a disconnect
  std::uint64_t timeouts = 0;       ///< next() calls that timed out
};

/// A camera's CameraStats as its capture thread updates them: relaxed atomics, so stats() may
/// be read from another thread (signlocd's status line) while next() runs (ThreadSanitizer).
struct CameraCounters {
  std::atomic<std::uint64_t> frames{0}, dropped{0}, error_buffers{0}, disconnects{0}, reopens{0},
      timeouts{0};
  CameraStats snapshot() const noexcept {
    constexpr auto r = std::memory_order_relaxed;
    CameraStats s;
    s.frames = frames.load(r);
    s.dropped = dropped.load(r);
    s.error_buffers = error_buffers.load(r);
    s.disconnects = disconnects.load(r);
    s.reopens = reopens.load(r);
    s.timeouts = timeouts.load(r);
    return s;
  }
};

class Camera {
 public:
  virtual ~Camera() = default;
  /// Opens and configures the device (format, size, rate, buffers). Not streaming yet.
  virtual DeviceStatus open(const CameraConfig& config) = 0;
  virtual DeviceStatus start() = 0;
  /// Waits up to timeout_ms for the next frame. -ETIMEDOUT when none came; -ENODEV once when the
  /// device disappears; while it is gone, -ENODEV each call (with reopen attempts every
  /// reopen_interval_ms); when it is back, -EAGAIN once ("reopened") and streaming resumes with
  /// the same configuration.
  virtual DeviceStatus next(int timeout_ms, CameraFrame& frame) = 0;
  /// Stops streaming and returns all buffers (safe to call when not streaming).
  virtual void stop() = 0;
  /// Releases the device and every buffer (safe to call twice).
  virtual void close() = 0;
  virtual CameraStats stats() const = 0;
  /// Negotiated configuration, e.g. "/dev/video0 vivid: YUYV 640x480 bpl 1280, 1/25 s, 4 buffers".
  virtual std::string describe() const = 0;
};

/// Counts frames lost from driver sequence numbers (32-bit, wrapping).
class SequenceTracker {
 public:
  /// Returns the number of frames missing before `sequence` (0 for the first frame after reset).
  std::uint32_t onFrame(std::uint32_t sequence) noexcept {
    std::uint32_t gap = 0;
    if (have_last_) gap = sequence - last_ - 1u;  // unsigned wrap is the intended arithmetic
    // A sequence that goes backwards (driver restart) is not a gap of ~4e9 frames.
    if (gap > 0x7fffffffu) gap = 0;
    last_ = sequence;
    have_last_ = true;
    dropped_.fetch_add(gap, std::memory_order_relaxed);
    return gap;
  }
  void reset() noexcept { have_last_ = false; }
  /// Any thread may read it (relaxed atomic); onFrame() is called by the capture thread only.
  std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

 private:
  std::uint32_t last_ = 0;
  bool have_last_ = false;
  std::atomic<std::uint64_t> dropped_{0};
};

/// V4L2 capture device (MMAP streaming).
std::unique_ptr<Camera> makeV4l2Camera();
/// A camera that opens and starts successfully but never delivers a frame (next() waits the
/// timeout and returns -ETIMEDOUT): for boards without a camera, like ArduPilot's empty HAL.
std::unique_ptr<Camera> makeNullCamera();

}  // namespace signloc::platform
