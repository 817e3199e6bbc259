// Unit tests of the per-sign yaw corrections of map.yaml (firmware/localizer/sign_offsets.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sign_offsets.hpp"

using namespace signloc;
using firmware::SignOffsetConfig;
using firmware::SignOffsets;

namespace {

std::vector<Pose2> fiveSigns() {
  return {
      {-3.0, 7.5, 0.0}, {18.0, 5.0, 3.1}, {7.5, 13.0, -1.5}, {7.5, -3.0, 1.5}, {17.0, 12.0, -2.3}};
}

}  // namespace

TEST(SignOffsets, NothingChangesUntilEnabled) {
  const std::vector<Pose2> map = fiveSigns();
  std::vector<Pose2> used = map;
  SignOffsets o;
  o.reset(map, SignOffsetConfig{});
  for (int i = 0; i < 100; ++i) o.addHeadingInnovation(1, 0.1, &used);
  for (std::size_t i = 0; i < map.size(); ++i) EXPECT_EQ(used[i].yaw_rad, map[i].yaw_rad);
  EXPECT_EQ(o.warningOnce(map), "");
  EXPECT_NE(o.summary().find("off"), std::string::npos);
}

TEST(SignOffsets, ConvergesToTheSignsYawErrorZeroMeanAndNamesTheSign) {
  // Sign 1 is mapped 0.12 rad too far counter-clockwise: with the estimate right, its heading
  // innovation is the map's error minus the correction applied so far.
  const std::vector<Pose2> map = fiveSigns();
  std::vector<Pose2> used = map;
  SignOffsets o;
  o.reset(map, SignOffsetConfig{});
  o.enable();
  const double map_error_rad = 0.12;
  for (int i = 0; i < 400; ++i)
    o.addHeadingInnovation(1, map_error_rad + (used[1].yaw_rad - map[1].yaw_rad), &used);
  EXPECT_NEAR(o.offsetRad(1), -map_error_rad, 1e-3);
  EXPECT_NEAR(used[1].yaw_rad, map[1].yaw_rad - map_error_rad, 1e-3);
  double sum = 0.0;
  for (std::size_t i = 0; i < map.size(); ++i) sum += o.offsetRad(i);
  EXPECT_NEAR(sum, 0.0, 1e-12);
  const std::string w = o.warningOnce(map);
  EXPECT_NE(w.find("(18.00, 5.00) m"), std::string::npos) << w;
  EXPECT_NE(w.find("-6.9 deg"), std::string::npos) << w;
  EXPECT_NE(w.find("map.yaml"), std::string::npos) << w;
  EXPECT_EQ(o.warningOnce(map), "");  // once
}

TEST(SignOffsets, BoundedGatedAndRobustToBadInput) {
  const std::vector<Pose2> map = fiveSigns();
  std::vector<Pose2> used = map;
  SignOffsetConfig c;
  SignOffsets o;
  o.reset(map, c);
  o.enable();
  for (int i = 0; i < 2000; ++i) o.addHeadingInnovation(2, 0.29, &used);  // no feedback
  EXPECT_LE(std::fabs(o.offsetRad(2)), c.max_rad + 1e-12);
  const double before = o.offsetRad(2);
  o.addHeadingInnovation(2, 0.5, &used);           // beyond gate_rad
  o.addHeadingInnovation(2, std::nan(""), &used);  // not finite
  o.addHeadingInnovation(99, 0.1, &used);          // no such sign
  EXPECT_EQ(o.offsetRad(2), before);
  EXPECT_EQ(o.offsetRad(99), 0.0);
}
