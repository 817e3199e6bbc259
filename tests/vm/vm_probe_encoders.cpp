// Guest side, aarch64 + PL061: three encoders through the gpiod backend, each in its own sensor
// thread, merged in timestamp order:
//   left  quadrature lines 0 (A), 1 (B)
//   right quadrature lines 4 (A), 5 (B)
//   pulse pulse+direction lines 6 (pulse), 7 (direction)
// (line 3 belongs to QEMU's gpio-keys power button.) The host drives the lines through qtest
// and raises line 2 when its sequence is done; the probe then prints the counts as
//   ENCODER <name> ticks=<n> edges=<n> glitches=<n> reversals=<n>
// for the host to compare with the sequence it sent (tests/vm/pl061_drive.py). While running it
// prints "EDGES <n>" whenever the number of kernel line events read changes: the host waits for
// that acknowledgement before the next edge, so a starved vCPU (TCG on a loaded machine) cannot
// make the emulated interrupt path merge two edges of one line.
#include <gpiod.h>

#include <cstdio>
#include <memory>
#include <vector>

#include "signloc/platform/clock.hpp"
#include "signloc/platform/encoder.hpp"
#include "signloc/platform/sensor_threads.hpp"
#include "vm_probe.hpp"

namespace signloc::vmprobe {

using namespace signloc::platform;

int runEncoders(int argc, char** argv) {
  Checker check;
  const std::string chip = argc > 0 ? argv[0] : "gpiochip0";
  struct Spec {
    const char* name;
    EncoderMode mode;
    unsigned a, b;
  };
  const Spec specs[] = {{"left", EncoderMode::kQuadrature, 0, 1},
                        {"right", EncoderMode::kQuadrature, 4, 5},
                        {"pulse", EncoderMode::kPulseDirection, 6, 7}};
  std::vector<std::unique_ptr<Encoder>> encoders;
  std::vector<std::unique_ptr<EncoderThread>> threads;
  TimeOrderedMerger merger(50000000);
  std::uint8_t source = 0;
  for (const Spec& sp : specs) {
    auto enc = makeGpiodEncoder();
    EncoderConfig c;
    c.name = sp.name;
    c.chip = chip;
    c.mode = sp.mode;
    c.line_a = sp.a;
    c.line_b = sp.b;
    c.consumer = "signloc-vm";
    const DeviceStatus s = enc->open(c);
    check.expect(s.ok(), std::string("open ") + (s.ok() ? enc->describe() : s.message));
    if (!s) return check.finish("GPIO");
    threads.push_back(std::make_unique<EncoderThread>(sp.name, source++, *enc));
    check.expect(merger.addSource(&threads.back()->queue()), "merger source");
    encoders.push_back(std::move(enc));
  }
  gpiod_chip* c = gpiod_chip_open_lookup(chip.c_str());
  gpiod_line* done = c != nullptr ? gpiod_chip_get_line(c, 2) : nullptr;
  if (done == nullptr || gpiod_line_request_rising_edge_events(done, "signloc-vm-done") != 0) {
    check.expect(false, "request the end-of-sequence line 2");
    return check.finish("GPIO");
  }
  for (auto& t : threads) t->start(ThreadPolicy{});
  // Lines are requested and threads waiting: now the host may drive edges.
  std::printf("GPIO_READY\n");
  std::fflush(stdout);

  std::uint64_t merged = 0;
  std::int64_t last_t = 0;
  bool ordered = true, finished = false;
  const std::int64_t deadline = monotonicNowNs() + 120000000000LL;
  std::int64_t finish_at = 0;
  std::uint64_t acked = 0;
  while (monotonicNowNs() < deadline) {
    std::uint64_t events = 0;
    for (auto& t : threads) events += t->reading().events_read;
    if (events != acked) {
      acked = events;
      std::printf("EDGES %llu\n", static_cast<unsigned long long>(events));
      std::fflush(stdout);
    }
    SensorSample s;
    while (merger.next(s, monotonicNowNs())) {
      if (s.t_ns < last_t) ordered = false;
      last_t = s.t_ns;
      ++merged;
    }
    if (!finished) {
      timespec to{0, 1000000};
      if (gpiod_line_event_wait(done, &to) == 1) {
        gpiod_line_event ev;
        (void)gpiod_line_event_read(done, &ev);
        finished = true;
        finish_at = monotonicNowNs() + 300000000;  // let the last edges drain
      }
    } else if (monotonicNowNs() > finish_at) {
      break;
    } else {
      timespec ts{0, 1000000};
      nanosleep(&ts, nullptr);
    }
  }
  for (auto& t : threads) {
    t->requestStop();
    t->join();
  }
  SensorSample s;
  while (merger.next(s, INT64_MAX)) {
    if (s.t_ns < last_t) ordered = false;
    last_t = s.t_ns;
    ++merged;
  }
  check.expect(finished, "host signalled the end of its sequence");
  check.expect(ordered && merger.outOfOrder() == 0, "merged encoder samples in timestamp order");
  std::printf("  merged samples: %llu\n", static_cast<unsigned long long>(merged));
  for (std::size_t i = 0; i < threads.size(); ++i) {
    const EncoderReading r = encoders[i]->reading();
    check.expect(threads[i]->stats().errors.load() == 0,
                 threads[i]->name() + " thread without errors " + threads[i]->lastMessage());
    std::printf("ENCODER %s ticks=%lld edges=%llu glitches=%u reversals=%u\n", specs[i].name,
                static_cast<long long>(r.counts.ticks),
                static_cast<unsigned long long>(r.counts.edges), r.counts.glitches,
                r.counts.reversals);
    encoders[i]->close();
  }
  gpiod_line_release(done);
  gpiod_chip_close(c);
  return check.finish("GPIO");
}

}  // namespace signloc::vmprobe
