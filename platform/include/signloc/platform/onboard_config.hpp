// The onboard configuration of signlocd (`signlocd --config onboard.yaml`): which camera and
// encoders to open, their threads' scheduling, status output and recording. Parsed strictly:
// unknown keys, wrong types and out-of-range values are errors naming the file, the key and
// the line (library target signloc::platform_config, yaml-cpp).
#pragma once

#include <string>
#include <vector>

#include "signloc/platform/camera.hpp"
#include "signloc/platform/device_status.hpp"
#include "signloc/platform/encoder.hpp"
#include "signloc/platform/recorder.hpp"
#include "signloc/platform/sensor_threads.hpp"

namespace signloc::platform {

enum class CameraBackend { kV4l2, kLibcamera, kNone };
enum class EncoderBackend { kGpiod, kNone };

struct OnboardCamera {
  CameraBackend backend = CameraBackend::kV4l2;
  CameraConfig camera{};
  int frame_pool = 4;  ///< gray frame slots between the capture thread and the consumer
  ThreadPolicy thread{};
};

struct OnboardEncoder {
  EncoderBackend backend = EncoderBackend::kGpiod;
  EncoderConfig encoder{};
  double ticks_per_metre = 0.0;  ///< 0 = unknown (distance not reported)
  ThreadPolicy thread{};
};

struct OnboardConfig {
  OnboardCamera camera{};
  std::vector<OnboardEncoder> encoders;
  double status_period_s = 1.0;
  double merge_hold_ms =
      20.0;  ///< TimeOrderedMerger hold: how long a sample waits for silent sources
  RecorderConfig recording{};
};

/// Parses YAML text; `name` (the file path) prefixes every message. `out` is unchanged on error.
DeviceStatus parseOnboardConfig(const std::string& text, const std::string& name,
                                OnboardConfig& out);
/// Reads and parses a file (-ENOENT etc. when it cannot be read).
DeviceStatus loadOnboardConfig(const std::string& path, OnboardConfig& out);

}  // namespace signloc::platform
