#include <algorithm>
#include <chrono>
#include <thread>

#include "signloc/platform/encoder.hpp"

namespace signloc::platform {

int decodeEdgeBatch(EdgeEvent* events, int count, EncoderMode mode, bool& direction_level,
                    odometry::QuadratureDecoder& quadrature,
                    odometry::PulseDirectionDecoder& pulse) noexcept {
  std::stable_sort(events, events + count,
                   [](const EdgeEvent& a, const EdgeEvent& b) { return a.t_ns < b.t_ns; });
  int fed = 0;
  for (int i = 0; i < count; ++i) {
    const EdgeEvent& e = events[i];
    if (mode == EncoderMode::kQuadrature) {
      (void)quadrature.onEdge(
          e.line_index == 0 ? odometry::QuadratureChannel::kA : odometry::QuadratureChannel::kB,
          e.level, e.t_ns);
      ++fed;
    } else if (e.line_index == 0) {
      (void)pulse.onEdge(e.level, direction_level, e.t_ns);
      ++fed;
    } else {
      direction_level = e.level;
    }
  }
  return fed;
}

namespace {
class NullEncoder final : public Encoder {
 public:
  DeviceStatus open(const EncoderConfig& config) override {
    name_ = config.name;
    return DeviceStatus::success();
  }
  DeviceStatus poll(int timeout_ms, int& edges) override {
    edges = 0;
    if (timeout_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
    return DeviceStatus::success();
  }
  EncoderReading reading() const override { return EncoderReading{}; }
  void close() override {}
  std::string describe() const override { return name_ + ": null encoder (no device)"; }

 private:
  std::string name_;
};
}  // namespace

std::unique_ptr<Encoder> makeNullEncoder() {
  return std::make_unique<NullEncoder>();
}

}  // namespace signloc::platform
