#include <chrono>
#include <thread>

#include "signloc/platform/encoder.hpp"

namespace signloc::platform {

int decodeEdgeBatch(EdgeEvent* events, int count, EncoderMode mode, bool& direction_level,
                    odometry::QuadratureDecoder& quadrature,
                    odometry::PulseDirectionDecoder& pulse) noexcept {
  // Stable insertion sort by time: each line's events arrive in order, so a batch is two sorted
  // runs and this is close to linear; unlike std::stable_sort it needs no temporary buffer
  // (no heap allocation on the encoder thread) and no recursion (a bounded stack).
  for (int i = 1; i < count; ++i) {
    const EdgeEvent e = events[i];
    int j = i;
    for (; j > 0 && events[j - 1].t_ns > e.t_ns; --j) events[j] = events[j - 1];
    events[j] = e;
  }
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
