#include "config_reload.hpp"

#include <signal.h>

#include <atomic>
#include <cstdio>

namespace signloc::firmware {
namespace {

std::atomic<bool> g_reload_requested{false};
void onSighup(int) { g_reload_requested.store(true); }

}  // namespace

void ConfigReload::installHandler() {
  struct sigaction sa {};
  sa.sa_handler = onSighup;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGHUP, &sa, nullptr);
}

bool ConfigReload::requested() noexcept { return g_reload_requested.exchange(false); }

std::string ConfigReload::apply(const std::string& path, platform::OnboardConfig& running) {
  platform::OnboardConfig fresh;
  if (const platform::DeviceStatus s = platform::loadOnboardConfig(path, fresh); !s) {
    ++errors_;
    return "reload refused, the running configuration stays: " + s.message;
  }
  running.status_period_s = fresh.status_period_s;
  running.localization.max_frame_age_ms = fresh.localization.max_frame_age_ms;
  running.recording.frame_decimation = fresh.recording.frame_decimation;
  ++reloads_;
  char line[256];
  std::snprintf(line, sizeof line,
                "%s reloaded: status_period_s %g, localization.max_frame_age_ms %g, "
                "recording.frame_decimation %d (other keys take effect at the next start)",
                path.c_str(), fresh.status_period_s, fresh.localization.max_frame_age_ms,
                fresh.recording.frame_decimation);
  return line;
}

void ConfigReload::formatStatus(char* out, std::size_t size) const {
  std::snprintf(out, size, " | reloads=%llu reload_errors=%llu",
                static_cast<unsigned long long>(reloads_),
                static_cast<unsigned long long>(errors_));
}

std::string ConfigReload::status() const {
  char line[96];
  formatStatus(line, sizeof line);
  return line;
}

}  // namespace signloc::firmware
