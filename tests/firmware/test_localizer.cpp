// Unit tests of firmware::Localizer (firmware/localizer/localizer.hpp): the contracts of
// configure(), the per-sample calls, the collapse counter that gates augmented MCL's injection
// and the kidnap prior's anchor (docs/localize.md, "Kidnapping"). Frames are rendered with the
// simulator's sign renderer from chosen robot poses, so every detection's geometry is known:
// a frame shows exactly one sign at a known range straight ahead, and a "kidnap" is a frame
// rendered from a pose the belief does not explain.
//
// The map (four identical signs around a 20 m x 10 m box, which is also the injection region):
//   S0 (0, 5) facing east, S1 (20, 5) facing west, S2 (10, 10) facing south, S3 (10, 0) facing
//   north. A detection of "a sign r metres straight ahead" therefore allows four robot poses:
//   (r, 5, pi), (20 - r, 5, 0), (10, 10 - r, pi/2) and (10, r, -pi/2).
#include <gtest/gtest.h>

#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "alloc_counter.hpp"
#include "localizer.hpp"
#include "signloc/geometry/pose.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/platform/sign_spec_file.hpp"
#include "signloc/sim/scenario.hpp"
#include "signloc/sim/sign_frame_renderer.hpp"
#include "signloc/sim/simulator.hpp"
#include "temp_path.hpp"

using namespace signloc;
using firmware::Localizer;
using firmware::LocalizerFiles;
using firmware::LocalizerOptions;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kWheelRadius = 0.1;  // robot.yaml: both wheels, metres
constexpr double kTrack = 0.5;        // metres
constexpr std::int64_t kTicksPerRev = 2048;
constexpr std::int64_t kTickPeriodNs = 20000000;    // 50 Hz
constexpr std::int64_t kFramePeriodNs = 200000000;  // 5 Hz

// Where the filter starts (robot.yaml's initial pose): S0 4 m straight ahead.
const Pose2 kStart{4.0, 5.0, kPi};
// The kidnap pose of the collapse tests: S2 2.5 m straight ahead. Its detection allows the four
// poses below; none is within 1 m of kStart (the belief cannot explain it: range 2.5 vs 4 m).
const Pose2 kKidnap{10.0, 7.5, kPi / 2};
const Pose2 kKidnapPoses[4] = {
    {2.5, 5.0, kPi}, {17.5, 5.0, 0.0}, {10.0, 7.5, kPi / 2}, {10.0, 2.5, -kPi / 2}};

double distance(const Pose2& a, const Pose2& b) {
  return std::hypot(a.x_m - b.x_m, a.y_m - b.y_m);
}
double yawError(const Pose2& a, const Pose2& b) {
  return std::fabs(wrapAngle(a.yaw_rad - b.yaw_rad));
}

sim::Scenario makeScenario() {
  sim::Scenario sc;
  sc.name = "localizer-unit";
  sc.signs = {{0.0, 5.0, 0.9, 0.0},
              {20.0, 5.0, 0.9, kPi},
              {10.0, 10.0, 0.9, -kPi / 2},
              {10.0, 0.0, 0.9, kPi / 2}};
  sc.camera.width = 640;
  sc.camera.height = 480;
  sc.camera.fx = sc.camera.fy = 520.0;
  sc.camera.cx = 319.5;
  sc.camera.cy = 239.5;
  sc.camera.x_m = 0.20;
  sc.camera.z_m = 0.45;
  sc.camera.pitch_rad = -5.0 * kPi / 180.0;  // tilted up, toward the signs (as tiny.yaml)
  // robot.yaml's geometry (the test's ticks follow it exactly) and noise figures.
  sc.robot.nominal_wheel_radius_m = kWheelRadius;
  sc.robot.nominal_track_width_m = kTrack;
  sc.robot.ticks_per_revolution = kTicksPerRev;
  sc.robot.odometry_v_sigma_mps = 0.02;
  sc.robot.odometry_omega_sigma_radps = 0.03;
  sc.visual_odometry.v_sigma_mps = 0.02;
  sc.visual_odometry.omega_sigma_radps = 0.02;
  return sc;
}

/// Writes map.yaml / calib.yaml / robot.yaml (sim::runDescriptionOf, as `signloc simulate`) into a
/// fresh directory once per process (ctest runs each test in its own process, possibly in
/// parallel).
struct TestFiles {
  test::TempDir tmp{"localizer"};
  std::string dir = tmp.path();
  LocalizerFiles files;
  TestFiles() {
    const sim::Scenario sc = makeScenario();
    const sim::RunDescription run = sim::runDescriptionOf(sc, kStart);
    files.map = dir + "/map.yaml";
    files.calib = dir + "/calib.yaml";
    files.robot = dir + "/robot.yaml";
    files.spec = std::string(SIGNLOC_SOURCE_DIR) + "/data/signs/parking-e.yaml";
    files.weights = std::string(SIGNLOC_SOURCE_DIR) + "/data/detector/perceptron.txt";
    EXPECT_EQ(platform::writeSignMap(files.map, run.map), "");
    EXPECT_EQ(platform::writeCameraCalibration(files.calib, run.calib), "");
    EXPECT_EQ(platform::writeRobotDescription(files.robot, run.robot), "");
  }
};

const TestFiles& testFiles() {
  static const TestFiles f;
  return f;
}

/// Renders the frame the camera sees with the robot at `robot` (the simulator's sign renderer,
/// the background of `signloc simulate --renderer sign`).
class FrameMaker {
 public:
  FrameMaker() : sc_(makeScenario()), pixels_(640 * 480) {
    const auto spec = platform::readSignSpecFile(testFiles().files.spec);
    EXPECT_TRUE(spec.ok) << spec.error;
    renderer_ = std::make_unique<sim::SignFrameRenderer>(spec.spec, 128, 2.0);
  }
  /// The frame; *signs_in_view = how many signs the renderer drew (the tests' premise).
  GrayView render(const Pose2& robot, std::size_t* signs_in_view = nullptr) {
    Eigen::Isometry3d T_map_robot = Eigen::Isometry3d::Identity();
    T_map_robot.linear() =
        Eigen::AngleAxisd(robot.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T_map_robot.translation() = Eigen::Vector3d(robot.x_m, robot.y_m, 0.0);
    sim::FrameRequest req;
    req.frame_index = frame_index_;
    req.noise_seed = 1000 + frame_index_++;
    req.camera = sim::intrinsicsOf(sc_.camera);
    req.signs = sim::signsInView(sc_, T_map_robot * sim::robotToCamera(sc_.camera));
    if (signs_in_view != nullptr) *signs_in_view = req.signs.size();
    std::string why;
    EXPECT_TRUE(renderer_->render(req, MutableGrayView(pixels_.data(), 640, 480), &why)) << why;
    return GrayView(pixels_.data(), 640, 480);
  }

 private:
  sim::Scenario sc_;
  std::vector<std::uint8_t> pixels_;
  std::unique_ptr<sim::FrameRenderer> renderer_;
  std::uint64_t frame_index_ = 0;
};

/// A localizer plus a sensor clock: frames and ticks in non-decreasing time.
struct Rig {
  Localizer loc;
  FrameMaker frames;
  std::int64_t t_ns = 1000000000;
  std::int64_t left = 0, right = 0;

  explicit Rig(const LocalizerOptions& o = LocalizerOptions{}) {
    const std::string err = loc.configure(testFiles().files, o, nullptr);
    EXPECT_EQ(err, "");
  }
  /// One frame rendered at `robot`; returns the detections used.
  std::size_t frame(const Pose2& robot) {
    t_ns += kFramePeriodNs;
    std::size_t in_view = 0;
    const GrayView img = frames.render(robot, &in_view);
    EXPECT_EQ(in_view, 1u) << "test premise: one sign in view at " << robot.x_m << ", "
                           << robot.y_m;
    return loc.onFrame(t_ns, img);
  }
  /// `steps` tick readings at 50 Hz, each wheel advancing by dl / dr ticks per reading.
  void ticks(int steps, std::int64_t dl, std::int64_t dr) {
    for (int i = 0; i < steps; ++i) {
      t_ns += kTickPeriodNs;
      left += dl;
      right += dr;
      (void)loc.onWheelTicks(t_ns, left, right);
    }
  }
  Pose2 pose() {
    FilterEstimate e{};
    EXPECT_TRUE(loc.estimate(&e));
    return e.mode.pose;
  }
  std::uint64_t injected() const { return loc.filterCounters().injected_particles; }
};

// Metres one wheel moves per tick.
constexpr double kMetresPerTick = 2.0 * kPi * kWheelRadius / static_cast<double>(kTicksPerRev);

}  // namespace

// ---- configure() ------------------------------------------------------------------------------

TEST(Localizer, UnconfiguredCallsDoNothing) {
  Localizer loc;
  std::vector<std::uint8_t> px(64 * 48, 128);
  EXPECT_FALSE(loc.onWheelTicks(1, 0, 0));
  EXPECT_FALSE(loc.onWheelTicks(2, 10, 10));
  loc.onVisualOdometry(3, 0.5, 0.0);
  EXPECT_EQ(loc.onFrame(4, GrayView(px.data(), 64, 48)), 0u);
  FilterEstimate e{};
  EXPECT_FALSE(loc.estimate(&e));
  EXPECT_EQ(loc.counters().frames, 0u);
  EXPECT_EQ(loc.counters().wheel_readings, 0u);
  EXPECT_EQ(loc.filterCounters().predictions, 0u);
}

TEST(Localizer, ConfigureErrorsNameTheFileOrOption) {
  const LocalizerFiles good = testFiles().files;
  Localizer loc;
  {
    LocalizerFiles f = good;
    f.robot = testFiles().dir + "/no-such-robot.yaml";
    const std::string err = loc.configure(f, LocalizerOptions{}, nullptr);
    EXPECT_NE(err.find("no-such-robot.yaml"), std::string::npos) << err;
  }
  {
    LocalizerFiles f = good;
    f.map = testFiles().dir + "/no-such-map.yaml";
    const std::string err = loc.configure(f, LocalizerOptions{}, nullptr);
    EXPECT_NE(err.find("no-such-map.yaml"), std::string::npos) << err;
  }
  {
    LocalizerFiles f = good;
    f.map = testFiles().dir + "/empty-map.yaml";
    std::ofstream(f.map) << "frame_id: map\nsigns: []\n";
    const std::string err = loc.configure(f, LocalizerOptions{}, nullptr);
    EXPECT_NE(err.find("empty-map.yaml"), std::string::npos) << err;
    EXPECT_NE(err.find("no signs"), std::string::npos) << err;
  }
  {
    LocalizerFiles f = good;
    f.weights = testFiles().dir + "/no-such-weights.txt";
    const std::string err = loc.configure(f, LocalizerOptions{}, nullptr);
    EXPECT_NE(err.find("no-such-weights.txt"), std::string::npos) << err;
  }
  // Options outside their documented domains.
  const auto optionError = [&](LocalizerOptions o) { return loc.configure(good, o, nullptr); };
  LocalizerOptions o;
  o.kidnap_sigma_m = -1.0;
  EXPECT_NE(optionError(o), "");
  o = {};
  o.kidnap_sigma_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(optionError(o), "");
  o = {};
  o.kidnap_floor = -0.1;
  EXPECT_NE(optionError(o), "");
  o = {};
  o.inject_after_collapses = 0;
  EXPECT_NE(optionError(o), "");
  o = {};
  o.collapse_fraction = 0.0;
  EXPECT_NE(optionError(o), "");
  o = {};
  o.collapse_fraction = 1.5;
  EXPECT_NE(optionError(o), "");
  o = {};
  o.collapse_fraction = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(optionError(o), "");
  o = {};
  o.collapse_max_range_m = -1.0;
  EXPECT_NE(optionError(o).find("collapse_max_range_m"), std::string::npos);
  o = {};
  o.collapse_azimuth_rad = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(optionError(o).find("collapse_azimuth_rad"), std::string::npos);
  o = {};
  o.collapse_range_fraction = -0.1;
  EXPECT_NE(optionError(o), "");
  o = {};
  o.covariance_inflation = 0.9;
  EXPECT_NE(optionError(o).find("covariance inflation"), std::string::npos);
  o = {};
  o.covariance_azimuth_gain = -1.0;
  EXPECT_NE(optionError(o).find("covariance azimuth gain"), std::string::npos);
  // Capacity: more particles than the filter's fixed arrays hold.
  o = {};
  o.particles = static_cast<int>(limits::kMaxParticles) + 1;
  const std::string err = optionError(o);
  EXPECT_NE(err.find("filter"), std::string::npos) << err;
  // The domain's edges are accepted.
  o = {};
  o.collapse_fraction = 1.0;
  o.inject_after_collapses = 1;
  o.kidnap_sigma_m = 0.0;
  o.kidnap_floor = 0.0;
  o.collapse_max_range_m = 0.0;
  o.covariance_inflation = 1.0;
  o.particles = static_cast<int>(limits::kMaxParticles);
  EXPECT_EQ(optionError(o), "");
  // A failed configure leaves the localizer unconfigured (no half-configured pipeline runs).
  o = {};
  o.inject_after_collapses = 0;
  EXPECT_NE(optionError(o), "");
  EXPECT_FALSE(loc.onWheelTicks(1, 0, 0));
  FilterEstimate e{};
  EXPECT_FALSE(loc.estimate(&e));
}

TEST(Localizer, StartsAtTheInitialPoseWithTheMapsBeacons) {
  Rig rig;
  // Particles at robot.yaml's start pose (sigma 5 cm, 0.02 rad): the estimate is there.
  const Pose2 p = rig.pose();
  EXPECT_LT(distance(p, kStart), 0.05);
  EXPECT_LT(yawError(p, kStart), 0.02);
  // beacons(): one per map sign, in map order, at the sign's position facing its way.
  const sim::Scenario sc = makeScenario();
  ASSERT_EQ(rig.loc.beacons().size(), sc.signs.size());
  for (std::size_t i = 0; i < sc.signs.size(); ++i) {
    EXPECT_NEAR(rig.loc.beacons()[i].x_m, sc.signs[i].x_m, 1e-9);
    EXPECT_NEAR(rig.loc.beacons()[i].y_m, sc.signs[i].y_m, 1e-9);
    EXPECT_NEAR(wrapAngle(rig.loc.beacons()[i].yaw_rad - sc.signs[i].yaw_rad), 0.0, 1e-9);
  }
}

// ---- odometry -------------------------------------------------------------------------------

TEST(Localizer, WheelTicksMoveTheBelief) {
  LocalizerOptions o;
  o.calibrate_odometry = false;  // the nominal geometry: the expected motion follows from it
  Rig rig(o);
  // The first reading only starts the differencing.
  EXPECT_FALSE(rig.loc.onWheelTicks(rig.t_ns, 0, 0));
  EXPECT_EQ(rig.loc.counters().wheel_readings, 1u);
  EXPECT_EQ(rig.loc.counters().predictions, 0u);
  EXPECT_TRUE(rig.loc.onWheelTicks(rig.t_ns + kTickPeriodNs, 30, 30));
  EXPECT_EQ(rig.loc.counters().predictions, 1u);
  rig.t_ns += kTickPeriodNs;
  rig.left = rig.right = 30;
  // Straight: 99 more readings of 30 ticks per wheel; the robot faces west (yaw pi).
  rig.ticks(99, 30, 30);
  const double d = 100 * 30 * kMetresPerTick;  // 0.92 m
  Pose2 p = rig.pose();
  EXPECT_NEAR(p.x_m, kStart.x_m - d, 0.1);
  EXPECT_NEAR(p.y_m, kStart.y_m, 0.1);
  EXPECT_LT(yawError(p, kStart), 0.05);
  EXPECT_EQ(rig.loc.counters().predictions, 100u);
  // Turn in place: dtheta = (d_r - d_l) / track = 2 * 20 * 40 ticks * m/tick / track.
  rig.ticks(40, -20, 20);
  const double turn = 2.0 * 40 * 20 * kMetresPerTick / kTrack;  // 0.98 rad to the left
  p = rig.pose();
  EXPECT_NEAR(wrapAngle(p.yaw_rad - (kStart.yaw_rad + turn)), 0.0, 0.05);
  EXPECT_NEAR(p.x_m, kStart.x_m - d, 0.1);
  // Time that does not advance: rejected, nothing predicted, the belief is unchanged.
  const std::size_t before = rig.loc.counters().predictions;
  EXPECT_FALSE(rig.loc.onWheelTicks(rig.t_ns, rig.left + 500, rig.right + 500));
  EXPECT_FALSE(rig.loc.onWheelTicks(rig.t_ns - kTickPeriodNs, rig.left + 500, rig.right + 500));
  EXPECT_EQ(rig.loc.counters().predictions, before);
  EXPECT_NEAR(distance(rig.pose(), p), 0.0, 1e-12);
}

TEST(Localizer, NonFiniteVisualOdometryIsIgnored) {
  Rig rig;  // with the online calibration: a NaN must not poison its fit either
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  (void)rig.loc.onWheelTicks(rig.t_ns, 0, 0);
  for (int i = 0; i < 100; ++i) {
    rig.t_ns += kTickPeriodNs;
    if (i % 5 == 0) rig.loc.onVisualOdometry(rig.t_ns, i % 10 == 0 ? nan : inf, nan);
    rig.left += 30;
    rig.right += 30;
    EXPECT_TRUE(rig.loc.onWheelTicks(rig.t_ns, rig.left, rig.right));
  }
  // The wheels drove the filter (no visual step, no non-finite prediction): 0.92 m west.
  EXPECT_EQ(rig.loc.counters().visual_steps, 0u);
  EXPECT_EQ(rig.loc.filterCounters().rejected_nonfinite, 0u);
  EXPECT_EQ(rig.loc.counters().predictions, 100u);
  const Pose2 p = rig.pose();
  EXPECT_NEAR(p.x_m, kStart.x_m - 100 * 30 * kMetresPerTick, 0.1);
  EXPECT_NEAR(p.y_m, kStart.y_m, 0.1);
  const VelocitySample v = rig.loc.odometryCalibrator().apply({0.5, 0.1, 0});
  EXPECT_TRUE(std::isfinite(v.v_mps) && std::isfinite(v.omega_radps));
  EXPECT_EQ(rig.loc.odometryCalibrator().pairsUsed(), 0u);
}

TEST(Localizer, SlipSwitchPredictsWithVisualOdometry) {
  LocalizerOptions o;
  o.calibrate_odometry = false;
  Rig rig(o);
  // The wheels spin (0.49 m/s) while the visual odometry says the robot stands still: after
  // the switch's enter samples the filter predicts with the visual odometry.
  (void)rig.loc.onWheelTicks(rig.t_ns, 0, 0);
  for (int i = 0; i < 50; ++i) {
    rig.t_ns += kTickPeriodNs;
    rig.loc.onVisualOdometry(rig.t_ns, 0.0, 0.0);
    rig.left += 32;
    rig.right += 32;
    (void)rig.loc.onWheelTicks(rig.t_ns, rig.left, rig.right);
  }
  EXPECT_EQ(rig.loc.counters().predictions, 50u);
  EXPECT_GE(rig.loc.counters().visual_steps, 45u);
  // 1 s of wheels would be 0.49 m; at most the few wheel steps before the switch remain.
  EXPECT_LT(distance(rig.pose(), kStart), 0.1);
}

// Contract (localizer.hpp): "Returns true when the filter was predicted";
// LocalizerCounters::predictions "readings that moved the filter (first one: none)". The first
// tick interval and the first one after a wheel gap move the belief too: onWheelTicks
// integrates each sample over its own wheel interval (the filter's own clock would start at the
// first velocity sample and lose that interval, and after a gap see the whole gap and reject
// the next one). Here the first interval is 0.5 s with 1000 ticks per wheel: 0.307 m the
// belief should move west.
TEST(Localizer, FirstTickIntervalMovesTheBelief) {
  LocalizerOptions o;
  o.calibrate_odometry = false;
  Rig rig(o);
  EXPECT_FALSE(rig.loc.onWheelTicks(rig.t_ns, 0, 0));
  EXPECT_TRUE(rig.loc.onWheelTicks(rig.t_ns + 500000000, 1000, 1000));
  EXPECT_EQ(rig.loc.filterCounters().predictions, rig.loc.counters().predictions);
  EXPECT_NEAR(rig.pose().x_m, kStart.x_m - 1000 * kMetresPerTick, 0.05);
  // After a 2 s gap the wheel odometry restarts (false), and the next interval is lost again:
  // the filter's clock still holds the reading before the gap and rejects the 2.5 s step.
  const double x_before = rig.pose().x_m;
  EXPECT_FALSE(rig.loc.onWheelTicks(rig.t_ns + 2500000000, 1000, 1000));
  EXPECT_TRUE(rig.loc.onWheelTicks(rig.t_ns + 3000000000, 2000, 2000));
  EXPECT_EQ(rig.loc.filterCounters().rejected_dt, 0u);
  EXPECT_NEAR(rig.pose().x_m, x_before - 1000 * kMetresPerTick, 0.05);
}

// ---- frames ---------------------------------------------------------------------------------

TEST(Localizer, InvalidAndSignFreeFramesChangeNothing) {
  Rig rig;
  const Pose2 before = rig.pose();
  EXPECT_EQ(rig.loc.onFrame(rig.t_ns, GrayView()), 0u);  // empty view: the detector's error
  std::vector<std::uint8_t> flat(640 * 480, 128);
  EXPECT_EQ(rig.loc.onFrame(rig.t_ns + 1, GrayView(flat.data(), 640, 480)), 0u);
  EXPECT_EQ(rig.loc.counters().frames, 2u);
  EXPECT_EQ(rig.loc.counters().detections, 0u);
  EXPECT_EQ(rig.loc.counters().corrections, 0u);
  EXPECT_EQ(rig.loc.filterCounters().corrections, 0u);
  const Pose2 after = rig.pose();
  EXPECT_EQ(after.x_m, before.x_m);
  EXPECT_EQ(after.y_m, before.y_m);
  EXPECT_EQ(after.yaw_rad, before.yaw_rad);
}

TEST(Localizer, FrameOfAnotherSizeThanTheCalibrationIsCountedNotDetected) {
  Rig rig;
  ASSERT_EQ(rig.loc.calibrationWidth(), 640);
  ASSERT_EQ(rig.loc.calibrationHeight(), 480);
  std::size_t in_view = 0;
  const GrayView full = rig.frames.render(kStart, &in_view);
  // The same pixels seen as a 320x240 image (first rows): not the calibration's size.
  const GrayView cropped(full.data, 320, 240, full.stride);
  EXPECT_EQ(rig.loc.onFrame(rig.t_ns, cropped), 0u);
  EXPECT_EQ(rig.loc.counters().frames, 1u);
  EXPECT_EQ(rig.loc.counters().size_mismatch_frames, 1u);
  EXPECT_EQ(rig.loc.counters().detections, 0u);
}

// A tick counter that wraps (int64 totals past INT64_MAX) moves the belief exactly as the same
// steps from zero do: the differencing is modulo 2^64 (WheelOdometry, DiffDriveParams).
TEST(Localizer, WrappingTickCountersMoveTheBeliefLikeUnwrappedOnes) {
  LocalizerOptions o;
  o.calibrate_odometry = false;
  Rig plain(o), wrapped(o);
  // The counter a 64-bit register would hold (unsigned arithmetic: wraps, no overflow).
  const auto reading = [](std::uint64_t start, std::uint64_t step) {
    const std::uint64_t u = start + step;
    std::int64_t v;
    std::memcpy(&v, &u, sizeof v);
    return v;
  };
  const std::uint64_t start = std::numeric_limits<std::int64_t>::max() - 1500;
  std::int64_t last = 0;
  for (int i = 0; i <= 100; ++i) {  // 3000 ticks per wheel: the wrapped counters pass INT64_MAX
    const std::int64_t t = plain.t_ns + i * kTickPeriodNs;
    (void)plain.loc.onWheelTicks(t, 30 * i, 30 * i);
    last = reading(start, 30u * static_cast<std::uint64_t>(i));
    (void)wrapped.loc.onWheelTicks(t, last, last);
  }
  EXPECT_LT(last, 0);
  EXPECT_EQ(wrapped.loc.counters().predictions, plain.loc.counters().predictions);
  const Pose2 a = plain.pose(), b = wrapped.pose();
  EXPECT_EQ(a.x_m, b.x_m);
  EXPECT_EQ(a.y_m, b.y_m);
  EXPECT_EQ(a.yaw_rad, b.yaw_rad);
  EXPECT_GT(distance(a, kStart), 0.5);  // it did move (0.92 m)
}

TEST(Localizer, ConsistentDetectionCorrectsWithoutInjection) {
  Rig rig;
  for (int i = 0; i < 5; ++i) EXPECT_EQ(rig.frame(kStart), 1u);
  const firmware::LocalizerCounters& c = rig.loc.counters();
  EXPECT_EQ(c.frames, 5u);
  EXPECT_EQ(c.detections, 5u);
  EXPECT_EQ(c.corrections, 5u);
  EXPECT_GE(c.solutions_used, 5u);
  EXPECT_EQ(rig.injected(), 0u);
  EXPECT_LT(distance(rig.pose(), kStart), 0.15);
  EXPECT_LT(yawError(rig.pose(), kStart), 0.05);
}

// ---- augmented MCL: the collapse counter ---------------------------------------------------
//
// w_slow starts at 0 and averages each detection's mean likelihood with alpha_slow = 0.05, so a
// detection can only count as collapsed (mean < collapse_fraction x w_slow) once some consistent
// detections have built w_slow up: 10 frames at the start pose first. A kidnap frame then fits
// no particle (its mean likelihood is the 0.01 floor), i.e. it is collapsed.

namespace {
constexpr int kWarmupFrames = 10;
}

TEST(Localizer, InjectsAtTheThirdConsecutiveCollapseOnly) {
  Rig rig;  // defaults: inject_after_collapses = 3
  for (int i = 0; i < kWarmupFrames; ++i) ASSERT_EQ(rig.frame(kStart), 1u);
  ASSERT_EQ(rig.injected(), 0u);
  // Two collapsed detections: no injection; the belief stays where it was.
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(rig.frame(kKidnap), 1u);
    EXPECT_EQ(rig.injected(), 0u) << "collapse " << i + 1;
  }
  EXPECT_LT(distance(rig.pose(), kStart), 0.15);
  // A consistent detection resets the count ...
  ASSERT_EQ(rig.frame(kStart), 1u);
  EXPECT_EQ(rig.injected(), 0u);
  // ... so two more collapses (4 in all, 2 consecutive) still do not inject ...
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(rig.frame(kKidnap), 1u);
    EXPECT_EQ(rig.injected(), 0u) << "collapse " << i + 1 << " after the reset";
  }
  // ... and the third consecutive one does.
  ASSERT_EQ(rig.frame(kKidnap), 1u);
  EXPECT_GT(rig.injected(), 0u);
  // The injected particles come from the poses the detection allows: after two more frames the
  // estimate is one of them.
  ASSERT_EQ(rig.frame(kKidnap), 1u);
  ASSERT_EQ(rig.frame(kKidnap), 1u);
  const Pose2 p = rig.pose();
  double nearest = 1e9;
  for (const Pose2& h : kKidnapPoses)
    if (yawError(p, h) < 0.2) nearest = std::min(nearest, distance(p, h));
  EXPECT_LT(nearest, 0.3) << "estimate " << p.x_m << ", " << p.y_m << ", " << p.yaw_rad;
}

// A small E's P3P orientation scatters: detections that disagree with the belief only by a
// rotation about the sign (range and the camera's bearing agree) never declare it lost. The robot
// is put 0.5 rad around S0 at the same 4 m, still facing it: a collapse each frame, no injection;
// with the rule off (collapse_max_range_m 0) the third such collapse injects.
TEST(Localizer, ARotationAboutTheSignIsNoEvidenceOfALostBelief) {
  const double a = 0.5;
  const Pose2 rotated{4.0 * std::cos(a), 5.0 + 4.0 * std::sin(a), kPi + a};
  for (const double max_range_m : {LocalizerOptions{}.collapse_max_range_m, 0.0}) {
    LocalizerOptions o;
    o.collapse_max_range_m = max_range_m;
    Rig rig(o);
    for (int i = 0; i < kWarmupFrames; ++i) ASSERT_EQ(rig.frame(kStart), 1u);
    for (int i = 0; i < 4; ++i) ASSERT_EQ(rig.frame(rotated), 1u);
    if (max_range_m > 0.0)
      EXPECT_EQ(rig.injected(), 0u) << "rule on";
    else
      EXPECT_GT(rig.injected(), 0u) << "rule off: the test's collapses are real";
  }
}

// The injection averages the collapse run: three collapsed frames with S2 2.8, 2.5 and 2.2 m
// ahead (the robot does not move: no ticks) allow the pose (10, 7.2 / 7.5 / 7.8, pi/2) each; the
// particles injected at the third are drawn around their mean y 7.5, not the last frame's 7.8.
TEST(Localizer, InjectionAveragesTheCollapseRunsPoses) {
  Rig rig;
  for (int i = 0; i < kWarmupFrames; ++i) ASSERT_EQ(rig.frame(kStart), 1u);
  for (const double y_m : {7.2, 7.5, 7.8}) ASSERT_EQ(rig.frame({10.0, y_m, kPi / 2}), 1u);
  ASSERT_GT(rig.injected(), 0u);
  const ParticleFilter& pf = rig.loc.filter();
  double sum_y = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < pf.size(); ++i) {
    const Pose2 q = pf.particle(i);
    if (std::fabs(q.x_m - 10.0) < 1.0 && q.y_m > 6.0 && q.y_m < 9.5 &&
        yawError(q, {0.0, 0.0, kPi / 2}) < 0.3) {
      sum_y += q.y_m;
      ++n;
    }
  }
  ASSERT_GT(n, 20) << "injected around S2's hypothesis";
  EXPECT_NEAR(sum_y / n, 7.5, 0.1) << n << " particles";
}

// inject_after_collapses = n: the n-th consecutive collapse injects, none before. The filter
// injects only while its probability 1 - w_fast / w_slow reaches 5 %; after 20 consistent frames
// w_slow ~ 0.64 L (L: their mean likelihood) and w_fast ~ L, and each collapse halves w_fast
// (alpha_fast 0.5), so from the first collapse on that probability is >= 18 %: the collapse count
// alone decides when.
TEST(Localizer, InjectionWaitsForInjectAfterCollapses) {
  for (const int n : {1, 2, 4}) {
    LocalizerOptions o;
    o.inject_after_collapses = n;
    Rig rig(o);
    for (int i = 0; i < 20; ++i) ASSERT_EQ(rig.frame(kStart), 1u);
    ASSERT_EQ(rig.injected(), 0u);
    for (int k = 1; k < n; ++k) {
      ASSERT_EQ(rig.frame(kKidnap), 1u);
      EXPECT_EQ(rig.injected(), 0u) << "inject_after " << n << ", collapse " << k;
    }
    ASSERT_EQ(rig.frame(kKidnap), 1u);
    EXPECT_GT(rig.injected(), 0u) << "inject_after " << n << ", collapse " << n;
  }
}

TEST(Localizer, NoInjectionWithAugmentedMclOff) {
  LocalizerOptions o;
  o.alpha_slow = 0.0;
  Rig rig(o);
  for (int i = 0; i < kWarmupFrames; ++i) ASSERT_EQ(rig.frame(kStart), 1u);
  for (int i = 0; i < 5; ++i) ASSERT_EQ(rig.frame(kKidnap), 1u);
  EXPECT_EQ(rig.injected(), 0u);
  // Lost: the belief never left the start pose (docs/localize.md: "stays lost").
  EXPECT_LT(distance(rig.pose(), kStart), 0.3);
}

// configure() again starts over: counters, filter (particles back at the start pose). (Its
// reset of the collapse count is not observable: right after configure w_slow is 0, and the
// consistent detections that rebuild it reset the count anyway.)
TEST(Localizer, ConfigureAgainStartsOver) {
  Rig rig;
  for (int i = 0; i < 3; ++i) ASSERT_EQ(rig.frame(kStart), 1u);
  rig.ticks(50, 30, 30);
  ASSERT_GT(distance(rig.pose(), kStart), 0.3);
  ASSERT_EQ(rig.loc.configure(testFiles().files, LocalizerOptions{}, nullptr), "");
  const firmware::LocalizerCounters& c = rig.loc.counters();
  EXPECT_EQ(c.frames, 0u);
  EXPECT_EQ(c.detections, 0u);
  EXPECT_EQ(c.corrections, 0u);
  EXPECT_EQ(c.wheel_readings, 0u);
  EXPECT_EQ(c.predictions, 0u);
  EXPECT_EQ(rig.loc.filterCounters().corrections, 0u);
  EXPECT_EQ(rig.loc.filterCounters().predictions, 0u);
  EXPECT_LT(distance(rig.pose(), kStart), 0.05);
  // The wheel odometry starts over too: the next reading is a first reading again.
  EXPECT_FALSE(rig.loc.onWheelTicks(rig.t_ns + kTickPeriodNs, rig.left + 30, rig.right + 30));
}

// collapse_fraction: a detection is collapsed when its mean likelihood is below collapse_fraction
// x w_slow. The mean likelihood is never below the filter's 0.01 floor (a fraction of the peak
// 1) and w_slow, an average of such means, never above 1; so with collapse_fraction 0.01 no
// detection collapses and a kidnapped robot is never re-injected.
TEST(Localizer, CollapseFractionScalesTheCollapseThreshold) {
  LocalizerOptions o;
  o.collapse_fraction = 0.01;
  o.inject_after_collapses = 1;
  Rig rig(o);
  for (int i = 0; i < 20; ++i) ASSERT_EQ(rig.frame(kStart), 1u);
  for (int i = 0; i < 4; ++i) ASSERT_EQ(rig.frame(kKidnap), 1u);
  EXPECT_EQ(rig.injected(), 0u);
}

// A P3P solution that puts the robot more than 0.25 m off the ground is rejected: a map whose
// signs are 0.6 m lower than the rendered ones makes every solution put the robot 0.6 m up.
TEST(Localizer, OffGroundSolutionsAreRejected) {
  platform::SignMap map;
  ASSERT_EQ(platform::loadSignMap(testFiles().files.map, &map), "");
  for (platform::MapSign& s : map.signs) s.z_m -= 0.6;
  LocalizerFiles files = testFiles().files;
  files.map = testFiles().dir + "/map-low.yaml";
  ASSERT_EQ(platform::writeSignMap(files.map, map), "");
  Localizer loc;
  ASSERT_EQ(loc.configure(files, LocalizerOptions{}, nullptr), "");
  FrameMaker frames;
  EXPECT_EQ(loc.onFrame(1000, frames.render(kStart)), 0u);
  EXPECT_GE(loc.counters().rejected_solutions, 1u);
  EXPECT_EQ(loc.counters().detections, 0u);
  EXPECT_EQ(loc.counters().corrections, 0u);
  EXPECT_EQ(loc.filterCounters().corrections, 0u);
}

// ---- augmented MCL: the kidnap prior's anchor ------------------------------------------------
//
// The prior weighs each pose the kidnap detection allows by exp(-d^2 / 2 sigma^2) + floor, d =
// distance to the belief when it was last unimodal. Here the robot starts at (4, 5) facing east,
// drives 12 m east on its wheels to P1 = (16, 5) (S1 4 m ahead; the belief stays unimodal),
// and is then kidnapped to a pose showing S2 2.5 m ahead. Of the four poses that detection
// allows, (17.5, 5, 0) is 1.5 m from P1 and (2.5, 5, pi) 1.5 m from the start; with sigma 2 m
// the prior gives the first ~90 % of the injected particles. An anchor that stayed at the
// initial pose would pick the second instead.

TEST(Localizer, KidnapPriorIsCentredOnTheLastUnimodalBelief) {
  // A robot.yaml starting at (4, 5) facing east.
  const std::string robot_path = testFiles().dir + "/robot-east.yaml";
  {
    platform::RobotDescription robot;
    ASSERT_EQ(platform::loadRobotDescription(testFiles().files.robot, &robot), "");
    robot.initial_pose = Pose2{4.0, 5.0, 0.0};
    ASSERT_EQ(platform::writeRobotDescription(robot_path, robot), "");
  }
  LocalizerFiles files = testFiles().files;
  files.robot = robot_path;
  LocalizerOptions o;
  o.kidnap_sigma_m = 2.0;
  o.calibrate_odometry = false;
  Localizer loc;
  ASSERT_EQ(loc.configure(files, o, nullptr), "");
  FrameMaker frames;
  std::int64_t t = 1000000000;
  std::int64_t ticks = 0;
  (void)loc.onWheelTicks(t, 0, 0);
  // 12 m at ~0.49 m/s: 32 ticks per wheel per 20 ms reading.
  const auto n_readings = static_cast<int>(std::lround(12.0 / (32 * kMetresPerTick)));
  for (int i = 0; i < n_readings; ++i) {
    t += kTickPeriodNs;
    ticks += 32;
    (void)loc.onWheelTicks(t, ticks, ticks);
  }
  const Pose2 p1{4.0 + n_readings * 32 * kMetresPerTick, 5.0, 0.0};
  ASSERT_NEAR(p1.x_m, 16.0, 0.01);
  FilterEstimate e{};
  ASSERT_TRUE(loc.estimate(&e));
  ASSERT_LT(distance(e.mode.pose, p1), 0.3) << "dead reckoning premise";
  const auto frame = [&](const Pose2& robot) {
    t += kFramePeriodNs;
    std::size_t in_view = 0;
    const GrayView img = frames.render(robot, &in_view);
    EXPECT_EQ(in_view, 1u);
    return loc.onFrame(t, img);
  };
  for (int i = 0; i < kWarmupFrames; ++i) ASSERT_EQ(frame(p1), 1u);
  ASSERT_EQ(loc.filterCounters().injected_particles, 0u);
  // Kidnapped: 3 collapses inject; two more frames let the injected particles take over.
  for (int i = 0; i < 5; ++i) ASSERT_EQ(frame(kKidnap), 1u);
  ASSERT_GT(loc.filterCounters().injected_particles, 0u);
  ASSERT_TRUE(loc.estimate(&e));
  const Pose2 near_p1{17.5, 5.0, 0.0};
  const Pose2 near_start{2.5, 5.0, kPi};
  EXPECT_LT(distance(e.mode.pose, near_p1), 0.3)
      << "estimate " << e.mode.pose.x_m << ", " << e.mode.pose.y_m << ", " << e.mode.pose.yaw_rad;
  EXPECT_LT(yawError(e.mode.pose, near_p1), 0.1);
  // The mode is carried by most of the weight: the prior put most injected particles there.
  EXPECT_GT(e.mode.weight, 0.6);
  EXPECT_GT(distance(e.mode.pose, near_start), 10.0);
}

// While the belief is not unimodal, the anchor stays where the belief last was unimodal. Start
// at (4, 5, pi) (consistent frames), kidnap 1 to kKidnap: with the default sigma 5 m the prior
// splits the injection over kKidnapPoses ~51 / 2 / 24 / 24 %, and frames showing the same sign
// keep all four (identical signs), so the belief stays multimodal with its mode at (2.5, 5, pi).
// Every mode then turns by pi and drives 6 m on the wheels: the mode goes to (8.5, 5, 0); the
// anchor must stay at (4, 5). Kidnap 2 shows S0 4 m ahead (the start frame), which no mode
// explains; of its four poses (4, 5, pi) is 0 m from the anchor and (10, 6) / (10, 4) are 6.1 m
// (prior 1.02 vs 0.50 each: the start pose wins). Had the anchor followed the multimodal mode
// (8.5, 5), (10, 6) / (10, 4) at 1.8 m would win over (4, 5) at 4.5 m (0.96 each vs 0.69).
TEST(Localizer, KidnapAnchorIgnoresAMultimodalBelief) {
  LocalizerOptions o;
  o.calibrate_odometry = false;
  Rig rig(o);
  for (int i = 0; i < kWarmupFrames; ++i) ASSERT_EQ(rig.frame(kStart), 1u);
  for (int i = 0; i < 6; ++i) ASSERT_EQ(rig.frame(kKidnap), 1u);
  const std::uint64_t first_injection = rig.injected();
  ASSERT_GT(first_injection, 0u);
  FilterEstimate e{};
  ASSERT_TRUE(rig.loc.estimate(&e));
  ASSERT_LT(distance(e.mode.pose, kKidnapPoses[0]), 0.3) << "premise: mode at (2.5, 5, pi)";
  ASSERT_LT(e.mode.weight, 0.75) << "premise: the belief is multimodal";
  // Turn in place by pi (128 readings of -/+20 ticks: 0.0245 rad each), then 6 m straight.
  (void)rig.loc.onWheelTicks(rig.t_ns, rig.left, rig.right);  // after the frames: restart
  rig.ticks(128, -20, 20);
  rig.ticks(611, 32, 32);
  ASSERT_TRUE(rig.loc.estimate(&e));
  ASSERT_LT(distance(e.mode.pose, Pose2{8.5, 5.0, 0.0}), 0.4)
      << "premise: mode " << e.mode.pose.x_m << ", " << e.mode.pose.y_m;
  for (int i = 0; i < 5; ++i) ASSERT_EQ(rig.frame(kStart), 1u);
  ASSERT_GT(rig.injected(), first_injection);
  ASSERT_TRUE(rig.loc.estimate(&e));
  EXPECT_LT(distance(e.mode.pose, kStart), 0.3)
      << "estimate " << e.mode.pose.x_m << ", " << e.mode.pose.y_m << ", " << e.mode.pose.yaw_rad;
  EXPECT_LT(yawError(e.mode.pose, kStart), 0.1);
}

// ---- observer and allocation contracts ----------------------------------------------------

TEST(Localizer, ObserverSeesEachDetectionAndDoesNotChangeTheEstimate) {
  Rig plain;
  Rig observed;
  std::vector<firmware::DetectionReport> reports;
  std::vector<std::size_t> solution_counts;
  observed.loc.setDetectionObserver([&](const firmware::DetectionReport& r) {
    reports.push_back(r);
    solution_counts.push_back(r.solutions.size());
  });
  std::vector<std::int64_t> stamps;
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(plain.frame(kStart), 1u);
    EXPECT_EQ(observed.frame(kStart), 1u);
    stamps.push_back(observed.t_ns);
    observed.ticks(5, 10, 10);
    plain.ticks(5, 10, 10);
  }
  ASSERT_EQ(reports.size(), 4u);
  for (std::size_t i = 0; i < reports.size(); ++i) {
    EXPECT_EQ(reports[i].stamp_ns, stamps[i]);
    EXPECT_GE(solution_counts[i], 1u);
    EXPECT_LT(distance(reports[i].before, kStart), 0.3);
    EXPECT_LT(distance(reports[i].after, kStart), 0.3);
  }
  FilterEstimate a, b;
  ASSERT_TRUE(plain.loc.estimate(&a));
  ASSERT_TRUE(observed.loc.estimate(&b));
  EXPECT_EQ(a.mode.pose.x_m, b.mode.pose.x_m);
  EXPECT_EQ(a.mode.pose.y_m, b.mode.pose.y_m);
  EXPECT_EQ(a.mode.pose.yaw_rad, b.mode.pose.yaw_rad);
  EXPECT_EQ(a.mean.pose.x_m, b.mean.pose.x_m);
}

TEST(Localizer, EstimateAfterAFrameIsTheFreshlyComputedOne) {
  // estimate() reuses the frame's own mode search while the filter is unchanged; the observer's
  // `after` is computed afresh on the same final state (no unseen correction by default).
  Rig rig;
  std::vector<Pose2> after;
  rig.loc.setDetectionObserver([&](const firmware::DetectionReport& r) { after.push_back(r.after); });
  for (int i = 0; i < 4; ++i) {
    ASSERT_EQ(rig.frame(kStart), 1u);
    FilterEstimate e{};
    ASSERT_TRUE(rig.loc.estimate(&e));
    ASSERT_EQ(after.size(), static_cast<std::size_t>(i + 1));
    EXPECT_EQ(e.mode.pose.x_m, after.back().x_m);
    EXPECT_EQ(e.mode.pose.y_m, after.back().y_m);
    EXPECT_EQ(e.mode.pose.yaw_rad, after.back().yaw_rad);
    rig.ticks(5, 10, 10);  // the prediction moves the belief: the next estimate is recomputed
    FilterEstimate moved{};
    ASSERT_TRUE(rig.loc.estimate(&moved));
    EXPECT_TRUE(moved.mode.pose.x_m != e.mode.pose.x_m || moved.mode.pose.y_m != e.mode.pose.y_m);
  }
}

TEST(Localizer, PerSampleCallsDoNotAllocate) {
  Rig rig;
  rig.ticks(2, 10, 10);
  for (int i = 0; i < kWarmupFrames; ++i) ASSERT_EQ(rig.frame(kStart), 1u);
  (void)rig.loc.onWheelTicks(rig.t_ns, rig.left, rig.right);  // after the gap: restart
  // Render first (the renderer allocates), then feed inside the no-allocation scope.
  for (int i = 0; i < 4; ++i) {
    rig.t_ns += kFramePeriodNs;
    const GrayView img = rig.frames.render(kKidnap);
    std::size_t used = 0;
    SIGNLOC_EXPECT_NO_ALLOCATIONS(used = rig.loc.onFrame(rig.t_ns, img));
    EXPECT_EQ(used, 1u);
    bool predicted = false;
    SIGNLOC_EXPECT_NO_ALLOCATIONS(
        predicted = rig.loc.onWheelTicks(rig.t_ns + 1, rig.left += 10, rig.right += 10),
        rig.loc.onVisualOdometry(rig.t_ns + 2, 0.1, 0.0));
    EXPECT_TRUE(predicted);
    FilterEstimate e{};
    SIGNLOC_EXPECT_NO_ALLOCATIONS(EXPECT_TRUE(rig.loc.estimate(&e)));
  }
  // The sequence above went through the injection (3rd collapse): its poses, too, were stored
  // without allocating.
  EXPECT_GT(rig.injected(), 0u);
}

// ---- global start (docs/global-localization.md) ----------------------------------------------

TEST(Localizer, GlobalStartSpreadsThenKeepsOneModePerSign) {
  LocalizerOptions o;
  o.global_init = true;
  o.particles = 2000;
  Rig rig(o);
  EXPECT_TRUE(rig.loc.globalStart());
  EXPECT_EQ(rig.loc.state(), firmware::LocalizerState::kInitializing);
  // The map-derived region covers every sign's visible fan, beyond the signs' own box.
  const Region2& r = rig.loc.startRegion();
  EXPECT_LT(r.min_y_m, 0.0);
  EXPECT_GT(r.max_y_m, 10.0);
  firmware::LocalizerEstimate e;
  ASSERT_TRUE(rig.loc.estimateWithCovariance(&e));
  EXPECT_GT(e.covariance(0, 0), 4.0);  // spread over metres
  // A sign 4 m straight ahead: one hypothesis per sign (kKidnapPoses' geometry at 4 m).
  for (int i = 0; i < 5; ++i) EXPECT_EQ(rig.frame(kStart), 1u);
  EXPECT_EQ(rig.loc.counters().resets, 1u);
  EXPECT_EQ(rig.loc.state(), firmware::LocalizerState::kAmbiguous);
  EXPECT_EQ(rig.loc.modeCount(), 4u);
  const Pose2 hypotheses[4] = {kStart, {16.0, 5.0, 0.0}, {10.0, 6.0, kPi / 2}, {10.0, 4.0, -kPi / 2}};
  for (const firmware::BeliefMode& m : rig.loc.modes()) {
    double nearest = 1e9;
    for (const Pose2& h : hypotheses) nearest = std::min(nearest, distance(m.pose, h));
    EXPECT_LT(nearest, 0.3) << m.pose.x_m << ", " << m.pose.y_m;
    EXPECT_GT(m.weight, 0.1);
  }
}

// Tracking covariance: the cloud's plus (g r sigma)^2 across the line of sight of the sign seen
// last, sigma = 1.4826 x the median |bearing innovation|. At kStart S0 lies 4 m behind along -x:
// the term adds to c_yy only (the same run with g = 0 gives the cloud's).
TEST(Localizer, TrackingCovarianceAddsTheAzimuthAcrossTheLineOfSight) {
  LocalizerOptions off;
  off.covariance_azimuth_gain = 0.0;
  Rig with, without(off);
  for (int i = 0; i < 4; ++i) {
    ASSERT_EQ(with.frame(kStart), 1u);
    ASSERT_EQ(without.frame(kStart), 1u);
  }
  firmware::LocalizerEstimate a, b;
  ASSERT_TRUE(with.loc.estimateWithCovariance(&a));
  ASSERT_TRUE(without.loc.estimateWithCovariance(&b));
  ASSERT_EQ(a.state, firmware::LocalizerState::kTracking);
  const double g = LocalizerOptions{}.covariance_azimuth_gain;
  const double s_m = g * 1.4826 * with.loc.residuals().stats().bearing_median_abs_rad * 4.0;
  ASSERT_GT(s_m, 0.0) << "premise: rendered detections have a bearing innovation";
  EXPECT_NEAR(a.covariance(1, 1) - b.covariance(1, 1), s_m * s_m, 0.1 * s_m * s_m);
  EXPECT_NEAR(a.covariance(0, 0), b.covariance(0, 0), 1e-4 * s_m * s_m);
  EXPECT_NEAR(a.covariance(2, 2), b.covariance(2, 2), 1e-12);
}

TEST(Localizer, RobotYamlWithoutInitialPoseStartsGlobally) {
  const TestFiles& tf = testFiles();
  platform::RobotDescription robot;
  ASSERT_EQ(platform::loadRobotDescription(tf.files.robot, &robot), "");
  robot.has_initial_pose = false;
  LocalizerFiles files = tf.files;
  files.robot = tf.dir + "/robot-no-start.yaml";
  ASSERT_EQ(platform::writeRobotDescription(files.robot, robot), "");
  platform::RobotDescription back;
  ASSERT_EQ(platform::loadRobotDescription(files.robot, &back), "");
  EXPECT_FALSE(back.has_initial_pose);
  Localizer loc;
  ASSERT_EQ(loc.configure(files, LocalizerOptions{}, nullptr), "");
  EXPECT_TRUE(loc.globalStart());
  EXPECT_EQ(loc.state(), firmware::LocalizerState::kInitializing);
}

TEST(Localizer, GlobalStartRegionOptionIsUsedAndChecked) {
  LocalizerOptions o;
  o.global_init = true;
  o.has_region = true;
  o.region = Region2{1.0, 2.0, 5.0, 4.0};
  Localizer loc;
  ASSERT_EQ(loc.configure(testFiles().files, o, nullptr), "");
  EXPECT_EQ(loc.startRegion().min_x_m, 1.0);
  EXPECT_EQ(loc.startRegion().max_y_m, 4.0);
  o.region = Region2{1.0, 2.0, 1.0, 4.0};  // empty
  EXPECT_NE(loc.configure(testFiles().files, o, nullptr).find("start region"), std::string::npos);
  o.has_region = false;
  o.mode_weight = 1.5;
  EXPECT_NE(loc.configure(testFiles().files, o, nullptr).find("mode weight"), std::string::npos);
}

TEST(Localizer, TrackingEstimateCarriesASmallCovariance) {
  Rig rig;
  for (int i = 0; i < 5; ++i) ASSERT_EQ(rig.frame(kStart), 1u);
  firmware::LocalizerEstimate e;
  ASSERT_TRUE(rig.loc.estimateWithCovariance(&e));
  EXPECT_EQ(e.state, firmware::LocalizerState::kTracking);
  EXPECT_EQ(e.modes, 1u);
  EXPECT_LT(distance(e.pose, kStart), 0.15);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(e.covariance);
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
  EXPECT_LT(e.covariance(0, 0) + e.covariance(1, 1), 0.1);
}

namespace {

/// The slip switch's transitions (s) on a start at 0.25 m/s^2 to 0.5 m/s and a turn ramped up
/// and down at 1.2 rad/s^2 to 0.6 rad/s (ticks at 50 Hz, visual odometry at 10 Hz averaged over
/// its interval), the wheels' heading rate `spin_radps` too high from 3.0 to 3.5 s.
std::vector<double> slipTransitions(const SlipConfig& config, double spin_radps) {
  OdometrySelector sel;
  EXPECT_TRUE(sel.configure(config, 200000000).isOk());
  // An interval's mean of these ramps is their value at its middle (but at the kinks).
  const auto speed_at = [](double t_s) { return std::fmin(0.5, 0.25 * t_s); };
  const auto turn_at = [](double t_s) {
    return std::fmin(0.6, std::fmax(0.0, std::fmin(1.2 * (t_s - 2.0), 1.2 * (5.5 - t_s))));
  };
  std::vector<double> transitions;
  bool slipping = false;
  for (int tick = 1; tick <= 400; ++tick) {
    const double t_s = 0.02 * tick;
    const std::int64_t stamp_ns = 20000000LL * tick;
    if (tick % 5 == 0) sel.onVisual({speed_at(t_s - 0.05), turn_at(t_s - 0.05), stamp_ns});
    const bool spinning = t_s > 3.0 + 1e-9 && t_s <= 3.5 + 1e-9;
    const VelocitySample wheel{speed_at(t_s - 0.01),
                               turn_at(t_s - 0.01) + (spinning ? spin_radps : 0.0), stamp_ns};
    if (sel.select(wheel).slipping == slipping) continue;
    slipping = !slipping;
    transitions.push_back(t_s);
  }
  return transitions;
}

}  // namespace

TEST(LocalizerSlipConfig, TheMappersAllowanceExplainsAccelerationsAndStillCatchesASpin) {
  const SlipConfig plain = firmware::localizerSlipConfig();
  const SlipConfig mapping = firmware::localizerSlipConfig(true);
  EXPECT_EQ(plain.max_accel_mps2, 0.0);
  EXPECT_EQ(plain.max_turn_accel_radps2, 0.0);
  EXPECT_GT(mapping.max_accel_mps2, 0.0);
  EXPECT_GT(mapping.max_turn_accel_radps2, 0.0);
  // Without the allowance the turn's start and end look like slip; with it they do not.
  EXPECT_FALSE(slipTransitions(plain, 0.0).empty());
  EXPECT_TRUE(slipTransitions(mapping, 0.0).empty());
  // A one-sided spin in the turn is caught at once and released after it.
  const std::vector<double> t = slipTransitions(mapping, 0.3);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_GT(t[0], 3.0);
  EXPECT_LT(t[0], 3.13);
  EXPECT_GT(t[1], 3.5);
}
