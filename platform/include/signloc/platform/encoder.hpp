// Wheel encoders on GPIO lines: edge events with kernel timestamps (CLOCK_MONOTONIC) decoded by
// the heap-free state machines of core (signloc/odometry/quadrature.hpp).
//
// Backends: libgpiod 1.6 (v1 API) character-device lines, and a null encoder for boards without
// encoders. One thread owns an Encoder and calls every method.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "signloc/odometry/quadrature.hpp"
#include "signloc/platform/device_status.hpp"

namespace signloc::platform {

enum class EncoderMode : std::uint8_t {
  kQuadrature,      ///< line_a, line_b in quadrature: 4 ticks per cycle
  kPulseDirection,  ///< line_a pulses (2 ticks per period: both edges), line_b = direction level
};

struct EncoderConfig {
  std::string name = "wheel";      ///< for messages and status ("left", "right")
  std::string chip = "gpiochip0";  ///< name, /dev path, label or number (gpiod_chip_open_lookup)
  EncoderMode mode = EncoderMode::kQuadrature;
  unsigned line_a = 0;
  unsigned line_b = 1;
  bool invert = false;  ///< swap forward/backward
  std::string consumer = "signloc";
};

/// A decoder snapshot: counts plus the time of the newest edge.
struct EncoderReading {
  odometry::EncoderCounts counts{};
  std::int64_t read_ns = 0;       ///< CLOCK_MONOTONIC when this process read the newest edge
  std::uint64_t events_read = 0;  ///< raw kernel line events read (both lines, incl. direction)
};

class Encoder {
 public:
  virtual ~Encoder() = default;
  /// Requests the lines (both-edge events) and reads their initial levels.
  virtual DeviceStatus open(const EncoderConfig& config) = 0;
  /// Waits up to timeout_ms for edges and decodes every pending one, in kernel-timestamp order.
  /// Returns the number of edges decoded (0 on timeout) or a negative errno status.
  virtual DeviceStatus poll(int timeout_ms, int& edges_decoded) = 0;
  virtual EncoderReading reading() const = 0;
  virtual void close() = 0;
  virtual std::string describe() const = 0;
};

/// libgpiod 1.6 backend.
std::unique_ptr<Encoder> makeGpiodEncoder();
/// No encoder on this board: open() succeeds, poll() waits and reports no edges.
std::unique_ptr<Encoder> makeNullEncoder();

/// One kernel edge event, as the decoder consumes it (exposed for tests with fakes).
struct EdgeEvent {
  std::int64_t t_ns = 0;
  std::uint8_t line_index = 0;  ///< 0 = line_a, 1 = line_b
  bool level = false;           ///< level after the edge (rising = true)
};

/// Sorts a batch by kernel timestamp (stable) and feeds it to the decoder selected by `mode`.
/// For kPulseDirection, `direction_level` is the direction line's level before the batch; its
/// edges in the batch update it in timestamp order. Returns the number of pulse/quadrature
/// events fed. Pure function of its inputs: unit-tested without a GPIO chip.
int decodeEdgeBatch(EdgeEvent* events, int count, EncoderMode mode, bool& direction_level,
                    odometry::QuadratureDecoder& quadrature,
                    odometry::PulseDirectionDecoder& pulse) noexcept;

}  // namespace signloc::platform
