#include <gtest/gtest.h>

#include <string>

#include "signloc/platform/sign_spec_file.hpp"

using signloc::platform::parseSignSpec;
using signloc::platform::readSignSpecFile;

namespace {
std::string shipped() {
  return std::string(SIGNLOC_SOURCE_DIR) + "/data/signs/parking-e.yaml";
}

const char* kGood = R"(format: signloc-sign-spec
version: 1
disc: {radius_m: 0.25, white_radius_m: 0.20, ring_rgb: [200, 30, 40], white_rgb: [240, 240, 240]}
letter_e: {width_m: 0.16, height_m: 0.24, stroke_m: 0.045, middle_arm_length_m: 0.13, rgb: [20, 20, 20]}
)";

std::string replaced(const std::string& from, const std::string& to) {
  std::string s = kGood;
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos);
  return s.replace(pos, from.size(), to);
}
}  // namespace

TEST(SignSpecFile, ShippedFileMatchesSpec) {
  const auto r = readSignSpecFile(shipped());
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_DOUBLE_EQ(r.spec.disc_radius_m, 0.25);
  EXPECT_DOUBLE_EQ(r.spec.white_radius_m, 0.20);
  EXPECT_DOUBLE_EQ(r.spec.e_width_m, 0.16);
  EXPECT_DOUBLE_EQ(r.spec.e_height_m, 0.24);
  EXPECT_DOUBLE_EQ(r.spec.stroke_m, 0.045);
  EXPECT_DOUBLE_EQ(r.spec.middle_arm_length_m, 0.13);
  EXPECT_EQ(r.spec.ring.r, 200);
  EXPECT_EQ(r.spec.black.g, 20);
  const auto c = r.spec.corners();
  EXPECT_DOUBLE_EQ(c[0].x(), -0.08);
  EXPECT_DOUBLE_EQ(c[0].y(), 0.12);
  EXPECT_DOUBLE_EQ(c[3].x(), 0.08);
  EXPECT_DOUBLE_EQ(c[3].y(), -0.12);
  EXPECT_NEAR((c[1] - c[2]).norm(), 0.2884, 1e-4);
}

TEST(SignSpecFile, InlineGoodParses) {
  const auto r = parseSignSpec(kGood, "inline");
  EXPECT_TRUE(r.ok) << r.error;
}

TEST(SignSpecFile, MissingFileNamesPath) {
  const auto r = readSignSpecFile("/nonexistent/spec.yaml");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("/nonexistent/spec.yaml"), std::string::npos);
}

TEST(SignSpecFile, MalformedYaml) {
  const auto r = parseSignSpec("disc: [1, 2\n  x: }", "bad.yaml");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("bad.yaml"), std::string::npos);
  EXPECT_NE(r.error.find("malformed YAML"), std::string::npos);
}

TEST(SignSpecFile, EmptyFile) {
  const auto r = parseSignSpec("", "empty.yaml");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("empty.yaml"), std::string::npos);
}

TEST(SignSpecFile, MissingField) {
  const auto r = parseSignSpec(replaced("stroke_m: 0.045, ", ""), "x.yaml");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("letter_e.stroke_m"), std::string::npos) << r.error;
}

TEST(SignSpecFile, NonNumericField) {
  const auto r = parseSignSpec(replaced("0.16", "wide"), "x.yaml");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("letter_e.width_m"), std::string::npos) << r.error;
}

TEST(SignSpecFile, NanField) {
  const auto r = parseSignSpec(replaced("0.16", ".nan"), "x.yaml");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("finite"), std::string::npos) << r.error;
}

TEST(SignSpecFile, ColourOutOfRange) {
  const auto r = parseSignSpec(replaced("[200, 30, 40]", "[300, 30, 40]"), "x.yaml");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("disc.ring_rgb"), std::string::npos) << r.error;
}

TEST(SignSpecFile, InconsistentGeometry) {
  const auto r = parseSignSpec(replaced("white_radius_m: 0.20", "white_radius_m: 0.30"), "x.yaml");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("inconsistent geometry"), std::string::npos) << r.error;
}

TEST(SignSpecFile, WrongFormatOrVersion) {
  EXPECT_FALSE(parseSignSpec(replaced("signloc-sign-spec", "other"), "x").ok);
  const auto r = parseSignSpec(replaced("version: 1", "version: 2"), "x");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("version"), std::string::npos);
}
