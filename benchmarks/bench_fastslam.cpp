// The online SLAM step (core/include/signloc/slam/fastslam.hpp): fixed memory and time per
// particle per detection. Prints
//   1. the state's bytes for N particles x M signs (FastSlam::stateBytes: both resampling
//      buffers) and sizeof(FastSlam), the object sized for the capacities;
//   2. FastSlam::observe() on a map of M = 12 signs per particle (the worst case for time: every
//      sign within the candidate radius, so each is compared with the detection's two P3P
//      solutions by Mahalanobis distance), and predictDt() for comparison, at several N, with
//      FastSLAM 1.0's update and with 2.0's proposal (FastSlamConfig::proposal: gating with the
//      motion covariance per solution, the pose drawn from the proposal).
//
//   build/host-release/benchmarks/bench_fastslam [--batches B]
//
//   3. SlamSmoother::smooth() (core/include/signloc/slam/slam_smoother.hpp), the export's
//      keyframe graph, on a synthetic drive of K keyframes (two laps of a 6 m circle, 12 signs
//      on an 8.5 m circle facing in, the nearest in view seen from each keyframe; wheels biased
//      0.003 rad/m, undone by the calibration handed in): median of 5 smooths, with its
//      Gauss-Newton iterations.
//
// Timing: batches of 64 consecutive observe() calls (a detection matching one of the signs,
// alternating signs; the EKF update, the weights, the ESS resampling when it falls and the
// tentative-sign sweep included) timed with steady_clock; the figure is the median over batches
// of batch time / (64 x N), robust against the other processes of a shared machine, and the 10th
// percentile (p10), what an otherwise idle core gives. Target (issue 18): <= 1 us per particle
// per detection at 12 signs.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

#include "signloc/slam/fastslam.hpp"
#include "signloc/slam/slam_smoother.hpp"

namespace {

using signloc::FastSlam;
using signloc::FastSlamConfig;
using signloc::SlamObservation;

constexpr int kBatch = 64;
constexpr std::size_t kSigns = 12;

/// Sign k of the benchmark map seen from the origin: on a 6 m circle, facing the robot.
SlamObservation signSeen(std::size_t k) {
  const double a = 2.0 * M_PI * static_cast<double>(k) / static_cast<double>(kSigns);
  SlamObservation ob;
  ob.range_m = 6.0;
  ob.count = 2;
  ob.solutions[0] = {6.0 * std::cos(a), 6.0 * std::sin(a), 1.0, std::remainder(a + M_PI, 2 * M_PI)};
  ob.solutions[1] = {6.0 * std::cos(a) + 0.3, 6.0 * std::sin(a), 1.0,
                     std::remainder(a + M_PI + 0.5, 2 * M_PI)};
  return ob;
}

struct Timing {
  double median_ns = 0.0;
  double p10_ns = 0.0;
};

Timing summarise(std::vector<double>* per_particle_ns) {
  std::sort(per_particle_ns->begin(), per_particle_ns->end());
  const std::size_t n = per_particle_ns->size();
  return {(*per_particle_ns)[n / 2], (*per_particle_ns)[n / 10]};
}

void run(std::size_t n, int batches, bool proposal) {
  auto slam = std::make_unique<FastSlam>();
  FastSlamConfig c;
  c.num_particles = n;
  c.seed = 7;
  c.proposal = proposal;
  c.proposal_min_observations = 1;
  if (!slam->configure(c) || !slam->initAtPose({0.0, 0.0, 0.0})) {
    std::fprintf(stderr, "bench_fastslam: configure failed\n");
    std::exit(1);
  }
  std::int64_t t_ns = 0;
  // Map 12 signs in every particle (twice each: none tentative).
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t k = 0; k < kSigns; ++k) (void)slam->observe(signSeen(k), t_ns += 1000000);
  std::vector<SlamObservation> obs;
  for (std::size_t k = 0; k < kSigns; ++k) obs.push_back(signSeen(k));
  std::vector<double> observe_ns, predict_ns;
  std::size_t k = 0;
  for (int b = 0; b < batches; ++b) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < kBatch; ++i) {
      (void)slam->observe(obs[k], t_ns += 1000000);
      k = (k + 1) % kSigns;
    }
    const auto t1 = std::chrono::steady_clock::now();
    for (int i = 0; i < kBatch; ++i)
      (void)slam->predictDt(0.0, 0.0, 0.0, signloc::OdometrySource::kWheel);  // stays in place
    const auto t2 = std::chrono::steady_clock::now();
    const double scale = 1.0 / (static_cast<double>(kBatch) * static_cast<double>(n));
    observe_ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() * scale);
    predict_ns.push_back(std::chrono::duration<double, std::nano>(t2 - t1).count() * scale);
  }
  const std::size_t mapped = slam->signs(slam->bestParticle()).size();
  const Timing o = summarise(&observe_ns);
  const Timing p = summarise(&predict_ns);
  std::printf("  %s N = %4zu, %zu signs mapped: observe %7.1f ns (p10 %7.1f) per particle per "
              "detection; predict %5.1f ns (p10 %5.1f) per particle; %llu resamples%s\n",
              proposal ? "2.0" : "1.0", n, mapped, o.median_ns, o.p10_ns, p.median_ns, p.p10_ns,
              static_cast<unsigned long long>(slam->counters().resamples),
              o.median_ns <= 1000.0 ? "" : "  (target 1 us NOT met)");
}

void runSmoother(std::size_t keyframes) {
  auto g = std::make_unique<signloc::SlamSmoother>();
  if (!g->configure(signloc::SlamSmootherConfig{}) || !g->reset({6.0, 0.0, M_PI / 2.0})) {
    std::fprintf(stderr, "bench_fastslam: smoother configure failed\n");
    std::exit(1);
  }
  const double lap_m = 2.0 * M_PI * 6.0;
  const double step_m = 2.0 * lap_m / static_cast<double>(keyframes);
  const double turn = step_m / 6.0;
  const double bias = 0.003;  // rad per metre in the raw wheels
  double yaw = M_PI / 2.0;
  double x = 6.0, y = 0.0;
  signloc::FixedVector<signloc::SlamSign, signloc::limits::kMaxSlamSigns> truth;
  for (std::size_t k = 0; k < kSigns; ++k) {
    const double a = 2.0 * M_PI * static_cast<double>(k) / static_cast<double>(kSigns);
    signloc::SlamSign* s = truth.emplace_back();
    s->mean = {8.5 * std::cos(a), 8.5 * std::sin(a), std::remainder(a + M_PI, 2 * M_PI)};
    s->covariance = Eigen::Vector3d(0.01, 0.01, 0.001).asDiagonal();
  }
  for (std::size_t i = 1; i < keyframes; ++i) {
    x += step_m * std::cos(yaw + 0.5 * turn);
    y += step_m * std::sin(yaw + 0.5 * turn);
    yaw += turn;
    g->addWheelMotion(step_m, turn + bias * step_m);
    if (!g->addKeyframe(static_cast<std::int64_t>(i), {x, y, yaw})) break;
    // The sign nearest ahead: the one at the robot's polar angle + 0.4 rad.
    const double a = std::atan2(y, x) + 0.4;
    const std::size_t k = static_cast<std::size_t>(
        std::lround(a / (2.0 * M_PI) * static_cast<double>(kSigns)) % static_cast<long>(kSigns) +
        static_cast<long>(kSigns)) % kSigns;
    const double dx = truth[k].mean(0) - x, dy = truth[k].mean(1) - y;
    const double c = std::cos(yaw), sn = std::sin(yaw);
    SlamObservation ob;
    ob.count = 1;
    ob.solutions[0] = {c * dx + sn * dy, -sn * dx + c * dy, 1.0,
                       std::remainder(truth[k].mean(2) - yaw, 2 * M_PI)};
    ob.range_m = std::hypot(dx, dy);
    (void)g->addObservation(ob);
  }
  signloc::OdometryCalibration cal;
  cal.a0 = -bias;
  std::vector<double> ms;
  int iterations = 0;
  for (int r = 0; r < 5; ++r) {
    auto signs = truth;
    const auto t0 = std::chrono::steady_clock::now();
    const signloc::Status st = g->smooth(cal, &signs);
    const auto t1 = std::chrono::steady_clock::now();
    if (!st) {
      std::fprintf(stderr, "bench_fastslam: smooth failed: %s\n", st.message());
      std::exit(1);
    }
    iterations = g->counters().last_iterations;
    ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  std::printf("  K = %4zu keyframes, %zu detections, %zu signs: smooth %7.2f ms (%d iterations, "
              "%.2f ms each)\n",
              g->keyframes(), g->observations(), truth.size(), ms[ms.size() / 2], iterations,
              ms[ms.size() / 2] / std::max(1, iterations));
}

}  // namespace

int main(int argc, char** argv) {
  int batches = 400;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--batches") == 0 && i + 1 < argc) {
      batches = std::max(10, std::atoi(argv[++i]));
    } else {
      std::fprintf(stderr, "usage: bench_fastslam [--batches B]\n");
      return 2;
    }
  }
  std::printf("fastslam state (both resampling buffers), bytes; sizeof(SlamSign) = %zu, "
              "sizeof(FastSlam) = %zu (capacities %zu particles x %zu signs)\n",
              sizeof(signloc::SlamSign), sizeof(FastSlam), signloc::limits::kMaxSlamParticles,
              signloc::limits::kMaxSlamSigns);
  std::printf("  %8s", "N \\ M");
  const std::size_t ms[] = {12, 16, 32};
  for (std::size_t m : ms) std::printf(" %12zu", m);
  std::printf("\n");
  for (std::size_t n : {100u, 200u, 500u}) {
    std::printf("  %8zu", n);
    for (std::size_t m : ms) std::printf(" %12zu", FastSlam::stateBytes(n, m));
    std::printf("\n");
  }
  std::printf("observe() at %zu signs per particle (%d batches of %d detections):\n", kSigns,
              batches, kBatch);
  for (const bool proposal : {false, true})
    for (std::size_t n : {100u, 200u, 500u}) run(n, batches, proposal);
  std::printf("smoother: sizeof(SlamSmoother) = %zu bytes (%zu keyframes, %zu detections, %zu "
              "signs)\n",
              sizeof(signloc::SlamSmoother), signloc::limits::kMaxSlamKeyframes,
              signloc::limits::kMaxSlamGraphObservations, signloc::limits::kMaxSlamSigns);
  for (std::size_t k : {500u, 1000u, 2500u, 4000u}) runSmoother(k);
  return 0;
}
