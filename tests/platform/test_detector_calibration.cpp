#include <gtest/gtest.h>

#include "signloc/limits.hpp"
#include "signloc/platform/detector_calibration.hpp"

using signloc::platform::parseDetectorCalibration;

namespace {
const char* kRos = R"(image_width: 640
image_height: 480
camera_name: cam
camera_matrix: {rows: 3, cols: 3, data: [500, 0, 319.5, 0, 501, 239.5, 0, 0, 1]}
distortion_model: plumb_bob
distortion_coefficients: {rows: 1, cols: 5, data: [-0.1, 0.01, 0.001, -0.002, 0.0]}
)";
const char* kOpenCv = R"(%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 510., 0., 320., 0., 512., 240., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.2, 0.05, 0., 0., 0.01 ]
)";
}  // namespace

TEST(DetectorCalibration, RosCameraInfo) {
  const auto r = parseDetectorCalibration(kRos, "ros.yaml");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_DOUBLE_EQ(r.camera.fx, 500.0);
  EXPECT_DOUBLE_EQ(r.camera.fy, 501.0);
  EXPECT_DOUBLE_EQ(r.camera.k1, -0.1);
  EXPECT_DOUBLE_EQ(r.camera.p2, -0.002);
}

TEST(DetectorCalibration, OpenCvFileStorage) {
  const auto r = parseDetectorCalibration(kOpenCv, "cv.yaml");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_DOUBLE_EQ(r.camera.fx, 510.0);
  EXPECT_DOUBLE_EQ(r.camera.k3, 0.01);
}

TEST(DetectorCalibration, MalformedFieldsNamed) {
  std::string s = kRos;
  const std::string full = "data: [500, 0, 319.5, 0, 501, 239.5, 0, 0, 1]";
  s.replace(s.find(full), full.size(), "data: [500, 0, 319.5]");
  auto r = parseDetectorCalibration(s, "x.yaml");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("camera_matrix.data"), std::string::npos) << r.error;
  r = parseDetectorCalibration("image_width: 640\n", "y.yaml");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("y.yaml"), std::string::npos);
  r = parseDetectorCalibration("", "z.yaml");
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(signloc::platform::readDetectorCalibration("/nonexistent.yaml").ok);
}

TEST(DetectorCalibration, LargerThanTheBuildsMaximumFrameIsRefused) {
  std::string s = kRos;
  const std::string w = "image_width: 640";
  s.replace(s.find(w), w.size(),
            "image_width: " + std::to_string(signloc::limits::kMaxImageWidth * 2));
  const auto r = parseDetectorCalibration(s, "big.yaml");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("big.yaml: image_width/image_height: " +
                         std::to_string(signloc::limits::kMaxImageWidth * 2) +
                         "x480 exceeds the "
                         "build's maximum frame"),
            std::string::npos)
      << r.error;
}
