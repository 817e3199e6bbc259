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

Drive simulateDrive(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  Drive d;
  const std::vector<Pose2> corners = {{0, 0, 0}, {12, 0, 0}, {12, 8, 0}, {0, 8, 0}};
  Pose2 p{0.0, 0.0, 0.0}, odo = p;
  double t = 0.0;
  auto keyframe = [&](const Pose2& next) {
    // Odometry: the true step with 0.2 % over-turn, a 0.0005 rad/m heading drift (what is left
    // after the wheel-to-visual calibration) and noise.
    const Pose2 step = compose(inverse(p), next);
    const double dist = std::hypot(step.x_m, step.y_m);
    Pose2 noisy{step.x_m * 1.002 + 0.005 * std::sqrt(dist) * n01(rng),
                step.y_m + 0.005 * std::sqrt(dist) * n01(rng),
                step.yaw_rad * 1.002 + 0.0005 * dist + 0.001 * n01(rng)};
    p = next;
    odo = compose(odo, noisy);
    t += 0.5;
    d.truth.push_back(p);
    d.odometry.push_back(odo);
    d.t_s.push_back(t);
    for (const Pose2& s : kSigns) {
      const Pose2 rel = compose(inverse(p), s);
      const double range = std::hypot(rel.x_m, rel.y_m);
      const double bearing = std::atan2(rel.y_m, rel.x_m);
      const double incidence = wrapAngle(bearing + p.yaw_rad + M_PI - s.yaw_rad);
      if (range < 1.5 || range > 7.0 || std::fabs(bearing) > 0.5 || std::fabs(incidence) > 1.0)
        continue;
      SignObservation ob;
      ob.keyframe = d.truth.size() - 1;
      ob.range_m = range;
      const double sxy = 0.01 + 0.005 * range, syaw = 0.004 * range;
      SignInRobot good{rel.x_m + sxy * n01(rng), rel.y_m + sxy * n01(rng), 0.9,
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

}  // namespace
}  // namespace signloc::sim
