// Replay functions: dead reckoning, interpolation, control-point errors, plot files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "signloc/sim/replay.hpp"

namespace signloc::sim {
namespace {

platform::RobotDescription robot() {
  platform::RobotDescription r;
  r.wheel_radius_left_m = r.wheel_radius_right_m = 0.1;
  r.track_width_m = 0.5;
  r.ticks_per_revolution = 1000;
  return r;
}

TEST(Replay, DeadReckoningDrivesStraightAndTurnsInPlace) {
  const double per_m = 1000.0 / (2.0 * M_PI * 0.1);  // ticks per metre of wheel travel
  std::vector<platform::WheelTicks> ticks;
  for (int i = 0; i <= 10; ++i) {  // 1 m straight
    const auto n = static_cast<std::int64_t>(std::llround(0.1 * i * per_m));
    ticks.push_back({static_cast<std::uint64_t>(i) * 100000000ull, n, n});
  }
  // Turn +90 deg in place: each wheel travels (pi/2) * 0.25 m in opposite directions.
  const std::int64_t base = ticks.back().left_ticks;
  const auto turn = static_cast<std::int64_t>(std::llround(M_PI / 2 * 0.25 * per_m));
  ticks.push_back({1100000000ull, base - turn, base + turn});
  const auto tr = deadReckonWheelTicks(ticks, robot(), Pose2{1.0, 2.0, 0.0});
  ASSERT_EQ(tr.size(), ticks.size());
  EXPECT_NEAR(tr[10].pose.x_m, 2.0, 2e-3);
  EXPECT_NEAR(tr[10].pose.y_m, 2.0, 1e-9);
  EXPECT_NEAR(tr.back().pose.yaw_rad, M_PI / 2, 2e-3);
  EXPECT_NEAR(tr.back().pose.x_m, 2.0, 2e-3);
  // Interpolation and errors.
  const Pose2 mid = poseAt(tr, 0.55);
  EXPECT_NEAR(mid.x_m, 1.55, 2e-3);
  const std::vector<double> e =
      errorsAtControlPoints(tr, {{"A", 0.0, 1.0, 2.0}, {"B", 1.0, 2.0, 3.0}});
  EXPECT_NEAR(e[0], 0.0, 1e-12);
  EXPECT_NEAR(e[1], 1.0, 2e-3);
  EXPECT_TRUE(deadReckonWheelTicks({}, robot(), Pose2{}).empty());
}

TEST(Replay, PlotsNameTheirAxesWithUnits) {
  const std::string dir = ::testing::TempDir() + "signloc_replay_" + std::to_string(::getpid());
  Fig7Data f7;
  f7.title = "paths <&>";
  f7.paths.push_back({"odometry", "#555555", {{0.0, {0, 0, 0}}, {1.0, {3, 4, 0}}}, false});
  f7.signs.push_back({0, 5.0, 5.0, 0.9, 1.0});
  f7.control_points.push_back({"A", 0.5, 1.0, 1.0});
  f7.detection_times_s = {0.5};
  f7.detection_path = 0;
  ASSERT_EQ(writeFig7Svg(dir + "f7.svg", f7), "");
  Fig8Data f8;
  f8.series.push_back({"odometry", "#555555", {1.0, 2.0}, {0.1, 0.4}, {"A", "B"}});
  f8.detection_times_s = {1.5};
  ASSERT_EQ(writeFig8Svg(dir + "f8.svg", f8), "");
  std::stringstream a, b;
  a << std::ifstream(dir + "f7.svg").rdbuf();
  b << std::ifstream(dir + "f8.svg").rdbuf();
  EXPECT_NE(a.str().find(">x [m]</text>"), std::string::npos);
  EXPECT_NE(a.str().find(">y [m]</text>"), std::string::npos);
  EXPECT_NE(a.str().find("paths &lt;&amp;&gt;"), std::string::npos);  // escaped title
  EXPECT_NE(a.str().find(">sign detection</text>"), std::string::npos);
  EXPECT_NE(b.str().find(">time [s]</text>"), std::string::npos);
  EXPECT_NE(b.str().find(">error [m]</text>"), std::string::npos);
  EXPECT_NE(writeFig8Svg("/nonexistent/f8.svg", f8).find("/nonexistent/f8.svg: cannot create"),
            std::string::npos);
}

}  // namespace
}  // namespace signloc::sim
