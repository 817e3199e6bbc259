#include "signloc/slam/slam_smoother.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>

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

using Map = FixedVector<SlamSign, limits::kMaxSlamSigns>;

/// A synthetic drive: two laps of a circle of radius 6 m at 0.5 m/s with four identical signs
/// outside it facing its centre. The wheels report omega + 0.003 v (a left/right radius mismatch:
/// 0.003 rad per metre); dead reckoning on them is the keyframes' guess (a filter's path that kept
/// the bias), and the handed map places each sign through the guess where it was first seen
/// (turned with the path). Each 10 Hz frame sees the signs within 7 m and 0.6 rad of the optical
/// axis with small P3P noise and, every second detection, a wrong solution listed first.
struct Scene {
  std::vector<Pose2> signs;
  Map handed;  ///< the signs through the guess at their first sighting
  SlamSign decoy;  ///< sign 0 through the wrong solution of its first two-solution detection
  bool has_decoy = false;
  std::size_t detections = 0;
};

constexpr double kHeadingBiasPerM = 0.003;

void drive(SlamSmoother* g, Scene* scene, std::uint64_t seed) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (int k = 0; k < 4; ++k) {
    const double a = k * M_PI / 2.0 + 0.3;
    scene->signs.push_back({8.5 * std::cos(a), 8.5 * std::sin(a), wrap(a + M_PI)});
  }
  std::vector<bool> seen(scene->signs.size(), false);
  const double dt = 0.02, v = 0.5, radius = 6.0, omega = v / radius;
  Pose2 truth{radius, 0.0, M_PI / 2.0};
  Pose2 guess = truth;
  ASSERT_TRUE(g->reset(truth).isOk());
  const int steps = static_cast<int>(2.0 * 2.0 * M_PI * radius / v / dt);
  for (int step = 1; step <= steps; ++step) {
    truth.x_m += v * dt * std::cos(truth.yaw_rad + 0.5 * omega * dt);
    truth.y_m += v * dt * std::sin(truth.yaw_rad + 0.5 * omega * dt);
    truth.yaw_rad = wrap(truth.yaw_rad + omega * dt);
    const double w_wheel = omega + kHeadingBiasPerM * v;  // the raw wheels' turn rate
    guess.x_m += v * dt * std::cos(guess.yaw_rad + 0.5 * w_wheel * dt);
    guess.y_m += v * dt * std::sin(guess.yaw_rad + 0.5 * w_wheel * dt);
    guess.yaw_rad = wrap(guess.yaw_rad + w_wheel * dt);
    g->addWheelMotion(v * dt, w_wheel * dt);
    if (g->wantsKeyframe()) {
      ASSERT_TRUE(g->addKeyframe(step * 20'000'000LL, guess).isOk());
    }
    if (step % 5 != 0) continue;
    bool keyframe = false;
    for (std::size_t j = 0; j < scene->signs.size(); ++j) {
      const Pose2& s = scene->signs[j];
      const double dx = s.x_m - truth.x_m, dy = s.y_m - truth.y_m;
      const double c = std::cos(truth.yaw_rad), sn = std::sin(truth.yaw_rad);
      const double xr = c * dx + sn * dy, yr = -sn * dx + c * dy;
      const double range = std::hypot(xr, yr);
      if (range > 7.0 || range < 1.0 || std::fabs(std::atan2(yr, xr)) > 0.6) continue;
      SlamObservation ob;
      ob.range_m = range;
      const SignInRobotPose right{xr + 0.01 * n01(gen), yr + 0.003 * n01(gen), 1.0,
                                  wrap(s.yaw_rad - truth.yaw_rad + 0.01 * n01(gen))};
      if (scene->detections % 2 == 0)
        ob.solutions[ob.count++] = {right.x_m + 0.4, right.y_m, 1.0, wrap(right.yaw_rad + 0.5)};
      ob.solutions[ob.count++] = right;
      ++scene->detections;
      if (!keyframe) {
        ASSERT_TRUE(g->addKeyframe(step * 20'000'000LL, guess).isOk());
        keyframe = true;
      }
      ASSERT_TRUE(g->addObservation(ob).isOk());
      if (j == 0 && ob.count == 2 && !scene->has_decoy) {
        const SignInRobotPose& w = ob.solutions[0];
        const double gc = std::cos(guess.yaw_rad), gs = std::sin(guess.yaw_rad);
        scene->decoy.mean = {guess.x_m + gc * w.x_m - gs * w.y_m, guess.y_m + gs * w.x_m + gc * w.y_m,
                             wrap(guess.yaw_rad + w.yaw_rad)};
        scene->decoy.covariance = Eigen::Vector3d(0.01, 0.01, 0.001).asDiagonal();
        scene->decoy.observations = 7;
        scene->has_decoy = true;
      }
      if (!seen[j]) {
        seen[j] = true;
        SlamSign* h = scene->handed.emplace_back();
        ASSERT_NE(h, nullptr);
        const double gc = std::cos(guess.yaw_rad), gs = std::sin(guess.yaw_rad);
        h->mean = {guess.x_m + gc * right.x_m - gs * right.y_m,
                   guess.y_m + gs * right.x_m + gc * right.y_m, wrap(guess.yaw_rad + right.yaw_rad)};
        h->covariance = Eigen::Vector3d(0.01, 0.01, 0.001).asDiagonal();
        h->observations = 1;
      }
    }
  }
}

double worstError(const Map& map, const std::vector<Pose2>& truth, double* worst_yaw) {
  double worst = 0.0;
  *worst_yaw = 0.0;
  for (const Pose2& t : truth) {
    double best = 1e9, yaw = 0.0;
    for (const SlamSign& m : map) {
      const double e = std::hypot(m.mean(0) - t.x_m, m.mean(1) - t.y_m);
      if (e < best) {
        best = e;
        yaw = std::fabs(wrap(m.mean(2) - t.yaw_rad));
      }
    }
    worst = std::max(worst, best);
    *worst_yaw = std::max(*worst_yaw, yaw);
  }
  return worst;
}

TEST(SlamSmoother, PlacesTheSignsWithTheCalibratedOdometry) {
  auto g = std::make_unique<SlamSmoother>();
  ASSERT_TRUE(g->configure(SlamSmootherConfig{}).isOk());
  Scene scene;
  drive(g.get(), &scene, 1);
  ASSERT_EQ(scene.handed.size(), 4u);
  ASSERT_GT(scene.detections, 200u);
  double yaw_before = 0.0;
  const double before = worstError(scene.handed, scene.signs, &yaw_before);
  EXPECT_GT(before, 0.5) << "premise: the handed map carries the path's heading bias";
  // The wheel-to-visual calibration that undoes the bias: omega = a0 v_w + a1 omega_w.
  OdometryCalibration cal;
  cal.a0 = -kHeadingBiasPerM;
  Map smoothed = scene.handed;
  ASSERT_TRUE(g->smooth(cal, &smoothed).isOk());
  double yaw_after = 0.0;
  const double after = worstError(smoothed, scene.signs, &yaw_after);
  EXPECT_LT(after, 0.03);
  EXPECT_LT(yaw_after, 0.01);
  EXPECT_EQ(g->counters().associated, scene.detections);
  EXPECT_EQ(g->counters().unassociated, 0u);
  EXPECT_GE(g->counters().last_iterations, 2);
  for (std::size_t j = 0; j < smoothed.size(); ++j) {
    EXPECT_EQ(smoothed[j].observations, 1u) << "counts are the filter's";
    EXPECT_GT(smoothed[j].covariance(0, 0), 0.0);
    EXPECT_LT(smoothed[j].covariance(0, 0), 0.25) << "the marginal in {M}: the start is the gauge";
    EXPECT_GT(smoothed[j].covariance.determinant(), 0.0);
    EXPECT_NEAR(smoothed[j].covariance(0, 1), smoothed[j].covariance(1, 0), 1e-15);
  }
  // The last keyframe's pose moved onto the truth's circle (radius 6 m).
  const Pose2 last = g->keyframe(g->keyframes() - 1);
  EXPECT_NEAR(std::hypot(last.x_m, last.y_m), 6.0, 0.05);
  // Without the calibration the two laps' loop closures still pull the map most of the way.
  Map uncalibrated = scene.handed;
  ASSERT_TRUE(g->smooth(OdometryCalibration{}, &uncalibrated).isOk());
  double yaw_uncal = 0.0;
  const double uncal = worstError(uncalibrated, scene.signs, &yaw_uncal);
  EXPECT_LT(uncal, before);
  EXPECT_GT(uncal, after) << "the calibration is applied to the raw steps";
}

TEST(SlamSmoother, EstimatesTheHeadingErrorPerMetreWithTheMap) {
  // The wheels' bias left in the odometry (identity calibration): with the heading term the
  // graph finds it (each step turns by t + k d) and places the signs as the calibrated run does.
  SlamSmootherConfig c;
  c.odom_heading_per_m_prior_sigma = 0.01;
  auto g = std::make_unique<SlamSmoother>();
  ASSERT_TRUE(g->configure(c).isOk());
  Scene scene;
  drive(g.get(), &scene, 1);
  Map with_k = scene.handed;
  ASSERT_TRUE(g->smooth(OdometryCalibration{}, &with_k).isOk());
  EXPECT_NEAR(g->headingBiasPerM(), -kHeadingBiasPerM, 0.0003);
  double yaw = 0.0;
  const double err_k = worstError(with_k, scene.signs, &yaw);
  EXPECT_LT(err_k, 0.03);
  // Premise: the same graph without the term leaves the bias in the map.
  auto g0 = std::make_unique<SlamSmoother>();
  ASSERT_TRUE(g0->configure(SlamSmootherConfig{}).isOk());
  Scene scene0;
  drive(g0.get(), &scene0, 1);
  Map without = scene0.handed;
  ASSERT_TRUE(g0->smooth(OdometryCalibration{}, &without).isOk());
  EXPECT_EQ(g0->headingBiasPerM(), 0.0);
  EXPECT_GT(worstError(without, scene0.signs, &yaw), 2.0 * err_k);
}

TEST(SlamSmoother, MergesASignTheFilterMappedTwice) {
  auto g = std::make_unique<SlamSmoother>();
  ASSERT_TRUE(g->configure(SlamSmootherConfig{}).isOk());
  Scene scene;
  drive(g.get(), &scene, 3);
  ASSERT_TRUE(scene.has_decoy);
  OdometryCalibration cal;
  cal.a0 = -kHeadingBiasPerM;
  // The filter's map with sign 0 twice: once through its wrong P3P solution, listed last.
  Map with_decoy = scene.handed;
  ASSERT_NE(with_decoy.push_back(scene.decoy), false);
  const std::uint32_t first_count = with_decoy[0].observations;
  ASSERT_TRUE(g->smooth(cal, &with_decoy).isOk());
  EXPECT_EQ(g->counters().merged, 1u);
  ASSERT_EQ(with_decoy.size(), 4u) << "the decoy merged into sign 0";
  int summed = 0;
  for (const SlamSign& m : with_decoy) summed += m.observations == first_count + 7u;
  EXPECT_EQ(summed, 1) << "the kept sign carries both counts";
  double yaw = 0.0;
  EXPECT_LT(worstError(with_decoy, scene.signs, &yaw), 0.03);
  EXPECT_LT(yaw, 0.01) << "the sign that fits its detections kept";
  // Premise: without the merge the decoy stays a second sign.
  SlamSmootherConfig no_merge;
  no_merge.merge_radius_m = 0.0;
  auto g2 = std::make_unique<SlamSmoother>();
  ASSERT_TRUE(g2->configure(no_merge).isOk());
  Scene scene2;
  drive(g2.get(), &scene2, 3);
  Map kept = scene2.handed;
  ASSERT_NE(kept.push_back(scene2.decoy), false);
  ASSERT_TRUE(g2->smooth(cal, &kept).isOk());
  EXPECT_EQ(g2->counters().merged, 0u);
  EXPECT_EQ(kept.size(), 5u);
}

TEST(SlamSmoother, SmoothDoesNotAllocate) {
  auto g = std::make_unique<SlamSmoother>();
  SlamSmootherConfig c;
  c.odom_heading_per_m_prior_sigma = 0.002;  // the heading term's path too
  ASSERT_TRUE(g->configure(c).isOk());
  Scene scene;
  drive(g.get(), &scene, 2);
  OdometryCalibration cal;
  cal.a0 = -kHeadingBiasPerM;
  Map smoothed = scene.handed;
  SIGNLOC_EXPECT_NO_ALLOCATIONS((void)g->smooth(cal, &smoothed));
  SIGNLOC_EXPECT_NO_ALLOCATIONS({
    g->addWheelMotion(0.01, 0.0);
    (void)g->addKeyframe(1, {0.0, 0.0, 0.0});
    SlamObservation ob;
    ob.count = 1;
    ob.range_m = 3.0;
    ob.solutions[0] = {3.0, 0.0, 1.0, M_PI};
    (void)g->addObservation(ob);
  });
  EXPECT_TRUE(test::allocationCountingActive());
}

TEST(SlamSmoother, BadInputIsRejectedAndNamed) {
  auto g = std::make_unique<SlamSmoother>();
  SlamSmootherConfig c;
  c.obs_sigma_bearing_m = 0.0;
  Status s = g->configure(c);
  ASSERT_FALSE(s);
  EXPECT_NE(std::string(s.message()).find("observation sigmas"), std::string::npos);
  c = SlamSmootherConfig{};
  c.iterations = 0;
  s = g->configure(c);
  ASSERT_FALSE(s);
  EXPECT_NE(std::string(s.message()).find("iterations"), std::string::npos);
  c = SlamSmootherConfig{};
  c.keyframe_distance_m = std::nan("");
  EXPECT_FALSE(g->configure(c));
  c = SlamSmootherConfig{};
  c.odom_sigma_xy_per_sqrt_m = -1.0;
  EXPECT_FALSE(g->configure(c));
  c = SlamSmootherConfig{};
  c.obs_range_bias_per_m = 0.5;
  EXPECT_FALSE(g->configure(c));
  c = SlamSmootherConfig{};
  c.odom_heading_per_m_prior_sigma = -0.001;
  s = g->configure(c);
  ASSERT_FALSE(s);
  EXPECT_NE(std::string(s.message()).find("odom_heading_per_m_prior_sigma"), std::string::npos);
  c = SlamSmootherConfig{};
  c.merge_radius_m = -1.0;
  s = g->configure(c);
  ASSERT_FALSE(s);
  EXPECT_NE(std::string(s.message()).find("merge_radius_m"), std::string::npos);
  EXPECT_FALSE(g->reset({0.0, 0.0, 0.0})) << "not configured";

  ASSERT_TRUE(g->configure(SlamSmootherConfig{}).isOk());
  EXPECT_FALSE(g->reset({std::nan(""), 0.0, 0.0}));
  ASSERT_TRUE(g->reset({0.0, 0.0, 0.0}).isOk());
  Map signs;
  SlamSign* one = signs.emplace_back();
  one->mean = {3.0, 0.0, M_PI};
  one->covariance = Eigen::Matrix3d::Identity() * 0.01;
  s = g->smooth(OdometryCalibration{}, &signs);
  ASSERT_FALSE(s) << "no keyframe yet";
  EXPECT_NE(std::string(s.message()).find("no keyframe"), std::string::npos);
  SlamObservation ob;
  ob.count = 1;
  ob.range_m = 3.0;
  ob.solutions[0] = {3.0, 0.0, 1.0, M_PI};
  EXPECT_FALSE(g->addObservation(ob)) << "no keyframe for it";
  EXPECT_FALSE(g->addKeyframe(1, {0.0, std::nan(""), 0.0}));
  ASSERT_TRUE(g->addKeyframe(1, {0.0, 0.0, 0.0}).isOk());
  SlamObservation none;
  EXPECT_FALSE(g->addObservation(none));
  SlamObservation bad = ob;
  bad.solutions[0].yaw_rad = std::nan("");
  EXPECT_FALSE(g->addObservation(bad));
  bad = ob;
  bad.range_m = -1.0;
  EXPECT_FALSE(g->addObservation(bad));
  g->addWheelMotion(std::nan(""), 0.0);
  g->addVisualMotion(0.1, 0.0, -1.0);
  EXPECT_EQ(g->counters().rejected_nonfinite, 6u);
  ASSERT_TRUE(g->addObservation(ob).isOk());
  OdometryCalibration nan_cal;
  nan_cal.a0 = std::nan("");
  EXPECT_FALSE(g->smooth(nan_cal, &signs));
  Map empty;
  EXPECT_FALSE(g->smooth(OdometryCalibration{}, &empty));
  // One keyframe at the start pose seeing the sign: the smoother keeps it where it is seen.
  ASSERT_TRUE(g->smooth(OdometryCalibration{}, &signs).isOk());
  EXPECT_NEAR(signs[0].mean(0), 3.0 - 3.0 * 0.00025 * 3.0 / (1.0 + 0.00025 * 3.0), 1e-6)
      << "the line of sight divided by (1 + q r)";
  EXPECT_NEAR(signs[0].mean(1), 0.0, 1e-9);
}

TEST(SlamSmoother, AFullGraphIsCountedAndTheMapStands) {
  auto g = std::make_unique<SlamSmoother>();
  ASSERT_TRUE(g->configure(SlamSmootherConfig{}).isOk());
  ASSERT_TRUE(g->reset({0.0, 0.0, 0.0}).isOk());
  SlamObservation ob;
  ob.count = 1;
  ob.range_m = 3.0;
  ob.solutions[0] = {3.0, 0.0, 1.0, M_PI};
  for (std::size_t i = 1; i < SlamSmoother::kMaxKeyframes; ++i)
    ASSERT_TRUE(g->addKeyframe(static_cast<std::int64_t>(i), {0.0, 0.0, 0.0}).isOk());
  for (std::size_t i = 0; i < SlamSmoother::kMaxObservations; ++i)
    ASSERT_TRUE(g->addObservation(ob).isOk());
  EXPECT_EQ(g->addObservation(ob).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(g->addKeyframe(0, {0.0, 0.0, 0.0}).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(g->counters().keyframe_overflow, 1u);
  EXPECT_EQ(g->counters().observation_overflow, 1u);
  Map signs;
  SlamSign* one = signs.emplace_back();
  one->mean = {2.0, 1.0, M_PI};
  one->covariance = Eigen::Matrix3d::Identity() * 0.01;
  const Status s = g->smooth(OdometryCalibration{}, &signs);
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  EXPECT_NE(std::string(s.message()).find("overflowed"), std::string::npos);
  EXPECT_EQ(signs[0].mean(0), 2.0) << "untouched";
  ASSERT_TRUE(g->reset({0.0, 0.0, 0.0}).isOk());
  EXPECT_EQ(g->keyframes(), 1u) << "reset empties the graph";
}

TEST(SlamSmoother, WantsAKeyframeAfterTheStepLimits) {
  auto g = std::make_unique<SlamSmoother>();
  ASSERT_TRUE(g->configure(SlamSmootherConfig{}).isOk());
  ASSERT_TRUE(g->reset({0.0, 0.0, 0.0}).isOk());
  g->addWheelMotion(0.29, 0.0);
  EXPECT_FALSE(g->wantsKeyframe());
  g->addVisualMotion(0.02, 0.0, 0.1);
  EXPECT_TRUE(g->wantsKeyframe()) << "0.31 m > 0.3 m";
  ASSERT_TRUE(g->addKeyframe(1, {0.31, 0.0, 0.0}).isOk());
  EXPECT_FALSE(g->wantsKeyframe());
  g->addWheelMotion(0.0, -0.16);
  EXPECT_TRUE(g->wantsKeyframe()) << "0.16 rad > 0.15 rad";
}

}  // namespace
}  // namespace signloc
