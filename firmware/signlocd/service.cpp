#include "service.hpp"

#include <sys/mman.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#if SIGNLOC_HAVE_LIBSYSTEMD
#include <systemd/sd-daemon.h>
#endif

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define SIGNLOC_SANITIZER_BUILD 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define SIGNLOC_SANITIZER_BUILD 1
#endif
#endif

namespace signloc::firmware {

namespace {
void notify(const char* state) {
#if SIGNLOC_HAVE_LIBSYSTEMD
  (void)sd_notify(0, state);
#else
  (void)state;
#endif
}
}  // namespace

ServiceNotifier::ServiceNotifier() {
#if SIGNLOC_HAVE_LIBSYSTEMD
  const char* socket = std::getenv("NOTIFY_SOCKET");
  have_manager_ = socket != nullptr && socket[0] != '\0';
  std::uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0 && usec > 0)
    interval_ns_ = static_cast<std::int64_t>(usec) * 1000;
#endif
}

void ServiceNotifier::ready(const std::string& status) {
  if (!have_manager_) return;
  notify(("READY=1\nSTATUS=" + status).c_str());
}

void ServiceNotifier::feed(std::int64_t now_ns, bool threads_alive) {
  if (interval_ns_ <= 0 || now_ns < next_ping_ns_) return;
  if (!threads_alive) {
    ++withheld_;
    next_ping_ns_ = now_ns + interval_ns_ / 2;
    return;
  }
  notify("WATCHDOG=1");
  ++pings_;
  next_ping_ns_ = now_ns + interval_ns_ / 2;
}

void ServiceNotifier::stopping() {
  if (have_manager_) notify("STOPPING=1");
}

std::string ServiceNotifier::describe() const {
#if SIGNLOC_HAVE_LIBSYSTEMD
  if (interval_ns_ <= 0)
    return have_manager_ ? "service: notify socket, no watchdog (WatchdogSec unset)"
                         : "service: not under systemd (no NOTIFY_SOCKET), no watchdog";
  return "service: watchdog every " + std::to_string(interval_ns_ / 1000000) +
         " ms, pinged every " + std::to_string(interval_ns_ / 2000000) +
         " ms while every sensor thread is alive";
#else
  return "service: built without libsystemd: no readiness or watchdog notifications";
#endif
}

std::string lockMemory() {
#if defined(SIGNLOC_SANITIZER_BUILD)
  return "mlockall: skipped in a sanitizer build (its shadow memory cannot be locked)";
#else
  if (::mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return "";
  const int e = errno;
  return std::string("mlockall: ") + std::strerror(e) +
         ": memory is not locked, page faults may delay the loop (needs CAP_IPC_LOCK or "
         "LimitMEMLOCK=infinity in the unit)";
#endif
}

}  // namespace signloc::firmware
