// sim::runSignSlam on a synthetic drive: two laps of a 12 m x 8 m loop past four identical
// signs, odometry with a systematic heading drift and noise, detections with a second, wrong
// P3P solution (sometimes listed first). Every sign must come out once, near its truth, the
// second lap must close the loop onto the first lap's signs, and bad input must be named.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "signloc/geometry/pose.hpp"
#include "signloc/sim/sign_slam.hpp"

namespace signloc::sim {
namespace {

struct Drive {
  std::vector<Pose2> truth, odometry;
  std::vector<double> t_s;
  std::vector<SignObservation> observations;
};

const std::vector<Pose2> kSigns = {
    {15.0, 1.5, M_PI}, {13.5, 11.0, -M_PI / 2}, {-3.0, 6.5, 0.0}, {-1.5, -3.0, M_PI / 2}};

/// Systematic odometry error of the synthetic drive: the odometry reports the distance driven
/// times distance_factor, the turn times turn_factor plus heading_per_m per metre driven.
/// SignSlamConfig's (s, w, k) undo it with s = 1 / distance_factor - 1, w = 1 / turn_factor - 1,
/// k = -heading_per_m.
struct OdometryError {
  double distance_factor = 1.002;
  double turn_factor = 1.002;     ///< 0.2 % over-turn
  double heading_per_m = 0.0005;  ///< rad/m: the drift the wheel-to-visual calibration leaves
};

/// The apparent-size range bias of the synthetic detections: a range r from the camera (at
/// camera_x_m on the robot's x axis) reads (1 + per_m r) times too far.
struct RangeBias {
  double per_m = 0.0;
  double camera_x_m = 0.0;
};

Drive simulateDrive(unsigned seed, const OdometryError& e = OdometryError{},
                    const RangeBias& bias = RangeBias{}) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  Drive d;
  const std::vector<Pose2> corners = {{0, 0, 0}, {12, 0, 0}, {12, 8, 0}, {0, 8, 0}};
  Pose2 p{0.0, 0.0, 0.0}, odo = p;
  double t = 0.0;
  auto keyframe = [&](const Pose2& next) {
    // Odometry: the true step with the systematic error `e` and noise.
    const Pose2 step = compose(inverse(p), next);
    const double dist = std::hypot(step.x_m, step.y_m);
    Pose2 noisy{step.x_m * e.distance_factor + 0.005 * std::sqrt(dist) * n01(rng),
                step.y_m + 0.005 * std::sqrt(dist) * n01(rng),
                step.yaw_rad * e.turn_factor + e.heading_per_m * dist + 0.001 * n01(rng)};
    p = next;
    odo = compose(odo, noisy);
    t += 0.5;
    d.truth.push_back(p);
    d.odometry.push_back(odo);
    d.t_s.push_back(t);
    for (const Pose2& s : kSigns) {
      const Pose2 rel = compose(inverse(p), s);
      const double range = std::hypot(rel.x_m - bias.camera_x_m, rel.y_m);
      const double bearing = std::atan2(rel.y_m, rel.x_m - bias.camera_x_m);
      const double incidence = wrapAngle(bearing + p.yaw_rad + M_PI - s.yaw_rad);
      if (range < 1.5 || range > 7.0 || std::fabs(bearing) > 0.5 || std::fabs(incidence) > 1.0)
        continue;
      SignObservation ob;
      ob.keyframe = d.truth.size() - 1;
      ob.range_m = range * (1.0 + bias.per_m * range);
      ob.camera_x_m = bias.camera_x_m;
      // P3P's error structure (docs/slam.md): range error growing with range^2, a bearing
      // error of a fraction of a pixel, the facing the least certain.
      const double noisy_range = ob.range_m + (0.005 + 0.002 * range * range) * n01(rng);
      const double noisy_bearing = bearing + 0.0005 * n01(rng);
      const double syaw = 0.004 * range;
      SignInRobot good{bias.camera_x_m + noisy_range * std::cos(noisy_bearing),
                       noisy_range * std::sin(noisy_bearing), 0.9,
                       wrapAngle(rel.yaw_rad + syaw * n01(rng))};
      // P3P's mirror: the sign turned the other way about the viewing ray.
      SignInRobot mirror = good;
      mirror.yaw_rad = wrapAngle(2.0 * (bearing + M_PI) - rel.yaw_rad);
      if (u01(rng) < 0.2) {
        ob.solutions = {mirror, good};
      } else {
        ob.solutions = {good};
        if (u01(rng) < 0.5) ob.solutions.push_back(mirror);
      }
      d.observations.push_back(ob);
    }
  };
  keyframe(p);
  for (int lap = 0; lap < 2; ++lap)
    for (std::size_t c = 0; c < corners.size(); ++c) {
      const Pose2& to = corners[(c + 1) % corners.size()];
      const double heading = std::atan2(to.y_m - p.y_m, to.x_m - p.x_m);
      while (std::fabs(wrapAngle(heading - p.yaw_rad)) > 1e-9) {  // turn in place
        const double dyaw = std::clamp(wrapAngle(heading - p.yaw_rad), -0.15, 0.15);
        keyframe(Pose2{p.x_m, p.y_m, wrapAngle(p.yaw_rad + dyaw)});
      }
      while (std::hypot(to.x_m - p.x_m, to.y_m - p.y_m) > 1e-9) {
        const double left = std::hypot(to.x_m - p.x_m, to.y_m - p.y_m);
        const double step = std::min(0.25, left);
        keyframe(Pose2{p.x_m + step * std::cos(heading), p.y_m + step * std::sin(heading),
                       heading});
      }
    }
  return d;
}

TEST(SignSlam, MapsEachIdenticalSignOnceAndClosesTheLoop) {
  for (unsigned seed : {1u, 3u}) {
    const Drive d = simulateDrive(seed);
    SignSlamResult r;
    ASSERT_EQ(runSignSlam(d.odometry, d.t_s, Pose2{}, d.observations, SignSlamConfig{}, &r), "");
    // Dead reckoning alone ends decimetres away (the drift the graph has to undo).
    const Pose2& end_truth = d.truth.back();
    const Pose2& end_odo = d.odometry.back();
    EXPECT_GT(std::hypot(end_odo.x_m - end_truth.x_m, end_odo.y_m - end_truth.y_m), 0.2);
    ASSERT_EQ(r.signs.size(), kSigns.size()) << "seed " << seed;
    for (const Pose2& truth : kSigns) {
      int near = 0;
      for (const SlamSign& s : r.signs) {
        const double e_m = std::hypot(s.x_m - truth.x_m, s.y_m - truth.y_m);
        if (e_m > 1.0) continue;
        ++near;
        // The map frame is the start pose: heading noise before the first sign is seen rotates
        // the whole map about it (unobservable), ~0.1-0.2 m at these distances.
        EXPECT_LT(e_m, 0.20) << "seed " << seed << " sign at " << truth.x_m << ", " << truth.y_m;
        EXPECT_LT(std::fabs(wrapAngle(s.yaw_rad - truth.yaw_rad)), 2.0 * M_PI / 180.0);
        EXPECT_GE(s.observations, 5u);
        EXPECT_GT(s.covariance[0], 0.0);
        EXPECT_GT(s.covariance[8], 0.0);
      }
      EXPECT_EQ(near, 1) << "seed " << seed << " sign at " << truth.x_m << ", " << truth.y_m;
    }
    // Lap 2 re-observes every sign lap 1 mapped.
    EXPECT_GE(r.loop_closures, kSigns.size()) << "seed " << seed;
    const Pose2& end = r.keyframes.back();
    EXPECT_LT(std::hypot(end.x_m - end_truth.x_m, end.y_m - end_truth.y_m), 0.15);
  }
}

/// Mean distance of each true sign to the nearest mapped one.
double meanSignError(const SignSlamResult& r) {
  double sum = 0.0;
  for (const Pose2& truth : kSigns) {
    double best = 1e9;
    for (const SlamSign& s : r.signs) best = std::min(best, std::hypot(s.x_m - truth.x_m, s.y_m - truth.y_m));
    sum += best;
  }
  return sum / static_cast<double>(kSigns.size());
}

// A wheel-ratio error the calibration missed (0.01 rad/m: a 0.5 % radius mismatch on a 0.5 m
// track) and a 1 % distance error: the graph estimates both with the map, and the map is closer
// to the truth than with the odometry error held at zero (left to the odometry factors' noise).
TEST(SignSlam, EstimatesTheSystematicOdometryError) {
  OdometryError e;
  e.distance_factor = 1.01;
  e.heading_per_m = 0.01;
  const Drive d = simulateDrive(2, e);
  SignSlamResult est, fixed;
  SignSlamConfig on;
  on.estimateOdometryBias();
  ASSERT_EQ(runSignSlam(d.odometry, d.t_s, Pose2{}, d.observations, on, &est), "");
  ASSERT_EQ(runSignSlam(d.odometry, d.t_s, Pose2{}, d.observations, SignSlamConfig{}, &fixed), "");
  EXPECT_NEAR(est.odom_heading_per_m, -e.heading_per_m, 0.002);
  EXPECT_NEAR(est.odom_scale, 1.0 / e.distance_factor - 1.0, 0.004);
  EXPECT_NEAR(est.odom_turn_scale, 1.0 / e.turn_factor - 1.0, 0.01);
  EXPECT_GT(est.odom_heading_per_m_sigma, 0.0);
  EXPECT_LT(est.odom_heading_per_m_sigma, 0.005);
  EXPECT_NEAR(fixed.odom_heading_per_m, 0.0, 1e-6);  // off by default: held at zero
  ASSERT_EQ(est.signs.size(), kSigns.size());
  EXPECT_LT(meanSignError(est), 0.7 * meanSignError(fixed))
      << meanSignError(est) << " m against " << meanSignError(fixed) << " m";
}

// Detections whose apparent-size range reads (1 + q r) times too far (q = 0.004 / m: +2.4 % at
// 6 m, from a camera 0.2 m ahead of the axle) over odometry whose distance is exact. With q
// ignored the graph pushes every sign out along its lines of sight (away from the loop inside
// the signs); corrected by the known q, or by q estimated from a prior about zero, the signs are
// closer to the truth, and the estimate finds q.
TEST(SignSlam, CorrectsAndEstimatesTheApparentSizeRangeBias) {
  OdometryError exact;
  exact.distance_factor = 1.0;
  exact.turn_factor = 1.0;
  exact.heading_per_m = 0.0;
  const RangeBias bias{0.004, 0.2};
  SignSlamConfig ignored;
  ignored.obs_range_bias_per_m = 0.0;
  SignSlamConfig known = ignored;
  known.obs_range_bias_per_m = bias.per_m;
  SignSlamConfig estimated = ignored;
  estimated.obs_range_bias_prior_sigma_per_m = 0.01;
  for (unsigned seed : {1u, 2u}) {
    const Drive d = simulateDrive(seed, exact, bias);
    SignSlamResult none, fixed, est;
    ASSERT_EQ(runSignSlam(d.odometry, d.t_s, Pose2{}, d.observations, ignored, &none), "");
    ASSERT_EQ(runSignSlam(d.odometry, d.t_s, Pose2{}, d.observations, known, &fixed), "");
    ASSERT_EQ(runSignSlam(d.odometry, d.t_s, Pose2{}, d.observations, estimated, &est), "");
    ASSERT_EQ(fixed.signs.size(), kSigns.size()) << "seed " << seed;
    ASSERT_EQ(est.signs.size(), kSigns.size()) << "seed " << seed;
    EXPECT_EQ(fixed.range_bias_per_m, bias.per_m);  // held
    EXPECT_NEAR(est.range_bias_per_m, bias.per_m, 0.3 * bias.per_m) << "seed " << seed;
    EXPECT_GT(est.range_bias_per_m_sigma, 0.0);
    EXPECT_LT(est.range_bias_per_m_sigma, 0.5 * bias.per_m);
    EXPECT_LT(meanSignError(fixed), 0.6 * meanSignError(none))
        << "seed " << seed << ": " << meanSignError(fixed) << " m against " << meanSignError(none);
    EXPECT_LT(meanSignError(est), 0.6 * meanSignError(none))
        << "seed " << seed << ": " << meanSignError(est) << " m against " << meanSignError(none);
  }
}

// A slip the switch bridged on the visual odometry: 3 s in which the dead reckoning loses 8 cm of
// distance and 1.5 degrees. Told which step that was (visual_s), the graph lets that step bend by
// the visual odometry's noise instead of spreading the error over the steps and signs around it:
// its map is nearer the map of the same drive without the slip.
TEST(SignSlam, StepsOnTheVisualOdometryCarryItsNoise) {
  auto distance = [](const SignSlamResult& a, const SignSlamResult& b) {
    double sum = 0.0;
    for (const SlamSign& s : a.signs) {
      double best = 1e9;
      for (const SlamSign& t : b.signs) best = std::min(best, std::hypot(s.x_m - t.x_m, s.y_m - t.y_m));
      sum += best;
    }
    return sum / static_cast<double>(a.signs.size());
  };
  for (unsigned seed : {1u, 3u}) {
    const Drive clean = simulateDrive(seed);
    Drive d = clean;
    const std::size_t slip = d.odometry.size() / 4;  // on lap 1's second side
    const Pose2 error{-0.08, 0.0, 1.5 * M_PI / 180.0};
    for (std::size_t i = slip + 1; i < d.odometry.size(); ++i)
      d.odometry[i] = compose(compose(clean.odometry[slip], error),
                              compose(inverse(clean.odometry[slip]), clean.odometry[i]));
    std::vector<double> visual_s(d.odometry.size() - 1, 0.0);
    visual_s[slip] = 3.0;
    SignSlamResult reference, told, blind;
    ASSERT_EQ(runSignSlam(clean.odometry, clean.t_s, Pose2{}, clean.observations, SignSlamConfig{},
                          &reference),
              "");
    ASSERT_EQ(runSignSlam(d.odometry, d.t_s, Pose2{}, d.observations, SignSlamConfig{}, &told,
                          visual_s),
              "");
    ASSERT_EQ(runSignSlam(d.odometry, d.t_s, Pose2{}, d.observations, SignSlamConfig{}, &blind), "");
    ASSERT_EQ(told.signs.size(), kSigns.size()) << "seed " << seed;
    ASSERT_EQ(blind.signs.size(), kSigns.size()) << "seed " << seed;
    EXPECT_LT(distance(told, reference), 0.8 * distance(blind, reference))
        << "seed " << seed << ": " << distance(told, reference) << " m against "
        << distance(blind, reference);
  }
  Drive d = simulateDrive(1);
  SignSlamResult r;
  EXPECT_NE(runSignSlam(d.odometry, d.t_s, Pose2{}, d.observations, SignSlamConfig{}, &r, {1.0})
                .find("visual odometry seconds"),
            std::string::npos);
}

TEST(SignSlam, BadInputIsNamed) {
  Drive d = simulateDrive(1);
  SignSlamResult r;
  EXPECT_NE(runSignSlam({}, {}, Pose2{}, {}, SignSlamConfig{}, &r).find("no keyframes"),
            std::string::npos);
  std::vector<Pose2> odo = d.odometry;
  odo[3].yaw_rad = std::nan("");
  EXPECT_NE(runSignSlam(odo, d.t_s, Pose2{}, d.observations, SignSlamConfig{}, &r)
                .find("non-finite odometry"),
            std::string::npos);
  std::vector<SignObservation> obs = d.observations;
  obs[0].keyframe = d.odometry.size();
  EXPECT_NE(runSignSlam(d.odometry, d.t_s, Pose2{}, obs, SignSlamConfig{}, &r).find("no keyframe"),
            std::string::npos);
  obs = d.observations;
  obs[0].solutions[0].x_m = std::nan("");
  EXPECT_NE(runSignSlam(d.odometry, d.t_s, Pose2{}, obs, SignSlamConfig{}, &r)
                .find("non-finite sign observation"),
            std::string::npos);
  obs = d.observations;
  obs[0].solutions.clear();
  EXPECT_NE(runSignSlam(d.odometry, d.t_s, Pose2{}, obs, SignSlamConfig{}, &r)
                .find("without solutions"),
            std::string::npos);
}

// P3P measures the bearing far better than the range: the information is that of
// diag(sigma_range, sigma_bearing) turned onto the line of sight.
SignObservation observationAt(double x_m, double y_m, double yaw_rad) {
  SignObservation o;
  o.range_m = std::hypot(x_m, y_m);
  o.solutions.push_back(SignInRobot{x_m, y_m, 0.9, yaw_rad});
  return o;
}

TEST(SignSlam, ObservationInformationIsTightAcrossTheLineOfSight) {
  const SignSlamConfig cfg;
  const SignObservation ahead = observationAt(10.0, 0.0, M_PI);
  const double s_range = cfg.obs_sigma_range_m + cfg.obs_sigma_range_per_m2 * 100.0;
  const double s_bearing = cfg.obs_sigma_bearing_m + cfg.obs_sigma_bearing_per_m * 10.0;
  const double s_yaw = cfg.obs_sigma_yaw_rad + cfg.obs_sigma_yaw_rad_per_m2 * 100.0;
  const Eigen::Matrix3d a = signObservationInformation(cfg, ahead);
  EXPECT_NEAR(a(0, 0), 1.0 / (s_range * s_range), 1e-9 * a(0, 0));
  EXPECT_NEAR(a(1, 1), 1.0 / (s_bearing * s_bearing), 1e-9 * a(1, 1));
  EXPECT_NEAR(a(2, 2), 1.0 / (s_yaw * s_yaw), 1e-9 * a(2, 2));
  EXPECT_GT(a(1, 1), 100.0 * a(0, 0));
  const Eigen::Matrix3d l = signObservationInformation(cfg, observationAt(0.0, 10.0, -M_PI / 2));
  EXPECT_NEAR(l(0, 0), a(1, 1), 1e-6 * a(1, 1));
  EXPECT_NEAR(l(1, 1), a(0, 0), 1e-6 * a(1, 1));
  const Eigen::Matrix3d d =
      signObservationInformation(cfg, observationAt(std::sqrt(50.0), std::sqrt(50.0), M_PI));
  const Eigen::Vector2d along(std::sqrt(0.5), std::sqrt(0.5)), across(-std::sqrt(0.5), std::sqrt(0.5));
  EXPECT_NEAR(along.dot(d.topLeftCorner<2, 2>() * along), a(0, 0), 1e-6 * a(1, 1));
  EXPECT_NEAR(across.dot(d.topLeftCorner<2, 2>() * across), a(1, 1), 1e-6 * a(1, 1));
  SignSlamConfig halved;
  halved.scaleSigmas(1.0, 0.5);
  EXPECT_NEAR(signObservationInformation(halved, ahead)(0, 0), 4.0 * a(0, 0), 1e-6 * a(0, 0));
}

// A drive past one sign whose every detection lists P3P's mirror solution first: the mirror
// turns with the bearing (by twice its change, ~0.6 rad here) while the true solution stays put,
// so the whole track picks the true one for every detection.
TEST(SignSlam, ChoosesTheP3PSolutionTheWholeTrackAgreesOn) {
  const Pose2 sign{12.0, 3.0, M_PI};
  std::mt19937 rng(7);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<Pose2> odometry;
  std::vector<double> t_s;
  std::vector<SignObservation> obs;
  for (int i = 0; i <= 28; ++i) {
    const Pose2 p{0.25 * i, 0.0, 0.2};
    odometry.push_back(p);
    t_s.push_back(0.5 * i);
    const Pose2 rel = compose(inverse(p), sign);
    const double range = std::hypot(rel.x_m, rel.y_m), bearing = std::atan2(rel.y_m, rel.x_m);
    SignInRobot good{rel.x_m + 0.003 * n01(rng), rel.y_m + 0.003 * n01(rng), 0.9,
                     wrapAngle(rel.yaw_rad + 0.01 * n01(rng))};
    SignInRobot mirror = good;
    mirror.yaw_rad = wrapAngle(2.0 * (bearing + M_PI) - rel.yaw_rad);
    SignObservation ob;
    ob.keyframe = odometry.size() - 1;
    ob.range_m = range;
    ob.solutions.push_back(mirror);
    ob.solutions.push_back(good);
    obs.push_back(ob);
  }
  const std::vector<int> chosen = chooseTrackSolutions(SignSlamConfig{}, odometry, obs);
  ASSERT_EQ(chosen.size(), obs.size());
  for (std::size_t m = 0; m < chosen.size(); ++m) EXPECT_EQ(chosen[m], 1) << "detection " << m;
  SignSlamResult r;
  ASSERT_EQ(runSignSlam(odometry, t_s, odometry.front(), obs, SignSlamConfig{}, &r), "");
  ASSERT_EQ(r.signs.size(), 1u);
  EXPECT_LT(std::hypot(r.signs[0].x_m - sign.x_m, r.signs[0].y_m - sign.y_m), 0.05);
  EXPECT_LT(std::fabs(wrapAngle(r.signs[0].yaw_rad - sign.yaw_rad)), 2.0 * M_PI / 180.0);
}

}  // namespace
}  // namespace signloc::sim
