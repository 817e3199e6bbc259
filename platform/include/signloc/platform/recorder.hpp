// Recording hook of signlocd: every merged sample (in timestamp order, on the consumer thread)
// is offered to a Recorder. makeRecorder() returns the MCAP recorder (crash-safe chunks, the
// format of docs/recording.md) when recording is enabled, else a recorder that drops everything.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "signloc/image.hpp"
#include "signloc/platform/device_status.hpp"
#include "signloc/platform/sensor_threads.hpp"

namespace signloc::platform {

struct RecorderConfig {
  bool enabled = false;
  std::string path = "signloc-recording.mcap";
  int frame_decimation = 1;  ///< record every Nth frame (encoder samples: all); 0 = no frames
};

class Recorder {
 public:
  virtual ~Recorder() = default;
  virtual DeviceStatus open(const RecorderConfig& config) = 0;
  /// One merged sample. For frames, `image` is the gray frame (valid during the call only) or
  /// nullptr when this frame is decimated away. Must not block for long: it runs on the
  /// localization loop (buffer internally; write chunks from a thread of its own if needed).
  virtual DeviceStatus write(const SensorSample& sample, const GrayView* image) = 0;
  /// Makes everything written so far durable (called at shutdown and periodically).
  virtual DeviceStatus flush() = 0;
  virtual void close() = 0;
  virtual std::string describe() const = 0;
  /// Messages already durable in the file (a crash or a full disk cannot take them away).
  virtual std::uint64_t durableMessages() const { return 0; }
};

/// A recorder that drops everything (recording disabled, or no recorder in this build).
std::unique_ptr<Recorder> makeNullRecorder();
/// The recorder for `config`: MCAP when enabled, null otherwise.
std::unique_ptr<Recorder> makeRecorder(const RecorderConfig& config);

}  // namespace signloc::platform
