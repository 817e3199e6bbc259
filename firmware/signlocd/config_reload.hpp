// SIGHUP reloads signlocd's configuration file without a restart. The file is parsed again with
// the same strict parser; an invalid file is refused (the message names file, key and line) and
// the running configuration stays. A valid one applies the keys that need no device or thread
// to be reopened: status_period_s, localization.max_frame_age_ms, recording.frame_decimation;
// the other keys take effect at the next start (the reload says so).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "signloc/platform/onboard_config.hpp"

namespace signloc::firmware {

class ConfigReload {
 public:
  /// Installs the SIGHUP handler (async-signal-safe: it only sets a flag).
  static void installHandler();
  /// true once per received SIGHUP (coalesced).
  static bool requested() noexcept;
  /// Re-reads `path` into `running` (the reloadable keys). Returns the line to log.
  std::string apply(const std::string& path, platform::OnboardConfig& running);
  /// " | reloads=N reload_errors=M".
  std::string status() const;
  /// The same into `out` (no allocation: the periodic status line).
  void formatStatus(char* out, std::size_t size) const;

 private:
  std::uint64_t reloads_ = 0, errors_ = 0;
};

}  // namespace signloc::firmware
