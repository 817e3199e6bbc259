// Localizer::onFrame (the `localize.frame` counter: detector, P3P, filter correction, estimates)
// per camera frame of a recording, fed as signlocd feeds it (wheel ticks, recorded visual
// odometry, frames in time order; no diagnostic observer), timed with the thread's CPU clock
// (CLOCK_THREAD_CPUTIME_ID) or CLOCK_MONOTONIC.
//
//   bench_localize_frames --help  prints the options (kUsage below).
//
// The replay is deterministic (same recording, seed and options), so frame i costs the same work
// in every pass: "per-frame min" takes each frame's least time over the P passes, which removes
// what the host did to one pass (preemption, and on a VM the stolen time the guest's thread
// clock counts) without leaving any frame out. Each pass's own median / p99 / max is printed too.
// The K slowest frames (by the per-frame min) are listed with what the detector did in them;
// --stages 1 prints the last pass's stage counters (PerfRegistry report); --frame-stages I the
// events and time each counter recorded within frame I of the last pass.
#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <sys/resource.h>
#include <time.h>

#include "bench_args.hpp"
#include "localizer.hpp"
#include "signloc/platform/clock.hpp"
#include "signloc/platform/recording.hpp"

using namespace signloc;

namespace {

std::int64_t threadCpuNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

struct FrameInfo {
  std::uint64_t stamp_ns = 0;
  std::size_t used = 0;  ///< detections the filter used (onFrame's result)
  std::uint32_t keypoints = 0, verified = 0, detections = 0;
};

/// This thread's minor + major page faults and involuntary context switches so far.
void threadFaults(long* faults, long* preempted) {
  rusage u{};
  getrusage(RUSAGE_THREAD, &u);
  *faults = u.ru_minflt + u.ru_majflt;
  *preempted = u.ru_nivcsw;
}

void printStats(const char* what, std::vector<double> ms) {
  if (ms.empty()) return;
  std::sort(ms.begin(), ms.end());
  const auto at = [&](double q) {
    return ms[static_cast<std::size_t>(q * static_cast<double>(ms.size() - 1) + 0.5)];
  };
  const double med = at(0.5);
  std::printf("%-24s %5zu frames  median %6.3f ms  p99 %6.3f ms (%.2fx)  max %7.3f ms (%.2fx)\n",
              what, ms.size(), med, at(0.99), at(0.99) / med, ms.back(), ms.back() / med);
}

/// Each counter's event count and total time so far (the total from the all-samples mean).
void snapshotCounters(const PerfRegistry& perf, std::vector<std::uint64_t>& count,
                      std::vector<double>& total_ns) {
  static std::array<std::int64_t, PerfCounter::kWindow> scratch;
  count.resize(perf.size());
  total_ns.resize(perf.size());
  for (std::size_t i = 0; i < perf.size(); ++i) {
    const PerfStats st = perf[i].stats(scratch);
    count[i] = st.count;
    total_ns[i] = st.mean_ns * static_cast<double>(st.count);
  }
}


constexpr char kUsage[] =
    "Usage: bench_localize_frames [--recording build/demo/run]\n"
    "    [--passes P] [--particles N] [--frame-budget-ms B] [--clock cpu|wall] [--slowest K]\n"
    "    [--stages 1] [--frame-stages I] [--blur-refine 0|1]\n";
}  // namespace

int main(int argc, char** argv) {
  const int help_status = bench::checkPairedOptions(argc, argv, "bench_localize_frames", kUsage);
  if (help_status >= 0) return help_status;
  std::string run = "build/demo/run";
  int passes = 3, particles = 1000, slowest = 10, stages = 0;
  double budget_ms = 0.0;
  long frame_stages = -1;
  bool blur_refine = true;
  MonotonicClockFn clock = &threadCpuNs;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--recording"))
      run = argv[i + 1];
    else if (!std::strcmp(argv[i], "--passes"))
      passes = std::max(1, std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--particles"))
      particles = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--frame-budget-ms"))
      budget_ms = std::atof(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--stages"))
      stages = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--frame-stages"))
      frame_stages = std::atol(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--slowest"))
      slowest = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--blur-refine"))
      blur_refine = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--clock"))
      clock = !std::strcmp(argv[i + 1], "wall") ? &platform::monotonicNowNs : &threadCpuNs;
    else {
      std::fprintf(stderr, "bench_localize_frames: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  const std::string src = SIGNLOC_BENCH_SOURCE_DIR;
  const firmware::LocalizerFiles files{run + "/map.yaml", run + "/calib.yaml", run + "/robot.yaml",
                                       src + "/data/signs/parking-e.yaml",
                                       src + "/data/detector/perceptron.txt"};
  firmware::LocalizerOptions options;
  options.particles = particles;
  options.frame_budget_ms = budget_ms;
  options.blur_refine = blur_refine;
  std::printf("%s, %s clock, %d particles, frame budget %.1f ms, %d passes\n", run.c_str(),
              clock == &threadCpuNs ? "thread CPU" : "monotonic", particles, budget_ms, passes);
  std::vector<std::vector<double>> pass_ms(static_cast<std::size_t>(passes));
  std::vector<FrameInfo> info;
  for (int p = 0; p < passes; ++p) {
    // As in signlocd: the stage counters and the frame budget's deadlines read `clock`.
    auto perf = std::make_unique<PerfRegistry>(clock);
    auto loc = std::make_unique<firmware::Localizer>();
    const std::string err = loc->configure(files, options, perf.get());
    if (!err.empty()) {
      std::fprintf(stderr, "bench_localize_frames: %s\n", err.c_str());
      return 1;
    }
    platform::RecordingReader reader;
    if (const auto opened = reader.open(run + "/log.mcap"); !opened.ok()) {
      std::fprintf(stderr, "bench_localize_frames: %s\n", opened.error.c_str());
      return 1;
    }
    std::vector<double>& ms = pass_ms[static_cast<std::size_t>(p)];
    std::vector<long> faults, preempted;
    platform::RecordingEvent ev;
    while (reader.next(&ev)) {
      if (ev.kind == platform::RecordingEvent::Kind::kWheelTicks) {
        (void)loc->onWheelTicks(static_cast<std::int64_t>(ev.ticks.stamp_ns), ev.ticks.left_ticks,
                                ev.ticks.right_ticks);
      } else if (ev.kind == platform::RecordingEvent::Kind::kVisualOdometry) {
        loc->onVisualOdometry(static_cast<std::int64_t>(ev.vo.stamp_ns), ev.vo.v_mps,
                              ev.vo.omega_radps);
      } else if (ev.kind == platform::RecordingEvent::Kind::kFrame) {
        const bool staged = p + 1 == passes && static_cast<long>(ms.size()) == frame_stages;
        std::vector<std::uint64_t> count0, count1;
        std::vector<double> total0_ns, total1_ns;
        if (staged) snapshotCounters(*perf, count0, total0_ns);
        long f0 = 0, c0 = 0, f1 = 0, c1 = 0;
        threadFaults(&f0, &c0);
        const std::int64_t t0 = clock();
        const std::size_t used = loc->onFrame(static_cast<std::int64_t>(ev.stamp_ns),
                                              ev.frame.view(),
                                              {0, ev.frame.exposure_us, ev.frame.analogue_gain});
        ms.push_back(1e-6 * static_cast<double>(clock() - t0));
        threadFaults(&f1, &c1);
        faults.push_back(f1 - f0);
        preempted.push_back(c1 - c0);
        if (staged) {
          snapshotCounters(*perf, count1, total1_ns);
          std::printf("frame %ld, %.3f ms: counter, events, ms\n", frame_stages, ms.back());
          for (std::size_t i = 0; i < count1.size(); ++i)
            if (count1[i] != count0[i])
              std::printf("  %-28s %6llu %8.3f\n", (*perf)[i].name(),
                          static_cast<unsigned long long>(count1[i] - count0[i]),
                          1e-6 * (total1_ns[i] - total0_ns[i]));
        }
        if (p == 0) {
          const DetectorStats& st = loc->detectorStats();
          info.push_back({ev.stamp_ns, used, st.described + st.prefiltered, st.verified,
                          static_cast<std::uint32_t>(loc->frameDetections().size())});
        }
      }
    }
    char what[32];
    std::snprintf(what, sizeof what, "pass %d", p + 1);
    printStats(what, ms);
    const std::size_t worst = static_cast<std::size_t>(std::max_element(ms.begin(), ms.end()) - ms.begin());
    std::printf("  its max: frame %zu, %ld page faults, %ld involuntary context switches in it\n",
                worst, faults[worst], preempted[worst]);
    if (stages != 0 && p + 1 == passes) {
      static char report[16384];
      perf->writeReport(report, sizeof report);
      std::fputs(report, stdout);
    }
  }
  std::vector<double> best = pass_ms[0];
  for (const std::vector<double>& ms : pass_ms)
    for (std::size_t i = 0; i < best.size() && i < ms.size(); ++i) best[i] = std::min(best[i], ms[i]);
  printStats("per-frame min", best);
  std::vector<std::size_t> order(best.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return best[a] > best[b]; });
  for (int k = 0; k < slowest && k < static_cast<int>(order.size()); ++k) {
    const std::size_t i = order[static_cast<std::size_t>(k)];
    std::printf("  frame %4zu t=%7.2f s  %6.3f ms  keypoints %4u verified %2u detections %u used %zu\n",
                i, 1e-9 * static_cast<double>(info[i].stamp_ns), best[i], info[i].keypoints,
                info[i].verified, info[i].detections, info[i].used);
  }
  return 0;
}
