// Checks of every merged sample before signlocd's localizer and recorder see it: per-source
// stamps that go backwards, repeat or lie in the future (a jumped clock), non-finite values,
// wrapping tick counters, and sensors that fall silent (a stalled camera, a stopped encoder).
// Each is counted by name for the status line (`| faults ...`); a sample with a bad stamp or a
// non-finite velocity is dropped (encoder counts are absolute, so the next reading carries its
// ticks), a non-finite analogue gain becomes 0 (= not reported). Consumer thread only; fixed
// memory (no allocation per sample).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "signloc/platform/sensor_threads.hpp"

namespace signloc::firmware {

struct SampleFaultCounters {
  std::uint64_t stamps_backwards = 0;  ///< a source's stamp earlier than its previous one
  std::uint64_t stamps_duplicate = 0;  ///< equal to its previous one
  std::uint64_t stamps_future = 0;     ///< later than now + kFutureToleranceNs
  std::uint64_t nonfinite = 0;         ///< NaN / inf velocity or gain
  std::uint64_t tick_wraps = 0;        ///< a tick counter passed its register's end
  std::uint64_t camera_stalls = 0;     ///< a camera silent for longer than its stall limit
  std::uint64_t encoder_stalls = 0;    ///< an encoder silent while another one reports motion
};

class SampleChecks {
 public:
  /// A sample stamped this much after the loop's clock is a jumped clock, not a late sample.
  static constexpr std::int64_t kFutureToleranceNs = 50'000'000;
  /// A sensor is stalled after max(kMinStallNs, kStallPeriods x its mean sample interval) of
  /// silence (mean over its last samples; only once it delivered kMinSamples).
  static constexpr std::int64_t kMinStallNs = 1'000'000'000;
  static constexpr int kStallPeriods = 5;
  static constexpr std::uint64_t kMinSamples = 3;

  /// `tick_counter_bits`: the width of the encoders' registers (robot.yaml), 2..64.
  explicit SampleChecks(int tick_counter_bits) : tick_bits_(tick_counter_bits) {}
  /// false: the sample must reach neither the localizer nor the recorder (it is counted).
  /// May clear a non-finite field of `s`. `now_ns`: CLOCK_MONOTONIC, the stamps' clock.
  bool accept(platform::SensorSample& s, std::int64_t now_ns) noexcept;
  /// Stall detection; call every loop iteration.
  void poll(std::int64_t now_ns) noexcept;
  const SampleFaultCounters& counters() const noexcept { return counters_; }
  /// " | faults stamps_backwards=N ... encoder_stalls=N" for the status line.
  std::string status() const;
  /// The same into `out` (no allocation: the periodic status line).
  void formatStatus(char* out, std::size_t size) const;

 private:
  struct Source {
    platform::SampleKind kind = platform::SampleKind::kFrame;
    std::uint64_t samples = 0;
    std::int64_t last_t_ns = 0;
    std::int64_t mean_interval_ns = 0;
    std::int64_t last_ticks = 0;
    bool stalled = false;
  };
  std::int64_t stallLimitNs(const Source& src) const noexcept;
  bool silent(const Source& src, std::int64_t now_ns) const noexcept;

  int tick_bits_;
  Source sources_[platform::TimeOrderedMerger::kMaxSources];
  SampleFaultCounters counters_;
};

}  // namespace signloc::firmware
