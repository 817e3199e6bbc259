// libgpiod 1.6 (v1 API) encoder backend. Both lines of a quadrature pair are requested in one
// bulk request with both-edge events; each wait returns the lines with pending events, their
// events are read, merged by kernel timestamp and decoded. Kernel >= 5.7 stamps v1 line events
// with CLOCK_MONOTONIC, the time base of every other sample.
#include <gpiod.h>

#include <cerrno>
#include <ctime>

#include "signloc/platform/clock.hpp"
#include "signloc/platform/encoder.hpp"

namespace signloc::platform {
namespace {

constexpr int kMaxEventsPerRead = 16;

class GpiodEncoder final : public Encoder {
 public:
  ~GpiodEncoder() override { close(); }

  DeviceStatus open(const EncoderConfig& config) override {
    close();
    config_ = config;
    const std::string where = config.name + " (" + config.chip + " lines " +
                              std::to_string(config.line_a) + "," + std::to_string(config.line_b) +
                              ")";
    if (config.line_a == config.line_b)
      return DeviceStatus::error(EINVAL, where + ": line_a and line_b must differ");
    chip_ = gpiod_chip_open_lookup(config.chip.c_str());
    if (chip_ == nullptr) return DeviceStatus::fromErrno(errno, where + ": open GPIO chip");
    const unsigned n = gpiod_chip_num_lines(chip_);
    if (config.line_a >= n || config.line_b >= n) {
      close();
      return DeviceStatus::error(EINVAL, where + ": chip has only " + std::to_string(n) + " lines");
    }
    line_a_ = gpiod_chip_get_line(chip_, config.line_a);
    line_b_ = gpiod_chip_get_line(chip_, config.line_b);
    if (line_a_ == nullptr || line_b_ == nullptr) {
      const int err = errno;
      close();
      return DeviceStatus::fromErrno(err, where + ": get line");
    }
    // Both modes request both lines with both-edge events: in pulse+direction mode the
    // direction edges keep its level exact at every pulse edge (timestamp order).
    gpiod_line_bulk bulk;
    gpiod_line_bulk_init(&bulk);
    gpiod_line_bulk_add(&bulk, line_a_);
    gpiod_line_bulk_add(&bulk, line_b_);
    const int r = gpiod_line_request_bulk_both_edges_events(&bulk, config.consumer.c_str());
    if (r != 0) {
      const int err = errno;
      line_a_ = line_b_ = nullptr;
      close();
      return DeviceStatus::fromErrno(err, where + ": request lines (in use by another consumer?)");
    }
    requested_ = true;
    const int a = gpiod_line_get_value(line_a_);
    const int b = gpiod_line_get_value(line_b_);
    if (a < 0 || b < 0) {
      const int err = errno;
      close();
      return DeviceStatus::fromErrno(err, where + ": read initial levels");
    }
    const std::int64_t now = monotonicNowNs();
    quadrature_.reset(a != 0, b != 0, now);
    pulse_ = odometry::PulseDirectionDecoder(config.invert);
    pulse_.reset(a != 0, now);
    invert_sign_ = config.mode == EncoderMode::kQuadrature && config.invert;
    direction_level_ = b != 0;
    description_ = where + ": " +
                   (config.mode == EncoderMode::kQuadrature ? "quadrature 4x" : "pulse+direction") +
                   ", chip label " + gpiod_chip_label(chip_) + ", initial A=" + std::to_string(a) +
                   " B=" + std::to_string(b);
    where_ = where;
    return DeviceStatus::success();
  }

  DeviceStatus poll(int timeout_ms, int& edges_decoded) override {
    edges_decoded = 0;
    if (!requested_) return DeviceStatus::error(EBADF, config_.name + ": poll() before open()");
    timespec to{timeout_ms / 1000, static_cast<long>(timeout_ms % 1000) * 1000000L};
    gpiod_line_bulk watch;
    gpiod_line_bulk_init(&watch);
    gpiod_line_bulk_add(&watch, line_a_);
    gpiod_line_bulk_add(&watch, line_b_);
    gpiod_line_bulk ready;
    gpiod_line_bulk_init(&ready);
    const int r = gpiod_line_event_wait_bulk(&watch, &to, &ready);
    if (r < 0) {
      if (errno == EINTR) return DeviceStatus::success();
      return DeviceStatus::fromErrno(errno, where_ + ": wait for edges");
    }
    if (r == 0) return DeviceStatus::success();

    EdgeEvent batch[2 * kMaxEventsPerRead];
    int count = 0;
    for (unsigned i = 0; i < gpiod_line_bulk_num_lines(&ready); ++i) {
      gpiod_line* line = gpiod_line_bulk_get_line(&ready, i);
      gpiod_line_event ev[kMaxEventsPerRead];
      const int n = gpiod_line_event_read_multiple(line, ev, kMaxEventsPerRead);
      if (n < 0) return DeviceStatus::fromErrno(errno, where_ + ": read edge events");
      const std::uint8_t index = line == line_a_ ? 0 : 1;
      for (int k = 0; k < n; ++k) {
        batch[count].t_ns =
            static_cast<std::int64_t>(ev[k].ts.tv_sec) * 1000000000LL + ev[k].ts.tv_nsec;
        batch[count].line_index = index;
        batch[count].level = ev[k].event_type == GPIOD_LINE_EVENT_RISING_EDGE;
        ++count;
      }
    }
    edges_decoded =
        decodeEdgeBatch(batch, count, config_.mode, direction_level_, quadrature_, pulse_);
    events_read_ += static_cast<std::uint64_t>(count);
    read_ns_ = monotonicNowNs();
    return DeviceStatus::success();
  }

  EncoderReading reading() const override {
    EncoderReading r;
    r.counts = config_.mode == EncoderMode::kQuadrature ? quadrature_.counts() : pulse_.counts();
    if (invert_sign_) {
      r.counts.ticks = -r.counts.ticks;
      r.counts.direction = static_cast<std::int8_t>(-r.counts.direction);
    }
    r.read_ns = read_ns_;
    r.events_read = events_read_;
    return r;
  }

  void close() override {
    if (requested_) {
      gpiod_line_release(line_a_);
      gpiod_line_release(line_b_);
    }
    requested_ = false;
    line_a_ = line_b_ = nullptr;
    if (chip_ != nullptr) gpiod_chip_close(chip_);
    chip_ = nullptr;
  }

  std::string describe() const override { return description_; }

 private:
  EncoderConfig config_{};
  gpiod_chip* chip_ = nullptr;
  gpiod_line* line_a_ = nullptr;
  gpiod_line* line_b_ = nullptr;
  bool requested_ = false;
  bool invert_sign_ = false;
  bool direction_level_ = false;
  odometry::QuadratureDecoder quadrature_{};
  odometry::PulseDirectionDecoder pulse_{};
  std::int64_t read_ns_ = 0;
  std::uint64_t events_read_ = 0;
  std::string description_;
  std::string where_;
};

}  // namespace

std::unique_ptr<Encoder> makeGpiodEncoder() {
  return std::make_unique<GpiodEncoder>();
}

}  // namespace signloc::platform
