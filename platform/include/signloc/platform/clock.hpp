// Clocks of the Linux platform layer.
#pragma once

#include <cstdint>

namespace signloc::platform {

/// CLOCK_MONOTONIC in nanoseconds: the time base of every sample and of the profiling counters
/// (the same clock V4L2 and gpiod stamp their buffers and events with). Matches
/// signloc::MonotonicClockFn.
std::int64_t monotonicNowNs() noexcept;

/// CLOCK_REALTIME in nanoseconds since the Unix epoch (for log headers only, never for dt).
std::int64_t realtimeNowNs() noexcept;

}  // namespace signloc::platform
