#include "signloc/slam/fastslam.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "alloc_counter.hpp"

namespace signloc {
namespace {

double wrap(double a) {
  a = std::remainder(a, 2.0 * M_PI);
  return a <= -M_PI ? a + 2.0 * M_PI : a;
}

/// A synthetic drive: a circle of radius 6 m driven counter-clockwise at 0.5 m/s, four
/// identical signs outside it facing its centre, two laps. The odometry the filter gets has a
/// bias (v x 1.002, omega + 0.0005 rad/s) and white noise; each frame (10 Hz) sees the signs within
/// 7 m, 0.6 rad of the optical axis and 1.2 rad of the sign's normal, with noisy P3P solutions
/// and, every second detection, a wrong one (0.4 m and 0.5 rad off) listed first; one false
/// detection a third of the way.
struct Drive {
  std::vector<Pose2> signs;
  double radius_m = 6.0;
  double v_mps = 0.5;
  double duration_s = 2.0 * 2.0 * M_PI * 6.0 / 0.5;
};

Drive fourSigns() {
  Drive d;
  for (int k = 0; k < 4; ++k) {
    const double a = k * M_PI / 2.0 + 0.3;
    d.signs.push_back({8.5 * std::cos(a), 8.5 * std::sin(a), wrap(a + M_PI)});
  }
  return d;
}

struct RunResult {
  FixedVector<SlamSign, limits::kMaxSlamSigns> map;
  FastSlamCounters counters{};
  std::size_t detections = 0;
};

FastSlamConfig testConfig(std::size_t n, std::uint64_t seed) {
  FastSlamConfig c;
  c.num_particles = n;
  c.seed = seed;
  c.wheel_noise = {0.02, 0.02};
  return c;
}

void runDrive(const Drive& d, std::uint64_t seed, FastSlam* slam, RunResult* out) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double dt = 0.02;
  const double omega = d.v_mps / d.radius_m;
  Pose2 truth{d.radius_m, 0.0, M_PI / 2.0};  // on the circle, heading counter-clockwise
  ASSERT_TRUE(slam->initAtPose(truth).isOk());
  const int steps = static_cast<int>(d.duration_s / dt);
  std::size_t detections = 0;
  for (int step = 1; step <= steps; ++step) {
    truth.x_m += d.v_mps * dt * std::cos(truth.yaw_rad + 0.5 * omega * dt);
    truth.y_m += d.v_mps * dt * std::sin(truth.yaw_rad + 0.5 * omega * dt);
    truth.yaw_rad = wrap(truth.yaw_rad + omega * dt);
    const double v_meas = d.v_mps * 1.002 + 0.01 * n01(gen);
    const double w_meas = omega + 0.0005 + 0.01 * n01(gen);
    ASSERT_TRUE(slam->predictDt(v_meas, w_meas, dt, OdometrySource::kWheel).isOk());
    if (step % 5 != 0) continue;  // frames at 10 Hz
    const std::int64_t stamp_ns = static_cast<std::int64_t>(step) * 20'000'000;
    if (step == (steps / 15) * 5) {  // one false detection: a tentative sign, dropped after the window
      SlamObservation phantom;
      phantom.count = 1;
      phantom.range_m = 3.0;
      phantom.solutions[0] = {3.0, -1.0, 1.0, 3.0};
      ASSERT_TRUE(slam->observe(phantom, stamp_ns).isOk());
    }
    for (const Pose2& s : d.signs) {
      const double dx = s.x_m - truth.x_m, dy = s.y_m - truth.y_m;
      const double c = std::cos(truth.yaw_rad), sn = std::sin(truth.yaw_rad);
      const double xr = c * dx + sn * dy, yr = -sn * dx + c * dy;
      const double range = std::hypot(xr, yr);
      const double yaw_r = wrap(s.yaw_rad - truth.yaw_rad);
      // Incidence: the robot seen from the sign, against its normal.
      const double incidence = std::fabs(wrap(std::atan2(-dy, -dx) - s.yaw_rad));
      if (range > 7.0 || range < 1.0 || std::fabs(std::atan2(yr, xr)) > 0.6 || incidence > 1.2)
        continue;
      SlamObservation ob;
      ob.range_m = range;
      const double sp = 0.01 + 0.005 * range, sy = 0.005 * range + 0.01;
      const SignInRobotPose right{xr + sp * n01(gen), yr + sp * n01(gen), 1.0,
                                  wrap(yaw_r + sy * n01(gen))};
      if (detections % 2 == 0) ob.solutions[ob.count++] = {right.x_m + 0.4, right.y_m, 1.0,
                                                           wrap(right.yaw_rad + 0.5)};
      ob.solutions[ob.count++] = right;
      ++detections;
      ASSERT_TRUE(slam->observe(ob, stamp_ns).isOk());
    }
  }
  slam->exportMap(&out->map);
  out->counters = slam->counters();
  out->detections = detections;
}

TEST(FastSlam, MapsEachIdenticalSignOnceOverTwoLaps) {
  for (std::uint64_t seed : {1u, 2u}) {
    auto slam = std::make_unique<FastSlam>();
    ASSERT_TRUE(slam->configure(testConfig(100, seed)).isOk());
    const Drive d = fourSigns();
    RunResult r;
    runDrive(d, seed, slam.get(), &r);
    ASSERT_GT(r.detections, 100u);
    EXPECT_GE(r.counters.dropped_tentative, 100u) << "the false detection's sign, in each particle";
    EXPECT_GT(r.counters.resamples, 0u);
    ASSERT_EQ(r.map.size(), d.signs.size()) << "seed " << seed;
    for (const Pose2& t : d.signs) {
      double best = 1e9;
      const SlamSign* near = nullptr;
      for (const SlamSign& m : r.map) {
        const double e = std::hypot(m.mean(0) - t.x_m, m.mean(1) - t.y_m);
        if (e < best) {
          best = e;
          near = &m;
        }
      }
      ASSERT_NE(near, nullptr);
      // The signs first seen late in the first lap carry its heading drift (~0.03 rad at 8 m).
      EXPECT_LT(best, 0.30) << "seed " << seed << " sign at " << t.x_m << ", " << t.y_m;
      EXPECT_LT(std::fabs(wrap(near->mean(2) - t.yaw_rad)), 3.0 * M_PI / 180.0);
      EXPECT_NEAR(near->z_m, 1.0, 1e-9);
      EXPECT_GE(near->observations, 10u);
      EXPECT_GT(near->covariance(0, 0), 0.0);
    }
  }
}

TEST(FastSlam, StepsDoNotAllocate) {
  auto slam = std::make_unique<FastSlam>();
  FastSlamConfig c = testConfig(200, 3);
  c.sigma_heading_bias_rad_per_m = 0.002;  // the per-particle bias's path too
  c.sigma_turn_scale = 0.01;
  ASSERT_TRUE(slam->configure(c).isOk());
  ASSERT_TRUE(slam->initAtPose({0.0, 0.0, 0.0}).isOk());
  SlamObservation ob;
  ob.count = 2;
  ob.range_m = 4.0;
  ob.solutions[0] = {4.0, 0.5, 1.0, M_PI};
  ob.solutions[1] = {4.2, 0.4, 1.0, M_PI - 0.4};
  ASSERT_TRUE(slam->observe(ob, 0).isOk());  // maps start filling outside the scope
  auto in_scope = [&] {
    for (int i = 1; i <= 50; ++i) {
      (void)slam->predictDt(0.1, 0.01, 0.02, OdometrySource::kWheel);
      (void)slam->observe(ob, i * 100'000'000LL);
    }
  };
  SIGNLOC_EXPECT_NO_ALLOCATIONS(in_scope());
  FixedVector<SlamSign, limits::kMaxSlamSigns> map;
  SIGNLOC_EXPECT_NO_ALLOCATIONS(slam->exportMap(&map));
  EXPECT_TRUE(test::allocationCountingActive());
  EXPECT_EQ(slam->counters().observations, 51u);
  EXPECT_GE(map.size(), 1u);
}

TEST(FastSlam, OneSightingIsDroppedAfterTheWindow) {
  auto slam = std::make_unique<FastSlam>();
  FastSlamConfig c = testConfig(10, 4);
  c.min_export_observations = 1;
  c.tentative_window_s = 2.0;
  ASSERT_TRUE(slam->configure(c).isOk());
  ASSERT_TRUE(slam->initAtPose({0.0, 0.0, 0.0}).isOk());
  SlamObservation ob;
  ob.count = 1;
  ob.range_m = 3.0;
  ob.solutions[0] = {3.0, 0.0, 1.0, M_PI};
  ASSERT_TRUE(slam->observe(ob, 0).isOk());
  FixedVector<SlamSign, limits::kMaxSlamSigns> map;
  slam->exportMap(&map);
  EXPECT_EQ(map.size(), 1u);
  EXPECT_EQ(slam->dropTentative(1'900'000'000), 0u);
  EXPECT_EQ(slam->dropTentative(2'100'000'000), 10u);  // one per particle
  slam->exportMap(&map);
  EXPECT_EQ(map.size(), 0u);
  // A sign seen twice inside the window stays.
  ASSERT_TRUE(slam->observe(ob, 3'000'000'000).isOk());
  const auto second = slam->observe(ob, 3'100'000'000);
  ASSERT_TRUE(second.isOk());
  EXPECT_EQ(second.value().associated, 10u);
  EXPECT_EQ(slam->dropTentative(10'000'000'000), 0u);
  slam->exportMap(&map);
  ASSERT_EQ(map.size(), 1u);
  EXPECT_EQ(map[0].observations, 2u);
  // Two equal observations: the EKF halves the first one's covariance Q.
  const double sp = c.sigma_xy_m + c.sigma_xy_per_m * ob.range_m;
  EXPECT_NEAR(map[0].covariance(0, 0), 0.5 * sp * sp, 1e-12);
  EXPECT_NEAR(map[0].covariance(0, 1), 0.0, 1e-12);
}

TEST(FastSlam, FullMapsCountTheOverflow) {
  auto slam = std::make_unique<FastSlam>();
  ASSERT_TRUE(slam->configure(testConfig(4, 5)).isOk());
  ASSERT_TRUE(slam->initAtPose({0.0, 0.0, 0.0}).isOk());
  SlamObservation ob;
  ob.count = 1;
  ob.range_m = 3.0;
  for (std::size_t k = 0; k < limits::kMaxSlamSigns + 3; ++k) {
    ob.solutions[0] = {3.0, -10.0 + 2.0 * static_cast<double>(k), 1.0, M_PI};
    ASSERT_TRUE(slam->observe(ob, static_cast<std::int64_t>(k)).isOk());
  }
  EXPECT_EQ(slam->signs(0).size(), limits::kMaxSlamSigns);
  EXPECT_EQ(slam->counters().sign_overflow, 3u * 4u);
}

TEST(FastSlam, BadInputIsRejectedAndNamed) {
  auto slam = std::make_unique<FastSlam>();
  FastSlamConfig c;
  c.num_particles = limits::kMaxSlamParticles + 1;
  Status s = slam->configure(c);
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  EXPECT_NE(std::string(s.message()).find("num_particles"), std::string::npos);
  c = FastSlamConfig{};
  c.gate_mahalanobis_sq = std::nan("");
  s = slam->configure(c);
  EXPECT_NE(std::string(s.message()).find("gate_mahalanobis_sq"), std::string::npos);
  c = FastSlamConfig{};
  c.new_sign_log_likelihood = 1.0;
  EXPECT_FALSE(slam->configure(c).isOk());
  c = FastSlamConfig{};
  c.sigma_xy_m = 0.0;
  EXPECT_FALSE(slam->configure(c).isOk());
  c = FastSlamConfig{};
  c.min_export_observations = 0;
  EXPECT_FALSE(slam->configure(c).isOk());
  c = FastSlamConfig{};
  c.sigma_yaw_per_sqrt_rad = -0.1;
  s = slam->configure(c);
  EXPECT_NE(std::string(s.message()).find("sigma_yaw_per_sqrt_rad"), std::string::npos);
  c = FastSlamConfig{};
  c.sigma_xy_per_sqrt_m = std::nan("");
  EXPECT_FALSE(slam->configure(c).isOk());

  ASSERT_TRUE(slam->configure(FastSlamConfig{}).isOk());
  SlamObservation ob;
  ob.count = 1;
  ob.solutions[0] = {3.0, 0.0, 1.0, 0.0};
  EXPECT_FALSE(slam->observe(ob, 0).isOk()) << "not initialised";
  ASSERT_TRUE(slam->initAtPose({0.0, 0.0, 0.0}).isOk());
  EXPECT_FALSE(slam->initAtPose({std::nan(""), 0.0, 0.0}).isOk());
  ob.solutions[0].y_m = std::nan("");
  EXPECT_FALSE(slam->observe(ob, 0).isOk());
  ob.solutions[0].y_m = 0.0;
  ob.count = 0;
  EXPECT_FALSE(slam->observe(ob, 0).isOk());
  EXPECT_FALSE(slam->predictDt(std::nan(""), 0.0, 0.02, OdometrySource::kWheel).isOk());
  EXPECT_EQ(slam->predictDt(0.1, 0.0, 5.0, OdometrySource::kWheel).code(),
            StatusCode::kOutOfRange);
  EXPECT_EQ(slam->counters().rejected_dt, 1u);
  EXPECT_EQ(slam->counters().rejected_nonfinite, 3u);
  EXPECT_EQ(slam->counters().observations, 0u);
}

double spreadYaw(const FastSlam& slam) {
  double m = 0.0, m2 = 0.0;
  for (std::size_t i = 0; i < slam.size(); ++i) m += slam.particle(i).yaw_rad;
  m /= static_cast<double>(slam.size());
  for (std::size_t i = 0; i < slam.size(); ++i) m2 += std::pow(slam.particle(i).yaw_rad - m, 2);
  return std::sqrt(m2 / static_cast<double>(slam.size()));
}

TEST(FastSlam, TurnNoiseGrowsWithTheTurn) {
  // 90 deg turned in place at 0.6 rad/s: input noise alone spreads the headings by
  // 0.02 x sqrt(0.02 s x 2.6 s) = 0.005 rad; b = 0.05 rad/sqrt(rad) adds 0.05 x sqrt(pi/2).
  for (const double b : {0.0, 0.05}) {
    auto slam = std::make_unique<FastSlam>();
    FastSlamConfig c = testConfig(500, 9);
    c.sigma_yaw_per_sqrt_rad = b;
    ASSERT_TRUE(slam->configure(c).isOk());
    ASSERT_TRUE(slam->initAtPose({0.0, 0.0, 0.0}).isOk());
    const double omega = 0.6, dt = 0.02;
    for (int i = 0; i < static_cast<int>(M_PI / 2.0 / omega / dt); ++i)
      ASSERT_TRUE(slam->predictDt(0.0, omega, dt, OdometrySource::kWheel).isOk());
    const double expected = std::sqrt(0.02 * 0.02 * 2.6 * dt + b * b * M_PI / 2.0);
    EXPECT_NEAR(spreadYaw(*slam), expected, 0.15 * expected) << "b " << b;
  }
}

TEST(FastSlam, EachParticleKeepsItsHeadingBiasAndTurnScale) {
  // No white noise: 5 m driven and 0.5 rad turned, then two detections that weigh the particles
  // apart (their own headings map the sign differently) and resample. Every particle's heading
  // stays b_i x 5 m + (1 + k_i) x 0.5 rad: pose, bias and turn-scale error move together.
  auto slam = std::make_unique<FastSlam>();
  FastSlamConfig c = testConfig(100, 4);
  c.wheel_noise = {0.0, 0.0};
  c.sigma_heading_bias_rad_per_m = 0.01;
  c.sigma_turn_scale = 0.05;
  c.resample_ess_fraction = 1.0;
  ASSERT_TRUE(slam->configure(c).isOk());
  ASSERT_TRUE(slam->initAtPose({0.0, 0.0, 0.0}).isOk());
  double sum_b2 = 0.0, sum_k2 = 0.0;
  for (std::size_t i = 0; i < slam->size(); ++i) {
    sum_b2 += slam->headingBias(i) * slam->headingBias(i);
    sum_k2 += slam->turnScaleError(i) * slam->turnScaleError(i);
  }
  EXPECT_NEAR(std::sqrt(sum_b2 / 100.0), 0.01, 0.003);
  EXPECT_NEAR(std::sqrt(sum_k2 / 100.0), 0.05, 0.015);
  auto expectConsistent = [&](double driven_m, double turned_rad) {
    for (std::size_t i = 0; i < slam->size(); ++i)
      ASSERT_NEAR(slam->particle(i).yaw_rad,
                  slam->headingBias(i) * driven_m + (1.0 + slam->turnScaleError(i)) * turned_rad,
                  1e-9)
          << "particle " << i;
  };
  for (int i = 0; i < 50; ++i)
    ASSERT_TRUE(slam->predictDt(0.5, 0.0, 0.2, OdometrySource::kWheel).isOk());
  for (int i = 0; i < 10; ++i)
    ASSERT_TRUE(slam->predictDt(0.0, 0.25, 0.2, OdometrySource::kWheel).isOk());
  expectConsistent(5.0, 0.5);
  SlamObservation ob;
  ob.count = 1;
  ob.range_m = 3.0;
  ob.solutions[0] = {3.0, 0.0, 1.0, M_PI};
  ASSERT_TRUE(slam->observe(ob, 0).isOk());
  for (int i = 0; i < 5; ++i)
    ASSERT_TRUE(slam->predictDt(0.5, 0.0, 0.2, OdometrySource::kWheel).isOk());
  ob.solutions[0].x_m = 2.5;
  const auto r = slam->observe(ob, 100'000'000);
  ASSERT_TRUE(r.isOk());
  EXPECT_TRUE(r.value().resampled);
  expectConsistent(5.5, 0.5);
  // Resampling copies whole particles: more than one bias survives.
  double b_min = 1.0, b_max = -1.0;
  for (std::size_t i = 0; i < slam->size(); ++i) {
    b_min = std::min(b_min, slam->headingBias(i));
    b_max = std::max(b_max, slam->headingBias(i));
  }
  EXPECT_GT(b_max - b_min, 0.0);

  c.sigma_heading_bias_rad_per_m = -0.001;
  Status s = slam->configure(c);
  EXPECT_NE(std::string(s.message()).find("sigma_heading_bias_rad_per_m"), std::string::npos);
  c.sigma_heading_bias_rad_per_m = 0.0;
  c.sigma_turn_scale = std::nan("");
  s = slam->configure(c);
  EXPECT_NE(std::string(s.message()).find("sigma_turn_scale"), std::string::npos);
}

TEST(FastSlam, ProposalPullsThePosesOntoAKnownSign) {
  // A sign mapped from the start is seen again from the same place after odometry claims
  // 0.5 m of forward motion (motion sigma ~0.2 m, the sign's ~0.01 m). FastSLAM 2.0's proposal
  // gates with the motion's uncertainty and draws every particle back onto the sign; FastSLAM
  // 1.0 gates with the sign's alone, so most particles start a second sign.
  for (int proposal = 0; proposal < 2; ++proposal) {
    auto slam = std::make_unique<FastSlam>();
    FastSlamConfig c = testConfig(200, 4);
    c.proposal = proposal == 1;
    c.proposal_min_observations = 1;
    c.sigma_xy_per_sqrt_m = 0.3;
    c.sigma_xy_m = 0.01;
    c.sigma_xy_per_m = 0.0;
    ASSERT_TRUE(slam->configure(c).isOk());
    ASSERT_TRUE(slam->initAtPose({0.0, 0.0, 0.0}).isOk());
    SlamObservation ob;
    ob.count = 1;
    ob.range_m = 4.0;
    ob.solutions[0] = {4.0, 0.0, 1.0, M_PI};
    for (int k = 0; k < 10; ++k) {
      ASSERT_TRUE(slam->predictDt(0.0, 0.0, 0.02, OdometrySource::kWheel).isOk());
      ASSERT_TRUE(slam->observe(ob, k * 100'000'000LL).isOk());
    }
    for (int i = 0; i < 50; ++i)
      ASSERT_TRUE(slam->predictDt(0.5, 0.0, 0.02, OdometrySource::kWheel).isOk());
    ASSERT_TRUE(slam->observe(ob, 2'000'000'000LL).isOk());
    const FastSlamCounters& n = slam->counters();
    if (proposal == 1) {
      EXPECT_EQ(n.associations, 10u * c.num_particles);
      EXPECT_EQ(n.proposals, n.associations) << "each re-observation drew the pose";
      double mean = 0.0, m2 = 0.0;
      for (std::size_t i = 0; i < slam->size(); ++i) mean += slam->particle(i).x_m / 200.0;
      for (std::size_t i = 0; i < slam->size(); ++i)
        m2 += std::pow(slam->particle(i).x_m - mean, 2) / 200.0;
      EXPECT_LT(std::fabs(mean), 0.05);
      EXPECT_LT(std::sqrt(m2), 0.03) << "the sign's sigma, not the motion's";
    } else {
      EXPECT_EQ(n.proposals, 0u);
      EXPECT_LT(n.associations, 9u * c.num_particles + 40u);
    }
  }
}

TEST(FastSlam, ObservationKeepsTheUprightSolutions) {
  // A camera at 0.3 m looking along x_R; a sign 4 m ahead, 1 m up, facing the robot.
  const CameraExtrinsics extr = CameraExtrinsics::fromMounting(0.1, 0.0, 0.3, 0.0, 0.0);
  const SignPose sign{4.0, 0.5, 1.0, M_PI};
  const RigidTransform T_CE = extr.robot_from_camera.inverse() * sign.mapFromSign();
  PoseSolutions p3p;
  p3p.count = 2;
  p3p.solutions[0].R = T_CE.R;
  p3p.solutions[0].t = T_CE.t;
  // The second one lies on its back (y_E along the optical axis): not upright.
  RigidTransform tilted = T_CE;
  tilted.R = T_CE.R * Eigen::AngleAxisd(M_PI / 2.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  p3p.solutions[1].R = tilted.R;
  p3p.solutions[1].t = tilted.t;
  SlamObservation ob;
  EXPECT_EQ(slamObservationOf(p3p, extr, 0.25, &ob), 1u);
  ASSERT_EQ(ob.count, 1u);
  EXPECT_NEAR(ob.solutions[0].x_m, 4.0, 1e-9);
  EXPECT_NEAR(ob.solutions[0].y_m, 0.5, 1e-9);
  EXPECT_NEAR(ob.solutions[0].z_m, 1.0, 1e-9);
  EXPECT_NEAR(std::fabs(wrap(ob.solutions[0].yaw_rad - M_PI)), 0.0, 1e-9);
  EXPECT_NEAR(ob.range_m, T_CE.t.norm(), 1e-12);
}

TEST(FastSlam, StateBytesScaleWithParticlesAndSigns) {
  // Linear in N plus the proposal's one motion covariance.
  EXPECT_EQ(FastSlam::stateBytes(400, 12) - FastSlam::stateBytes(200, 12),
            FastSlam::stateBytes(200, 12) - FastSlam::stateBytes(0, 12));
  EXPECT_EQ(FastSlam::stateBytes(0, 12), sizeof(Eigen::Matrix3d));
  EXPECT_GT(FastSlam::stateBytes(200, 24), FastSlam::stateBytes(200, 12));
  EXPECT_LE(FastSlam::stateBytes(limits::kMaxSlamParticles, limits::kMaxSlamSigns),
            sizeof(FastSlam));
}

}  // namespace
}  // namespace signloc
