// solveSignPose: P3P on p0, p1, p2, then every solution refined on all four corners.
#include "signloc/detector/sign_pose.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

namespace signloc {
namespace {

DetectorCamera testCamera() {
  DetectorCamera c;
  c.width = 640;
  c.height = 480;
  c.fx = 500.0;
  c.fy = 500.0;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

// Camera looking at the sign from `range_m`, `offset_deg` off its normal (about the sign's y
// axis); the camera's optical axis points at the E's centre. X_cam = R X_E + t.
void viewOfSign(double range_m, double offset_deg, Eigen::Matrix3d& R, Eigen::Vector3d& t) {
  const double a = offset_deg * M_PI / 180.0;
  // {E}: x right, y up, z out of the sign toward the viewer; camera: x right, y down, z forward.
  const Eigen::Matrix3d flip = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  R = flip * Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix().transpose();
  t = Eigen::Vector3d(0.0, 0.0, range_m);
}

// The four corners p0..p3 as the camera sees them, plus `noise_px` (a callable giving one
// pixel offset per coordinate; return 0 for exact corners).
template <typename Noise>
Quad cornersSeen(const DetectorCamera& cam, const SignSpec& spec, const Eigen::Matrix3d& R,
                 const Eigen::Vector3d& t, Noise noise_px) {
  const auto X = spec.corners();
  Quad q;
  for (std::size_t k = 0; k < 4; ++k) {
    const Eigen::Vector2d p = cam.project(R * X[k] + t);
    q[k] = Eigen::Vector2d(p.x() + noise_px(), p.y() + noise_px()).cast<float>();
  }
  return q;
}

double rotationErrorDeg(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  return Eigen::AngleAxisd(A * B.transpose()).angle() * 180.0 / M_PI;
}

double bestRotationErrorDeg(const PoseSolutions& s, const Eigen::Matrix3d& R) {
  double best = 1e9;
  for (int k = 0; k < s.count; ++k)
    best = std::min(best, rotationErrorDeg(s.solutions[static_cast<std::size_t>(k)].R, R));
  return best;
}

// The sign, the test camera and the camera's pose for one view (viewOfSign).
struct SignView {
  SignSpec spec;
  DetectorCamera cam = testCamera();
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  SignView(double range_m, double offset_deg) { viewOfSign(range_m, offset_deg, R, t); }
};

TEST(DetectorPose, NoiseFreeCornersGiveTheTruePose) {
  const SignView sv(4.0, 25.0);
  const SignSpec& spec = sv.spec;
  const DetectorCamera& cam = sv.cam;
  const Eigen::Matrix3d& R = sv.R;
  const Eigen::Vector3d& t = sv.t;
  const Quad q = cornersSeen(cam, spec, R, t, [] { return 0.0; });
  PoseSolutions s;
  ASSERT_TRUE(solveSignPose(spec, cam, q, s));
  ASSERT_GE(s.count, 1);
  // Float corners (~1e-5 px) limit the accuracy.
  EXPECT_LT(bestRotationErrorDeg(s, R), 0.05);
  EXPECT_LT(s.solutions[0].p3_reprojection_px, 1e-3);
}

// The E's p0, p1, p2 form a right triangle: the P3P "danger cylinder" has the radius of its
// circumcircle (half of |p1 p2| = 0.144 m) about the midpoint of p1 p2. A camera 1.1 m away and
// ~8 deg off the normal is on it, where three-point P3P amplifies 0.1 px corner noise into tens of
// degrees (measured: 20 deg in bench_detector). The four-corner refinement stays accurate there.
TEST(DetectorPose, FourCornerRefinementIsAccurateOnTheDangerCylinder) {
  const SignSpec spec;
  const DetectorCamera cam = testCamera();
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  viewOfSign(1.1, 8.0, R, t);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.15);
  double worst = 0.0;
  for (int trial = 0; trial < 50; ++trial) {
    const Quad q = cornersSeen(cam, spec, R, t, [&] { return noise(rng); });
    PoseSolutions s;
    ASSERT_TRUE(solveSignPose(spec, cam, q, s));
    worst = std::max(worst, bestRotationErrorDeg(s, R));
  }
  EXPECT_LT(worst, 5.0);
}

}  // namespace
}  // namespace signloc

namespace signloc {

// The sign's gray levels (SignSpec::grayAt) seen by `cam` from (R, t), 4x4 supersampled, on a
// background of 128; no blur or noise.
std::vector<std::uint8_t> renderSignGray(const DetectorCamera& cam, const SignSpec& spec,
                                         const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  std::vector<std::uint8_t> img(static_cast<std::size_t>(cam.width) * cam.height, 128);
  const Eigen::Vector3d n = R.col(2);
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      double sum = 0.0;
      for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) {
          const Eigen::Vector3d ray((u - 0.375 + 0.25 * b - cam.cx) / cam.fx,
                                    (v - 0.375 + 0.25 * a - cam.cy) / cam.fy, 1.0);
          const Eigen::Vector3d Xs = R.transpose() * (n.dot(t) / n.dot(ray) * ray - t);
          const float g = spec.grayAt(Xs.x(), Xs.y());
          sum += g < 0.0f ? 128.0 : static_cast<double>(g);
        }
      img[static_cast<std::size_t>(v) * cam.width + u] =
          static_cast<std::uint8_t>(std::lround(sum / 16.0));
    }
  return img;
}

// Over `trials` sets of corners with 0.15 px noise (seed 3): the sums of the best solution's
// rotation error (deg) from the corners alone and with the rim in `view`.
void sumRotationErrors(const SignView& sv, const GrayView& view, int trials, double& sum_corners,
                       double& sum_rim) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.15);
  for (int trial = 0; trial < trials; ++trial) {
    const Quad q = cornersSeen(sv.cam, sv.spec, sv.R, sv.t, [&] { return noise(rng); });
    PoseSolutions plain, rim;
    ASSERT_TRUE(solveSignPose(sv.spec, sv.cam, q, plain));
    ASSERT_TRUE(solveSignPose(sv.spec, sv.cam, q, rim, &view));
    sum_corners += bestRotationErrorDeg(plain, sv.R);
    sum_rim += bestRotationErrorDeg(rim, sv.R);
  }
}

// Near frontal the tilt is weakly determined by four noisy corners; the white disc's rim (1.4x
// the corners' distance from the centre, 48 edge points) pins it down (docs/detector.md).
TEST(DetectorPose, RimEdgesSharpenTheTiltNearFrontal) {
  const SignView sv(6.0, 6.0);  // E ~ 20 px tall
  const SignSpec& spec = sv.spec;
  const DetectorCamera& cam = sv.cam;
  const Eigen::Matrix3d& R = sv.R;
  const Eigen::Vector3d& t = sv.t;
  const std::vector<std::uint8_t> img = renderSignGray(cam, spec, R, t);
  const GrayView view(img.data(), cam.width, cam.height);
  constexpr int kTrials = 20;
  double sum_corners = 0.0, sum_rim = 0.0;
  sumRotationErrors(sv, view, kTrials, sum_corners, sum_rim);
  std::printf("mean best rotation error: corners only %.2f deg, with rim %.2f deg\n",
              sum_corners / kTrials, sum_rim / kTrials);
  EXPECT_LT(sum_rim, 0.6 * sum_corners);
  EXPECT_LT(sum_rim / kTrials, 4.0);  // measured 2.65 deg (corners only: 7.03 deg)
}

// A dark post (gray 60) over the disc beside the E, 1-16 cm right of the E's arm ends: the post's
// edges look like the rim (white, then dark) at any offset from it; those rim points are
// dropped, so the rim still sharpens the tilt instead of pulling it (bench_detector --defects,
// "occluder over the disc beside the E").
TEST(DetectorPose, RimIgnoresAPostOverTheDisc) {
  const SignView sv(6.0, 6.0);
  const DetectorCamera& cam = sv.cam;
  std::vector<std::uint8_t> img = renderSignGray(cam, sv.spec, sv.R, sv.t);
  const double u0 = cam.project(sv.R * Eigen::Vector3d(0.09, 0.0, 0.0) + sv.t).x();
  const double u1 = cam.project(sv.R * Eigen::Vector3d(0.24, 0.0, 0.0) + sv.t).x();
  for (int v = 0; v < cam.height; ++v)
    for (int u = static_cast<int>(std::ceil(u0)); u <= static_cast<int>(u1); ++u)
      img[static_cast<std::size_t>(v) * cam.width + u] = 60;
  const GrayView view(img.data(), cam.width, cam.height);
  constexpr int kTrials = 20;
  double sum_corners = 0.0, sum_rim = 0.0;
  sumRotationErrors(sv, view, kTrials, sum_corners, sum_rim);
  std::printf("post over the disc, mean best rotation error: corners only %.2f deg, with rim "
              "%.2f deg\n",
              sum_corners / kTrials, sum_rim / kTrials);
  EXPECT_LT(sum_rim, 0.6 * sum_corners);
  EXPECT_LT(sum_rim / kTrials, 4.0);
}

// DetectorCamera is configuration only: its projection and undistortion are the geometry
// module's CameraModel (same pixels, same bearings, same validation).
TEST(DetectorCamera, IsTheGeometryCameraModel) {
  DetectorCamera cam;
  cam.k1 = -0.21;
  cam.k2 = 0.05;
  cam.p1 = 1e-3;
  cam.p2 = -5e-4;
  cam.k3 = -0.004;
  ASSERT_TRUE(cam.validate().isOk());
  const CameraModel model = cam.model();
  for (const Eigen::Vector3d& X : {Eigen::Vector3d(0.3, -0.2, 2.0), Eigen::Vector3d(-1.0, 0.7, 3.0),
                                   Eigen::Vector3d(0.0, 0.0, 1.0)}) {
    double u = 0.0, v = 0.0;
    ASSERT_TRUE(model.bearingToPixel(X, u, v));
    const Eigen::Vector2d px = cam.project(X);
    EXPECT_EQ(px.x(), u);
    EXPECT_EQ(px.y(), v);
    EXPECT_LT((cam.bearing(px) - X.normalized()).norm(), 1e-9);
  }
  EXPECT_FALSE(cam.project(Eigen::Vector3d(0.0, 0.0, -1.0)).allFinite());  // behind
  DetectorCamera bad = cam;
  bad.fx = 0.0;
  EXPECT_FALSE(bad.validate().isOk());
  bad = cam;
  bad.k2 = std::nan("");
  EXPECT_FALSE(bad.validate().isOk());
}

}  // namespace signloc
