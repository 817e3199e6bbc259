#include <cerrno>
#include <chrono>
#include <thread>

#include "signloc/platform/camera.hpp"

namespace signloc::platform {
namespace {

class NullCamera final : public Camera {
 public:
  DeviceStatus open(const CameraConfig&) override { return DeviceStatus::success(); }
  DeviceStatus start() override { return DeviceStatus::success(); }
  DeviceStatus next(int timeout_ms, CameraFrame&) override {
    if (timeout_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
    ++stats_.timeouts;
    return DeviceStatus::error(ETIMEDOUT, "null camera: this board has no camera");
  }
  void stop() override {}
  void close() override {}
  CameraStats stats() const override { return stats_.snapshot(); }
  std::string describe() const override { return "null camera (no device)"; }

 private:
  CameraCounters stats_;
};

}  // namespace

std::unique_ptr<Camera> makeNullCamera() {
  return std::make_unique<NullCamera>();
}

}  // namespace signloc::platform
