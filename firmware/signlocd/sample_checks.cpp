#include "sample_checks.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "signloc/filter/odometry.hpp"

namespace signloc::firmware {

using platform::SampleKind;

bool SampleChecks::accept(platform::SensorSample& s, std::int64_t now_ns) noexcept {
  if (s.source >= platform::TimeOrderedMerger::kMaxSources) return true;
  Source& src = sources_[s.source];
  src.kind = s.kind;
  if (src.samples > 0 && s.t_ns == src.last_t_ns) {
    ++counters_.stamps_duplicate;
    return false;
  }
  if (src.samples > 0 && s.t_ns < src.last_t_ns) {
    ++counters_.stamps_backwards;
    return false;
  }
  if (s.t_ns > now_ns + kFutureToleranceNs) {
    ++counters_.stamps_future;
    return false;
  }
  if (s.kind == SampleKind::kVisualOdometry &&
      (!std::isfinite(s.v_mps) || !std::isfinite(s.omega_radps))) {
    ++counters_.nonfinite;
    return false;
  }
  if (s.kind == SampleKind::kFrame && !std::isfinite(s.analogue_gain)) {
    ++counters_.nonfinite;
    s.analogue_gain = 0.0f;  // "not reported"
  }
  if (s.kind == SampleKind::kEncoder && src.samples > 0) {
    // A wrap: the plain difference overflows or differs from the register's short way round.
    std::int64_t plain = 0;
    const bool overflow = __builtin_sub_overflow(s.ticks, src.last_ticks, &plain);
    if (overflow || plain != wrappedTickDelta(s.ticks, src.last_ticks, tick_bits_))
      ++counters_.tick_wraps;
  }
  if (src.samples > 0) {
    const std::int64_t dt = s.t_ns - src.last_t_ns;
    // Mean interval over about the last 8 samples (integer exponential average).
    src.mean_interval_ns = src.samples == 1 ? dt : src.mean_interval_ns + (dt - src.mean_interval_ns) / 8;
  }
  ++src.samples;
  src.last_t_ns = s.t_ns;
  src.last_ticks = s.ticks;
  src.stalled = false;
  return true;
}

std::int64_t SampleChecks::stallLimitNs(const Source& src) const noexcept {
  return std::max(kMinStallNs, kStallPeriods * src.mean_interval_ns);
}

bool SampleChecks::silent(const Source& src, std::int64_t now_ns) const noexcept {
  return src.samples >= kMinSamples && now_ns - src.last_t_ns > stallLimitNs(src);
}

void SampleChecks::poll(std::int64_t now_ns) noexcept {
  for (Source& src : sources_) {
    if (src.stalled || !silent(src, now_ns)) continue;
    if (src.kind == SampleKind::kFrame) {
      src.stalled = true;  // a camera streams continuously: silence is a stall
      ++counters_.camera_stalls;
    } else if (src.kind == SampleKind::kEncoder) {
      // A live encoder publishes on edges only: both silent is a robot standing still.
      for (const Source& other : sources_) {
        if (&other == &src || other.kind != SampleKind::kEncoder || other.samples < kMinSamples)
          continue;
        if (!silent(other, now_ns)) {
          src.stalled = true;
          ++counters_.encoder_stalls;
          break;
        }
      }
    }
  }
}

std::string SampleChecks::status() const {
  char line[256];
  formatStatus(line, sizeof line);
  return line;
}

void SampleChecks::formatStatus(char* out, std::size_t size) const {
  const SampleFaultCounters& c = counters_;
  std::snprintf(out, size,
                " | faults stamps_backwards=%llu stamps_duplicate=%llu stamps_future=%llu "
                "nonfinite=%llu tick_wraps=%llu camera_stalls=%llu encoder_stalls=%llu",
                static_cast<unsigned long long>(c.stamps_backwards),
                static_cast<unsigned long long>(c.stamps_duplicate),
                static_cast<unsigned long long>(c.stamps_future),
                static_cast<unsigned long long>(c.nonfinite),
                static_cast<unsigned long long>(c.tick_wraps),
                static_cast<unsigned long long>(c.camera_stalls),
                static_cast<unsigned long long>(c.encoder_stalls));
}

}  // namespace signloc::firmware
