// Unit tests of firmware::SlamMapper's configuration and export contracts
// (firmware/localizer/slam_mapper.hpp): every bad option is named, the smoother's own checks
// surface through configure(), and map() before any detection is empty with no smoothing error.
// The mapping itself is measured end to end (tests/firmware/localize.cmake's `slam --online`,
// scripts/eval-slam).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "signloc/platform/run_files.hpp"
#include "signloc/sim/scenario.hpp"
#include "signloc/sim/simulator.hpp"
#include "slam_mapper.hpp"
#include "temp_path.hpp"

using namespace signloc;
using firmware::SlamMapper;
using firmware::SlamMapperFiles;
using firmware::SlamMapperOptions;

namespace {

/// calib.yaml and robot.yaml (with a start pose) of a one-sign scenario in a fresh directory.
struct MapperFiles {
  test::TempDir tmp{"slam_mapper"};
  std::string dir = tmp.path();
  SlamMapperFiles files;
  MapperFiles() {
    sim::Scenario sc;
    sc.name = "slam-mapper-unit";
    sc.signs = {{5.0, 0.0, 0.9, 3.14159265358979323846}};
    sc.camera.width = 640;
    sc.camera.height = 480;
    sc.camera.fx = sc.camera.fy = 520.0;
    sc.camera.cx = 319.5;
    sc.camera.cy = 239.5;
    sc.camera.x_m = 0.20;
    sc.camera.z_m = 0.45;
    const sim::RunDescription run = sim::runDescriptionOf(sc, {0.0, 0.0, 0.0});
    files.calib = dir + "/calib.yaml";
    files.robot = dir + "/robot.yaml";
    files.spec = std::string(SIGNLOC_SOURCE_DIR) + "/data/signs/parking-e.yaml";
    files.weights = std::string(SIGNLOC_SOURCE_DIR) + "/data/detector/perceptron.txt";
    EXPECT_EQ(platform::writeCameraCalibration(files.calib, run.calib), "");
    EXPECT_EQ(platform::writeRobotDescription(files.robot, run.robot), "");
  }
};

}  // namespace

TEST(SlamMapper, ConfigureNamesEveryBadSmootherOption) {
  const MapperFiles f;
  SlamMapper mapper;
  SlamMapperOptions o;
  o.particles = 20;
  ASSERT_EQ(mapper.configure(f.files, o, nullptr), "");
  {
    SlamMapperOptions bad = o;
    bad.smoother_max_range_m = std::numeric_limits<double>::quiet_NaN();
    const std::string err = mapper.configure(f.files, bad, nullptr);
    EXPECT_NE(err.find("smoother_max_range_m"), std::string::npos) << err;
  }
  {
    SlamMapperOptions bad = o;
    bad.smoother_max_range_m = -1.0;
    EXPECT_NE(mapper.configure(f.files, bad, nullptr), "");
  }
  {
    SlamMapperOptions bad = o;
    bad.smoother.merge_radius_m = -0.5;
    const std::string err = mapper.configure(f.files, bad, nullptr);
    EXPECT_NE(err.find("merge_radius_m"), std::string::npos) << err;
  }
  {
    SlamMapperOptions bad = o;
    bad.smoother.iterations = 0;
    const std::string err = mapper.configure(f.files, bad, nullptr);
    EXPECT_NE(err.find("iterations"), std::string::npos) << err;
  }
}

TEST(SlamMapper, MapBeforeAnyDetectionIsEmptyAndUnsmoothed) {
  const MapperFiles f;
  SlamMapper mapper;
  SlamMapperOptions o;
  o.particles = 20;
  ASSERT_EQ(mapper.configure(f.files, o, nullptr), "");
  // The robot drives 1 m straight on both wheels; no frame.
  EXPECT_FALSE(mapper.onWheelTicks(0, 0, 0));  // the first reading starts the clock
  for (int i = 1; i <= 50; ++i) (void)mapper.onWheelTicks(i * 20'000'000LL, i * 61, i * 61);
  EXPECT_EQ(mapper.filterSignCount(), 0u);
  EXPECT_TRUE(mapper.map().signs.empty());
  EXPECT_EQ(mapper.lastSmoothError(), "") << "nothing to smooth is not a failure";
  EXPECT_EQ(mapper.counters().smooth_failures, 0u);
  EXPECT_GE(mapper.smoother().keyframes(), 3u) << "keyframes every 0.3 m without detections";
  EXPECT_EQ(mapper.smoother().observations(), 0u);
}
