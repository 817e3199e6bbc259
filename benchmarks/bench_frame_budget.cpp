// The detector's frame budget (DetectorConfig::frame_budget_ms): detect() time median / p99 /
// max and the work counters, without and with the budget, on the worst-case clutter frame
// (sim::clutterFrame) and on every camera frame of a recording (e.g. the demo's), and whether
// the budget changed any recorded frame's detections.
//
//   bench_frame_budget --help  prints the options (kUsage below).
//
// --clock cpu (default) times detect() and feeds the budget's deadlines with the thread's CPU
// time (CLOCK_THREAD_CPUTIME_ID): the work done, unaffected by other processes on a shared
// machine; --clock wall uses CLOCK_MONOTONIC, as signlocd does. Compare rows of one run.
#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <time.h>

#include "bench_args.hpp"
#include "signloc/detector/detector.hpp"
#include "signloc/platform/clock.hpp"
#include "signloc/platform/detector_calibration.hpp"
#include "signloc/platform/perceptron_file.hpp"
#include "signloc/platform/recording.hpp"
#include "signloc/platform/sign_spec_file.hpp"
#include "signloc/sim/clutter_frame.hpp"

using namespace signloc;

namespace {

using Found = FixedVector<Detection, limits::kMaxDetectionsPerFrame>;

std::int64_t threadCpuNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}
MonotonicClockFn g_clock = &threadCpuNs;

struct Row {
  std::vector<double> ms, sift_ms;  ///< detect(), and its SIFT part (detector.sift)
  double keypoints = 0, skipped_kp = 0, skipped_oct = 0, verified = 0, skipped_cand = 0,
         cut_cand = 0, detections = 0;
};

/// The sum of a kElapsed counter's samples, ms.
double elapsedSumMs(const PerfCounter* c) {
  static std::array<std::int64_t, PerfCounter::kWindow> scratch;
  if (c == nullptr) return 0.0;
  const PerfStats st = c->stats(scratch);
  return 1e-6 * st.mean_ns * static_cast<double>(st.count);
}

void runOnce(Detector& det, const GrayView& img, Found& found, Row& row,
             const PerfCounter* sift) {
  const double sift0 = elapsedSumMs(sift);
  const std::int64_t t0 = g_clock();
  const Status s = det.detect(img, found);
  row.ms.push_back(1e-6 * static_cast<double>(g_clock() - t0));
  row.sift_ms.push_back(elapsedSumMs(sift) - sift0);
  if (!s) std::fprintf(stderr, "detect: %s\n", s.message());
  const DetectorStats& st = det.stats();
  row.keypoints += st.described + st.prefiltered + st.budget_skipped_keypoints;
  row.skipped_kp += st.budget_skipped_keypoints;
  row.skipped_oct += st.budget_skipped_octaves;
  row.verified += st.verified;
  row.skipped_cand += st.budget_skipped_candidates;
  row.cut_cand += st.budget_cut_candidates;
  row.detections += static_cast<double>(found.size());
}

void print(const char* what, Row r, double budget_ms = 0.0) {
  if (r.ms.empty()) return;
  const double n = static_cast<double>(r.ms.size());
  if (budget_ms > 0.0) {  // frames over the budget, and those whose SIFT alone was
    int over = 0, sift_over = 0;
    for (std::size_t i = 0; i < r.ms.size(); ++i) {
      over += r.ms[i] > budget_ms;
      sift_over += r.sift_ms[i] > budget_ms;
    }
    std::sort(r.sift_ms.begin(), r.sift_ms.end());
    std::printf("%-28s over the budget: %d frames, %d of them in SIFT alone (SIFT median %.2f, max "
                "%.2f ms)\n",
                what, over, sift_over, r.sift_ms[r.sift_ms.size() / 2], r.sift_ms.back());
  }
  std::sort(r.ms.begin(), r.ms.end());
  const auto at = [&](double q) { return r.ms[static_cast<std::size_t>(q * (n - 1) + 0.5)]; };
  std::printf(
      "%-28s %6zu frames  median %6.2f ms  p99 %6.2f ms  max %6.2f ms | per frame: refined %7.1f "
      "not described %7.1f  octaves skipped %4.2f  verified %5.1f (cut %4.2f)  not verified %5.1f  "
      "detections %5.2f\n",
      what, r.ms.size(), at(0.5), at(0.99), r.ms.back(), r.keypoints / n, r.skipped_kp / n,
      r.skipped_oct / n, r.verified / n, r.cut_cand / n, r.skipped_cand / n, r.detections / n);
}


constexpr char kUsage[] =
    "Usage: bench_frame_budget [--budget-ms B] [--clutter-reps N]\n"
    "    [--recording build/demo/run] [--weights data/detector/perceptron.txt] [--clock cpu|wall]\n"
    "    [--max-described K] [--max-filtered F] [--max-verified C] [--reserve-ms R]\n";
}  // namespace

int main(int argc, char** argv) {
  const int help_status = bench::checkPairedOptions(argc, argv, "bench_frame_budget", kUsage);
  if (help_status >= 0) return help_status;
  float budget_ms = 4.0f;
  int reps = 30;
  DetectorConfig cfg;
  std::string recording, weights = std::string(SIGNLOC_BENCH_SOURCE_DIR) + "/data/detector/perceptron.txt";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--budget-ms"))
      budget_ms = static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--clutter-reps"))
      reps = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--recording"))
      recording = argv[i + 1];
    else if (!std::strcmp(argv[i], "--max-described"))
      cfg.budget_max_described = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--max-filtered"))
      cfg.budget_max_filtered = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--max-verified"))
      cfg.budget_max_verified = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--reserve-ms"))
      cfg.budget_reserve_ms = static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--weights"))
      weights = argv[i + 1];
    else if (!std::strcmp(argv[i], "--clock"))
      g_clock = !std::strcmp(argv[i + 1], "wall") ? &platform::monotonicNowNs : &threadCpuNs;
    else {
      std::fprintf(stderr, "bench_frame_budget: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  const auto spec =
      platform::readSignSpecFile(std::string(SIGNLOC_BENCH_SOURCE_DIR) + "/data/signs/parking-e.yaml");
  const auto w = platform::readPerceptronFile(weights);
  if (!spec.ok || !w.ok) {
    std::fprintf(stderr, "bench_frame_budget: %s%s\n", spec.error.c_str(), w.error.c_str());
    return 1;
  }
  DetectorCamera camera;
  if (!recording.empty()) {
    const auto cal = platform::readDetectorCalibration(recording + "/calib.yaml");
    if (!cal.ok) {
      std::fprintf(stderr, "bench_frame_budget: %s\n", cal.error.c_str());
      return 1;
    }
    camera = cal.camera;
  }
  auto perf = std::make_unique<PerfRegistry>(g_clock);
  auto perf_budget = std::make_unique<PerfRegistry>(g_clock);
  auto free_det = std::make_unique<Detector>();
  auto budget_det = std::make_unique<Detector>();
  Status s = free_det->configure(spec.spec, camera, cfg, w.perceptron, perf.get());
  cfg.frame_budget_ms = budget_ms;
  if (s) s = budget_det->configure(spec.spec, camera, cfg, w.perceptron, perf_budget.get());
  if (!s) {
    std::fprintf(stderr, "bench_frame_budget: %s\n", s.message());
    return 1;
  }
  std::printf(
      "clock %s; budget %.2f ms, K = %d described, F = %d filtered, C = %d verified, SIFT share "
      "%.2f, reserve %.2f ms\n",
      g_clock == &threadCpuNs ? "thread CPU" : "monotonic", static_cast<double>(budget_ms),
      cfg.budget_max_described, cfg.budget_max_filtered, cfg.budget_max_verified,
              static_cast<double>(cfg.budget_sift_share), static_cast<double>(cfg.budget_reserve_ms));
  const PerfCounter* sift_free = perf->find("detector.sift");
  const PerfCounter* sift_budget = perf_budget->find("detector.sift");
  auto found = std::make_unique<Found>();
  auto found2 = std::make_unique<Found>();
  {
    const sim::Gray8Image clutter = sim::clutterFrame(sim::ClutterFrameParams{});
    Row a, b;
    // Warm-up, not counted: the first frame faults in the detectors' pages (signlocd locks and
    // touches its memory at start-up).
    runOnce(*free_det, clutter.view(), *found, a, sift_free);
    runOnce(*budget_det, clutter.view(), *found, b, sift_budget);
    a = Row{};
    b = Row{};
    for (int r = 0; r < reps; ++r) {
      runOnce(*free_det, clutter.view(), *found, a, sift_free);
      runOnce(*budget_det, clutter.view(), *found, b, sift_budget);
    }
    print("clutter, unbounded", a);
    print("clutter, budget", b, budget_ms);
    if (std::getenv("BENCH_FRAME_BUDGET_STAGES") != nullptr) {  // stage times on the clutter
      static char report[16384];
      perf->writeReport(report, sizeof report);
      std::printf("unbounded:\n%s\n", report);
      perf_budget->writeReport(report, sizeof report);
      std::printf("budget:\n%s\n", report);
    }
  }
  if (!recording.empty()) {
    platform::RecordingReader reader;
    const auto opened = reader.open(recording + "/log.mcap");
    if (!opened.ok()) {
      std::fprintf(stderr, "bench_frame_budget: %s\n", opened.error.c_str());
      return 1;
    }
    Row a, b;
    int differ = 0;
    platform::RecordingEvent ev;
    while (reader.next(&ev)) {
      if (ev.kind != platform::RecordingEvent::Kind::kFrame) continue;
      runOnce(*free_det, ev.frame.view(), *found, a, sift_free);
      runOnce(*budget_det, ev.frame.view(), *found2, b, sift_budget);
      if (std::getenv("BENCH_FRAME_BUDGET_SLOW") != nullptr && (a.ms.back() > 10.0 || b.ms.back() > 10.0))
        std::printf("slow frame %zu (%d x %d): %.2f ms, keypoints %u prefiltered %u\n",
                    a.ms.size() - 1, ev.frame.width, ev.frame.height, a.ms.back(),
                    free_det->stats().keypoints, free_det->stats().prefiltered);
      bool same = found->size() == found2->size();
      for (std::size_t i = 0; same && i < found->size(); ++i)
        same = (*found)[i].corners[0] == (*found2)[i].corners[0] &&
               (*found)[i].corners[3] == (*found2)[i].corners[3];
      if (!same) ++differ;
    }
    print("recording, unbounded", a);
    print("recording, budget", b, budget_ms);
    std::printf("recording frames whose detections the budget changed: %d\n", differ);
    if (std::getenv("BENCH_FRAME_BUDGET_STAGES") != nullptr) {  // stage times, both rows
      static char report[16384];
      perf->writeReport(report, sizeof report);
      std::printf("unbounded (clutter and recording):\n%s\n", report);
    }
  }
  return 0;
}
