#include "signloc/geometry/camera_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "alloc_counter.hpp"

namespace signloc {
namespace {

// A typical 640x480 webcam calibration (strong barrel distortion).
CameraModel webcam() {
  auto m = CameraModel::create(640, 480, PinholeIntrinsics{502.3, 499.1, 321.7, 236.4},
                               PlumbBobDistortion{-0.28, 0.07, 1.2e-3, -6e-4, 0.0});
  EXPECT_TRUE(m.isOk());
  return m.value();
}

TEST(CameraModel, PixelConventionAndPinholeWithoutDistortion) {
  auto m = CameraModel::create(640, 480, PinholeIntrinsics{500.0, 500.0, 319.5, 239.5},
                               PlumbBobDistortion{});
  ASSERT_TRUE(m.isOk());
  Eigen::Vector3d b;
  // The principal point looks straight ahead.
  ASSERT_TRUE(m.value().pixelToBearing(319.5, 239.5, b));
  EXPECT_LT((b - Eigen::Vector3d(0, 0, 1)).norm(), 1e-15);
  // The centre of the top-left pixel is (0, 0): up (-y) and left (-x) of the axis.
  ASSERT_TRUE(m.value().pixelToBearing(0.0, 0.0, b));
  const Eigen::Vector3d expect = Eigen::Vector3d(-319.5 / 500.0, -239.5 / 500.0, 1.0).normalized();
  EXPECT_LT((b - expect).norm(), 1e-15);
  double u = 0, v = 0;
  ASSERT_TRUE(m.value().bearingToPixel(Eigen::Vector3d(1.0, 2.0, 10.0), u, v));
  EXPECT_NEAR(u, 319.5 + 50.0, 1e-12);
  EXPECT_NEAR(v, 239.5 + 100.0, 1e-12);
}

TEST(CameraModel, DistortionMatchesThePlumbBobFormula) {
  const CameraModel m = webcam();
  const double x = 0.3, y = -0.2, r2 = x * x + y * y;
  const double radial = 1.0 - 0.28 * r2 + 0.07 * r2 * r2;
  const Eigen::Vector2d d = m.distortNormalized(Eigen::Vector2d(x, y));
  EXPECT_NEAR(d.x(), x * radial + 2 * 1.2e-3 * x * y + -6e-4 * (r2 + 2 * x * x), 1e-15);
  EXPECT_NEAR(d.y(), y * radial + 1.2e-3 * (r2 + 2 * y * y) + 2 * -6e-4 * x * y, 1e-15);
}

TEST(CameraModel, PixelBearingPixelRoundTripOverTheWholeImage) {
  const CameraModel m = webcam();
  double worst = 0.0;
  for (double v = 0.0; v <= 479.0; v += 479.0 / 24) {
    for (double u = 0.0; u <= 639.0; u += 639.0 / 32) {
      Eigen::Vector3d b;
      ASSERT_TRUE(m.pixelToBearing(u, v, b)) << u << " " << v;
      EXPECT_NEAR(b.norm(), 1.0, 1e-15);
      EXPECT_GT(b.z(), 0.0);
      double u2 = 0, v2 = 0;
      ASSERT_TRUE(m.bearingToPixel(b, u2, v2));
      worst = std::max(worst, std::hypot(u2 - u, v2 - v));
    }
  }
  EXPECT_LT(worst, 1e-7);
}

TEST(CameraModel, BearingPixelBearingRoundTrip) {
  const CameraModel m = webcam();
  for (double y = -0.45; y <= 0.45; y += 0.05) {
    for (double x = -0.6; x <= 0.6; x += 0.05) {
      const Eigen::Vector3d b = Eigen::Vector3d(x, y, 1.0).normalized();
      double u = 0, v = 0;
      ASSERT_TRUE(m.bearingToPixel(b, u, v));
      Eigen::Vector3d b2;
      ASSERT_TRUE(m.pixelToBearing(u, v, b2));
      EXPECT_LT((b2 - b).norm(), 1e-12) << x << " " << y;
    }
  }
}

TEST(CameraModel, RejectsPointsBehindAndNonFinite) {
  const CameraModel m = webcam();
  double u = 7, v = 8;
  EXPECT_FALSE(m.bearingToPixel(Eigen::Vector3d(0.1, 0.1, -1.0), u, v));
  EXPECT_FALSE(m.bearingToPixel(Eigen::Vector3d(0.1, 0.1, 0.0), u, v));
  EXPECT_FALSE(
      m.bearingToPixel(Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(), 0, 1), u, v));
  EXPECT_EQ(u, 7);
  EXPECT_EQ(v, 8);
  Eigen::Vector3d b(1, 2, 3);
  EXPECT_FALSE(m.pixelToBearing(std::numeric_limits<double>::infinity(), 3.0, b));
  EXPECT_EQ(b, Eigen::Vector3d(1, 2, 3));
}

TEST(CameraModel, UndistortionReportsPixelsBeyondTheFold) {
  // radial = 1 - 2 r^2: the distorted radius peaks at ~0.272; radius 0.5 is unreachable.
  auto m = CameraModel::create(640, 480, PinholeIntrinsics{500.0, 500.0, 320.0, 240.0},
                               PlumbBobDistortion{-2.0, 0.0, 0.0, 0.0, 0.0});
  ASSERT_TRUE(m.isOk());
  Eigen::Vector3d b;
  EXPECT_FALSE(m.value().pixelToBearing(320.0 + 250.0, 240.0, b));
  EXPECT_TRUE(m.value().pixelToBearing(320.0 + 50.0, 240.0, b));
}

TEST(CameraModel, CreateRejectsInvalidParameters) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const PinholeIntrinsics ok{500, 500, 320, 240};
  EXPECT_FALSE(CameraModel::create(0, 480, ok, {}).isOk());
  EXPECT_FALSE(CameraModel::create(640, -1, ok, {}).isOk());
  auto fx0 = CameraModel::create(640, 480, PinholeIntrinsics{0, 500, 320, 240}, {});
  ASSERT_FALSE(fx0.isOk());
  EXPECT_NE(std::strstr(fx0.status().message(), "fx"), nullptr);
  auto fyneg = CameraModel::create(640, 480, PinholeIntrinsics{500, -5, 320, 240}, {});
  ASSERT_FALSE(fyneg.isOk());
  EXPECT_NE(std::strstr(fyneg.status().message(), "fy"), nullptr);
  EXPECT_FALSE(CameraModel::create(640, 480, PinholeIntrinsics{nan, 500, 320, 240}, {}).isOk());
  EXPECT_FALSE(CameraModel::create(640, 480, PinholeIntrinsics{500, 500, nan, 240}, {}).isOk());
  auto dist = CameraModel::create(640, 480, ok, PlumbBobDistortion{0, 0, nan, 0, 0});
  ASSERT_FALSE(dist.isOk());
  EXPECT_NE(std::strstr(dist.status().message(), "distortion"), nullptr);
}

TEST(CameraModel, NoHeapAllocations) {
  const CameraModel m = webcam();
  Eigen::Vector3d b;
  double u = 0, v = 0;
  bool ok = true;
  SIGNLOC_EXPECT_NO_ALLOCATIONS(ok &= m.pixelToBearing(100.0, 50.0, b);
                                ok &= m.bearingToPixel(b, u, v));
  EXPECT_TRUE(ok);
}

}  // namespace
}  // namespace signloc
