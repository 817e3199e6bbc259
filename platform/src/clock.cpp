#include "signloc/platform/clock.hpp"

#include <time.h>

namespace signloc::platform {

namespace {
std::int64_t readClock(clockid_t id) noexcept {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
}  // namespace

std::int64_t monotonicNowNs() noexcept {
  return readClock(CLOCK_MONOTONIC);
}
std::int64_t realtimeNowNs() noexcept {
  return readClock(CLOCK_REALTIME);
}

}  // namespace signloc::platform
