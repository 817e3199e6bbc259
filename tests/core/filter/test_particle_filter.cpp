#include "signloc/filter/particle_filter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iterator>
#include <memory>
#include <utility>
#include <vector>

#include "alloc_counter.hpp"
#include "pf_test_util.hpp"

namespace signloc {
namespace {

using test::dist;
using test::facing;
using test::polarOf;
using test::weightNear;

ParticleFilterConfig quietConfig(std::size_t n) {
  ParticleFilterConfig c;
  c.num_particles = n;
  c.seed = 11;
  c.wheel_noise = {0.0, 0.0};
  c.visual_noise = {0.0, 0.0};
  return c;
}

bool allFinite(const ParticleFilter& pf) {
  for (std::size_t i = 0; i < pf.size(); ++i) {
    const Pose2 p = pf.particle(i);
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.yaw_rad) ||
        std::isnan(pf.logWeight(i)) || !std::isfinite(pf.weight(i)))
      return false;
  }
  return std::isfinite(pf.ess());
}

// --- configuration and bad input -------------------------------------------------------------

// detPolarOf (deterministic_math.hpp, same bits on every target) agrees with the libm reference,
// including the heading wrap across +-pi and a beacon that faces away from the map axes.
TEST(ParticleFilterPolar, DeterministicPolarMatchesLibm) {
  const Pose2 beacons[] = {{0.0, 0.0, 0.0}, {3.0, -2.0, 2.5}, {-1.5, 4.0, -3.0}};
  const Pose2 robots[] = {{5.0, 1.0, 3.1}, {-2.0, -7.0, -3.1}, {0.2, 0.1, 0.0}, {10.0, 10.0, 1.0}};
  for (const Pose2& b : beacons) {
    for (const Pose2& r : robots) {
      const PolarPose d = detPolarOf(r, b);
      const PolarPose ref = polarOf(r, b);
      EXPECT_NEAR(d.range_m, ref.range_m, 1e-12);
      EXPECT_NEAR(d.bearing_rad, ref.bearing_rad, 1e-12);
      EXPECT_NEAR(std::remainder(d.heading_rad - ref.heading_rad, 2.0 * M_PI), 0.0, 1e-12);
      EXPECT_GT(d.heading_rad, -M_PI - 1e-12);
      EXPECT_LE(d.heading_rad, M_PI + 1e-12);
    }
  }
}

TEST(ParticleFilterConfig, RejectsEachInvalidField) {
  auto pf = std::make_unique<ParticleFilter>();
  EXPECT_TRUE(pf->configure(ParticleFilterConfig{}).isOk());
  auto expectBad = [&](auto mutate) {
    ParticleFilterConfig c;
    mutate(c);
    const Status s = pf->configure(c);
    EXPECT_FALSE(s.isOk());
    EXPECT_STRNE(s.message(), "");
  };
  expectBad([](ParticleFilterConfig& c) { c.num_particles = 0; });
  expectBad([](ParticleFilterConfig& c) { c.num_particles = limits::kMaxParticles + 1; });
  expectBad([](ParticleFilterConfig& c) { c.wheel_noise.sigma_v_mps = -1.0; });
  expectBad([](ParticleFilterConfig& c) { c.visual_noise.sigma_omega_radps = NAN; });
  expectBad([](ParticleFilterConfig& c) { c.max_dt_s = 0.0; });
  expectBad([](ParticleFilterConfig& c) { c.sigma_range_m = 0.0; });
  expectBad([](ParticleFilterConfig& c) { c.sigma_bearing_rad = NAN; });
  expectBad([](ParticleFilterConfig& c) { c.min_range_m = 40.0; });
  expectBad([](ParticleFilterConfig& c) { c.max_incidence_rad = 2.0; });
  expectBad([](ParticleFilterConfig& c) { c.half_fov_rad = 0.0; });
  expectBad([](ParticleFilterConfig& c) { c.likelihood_floor = 1.0; });
  expectBad([](ParticleFilterConfig& c) { c.underflow_log_threshold = 1.0; });
  expectBad([](ParticleFilterConfig& c) { c.resample_ess_fraction = 1.5; });
  expectBad([](ParticleFilterConfig& c) { c.alpha_slow = 0.5, c.alpha_fast = 0.1; });
  expectBad([](ParticleFilterConfig& c) {
    c.alpha_slow = 0.01, c.alpha_fast = 0.1, c.injection_region = {1.0, 0.0, 0.0, 1.0};
  });
  expectBad([](ParticleFilterConfig& c) { c.cluster_heading_bins = 0; });
  expectBad([](ParticleFilterConfig& c) { c.unseen_likelihood = 0.0; });
  expectBad([](ParticleFilterConfig& c) { c.unseen_likelihood = 1.5; });
  expectBad([](ParticleFilterConfig& c) { c.unseen_min_range_m = 7.0; });
  expectBad([](ParticleFilterConfig& c) { c.unseen_half_fov_rad = 2.0; });
  expectBad([](ParticleFilterConfig& c) { c.unseen_max_incidence_rad = NAN; });
}

TEST(ParticleFilterInit, RejectsBadInitialisation) {
  auto pf = std::make_unique<ParticleFilter>();
  EXPECT_FALSE(pf->initAtPose({}, 0.1, 0.1).isOk());  // not configured
  ASSERT_TRUE(pf->configure(quietConfig(100)).isOk());
  EXPECT_FALSE(pf->initAtPose({NAN, 0.0, 0.0}, 0.1, 0.1).isOk());
  EXPECT_FALSE(pf->initAtPose({0.0, 0.0, 0.0}, -0.1, 0.1).isOk());
  EXPECT_FALSE(pf->initUniform({0.0, 0.0, -1.0, 1.0}).isOk());
  EXPECT_FALSE(pf->initFromSet(Span<const Pose2>()).isOk());
  const Pose2 bad[2] = {{0.0, 0.0, 0.0}, {0.0, INFINITY, 0.0}};
  EXPECT_FALSE(pf->initFromSet(bad).isOk());
  EXPECT_EQ(pf->counters().rejected_nonfinite, 4u);
  EXPECT_EQ(pf->size(), 0u);
  EXPECT_FALSE(pf->predictDt(0.1, 0.0, 0.1, OdometrySource::kWheel).isOk());
  const PolarPose sol{1.0, 0.0, M_PI};
  const Pose2 beacon{};
  EXPECT_FALSE(pf->correct(Span<const Pose2>(&beacon, 1), Span<const PolarPose>(&sol, 1)).isOk());
}

TEST(ParticleFilterInit, AtPoseSpreadAndUniformRegion) {
  auto pf = std::make_unique<ParticleFilter>();
  ASSERT_TRUE(pf->configure(quietConfig(20000)).isOk());
  ASSERT_TRUE(pf->initAtPose({1.0, -2.0, 3.0}, 0.5, 0.2).isOk());
  FilterEstimate e;
  ASSERT_TRUE(pf->estimate(&e).isOk());
  EXPECT_NEAR(e.mean.pose.x_m, 1.0, 0.02);
  EXPECT_NEAR(e.mean.pose.y_m, -2.0, 0.02);
  EXPECT_NEAR(e.mean.pose.yaw_rad, 3.0, 0.01);  // circular mean across the +-pi seam
  EXPECT_NEAR(std::sqrt(e.mean.covariance(0, 0)), 0.5, 0.02);
  EXPECT_NEAR(std::sqrt(e.mean.covariance(1, 1)), 0.5, 0.02);
  EXPECT_NEAR(std::sqrt(e.mean.covariance(2, 2)), 0.2, 0.01);
  EXPECT_NEAR(e.mean.covariance(0, 1), 0.0, 0.01);
  EXPECT_NEAR(e.mean.weight, 1.0, 1e-9);
  EXPECT_DOUBLE_EQ(pf->ess(), 20000.0);

  ASSERT_TRUE(pf->initUniform({-2.0, 0.0, 2.0, 10.0}).isOk());
  double min_x = 1e9, max_x = -1e9, min_y = 1e9, max_y = -1e9;
  for (std::size_t i = 0; i < pf->size(); ++i) {
    const Pose2 p = pf->particle(i);
    min_x = std::fmin(min_x, p.x_m), max_x = std::fmax(max_x, p.x_m);
    min_y = std::fmin(min_y, p.y_m), max_y = std::fmax(max_y, p.y_m);
    ASSERT_GT(p.yaw_rad, -M_PI);
    ASSERT_LE(p.yaw_rad, M_PI);
  }
  EXPECT_GE(min_x, -2.0);
  EXPECT_LT(max_x, 2.0);
  EXPECT_LT(min_x, -1.99);
  EXPECT_GT(max_x, 1.99);
  EXPECT_GE(min_y, 0.0);
  EXPECT_LT(max_y, 10.0);
}

TEST(ParticleFilterInit, AroundPosesSplitsEvenlyAndRejectsBadPoses) {
  auto pf = std::make_unique<ParticleFilter>();
  ASSERT_TRUE(pf->configure(quietConfig(4000)).isOk());
  EXPECT_FALSE(pf->initAroundPoses(Span<const Pose2>(), 0.1, 0.05).isOk());
  const Pose2 bad[1] = {{0.0, NAN, 0.0}};
  EXPECT_FALSE(pf->initAroundPoses(bad, 0.1, 0.05).isOk());
  const Pose2 two[2] = {{0.0, 0.0, 0.0}, {10.0, 5.0, 3.0}};
  EXPECT_FALSE(pf->initAroundPoses(two, -0.1, 0.05).isOk());
  ASSERT_TRUE(pf->initAroundPoses(two, 0.1, 0.05).isOk());
  ASSERT_EQ(pf->size(), 4000u);
  std::size_t near_first = 0;
  double sxx = 0.0;
  for (std::size_t i = 0; i < pf->size(); ++i) {
    const Pose2 p = pf->particle(i);
    const bool first = std::hypot(p.x_m, p.y_m) < 1.0;
    const Pose2& c = first ? two[0] : two[1];
    ASSERT_LT(std::hypot(p.x_m - c.x_m, p.y_m - c.y_m), 1.0);
    near_first += first ? 1 : 0;
    sxx += (p.x_m - c.x_m) * (p.x_m - c.x_m);
  }
  EXPECT_NEAR(static_cast<double>(near_first), 2000.0, 150.0);
  EXPECT_NEAR(std::sqrt(sxx / 4000.0), 0.1, 0.01);
  EXPECT_DOUBLE_EQ(pf->ess(), 4000.0);
  EXPECT_TRUE(pf->setCorrectionSigmas(0.3, 0.2, 0.2).isOk());
  EXPECT_DOUBLE_EQ(pf->config().sigma_bearing_rad, 0.2);
  EXPECT_FALSE(pf->setCorrectionSigmas(0.0, 0.2, 0.2).isOk());
  EXPECT_FALSE(pf->setCorrectionSigmas(0.3, NAN, 0.2).isOk());
  EXPECT_DOUBLE_EQ(pf->config().sigma_range_m, 0.3);  // unchanged by the rejected calls
}

TEST(ParticleFilterCorrect, ReportsTheBestParticlesFit) {
  auto pf = std::make_unique<ParticleFilter>();
  ASSERT_TRUE(pf->configure(quietConfig(2)).isOk());
  const Pose2 poses[2] = {{2.0, 0.0, M_PI}, {2.0, 1.0, M_PI}};  // 2 m in front of the beacon
  ASSERT_TRUE(pf->initFromSet(poses).isOk());
  const Pose2 beacon{0.0, 0.0, 0.0};
  const PolarPose exact = detPolarOf(poses[0], beacon);
  auto r = pf->correct(Span<const Pose2>(&beacon, 1), Span<const PolarPose>(&exact, 1));
  ASSERT_TRUE(r.isOk());
  EXPECT_NEAR(r.value().log_max_likelihood, 0.0, 1e-6);
  // 0.4 m longer than either particle sees it: q = 0.4^2 / (2 * 0.2^2) = 2 for the first.
  PolarPose longer = exact;
  longer.range_m += 0.4;
  r = pf->correct(Span<const Pose2>(&beacon, 1), Span<const PolarPose>(&longer, 1));
  ASSERT_TRUE(r.isOk());
  EXPECT_NEAR(r.value().log_max_likelihood, -2.0, 1e-4);
}

// --- prediction --------------------------------------------------------------------------------

TEST(ParticleFilterPredict, OneStepIsEquationOneExactly) {
  auto pf = std::make_unique<ParticleFilter>();
  ASSERT_TRUE(pf->configure(quietConfig(3)).isOk());
  const Pose2 set[3] = {{0.0, 0.0, 0.0}, {1.0, 2.0, 2.5}, {-3.0, 1.0, -3.1}};
  ASSERT_TRUE(pf->initFromSet(set).isOk());
  const double v = 0.8, w = -0.6, dt = 0.25;
  ASSERT_TRUE(pf->predictDt(v, w, dt, OdometrySource::kWheel).isOk());
  for (int i = 0; i < 3; ++i) {
    const Pose2 p = pf->particle(static_cast<std::size_t>(i));
    EXPECT_NEAR(p.x_m, set[i].x_m + v * dt * std::cos(set[i].yaw_rad), 1e-14);
    EXPECT_NEAR(p.y_m, set[i].y_m + v * dt * std::sin(set[i].yaw_rad), 1e-14);
    EXPECT_NEAR(p.yaw_rad, test::wrap(set[i].yaw_rad + w * dt), 1e-14);
  }
}

TEST(ParticleFilterPredict, SmallStepsConvergeToTheClosedFormArc) {
  auto pf = std::make_unique<ParticleFilter>();
  ParticleFilterConfig c = quietConfig(1);
  c.max_dt_s = 0.01;
  ASSERT_TRUE(pf->configure(c).isOk());
  const Pose2 start{1.0, 2.0, 0.3};
  ASSERT_TRUE(pf->initFromSet(Span<const Pose2>(&start, 1)).isOk());
  const double v = 1.0, w = 0.5, dt = 1e-4;
  const int steps = 40000;  // T = 4 s
  for (int k = 0; k < steps; ++k)
    ASSERT_TRUE(pf->predictDt(v, w, dt, OdometrySource::kWheel).isOk());
  const double T = dt * steps;
  const double th = start.yaw_rad + w * T;
  const Pose2 p = pf->particle(0);
  EXPECT_NEAR(p.x_m, start.x_m + v / w * (std::sin(th) - std::sin(start.yaw_rad)), 2e-4);
  EXPECT_NEAR(p.y_m, start.y_m - v / w * (std::cos(th) - std::cos(start.yaw_rad)), 2e-4);
  EXPECT_NEAR(p.yaw_rad, test::wrap(th), 1e-9);
}

TEST(ParticleFilterPredict, NoiseHasTheConfiguredVariancePerSource) {
  auto pf = std::make_unique<ParticleFilter>();
  ParticleFilterConfig c = quietConfig(20000);
  c.wheel_noise = {0.1, 0.2};
  c.visual_noise = {0.3, 0.05};
  ASSERT_TRUE(pf->configure(c).isOk());
  for (OdometrySource src : {OdometrySource::kWheel, OdometrySource::kVisual}) {
    const MotionNoise& n = src == OdometrySource::kWheel ? c.wheel_noise : c.visual_noise;
    ASSERT_TRUE(pf->initAtPose({0.0, 0.0, 0.0}, 0.0, 0.0).isOk());
    const double dt = 0.5;
    ASSERT_TRUE(pf->predictDt(1.0, 0.0, dt, src).isOk());
    double sx = 0, sxx = 0, st = 0, stt = 0;
    for (std::size_t i = 0; i < pf->size(); ++i) {
      const Pose2 p = pf->particle(i);
      sx += p.x_m, sxx += p.x_m * p.x_m, st += p.yaw_rad, stt += p.yaw_rad * p.yaw_rad;
    }
    const double N = static_cast<double>(pf->size());
    EXPECT_NEAR(sx / N, 0.5, 0.003);
    EXPECT_NEAR(std::sqrt(sxx / N - (sx / N) * (sx / N)), n.sigma_v_mps * dt,
                0.03 * n.sigma_v_mps * dt);
    EXPECT_NEAR(st / N, 0.0, 0.003);
    EXPECT_NEAR(std::sqrt(stt / N), n.sigma_omega_radps * dt, 0.03 * n.sigma_omega_radps * dt);
  }
}

TEST(ParticleFilterPredict, TimestampsGiveDtAndBadOnesAreCountedNotIntegrated) {
  auto pf = std::make_unique<ParticleFilter>();
  ASSERT_TRUE(pf->configure(quietConfig(4)).isOk());
  ASSERT_TRUE(pf->initAtPose({0.0, 0.0, 0.0}, 0.0, 0.0).isOk());
  const std::int64_t ms = 1000000;
  EXPECT_TRUE(pf->predict({1.0, 0.0, 1000 * ms}, OdometrySource::kWheel).isOk());  // starts clock
  EXPECT_EQ(pf->particle(0).x_m, 0.0);
  EXPECT_TRUE(pf->predict({1.0, 0.0, 1100 * ms}, OdometrySource::kWheel).isOk());
  EXPECT_NEAR(pf->particle(0).x_m, 0.1, 1e-12);
  const std::uint64_t before = pf->stateHash();
  EXPECT_EQ(pf->predict({1.0, 0.0, 1050 * ms}, OdometrySource::kWheel).code(),
            StatusCode::kOutOfRange);  // backwards
  EXPECT_EQ(pf->predict({1.0, 0.0, 5000 * ms}, OdometrySource::kWheel).code(),
            StatusCode::kOutOfRange);  // 3.9 s gap > max_dt_s
  EXPECT_EQ(pf->predict({NAN, 0.0, 5100 * ms}, OdometrySource::kWheel).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(pf->predict({1.0, INFINITY, 5100 * ms}, OdometrySource::kWheel).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(pf->predictDt(1.0, 0.0, -0.1, OdometrySource::kWheel).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(pf->predictDt(1.0, 0.0, NAN, OdometrySource::kWheel).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(pf->stateHash(), before);
  EXPECT_EQ(pf->counters().rejected_dt, 3u);
  EXPECT_EQ(pf->counters().rejected_nonfinite, 3u);
  // After the gap the clock was resynchronised at 5000 ms: the next sample integrates 0.2 s.
  EXPECT_TRUE(pf->predict({1.0, 0.0, 5200 * ms}, OdometrySource::kWheel).isOk());
  EXPECT_NEAR(pf->particle(0).x_m, 0.3, 1e-12);
  EXPECT_EQ(pf->counters().predictions, 2u);
}

// --- correction --------------------------------------------------------------------------------

struct MirrorScene {
  Pose2 a{0.0, 0.0, 0.0};
  Pose2 b{};
  Pose2 truth{};
  Pose2 mirror{};
  PolarPose sol_a[2];
  PolarPose sol_b[2];
  MirrorScene() {
    truth = facing(a, 4.0, 0.4);
    // B: 3 m from the truth, 0.3 rad left of its optical axis, facing it (bearing -0.2).
    const double dir = truth.yaw_rad + 0.3;
    b.x_m = truth.x_m + 3.0 * std::cos(dir);
    b.y_m = truth.y_m + 3.0 * std::sin(dir);
    b.yaw_rad = test::wrap(dir + M_PI + 0.2);
    const PolarPose pa = polarOf(truth, a);
    const PolarPose pb = polarOf(truth, b);
    // P3P's mirror ambiguity: the pose reflected about the sign's axis.
    sol_a[0] = pa;
    sol_a[1] = {pa.range_m, -pa.bearing_rad, -pa.heading_rad};
    sol_b[0] = {pb.range_m, -pb.bearing_rad, -pb.heading_rad};
    sol_b[1] = pb;
    mirror = test::poseFromPolar(sol_a[1], a);
  }
  Span<const Pose2> beacons() const { return Span<const Pose2>(&a, 2); }
};

TEST(ParticleFilterCorrect, TwoBeaconsPickTheRightMirrorSolution) {
  MirrorScene s;
  ASSERT_NEAR(polarOf(s.truth, s.b).bearing_rad, -0.2, 1e-9);
  auto pf = std::make_unique<ParticleFilter>();
  ParticleFilterConfig c = quietConfig(2000);
  c.resample_ess_fraction = 0.0;  // look at the weights themselves
  ASSERT_TRUE(pf->configure(c).isOk());
  std::vector<Pose2> set;
  Rng rng(3);
  for (int i = 0; i < 2000; ++i) {
    const Pose2& centre = i % 2 == 0 ? s.truth : s.mirror;
    set.push_back({centre.x_m + rng.normal(0.0, 0.15), centre.y_m + rng.normal(0.0, 0.15),
                   test::wrap(centre.yaw_rad + rng.normal(0.0, 0.08))});
  }
  ASSERT_TRUE(pf->initFromSet(Span<const Pose2>(set.data(), set.size())).isOk());
  // Beacon A alone: both mirror poses explain the detection about equally well.
  auto r1 = pf->correct(s.beacons(), Span<const PolarPose>(s.sol_a, 2));
  ASSERT_TRUE(r1.isOk());
  EXPECT_TRUE(r1.value().applied);
  EXPECT_EQ(r1.value().candidate_beacons, 2u);
  const double w_truth_1 = weightNear(*pf, s.truth, 0.6);
  const double w_mirror_1 = weightNear(*pf, s.mirror, 0.6);
  EXPECT_GT(w_truth_1, 0.25);
  EXPECT_GT(w_mirror_1, 0.25);
  EXPECT_LT(r1.value().ess, 2000.0);
  // Beacon B disambiguates.
  auto r2 = pf->correct(s.beacons(), Span<const PolarPose>(s.sol_b, 2));
  ASSERT_TRUE(r2.isOk());
  EXPECT_GT(weightNear(*pf, s.truth, 0.6), 0.99);
  FilterEstimate e;
  ASSERT_TRUE(pf->estimate(&e).isOk());
  EXPECT_LT(dist(e.mode.pose, s.truth), 0.1);
  EXPECT_LT(std::fabs(test::wrap(e.mode.pose.yaw_rad - s.truth.yaw_rad)), 0.05);
  EXPECT_GT(e.mode.weight, 0.9);
  EXPECT_TRUE(allFinite(*pf));
  // Resampling now keeps (almost) only the right cluster.
  pf->resample();
  EXPECT_GT(weightNear(*pf, s.truth, 0.6), 0.98);
  EXPECT_TRUE(allFinite(*pf));
}

TEST(ParticleFilterCorrect, GatesRangeIncidenceAndFieldOfView) {
  const Pose2 beacon{0.0, 0.0, 0.0};
  const Pose2 good = facing(beacon, 5.0, 0.3);
  Pose2 far = facing(beacon, 40.0, 0.3);  // beyond max_range_m (30)
  Pose2 behind = good;                    // looking away from the sign
  behind.yaw_rad = test::wrap(good.yaw_rad + M_PI);
  // Behind the sign's plane (bearing ~ 3), but facing it: |bearing| > max_incidence.
  Pose2 back = test::poseFromPolar({5.0, 3.0, test::wrap(3.0 + M_PI)}, beacon);
  const Pose2 set[4] = {good, far, behind, back};
  auto pf = std::make_unique<ParticleFilter>();
  ParticleFilterConfig c = quietConfig(4);
  c.likelihood_floor = 1e-9;
  ASSERT_TRUE(pf->configure(c).isOk());
  ASSERT_TRUE(pf->initFromSet(set).isOk());
  // Solutions that each of the poses would produce: only `good` passes the gates.
  const PolarPose sols[4] = {
      polarOf(good, beacon), polarOf(far, beacon), polarOf(behind, beacon), {5.0, 1.5, 0.0}};
  auto r = pf->correct(Span<const Pose2>(&beacon, 1), sols);
  ASSERT_TRUE(r.isOk());
  EXPECT_GT(pf->weight(0), 0.999);
  EXPECT_NEAR(pf->logWeight(1), pf->logWeight(2), 1e-9);  // both at the floor
  EXPECT_NEAR(pf->logWeight(1) - pf->logWeight(0), std::log(1e-9), 1e-6);
  EXPECT_NEAR(pf->logWeight(3), pf->logWeight(1), 1e-9);
}

TEST(ParticleFilterCorrect, UsesTheGaussianInRangeBearingHeadingWithSigmaSquared) {
  const Pose2 beacon{2.0, 1.0, 0.7};
  const PolarPose meas{6.0, 0.1, test::wrap(0.1 + M_PI + 0.05)};
  // Two particles offset from the measured pose by known polar errors.
  const PolarPose p0 = meas;
  const PolarPose p1{6.0 + 0.1, 0.1 - 0.05, test::wrap(meas.heading_rad + 0.08)};
  const Pose2 set[2] = {test::poseFromPolar(p0, beacon), test::poseFromPolar(p1, beacon)};
  auto pf = std::make_unique<ParticleFilter>();
  ParticleFilterConfig c = quietConfig(2);
  c.sigma_range_m = 0.2, c.sigma_bearing_rad = 0.1, c.sigma_heading_rad = 0.04;
  ASSERT_TRUE(pf->configure(c).isOk());
  ASSERT_TRUE(pf->initFromSet(set).isOk());
  ASSERT_TRUE(pf->correct(Span<const Pose2>(&beacon, 1), Span<const PolarPose>(&meas, 1)).isOk());
  const double expected =
      -(0.1 * 0.1 / (2 * 0.04) + 0.05 * 0.05 / (2 * 0.01) + 0.08 * 0.08 / (2 * 0.0016));
  EXPECT_NEAR(pf->logWeight(1) - pf->logWeight(0), expected, 2e-4);  // float kernel
}

TEST(ParticleFilterCorrect, HeadingDifferenceIsWrappedAcrossPi) {
  // Beacon facing +x; the robot straight in front looks back at it (heading ~ +-pi).
  const Pose2 beacon{0.0, 0.0, 0.0};
  const Pose2 a{5.0, 0.0, M_PI - 0.01};
  const Pose2 b{5.0, 0.0, -M_PI + 0.01};
  const Pose2 set[2] = {a, b};
  auto pf = std::make_unique<ParticleFilter>();
  ASSERT_TRUE(pf->configure(quietConfig(2)).isOk());
  ASSERT_TRUE(pf->initFromSet(set).isOk());
  const PolarPose meas{5.0, 0.0, M_PI};
  ASSERT_TRUE(pf->correct(Span<const Pose2>(&beacon, 1), Span<const PolarPose>(&meas, 1)).isOk());
  EXPECT_NEAR(pf->weight(0), 0.5, 1e-4);  // both 0.01 rad away, not 2 pi - 0.01
}

TEST(ParticleFilterCorrect, BadMeasurementsAreIgnoredAndCounted) {
  MirrorScene s;
  auto pf = std::make_unique<ParticleFilter>();
  ASSERT_TRUE(pf->configure(quietConfig(100)).isOk());
  ASSERT_TRUE(pf->initAtPose(s.truth, 0.1, 0.05).isOk());
  const PolarPose nan_only[2] = {{NAN, 0.0, 0.0}, {1.0, INFINITY, 0.0}};
  auto r = pf->correct(s.beacons(), nan_only);
  EXPECT_FALSE(r.isOk());
  EXPECT_EQ(pf->counters().ignored_solutions, 2u);
  EXPECT_FALSE(pf->correct(Span<const Pose2>(), Span<const PolarPose>(s.sol_a, 2)).isOk());
  // Mixed: 6 solutions (2 too many), one NaN, one behind the sign (|bearing| >= pi/2).
  const PolarPose mixed[6] = {s.sol_a[0], {NAN, 0, 0}, {3.0, 2.0, 0.0},
                              s.sol_a[1], s.sol_a[0],  s.sol_a[1]};
  const Pose2 beacons[3] = {s.a, {NAN, 0.0, 0.0}, s.b};
  auto r2 = pf->correct(beacons, mixed);
  ASSERT_TRUE(r2.isOk());
  EXPECT_EQ(r2.value().solutions_used, 4u);
  EXPECT_EQ(pf->counters().ignored_solutions, 4u);
  EXPECT_EQ(pf->counters().ignored_beacons, 1u);
  EXPECT_TRUE(allFinite(*pf));
}

TEST(ParticleFilterCorrect, CostDoesNotGrowWithFarBeacons) {
  MirrorScene s;
  std::vector<Pose2> map = {s.a, s.b};
  for (int i = 0; i < 200; ++i) map.push_back({100.0 + i, -300.0, 0.0});  // far away
  auto pf = std::make_unique<ParticleFilter>();
  ASSERT_TRUE(pf->configure(quietConfig(500)).isOk());
  ASSERT_TRUE(pf->initAtPose(s.truth, 0.3, 0.1).isOk());
  auto r =
      pf->correct(Span<const Pose2>(map.data(), map.size()), Span<const PolarPose>(s.sol_a, 2));
  ASSERT_TRUE(r.isOk());
  EXPECT_EQ(r.value().candidate_beacons, 2u);
}

TEST(ParticleFilterCorrect, UnderflowKeepsThePriorAndIsCounted) {
  MirrorScene s;
  auto pf = std::make_unique<ParticleFilter>();
  ParticleFilterConfig c = quietConfig(500);
  ASSERT_TRUE(pf->configure(c).isOk());
  ASSERT_TRUE(pf->initAtPose(s.truth, 0.05, 0.02).isOk());
  // A detection no particle can explain: 12 m range with the robot only 4 m away.
  const PolarPose impossible{12.0, 0.1, test::wrap(0.1 + M_PI)};
  const std::uint64_t before = pf->stateHash();
  auto r = pf->correct(s.beacons(), Span<const PolarPose>(&impossible, 1));
  ASSERT_TRUE(r.isOk());
  EXPECT_FALSE(r.value().applied);
  EXPECT_EQ(pf->counters().underflow_events, 1u);
  EXPECT_EQ(pf->counters().corrections, 0u);
  EXPECT_EQ(pf->stateHash(), before);
  EXPECT_DOUBLE_EQ(pf->ess(), 500.0);
  EXPECT_TRUE(allFinite(*pf));
  FilterEstimate e;
  ASSERT_TRUE(pf->estimate(&e).isOk());
  EXPECT_LT(dist(e.mean.pose, s.truth), 0.05);
  // The same detection against particles that all lie outside every gate: also underflow.
  ASSERT_TRUE(pf->initAtPose({500.0, 500.0, 0.0}, 1.0, 0.1).isOk());
  auto r2 = pf->correct(s.beacons(), Span<const PolarPose>(s.sol_a, 2));
  ASSERT_TRUE(r2.isOk());
  EXPECT_FALSE(r2.value().applied);
  EXPECT_EQ(pf->counters().underflow_events, 2u);
  EXPECT_TRUE(allFinite(*pf));
}

// --- resampling --------------------------------------------------------------------------------

// Chi-square statistic of resampled copy counts against N * w, pooled over R repetitions.
double chiSquare(ResampleMethod method, int* dof) {
  const std::size_t n = 400;
  auto pf = std::make_unique<ParticleFilter>();
  ParticleFilterConfig c = quietConfig(n);
  c.resample_method = method;
  c.seed = method == ResampleMethod::kMultinomial ? 5 : 6;
  EXPECT_TRUE(pf->configure(c).isOk());
  // 8 groups of 50 particles with weights proportional to 1..8 (particles tagged by x = group),
  // in shuffled order (a periodic order would make systematic resampling's counts 0-or-50 per
  // group: unbiased, but not what a chi-square test models).
  std::vector<Pose2> set;
  std::vector<double> lw;
  std::vector<int> groups;
  for (std::size_t i = 0; i < n; ++i) groups.push_back(static_cast<int>(i % 8));
  Rng shuffle(77);
  for (std::size_t i = n - 1; i > 0; --i)
    std::swap(groups[i], groups[shuffle.below(static_cast<std::uint32_t>(i + 1))]);
  for (std::size_t i = 0; i < n; ++i) {
    const int g = groups[i];
    set.push_back({static_cast<double>(g), 0.0, 0.0});
    lw.push_back(std::log(1.0 + g));
  }
  const int reps = 200;
  double counts[8] = {};
  for (int r = 0; r < reps; ++r) {
    EXPECT_TRUE(pf->initFromSet(Span<const Pose2>(set.data(), n)).isOk());
    EXPECT_TRUE(pf->setLogWeights(Span<const double>(lw.data(), n)).isOk());
    pf->resample();
    for (std::size_t i = 0; i < n; ++i) counts[static_cast<int>(pf->particle(i).x_m)] += 1.0;
  }
  double chi2 = 0.0;
  for (int g = 0; g < 8; ++g) {
    const double expected = reps * static_cast<double>(n) * (1.0 + g) / 36.0;
    chi2 += (counts[g] - expected) * (counts[g] - expected) / expected;
  }
  *dof = 7;
  return chi2;
}

TEST(ParticleFilterResample, MultinomialIsUnbiasedChiSquare) {
  int dof = 0;
  const double chi2 = chiSquare(ResampleMethod::kMultinomial, &dof);
  EXPECT_LT(chi2, 24.32);  // chi-square(7) at p = 0.001
  EXPECT_GT(chi2, 0.0);
}

TEST(ParticleFilterResample, SystematicIsUnbiasedChiSquare) {
  int dof = 0;
  EXPECT_LT(chiSquare(ResampleMethod::kSystematic, &dof), 24.32);
}

TEST(ParticleFilterResample, MultinomialCopiesHaveBinomialSpread) {
  // One particle with weight 1/2 among 1000: its copy count is Binomial(1000, 0.5) per draw.
  const std::size_t n = 1000;
  auto pf = std::make_unique<ParticleFilter>();
  ASSERT_TRUE(pf->configure(quietConfig(n)).isOk());
  std::vector<Pose2> set(n, Pose2{0.0, 0.0, 0.0});
  set[0].x_m = 1.0;
  std::vector<double> lw(n, 0.0);
  lw[0] = std::log(static_cast<double>(n - 1));
  double s = 0, ss = 0;
  const int reps = 300;
  for (int r = 0; r < reps; ++r) {
    ASSERT_TRUE(pf->initFromSet(Span<const Pose2>(set.data(), n)).isOk());
    ASSERT_TRUE(pf->setLogWeights(Span<const double>(lw.data(), n)).isOk());
    EXPECT_NEAR(pf->ess(), 4.0 * n / (n + 2.0) * 0.999, 0.1);  // (sum w)^2 / sum w^2
    pf->resample();
    double k = 0;
    for (std::size_t i = 0; i < n; ++i) k += pf->particle(i).x_m;
    s += k, ss += k * k;
  }
  const double mean = s / reps;
  const double sd = std::sqrt(ss / reps - mean * mean);
  EXPECT_NEAR(mean, 500.0, 3.0);
  EXPECT_NEAR(sd, std::sqrt(250.0), 3.0);
}

TEST(ParticleFilterResample, EssTriggersAtTheConfiguredFraction) {
  const std::size_t n = 100;
  auto pf = std::make_unique<ParticleFilter>();
  ParticleFilterConfig c = quietConfig(n);
  c.resample_ess_fraction = 0.5;
  ASSERT_TRUE(pf->configure(c).isOk());
  ASSERT_TRUE(pf->initAtPose({}, 1.0, 1.0).isOk());
  EXPECT_FALSE(pf->resampleIfNeeded());  // ESS = N
  // k particles with weight 1, the rest 0: ESS = k exactly.
  for (std::size_t k : {60u, 51u, 49u, 10u}) {
    std::vector<double> lw(n, -INFINITY);
    for (std::size_t i = 0; i < k; ++i) lw[i] = 0.0;
    ASSERT_TRUE(pf->setLogWeights(Span<const double>(lw.data(), n)).isOk());
    EXPECT_NEAR(pf->ess(), static_cast<double>(k), 1e-9);
    const std::uint64_t before = pf->counters().resamples;
    EXPECT_EQ(pf->resampleIfNeeded(), k < 50) << k;
    EXPECT_EQ(pf->counters().resamples, before + (k < 50 ? 1 : 0));
  }
  EXPECT_DOUBLE_EQ(pf->ess(), 100.0);
  const double nan_w[1] = {NAN};
  EXPECT_FALSE(pf->setLogWeights(nan_w).isOk());
}

// --- estimate ----------------------------------------------------------------------------------

TEST(ParticleFilterEstimate, ModeFindsTheHeavierOfTwoClusters) {
  auto pf = std::make_unique<ParticleFilter>();
  ASSERT_TRUE(pf->configure(quietConfig(1000)).isOk());
  std::vector<Pose2> set;
  Rng rng(9);
  for (int i = 0; i < 1000; ++i) {
    const bool heavy = i < 600;
    const Pose2 c = heavy ? Pose2{5.0, 5.0, 3.1} : Pose2{-5.0, 0.0, 0.0};
    set.push_back({c.x_m + rng.normal(0.0, 0.1), c.y_m + rng.normal(0.0, 0.1),
                   test::wrap(c.yaw_rad + rng.normal(0.0, 0.05))});
  }
  ASSERT_TRUE(pf->initFromSet(Span<const Pose2>(set.data(), set.size())).isOk());
  FilterEstimate e;
  ASSERT_TRUE(pf->estimate(&e).isOk());
  EXPECT_NEAR(e.mean.pose.x_m, 0.6 * 5 - 0.4 * 5, 0.05);  // the mean sits between the modes
  EXPECT_NEAR(e.mode.pose.x_m, 5.0, 0.05);
  EXPECT_NEAR(e.mode.pose.y_m, 5.0, 0.05);
  EXPECT_NEAR(std::fabs(e.mode.pose.yaw_rad), 3.1, 0.05);
  EXPECT_NEAR(e.mode.weight, 0.6, 0.02);
  EXPECT_GT(e.mode.count, 550u);
  EXPECT_NEAR(std::sqrt(e.mode.covariance(0, 0)), 0.1, 0.02);
  EXPECT_NEAR(std::sqrt(e.mode.covariance(2, 2)), 0.05, 0.01);
  EXPECT_GT(e.mean.covariance(0, 0), 20.0);
  EXPECT_EQ(pf->counters().cluster_overflow, 0u);
}

// --- robustness: kidnapping --------------------------------------------------------------------

// The robot tracks at P0 (sign C in view), then is carried to the mirror scene's truth, where it
// sees A and B. With augmented MCL the filter re-localises; without, it stays lost.
// from_detection: injection draws from the poses the kidnapped detections allow (sensor
// resetting, setInjectionPoses) instead of uniformly over the region.
double kidnapError(bool augmented, int* steps_to_recover, bool from_detection = false) {
  MirrorScene s;
  const Pose2 c_sign{-6.0, 6.0, -0.5};
  const Pose2 p0 = facing(c_sign, 4.0, 0.2);
  const Pose2 map[3] = {s.a, s.b, c_sign};
  auto pf = std::make_unique<ParticleFilter>();
  ParticleFilterConfig c;
  c.num_particles = 5000;
  c.seed = 21;
  c.wheel_noise = {0.3, 0.3};
  c.sigma_range_m = 0.3, c.sigma_bearing_rad = 0.15, c.sigma_heading_rad = 0.15;
  if (augmented) {
    c.alpha_slow = 0.05, c.alpha_fast = 0.5;
    c.injection_region = {-8.0, -8.0, 8.0, 8.0};
  }
  EXPECT_TRUE(pf->configure(c).isOk());
  EXPECT_TRUE(pf->initAtPose(p0, 0.2, 0.1).isOk());
  const PolarPose sol_c = polarOf(p0, c_sign);
  for (int k = 0; k < 20; ++k) {  // tracking
    EXPECT_TRUE(pf->predictDt(0.0, 0.0, 0.1, OdometrySource::kWheel).isOk());
    EXPECT_TRUE(pf->correct(map, Span<const PolarPose>(&sol_c, 1)).isOk());
    pf->resampleIfNeeded();
  }
  FilterEstimate e;
  EXPECT_TRUE(pf->estimate(&e).isOk());
  EXPECT_LT(dist(e.mode.pose, p0), 0.3);
  *steps_to_recover = -1;
  for (int k = 0; k < 150; ++k) {  // kidnapped to s.truth
    EXPECT_TRUE(pf->predictDt(0.0, 0.0, 0.1, OdometrySource::kWheel).isOk());
    EXPECT_TRUE(pf->correct(map, Span<const PolarPose>(s.sol_a, 2)).isOk());
    EXPECT_TRUE(pf->correct(map, Span<const PolarPose>(s.sol_b, 2)).isOk());
    if (from_detection) {
      Pose2 allowed[6];
      std::size_t n = 0;
      for (const Pose2& b : map)
        for (const PolarPose& q : s.sol_b) allowed[n++] = test::poseFromPolar(q, b);
      EXPECT_TRUE(pf->setInjectionPoses(Span<const Pose2>(allowed, n), 0.2, 0.05).isOk());
    }
    pf->resampleIfNeeded();
    EXPECT_TRUE(allFinite(*pf));
    EXPECT_TRUE(pf->estimate(&e).isOk());
    if (*steps_to_recover < 0 && dist(e.mode.pose, s.truth) < 0.5 && e.mode.weight > 0.5)
      *steps_to_recover = k + 1;
  }
  if (augmented) {
    EXPECT_GT(pf->counters().injected_particles, 0u);
  }
  return dist(e.mode.pose, s.truth);
}

TEST(ParticleFilterRobustness, AugmentedMclRecoversFromKidnapping) {
  int steps = 0;
  const double err = kidnapError(true, &steps);
  EXPECT_LT(err, 0.5);
  EXPECT_GT(steps, 0);
  RecordProperty("steps_to_recover", steps);
}

TEST(ParticleFilterRobustness, InjectionFromTheDetectionRecoversInAFewSteps) {
  int uniform_steps = 0, sensor_steps = 0;
  (void)kidnapError(true, &uniform_steps);
  const double err = kidnapError(true, &sensor_steps, true);
  EXPECT_LT(err, 0.5);
  EXPECT_GT(sensor_steps, 0);
  EXPECT_LE(sensor_steps, 3);
  EXPECT_LT(sensor_steps, uniform_steps);
  RecordProperty("steps_uniform", uniform_steps);
  RecordProperty("steps_from_detection", sensor_steps);
}

TEST(ParticleFilterRobustness, InjectionPosesAreValidated) {
  auto pf = std::make_unique<ParticleFilter>();
  ASSERT_TRUE(pf->configure(ParticleFilterConfig{}).isOk());
  const Pose2 ok[1] = {{1.0, 2.0, 0.5}};
  const Pose2 nan[1] = {{NAN, 2.0, 0.5}};
  EXPECT_TRUE(pf->setInjectionPoses(Span<const Pose2>(ok, 1), 0.2, 0.05).isOk());
  EXPECT_FALSE(pf->setInjectionPoses(Span<const Pose2>(nan, 1), 0.2, 0.05).isOk());
  EXPECT_FALSE(pf->setInjectionPoses(Span<const Pose2>(ok, 1), -1.0, 0.05).isOk());
  static Pose2 many[limits::kMaxBeacons * limits::kMaxP3PSolutions + 1];
  EXPECT_FALSE(pf->setInjectionPoses(Span<const Pose2>(many, std::size(many)), 0.2, 0.05).isOk());
  EXPECT_TRUE(pf->setInjectionPoses(Span<const Pose2>(), 0.2, 0.05).isOk());
}

TEST(ParticleFilterRobustness, WithoutInjectionTheKidnappedFilterStaysLost) {
  int steps = 0;
  EXPECT_GT(kidnapError(false, &steps), 2.0);
  EXPECT_EQ(steps, -1);
}

// --- allocation ---------------------------------------------------------------------------------

// --- negative information (correctUnseen: an addition to the paper's filter) ---------------------

// One particle per pose, equal weights; then one frame showing `detections` signs.
std::unique_ptr<ParticleFilter> unseenFilter(const Pose2* poses, std::size_t n, double likelihood) {
  auto pf = std::make_unique<ParticleFilter>();
  ParticleFilterConfig c;
  c.unseen_likelihood = likelihood;
  EXPECT_TRUE(pf->configure(c).isOk());
  EXPECT_TRUE(pf->initFromSet(Span<const Pose2>(poses, n)).isOk());
  return pf;
}

TEST(ParticleFilterUnseen, ParticlesThatShouldSeeASignLoseWeightOthersDoNot) {
  const Pose2 sign{0.0, 0.0, 0.0};  // faces +x
  const Pose2 poses[6] = {
      facing(sign, 3.0, 0.3),              // in the zone
      facing(sign, 5.5, -0.5),             // in the zone
      {3.0, 0.0, 0.0},                     // 3 m in front, looking away
      facing(sign, 7.0, 0.0),              // beyond unseen_max_range_m (6 m)
      facing(sign, 3.0, 1.2),              // incidence 1.2 rad > 1.0
      {3.0, 0.0, test::wrap(M_PI + 0.6)},  // the sign 0.6 rad off the axis (> 0.45)
  };
  auto pf = unseenFilter(poses, 6, 0.25);
  const auto r = pf->correctUnseen(Span<const Pose2>(&sign, 1), 0);
  ASSERT_TRUE(r.isOk());
  EXPECT_TRUE(r.value().applied);
  EXPECT_EQ(r.value().candidate_beacons, 1u);
  for (int i = 2; i < 6; ++i) {
    EXPECT_NEAR(pf->weight(0) / pf->weight(i), 0.25, 1e-12) << i;
    EXPECT_NEAR(pf->weight(1) / pf->weight(i), 0.25, 1e-12) << i;
  }
  EXPECT_NEAR(pf->weight(0) * 2.0 + pf->weight(2) * 4.0, 1.0, 1e-12);
  EXPECT_EQ(pf->counters().unseen_corrections, 1u);
  // The ESS follows the new weights: 1 / (2 (1/18)^2 + 4 (4/18)^2) = 324 / 66.
  EXPECT_NEAR(pf->ess(), 324.0 / 66.0, 1e-9);
}

TEST(ParticleFilterUnseen, ADetectionInTheFrameExplainsOneExpectedSign) {
  const Pose2 signs[2] = {{0.0, 0.0, 0.0}, {0.0, 1.0, 0.0}};
  // Particle 0 expects both signs (3.0 m away, in view); particle 1 only the first (5.7 m; the
  // second is 6.04 m away, beyond unseen_max_range_m); particle 2 neither (looking away).
  const Pose2 poses[3] = {{3.0, 0.5, M_PI}, {5.5, -1.5, std::atan2(1.5, -5.5)}, {3.0, 0.5, 0.0}};
  auto pf = unseenFilter(poses, 3, 0.5);
  // One sign seen: only particle 0 misses one.
  const auto r = pf->correctUnseen(Span<const Pose2>(signs, 2), 1);
  ASSERT_TRUE(r.isOk());
  EXPECT_TRUE(r.value().applied);
  EXPECT_NEAR(pf->weight(0) / pf->weight(1), 0.5, 1e-12);
  EXPECT_NEAR(pf->weight(1) / pf->weight(2), 1.0, 1e-12);
  // Two signs seen: nobody misses one, nothing changes (bit for bit).
  const std::uint64_t h = pf->stateHash();
  const auto r2 = pf->correctUnseen(Span<const Pose2>(signs, 2), 2);
  ASSERT_TRUE(r2.isOk());
  EXPECT_FALSE(r2.value().applied);
  EXPECT_EQ(pf->stateHash(), h);
}

TEST(ParticleFilterUnseen, NoInformationOrDisabledLeavesTheWeightsUntouched) {
  const Pose2 sign{0.0, 0.0, 0.0};
  const Pose2 all_in[2] = {facing(sign, 3.0, 0.1), facing(sign, 4.0, -0.1)};
  auto pf = unseenFilter(all_in, 2, 0.3);
  std::uint64_t h = pf->stateHash();
  auto r = pf->correctUnseen(Span<const Pose2>(&sign, 1), 0);  // both miss it: same factor
  ASSERT_TRUE(r.isOk());
  EXPECT_FALSE(r.value().applied);
  EXPECT_EQ(pf->stateHash(), h);
  const Pose2 mixed[2] = {facing(sign, 3.0, 0.1), {3.0, 0.0, 0.0}};
  auto off = unseenFilter(mixed, 2, 1.0);  // disabled
  h = off->stateHash();
  r = off->correctUnseen(Span<const Pose2>(&sign, 1), 0);
  ASSERT_TRUE(r.isOk());
  EXPECT_FALSE(r.value().applied);
  EXPECT_EQ(off->stateHash(), h);
  EXPECT_EQ(off->counters().unseen_corrections, 0u);
  auto empty = std::make_unique<ParticleFilter>();
  EXPECT_TRUE(empty->configure(ParticleFilterConfig{}).isOk());
  EXPECT_FALSE(empty->correctUnseen(Span<const Pose2>(&sign, 1), 0).isOk());
}

// A filter that tracked the mirror scene's truth (w_slow settled), then lost it: the injection
// probability is high.
std::unique_ptr<ParticleFilter> collapsedFilter(const MirrorScene& s) {
  auto pf = std::make_unique<ParticleFilter>();
  ParticleFilterConfig c;
  c.num_particles = 2000;
  c.alpha_slow = 0.05, c.alpha_fast = 0.5, c.injection_region = {-8, -8, 8, 8};
  EXPECT_TRUE(pf->configure(c).isOk());
  EXPECT_TRUE(pf->initAtPose(s.truth, 0.1, 0.05).isOk());
  for (int k = 0; k < 100; ++k) {  // w_slow settles on the tracking likelihood
    (void)pf->correct(s.beacons(), Span<const PolarPose>(s.sol_a, 2));
    (void)pf->resampleIfNeeded();
  }
  EXPECT_TRUE(pf->initAtPose({7.0, 7.0, 0.0}, 0.1, 0.05).isOk());
  for (int k = 0; k < 2; ++k) (void)pf->correct(s.beacons(), Span<const PolarPose>(s.sol_a, 2));
  EXPECT_GT(pf->injectionProbability(), 0.3);
  return pf;
}

TEST(ParticleFilterUnseen, ResamplingWithoutInjectionInjectsNothing) {
  MirrorScene s;
  auto pf = collapsedFilter(s);
  pf->resample(false);
  EXPECT_EQ(pf->counters().injected_particles, 0u);
  EXPECT_GT(pf->injectionProbability(), 0.1);  // still pending for the next detection
  EXPECT_TRUE(pf->resampleIfNeeded(true));
  EXPECT_GT(pf->counters().injected_particles, 0u);
}

TEST(ParticleFilterRobustness, WeightedInjectionPosesAreDrawnInProportion) {
  MirrorScene s;
  auto pf = collapsedFilter(s);
  const Pose2 poses[3] = {{-5.0, 0.0, 0.0}, {0.0, -5.0, 1.0}, {5.0, -5.0, 2.0}};
  const double weights[3] = {3.0, 1.0, 0.0};
  const double bad_count[2] = {1.0, 1.0};
  const double bad_negative[3] = {1.0, -1.0, 1.0};
  const double all_zero[3] = {0.0, 0.0, 0.0};
  const Span<const Pose2> ps(poses, 3);
  EXPECT_FALSE(pf->setInjectionPoses(ps, Span<const double>(bad_count, 2), 0.1, 0.05).isOk());
  EXPECT_FALSE(pf->setInjectionPoses(ps, Span<const double>(bad_negative, 3), 0.1, 0.05).isOk());
  EXPECT_FALSE(pf->setInjectionPoses(ps, Span<const double>(all_zero, 3), 0.1, 0.05).isOk());
  ASSERT_TRUE(pf->setInjectionPoses(ps, Span<const double>(weights, 3), 0.1, 0.05).isOk());
  pf->resample();
  const double injected = static_cast<double>(pf->counters().injected_particles);
  ASSERT_GT(injected, 400.0);
  double near[3] = {0.0, 0.0, 0.0};
  for (std::size_t i = 0; i < pf->size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (dist(pf->particle(i), poses[k]) < 0.6) near[k] += 1.0;
  // 3 : 1 : 0 within binomial noise (sd of the first share ~ sqrt(0.1875 / injected) < 0.022).
  EXPECT_NEAR(near[0] / injected, 0.75, 0.07);
  EXPECT_NEAR(near[1] / injected, 0.25, 0.07);
  EXPECT_EQ(near[2], 0.0);
}

TEST(ParticleFilterAlloc, FullStepAllocatesNothing) {
  MirrorScene s;
  auto pf = std::make_unique<ParticleFilter>();
  ParticleFilterConfig c;
  c.num_particles = 2000;
  c.alpha_slow = 0.01, c.alpha_fast = 0.2, c.injection_region = {-8, -8, 8, 8};
  ASSERT_TRUE(pf->configure(c).isOk());
  ASSERT_TRUE(pf->initAtPose(s.truth, 0.3, 0.1).isOk());
  FilterEstimate e;
  std::int64_t t = 0;
  SIGNLOC_EXPECT_NO_ALLOCATIONS(for (int k = 0; k < 10; ++k) {
    t += 50000000;
    (void)pf->predict({0.0, 0.0, t}, OdometrySource::kWheel);
    (void)pf->correct(s.beacons(), Span<const PolarPose>(s.sol_a, 2));
    (void)pf->resampleIfNeeded();
    (void)pf->correctUnseen(s.beacons(), 1);
    pf->resample();
    (void)pf->estimate(&e);
  });
  EXPECT_GT(pf->counters().corrections, 0u);
}

}  // namespace
}  // namespace signloc
