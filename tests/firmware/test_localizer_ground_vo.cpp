// firmware::Localizer with the ground camera (robot.yaml `ground_camera`): onGroundFrame runs
// the core's ground visual odometry and feeds its accepted estimates to the slip switch; frames
// it rejects (textureless ground, too-fast motion) feed nothing, so the filter falls back to the
// wheels; a dropped frame is bridged. Ground frames are rendered by the simulator's ground
// camera (sim/ground_camera.hpp) from chosen robot poses.
#include <gtest/gtest.h>

#include <stdlib.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "localizer.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/sim/ground_camera.hpp"
#include "signloc/sim/scenario.hpp"
#include "signloc/sim/simulator.hpp"
#include "temp_path.hpp"

using namespace signloc;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::int64_t kTickPeriodNs = 20000000;    // 50 Hz wheels
constexpr std::int64_t kGroundPeriodNs = 33333333;  // 30 Hz ground camera
const Pose2 kStart{4.0, 5.0, kPi};

sim::Scenario makeScenario() {
  sim::Scenario sc;
  sc.signs = {{0.0, 5.0, 0.9, 0.0}, {20.0, 5.0, 0.9, kPi}};
  sc.robot.nominal_wheel_radius_m = 0.1;
  sc.robot.nominal_track_width_m = 0.5;
  sc.robot.ticks_per_revolution = 2048;
  sc.ground_camera.enabled = true;  // the defaults: 160x120, 0.2 m high, 0.25 m ahead
  sc.ground_camera.exposure_s = 0.0;
  sc.ground_camera.gain_sigma = 0.0;
  return sc;
}

struct Files {
  test::TempDir tmp{"ground_vo"};
  std::string dir = tmp.path();
  firmware::LocalizerFiles files;
  Files() {
    const sim::RunDescription run = sim::runDescriptionOf(makeScenario(), kStart);
    files = {dir + "/map.yaml", dir + "/calib.yaml", dir + "/robot.yaml",
             std::string(SIGNLOC_SOURCE_DIR) + "/data/signs/parking-e.yaml",
             std::string(SIGNLOC_SOURCE_DIR) + "/data/detector/perceptron.txt"};
    EXPECT_EQ(platform::writeSignMap(files.map, run.map), "");
    EXPECT_EQ(platform::writeCameraCalibration(files.calib, run.calib), "");
    EXPECT_EQ(platform::writeRobotDescription(files.robot, run.robot), "");
  }
};

const Files& files() {
  static const Files f;
  return f;
}

const sim::GroundTexture& texture() {
  static const sim::GroundTexture t = [] {
    sim::GroundTexture g;
    std::string why;
    EXPECT_TRUE(g.build("asphalt", 7, &why)) << why;
    return g;
  }();
  return t;
}

/// Wheels spinning at 0.49 m/s (32 ticks per 20 ms on 0.1 m wheels) for 1 s while the ground
/// camera sees the robot move by ground_step_m per frame (`textured` false: a bare gray floor);
/// frame `skip` (if >= 0) is dropped.
struct GroundRun {
  firmware::Localizer loc;
  double moved_m = 0.0;
  GroundRun(double ground_step_m, bool textured, int skip = -1) {
    EXPECT_EQ(loc.configure(files().files, firmware::LocalizerOptions{}, nullptr), "");
    const sim::Scenario sc = makeScenario();
    std::vector<std::uint8_t> px(160 * 120);
    std::int64_t left = 0, right = 0;
    std::int64_t t = 1000000000, next_frame = t;
    int frame = 0;
    (void)loc.onWheelTicks(t, 0, 0);
    for (int i = 0; i < 50; ++i) {
      t += kTickPeriodNs;
      while (next_frame <= t) {
        if (frame != skip) {
          sim::GroundFrameSample s;
          s.stamp_ns = static_cast<std::uint64_t>(next_frame);
          // push_back, not `= {pose}`: GCC 12 for armhf warns (-Wnonnull) on the
          // initializer-list assignment into an empty vector.
          s.exposure_poses.push_back(
              Pose2{kStart.x_m - ground_step_m * frame, kStart.y_m, kStart.yaw_rad});
          s.height_m = sc.ground_camera.height_m;
          MutableGrayView view(px.data(), 160, 120);
          if (textured) {
            sim::renderGroundFrame(sc.ground_camera, texture(), s, 100 + frame, view);
          } else {  // a bare floor: one gray level with +-1 of sensor noise
            for (std::size_t k = 0; k < px.size(); ++k)
              px[k] = static_cast<std::uint8_t>(140 + static_cast<int>((k * 2654435761u + frame) % 3) - 1);
          }
          (void)loc.onGroundFrame(next_frame, GrayView(px.data(), 160, 120));
        }
        next_frame += kGroundPeriodNs;
        ++frame;
      }
      left += 32;
      right += 32;
      (void)loc.onWheelTicks(t, left, right);
    }
    FilterEstimate e;
    EXPECT_TRUE(loc.estimate(&e));
    moved_m = std::hypot(e.mode.pose.x_m - kStart.x_m, e.mode.pose.y_m - kStart.y_m);
  }
};

}  // namespace

TEST(LocalizerGroundVo, ComputedVisualOdometryCatchesTheSlippingWheels) {
  // The ground stands still under the camera while the wheels spin: the computed visual
  // odometry says 0 m/s and the slip switch predicts with it.
  GroundRun r(0.0, true);
  ASSERT_TRUE(r.loc.hasGroundCamera());
  EXPECT_GE(r.loc.counters().ground_vo_used, 28u);
  EXPECT_GE(r.loc.counters().visual_steps, 40u);
  EXPECT_LT(r.moved_m, 0.1);  // 1 s of wheels would be 0.49 m
}

TEST(LocalizerGroundVo, TexturelessGroundFallsBackToTheWheels) {
  GroundRun r(0.0, false);
  EXPECT_EQ(r.loc.counters().ground_vo_used, 0u);
  // Each frame is textureless; the reference (the first frame) is kept until it is older than
  // max_dt_s, then a gap restarts from the next frame.
  const odometry::GroundVisualOdometry& g = *r.loc.groundVisualOdometry();
  EXPECT_GE(g.count(odometry::GroundVoVerdict::kTextureless), 20u);
  EXPECT_EQ(g.count(odometry::GroundVoVerdict::kTextureless) +
                g.count(odometry::GroundVoVerdict::kGap) +
                g.count(odometry::GroundVoVerdict::kFirstFrame),
            r.loc.counters().ground_frames);
  EXPECT_EQ(r.loc.counters().visual_steps, 0u);
  EXPECT_NEAR(r.moved_m, 0.49, 0.05);  // the wheels' distance
}

TEST(LocalizerGroundVo, TooFastMotionFallsBackToTheWheels) {
  // 60 mm per frame (36 px at 1.67 mm per pixel): beyond what the correlation can follow.
  GroundRun r(0.06, true);
  EXPECT_EQ(r.loc.counters().ground_vo_used, 0u);
  EXPECT_EQ(r.loc.counters().visual_steps, 0u);
  EXPECT_NEAR(r.moved_m, 0.49, 0.05);
}

TEST(LocalizerGroundVo, DroppedGroundFrameIsBridged) {
  // The ground moves with the wheels (16.3 mm per frame at 0.49 m/s); frame 10 is lost.
  GroundRun r(0.49 / 30.0, true, 10);
  const odometry::GroundVisualOdometry& g = *r.loc.groundVisualOdometry();
  EXPECT_EQ(g.droppedFrameCount(), 1u);
  EXPECT_EQ(r.loc.counters().ground_vo_used, r.loc.counters().ground_frames - 1);
  EXPECT_EQ(r.loc.counters().visual_steps, 0u);  // wheels and camera agree: no slip
  EXPECT_NEAR(r.moved_m, 0.49, 0.05);
}
