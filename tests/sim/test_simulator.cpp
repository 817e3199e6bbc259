// Scenario simulator: determinism, the route, sensor models, camera-to-sign geometry.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "signloc/sim/scenario.hpp"
#include "signloc/sim/simulator.hpp"

namespace signloc::sim {
namespace {

Scenario paper5() {
  const ScenarioResult r = loadScenario(SIGNLOC_SOURCE_DIR "/data/scenarios/paper-5.yaml");
  EXPECT_TRUE(r.ok()) << r.error;
  return r.scenario;
}

/// A short, slip-free route with exact nominal geometry.
Scenario shortScenario() {
  Scenario s = paper5();
  s.path = {"G", "C", "D", "H"};
  s.slip = SlipSpec{};
  s.robot.nominal_wheel_radius_m = s.robot.wheel_radius_left_m = s.robot.wheel_radius_right_m;
  s.robot.nominal_track_width_m = s.robot.track_width_m;
  return s;
}

/// Differential-drive dead reckoning from cumulative ticks (the model robot.yaml describes).
Pose2 deadReckon(const std::vector<platform::WheelTicks>& ticks, const RobotSpec& r, Pose2 p) {
  const double m_per_tick =
      2.0 * M_PI * r.nominal_wheel_radius_m / static_cast<double>(r.ticks_per_revolution);
  for (std::size_t i = 1; i < ticks.size(); ++i) {
    const double dl =
        static_cast<double>(ticks[i].left_ticks - ticks[i - 1].left_ticks) * m_per_tick;
    const double dr =
        static_cast<double>(ticks[i].right_ticks - ticks[i - 1].right_ticks) * m_per_tick;
    const double ds = 0.5 * (dl + dr), dth = (dr - dl) / r.nominal_track_width_m;
    p.x_m += ds * std::cos(p.yaw_rad + 0.5 * dth);
    p.y_m += ds * std::sin(p.yaw_rad + 0.5 * dth);
    p.yaw_rad += dth;
  }
  return p;
}

TEST(Simulator, SameSeedSameOutputDifferentSeedDifferentNoise) {
  const Scenario s = paper5();
  const SimulationResult a = simulate(s, 7);
  const SimulationResult b = simulate(s, 7);
  const SimulationResult c = simulate(s, 8);
  ASSERT_EQ(a.ticks.size(), b.ticks.size());
  for (std::size_t i = 0; i < a.ticks.size(); ++i) {
    EXPECT_EQ(a.ticks[i].left_ticks, b.ticks[i].left_ticks);
    EXPECT_EQ(a.ticks[i].right_ticks, b.ticks[i].right_ticks);
  }
  ASSERT_EQ(a.visual_odometry.size(), b.visual_odometry.size());
  for (std::size_t i = 0; i < a.visual_odometry.size(); ++i)
    EXPECT_EQ(a.visual_odometry[i].v_mps, b.visual_odometry[i].v_mps);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  EXPECT_NE(a.duration_s, c.duration_s);  // cruise speeds are drawn from the seed
}

TEST(Simulator, DrivesThePathStopsOverEachPointAndTurnsInPlace) {
  const Scenario s = paper5();
  const SimulationResult r = simulate(s, 1);
  ASSERT_EQ(r.control_points.size(), s.path.size());
  const double dt = 1.0 / s.motion.sample_rate_hz;
  for (std::size_t i = 0; i < s.path.size(); ++i) {
    EXPECT_EQ(r.control_points[i].name, s.path[i]);
    // The robot is over the point when the button is pressed.
    const auto k = static_cast<std::size_t>(
        std::llround(static_cast<double>(r.control_points[i].stamp_ns) * 1e-9 / dt));
    ASSERT_LT(k, r.truth.size());
    EXPECT_NEAR(r.truth[k].pose.x_m, r.control_points[i].x_m, 1e-6) << s.path[i];
    EXPECT_NEAR(r.truth[k].pose.y_m, r.control_points[i].y_m, 1e-6) << s.path[i];
    if (i > 0) {
      EXPECT_GT(r.control_points[i].stamp_ns, r.control_points[i - 1].stamp_ns);
    }
  }
  double v_max = 0.0;
  for (const TruthSample& t : r.truth) {
    EXPECT_GE(t.v_mps, 0.0);
    EXPECT_FALSE(t.v_mps > 1e-9 && std::fabs(t.omega_radps) > 1e-9) << "turning while driving";
    v_max = std::max(v_max, t.v_mps);
  }
  EXPECT_LE(v_max, s.motion.max_speed_mps + 1e-9);
  EXPECT_GT(v_max, 0.5);
  // G C D E J K L I A B H G: 5+5+sqrt(250)+sqrt(50)+5+5+15+10+5+sqrt(125)+5 metres.
  const double expect_m =
      5 + 5 + std::sqrt(250.0) + std::sqrt(50.0) + 5 + 5 + 15 + 10 + 5 + std::sqrt(125.0) + 5;
  EXPECT_NEAR(r.distance_m, expect_m, 1e-6);
}

TEST(Simulator, TicksReproduceTheTruthWithoutSlipAndDriftWithIt) {
  Scenario s = shortScenario();
  SimulationResult r = simulate(s, 3);
  const Pose2 start{10.0, 5.0, M_PI / 2};
  Pose2 end = deadReckon(r.ticks, s.robot, start);
  EXPECT_NEAR(end.x_m, 15.0, 0.01);  // H
  EXPECT_NEAR(end.y_m, 5.0, 0.01);
  // One slip episode on the left wheel during the first straight: heading error to the right.
  s.slip.episodes.push_back(SlipEpisode{4.0, 2.0, 0.3, 0.0});
  r = simulate(s, 3);
  end = deadReckon(r.ticks, s.robot, start);
  EXPECT_GT(std::hypot(end.x_m - 15.0, end.y_m - 5.0), 0.3);
}

TEST(Simulator, VisualOdometryIsUnbiasedNoisyAndImmuneToSlip) {
  Scenario s = shortScenario();
  s.slip.episodes.push_back(SlipEpisode{4.0, 3.0, 0.5, 0.5});
  const SimulationResult r = simulate(s, 5);
  double dist = 0.0, err2 = 0.0;
  const double period = 1.0 / s.visual_odometry.rate_hz;
  for (const platform::VisualOdometry& m : r.visual_odometry) {
    dist += m.v_mps * period;
    // At rest the error is pure white noise.
    const auto k = static_cast<std::size_t>(
        std::llround(static_cast<double>(m.stamp_ns) * 1e-9 * s.motion.sample_rate_hz));
    if (k < r.truth.size() && r.truth[k].v_mps == 0.0 && r.truth[k].omega_radps == 0.0)
      err2 += m.omega_radps * m.omega_radps;
  }
  EXPECT_NEAR(dist, r.distance_m, 0.05 * r.distance_m);
  EXPECT_GT(err2, 0.0);  // it is noisy
}

TEST(Simulator, CameraSeesASignInFrontWithTheSpecFrames) {
  Scenario s = paper5();
  s.camera.pitch_rad = 0.0;
  s.signs = {SignPlacement{5.0, 0.0, 0.45, M_PI}};  // faces -x, toward a robot at the origin
  const Eigen::Isometry3d T_map_cam =
      Eigen::Isometry3d(Eigen::Translation3d(0.0, 0.0, 0.0)) * robotToCamera(s.camera);
  const std::vector<SignInCamera> seen = signsInView(s, T_map_cam);
  ASSERT_EQ(seen.size(), 1u);
  const SignInCamera& v = seen[0];
  // Straight ahead at 5 - 0.2 m (camera 0.2 m ahead of the axle), same height.
  EXPECT_NEAR(v.t_cam_sign_m.x(), 0.0, 1e-9);
  EXPECT_NEAR(v.t_cam_sign_m.y(), 0.0, 1e-9);
  EXPECT_NEAR(v.t_cam_sign_m.z(), 4.8, 1e-9);
  // sign x (viewer's right) -> image right; sign y (up) -> image up (-y); sign z -> toward us.
  EXPECT_TRUE(v.R_cam_sign.col(0).isApprox(Eigen::Vector3d(1, 0, 0), 1e-9));
  EXPECT_TRUE(v.R_cam_sign.col(1).isApprox(Eigen::Vector3d(0, -1, 0), 1e-9));
  EXPECT_TRUE(v.R_cam_sign.col(2).isApprox(Eigen::Vector3d(0, 0, -1), 1e-9));
  // p0 (top-left corner of the E) projects left of and above the principal point.
  const Eigen::Vector2d p0 = projectPoint(
      intrinsicsOf(s.camera), v.R_cam_sign * Eigen::Vector3d(-0.08, 0.12, 0) + v.t_cam_sign_m);
  EXPECT_LT(p0.x(), s.camera.cx);
  EXPECT_LT(p0.y(), s.camera.cy);
  // Turned around (the sign's back faces us) or out of range: not seen.
  s.signs[0].yaw_rad = 0.0;
  EXPECT_TRUE(signsInView(s, T_map_cam).empty());
  s.signs[0] = SignPlacement{-5.0, 0.0, 0.45, 0.0};  // behind the camera
  EXPECT_TRUE(signsInView(s, T_map_cam).empty());
}

TEST(Simulator, Paper5FramesSeeEverySignSometimes) {
  const Scenario s = paper5();
  const SimulationResult r = simulate(s, 1);
  std::vector<int> seen(s.signs.size(), 0);
  for (const FrameSample& f : r.frames)
    for (const SignInCamera& v : f.signs)
      if (v.distance_m < 8.0) ++seen[static_cast<std::size_t>(v.sign_index)];
  for (std::size_t i = 0; i < seen.size(); ++i) EXPECT_GT(seen[i], 0) << "sign " << i;
  EXPECT_NEAR(static_cast<double>(r.frames.size()), r.duration_s * s.camera.rate_hz, 2.0);
}

}  // namespace
}  // namespace signloc::sim
