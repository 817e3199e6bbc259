// Seeded P3P problem sets shared by the P3P tests and benchmarks/bench_p3p.cpp, so both measure
// the same distributions (the sets (a) and (b)).
//
// (a) general: a uniformly random rotation, three points at depth z in [1, 10] m with
//     |x|, |y| <= z (a 90 deg field of view), translation uniform in [-2, 2]^3 m.
// (b) sign: p0, p1, p2 of the E (../shared/spec/sign.md) whose centre projects anywhere in a
//     640x480 image (f = 500 px, principal point (319.5, 239.5)) at range 2-30 m, the sign turned
//     by yaw in [-60, 60] deg and pitch in [-15, 15] deg relative to the line of sight.
// Bearings are exact (noise-free) unit vectors; the ground truth is X_cam = R * X + t.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <random>

namespace signloc::test {

struct P3PProblem {
  std::array<Eigen::Vector3d, 3> bearings;
  std::array<Eigen::Vector3d, 3> points;
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

/// The E's corners p0 (top-left), p1 (top-right), p2 (bottom-left) in {E}, metres.
inline std::array<Eigen::Vector3d, 3> signCorners() {
  return {Eigen::Vector3d(-0.08, 0.12, 0.0), Eigen::Vector3d(0.08, 0.12, 0.0),
          Eigen::Vector3d(-0.08, -0.12, 0.0)};
}

inline void finishProblem(P3PProblem& p) {
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d x = p.R * p.points[static_cast<std::size_t>(i)] + p.t;
    p.bearings[static_cast<std::size_t>(i)] = x.normalized();
  }
}

class P3PProblemGenerator {
 public:
  explicit P3PProblemGenerator(std::uint64_t seed) : rng_(seed) {}

  P3PProblem general() {
    P3PProblem p;
    Eigen::Quaterniond q(gauss_(rng_), gauss_(rng_), gauss_(rng_), gauss_(rng_));
    q.normalize();
    p.R = q.toRotationMatrix();
    p.t = Eigen::Vector3d(uniform(-2.0, 2.0), uniform(-2.0, 2.0), uniform(-2.0, 2.0));
    for (int i = 0; i < 3; ++i) {
      const double z = uniform(1.0, 10.0);
      const Eigen::Vector3d x(uniform(-1.0, 1.0) * z, uniform(-1.0, 1.0) * z, z);
      p.points[static_cast<std::size_t>(i)] = p.R.transpose() * (x - p.t);
    }
    finishProblem(p);
    return p;
  }

  P3PProblem sign() {
    constexpr double kPi = 3.14159265358979323846;
    constexpr double kF = 500.0, kCx = 319.5, kCy = 239.5;
    P3PProblem p;
    p.points = signCorners();
    const double u = uniform(0.0, 639.0), v = uniform(0.0, 479.0);
    const Eigen::Vector3d los = Eigen::Vector3d((u - kCx) / kF, (v - kCy) / kF, 1.0).normalized();
    const double range_m = uniform(2.0, 30.0);
    const double yaw = uniform(-60.0, 60.0) * kPi / 180.0;
    const double pitch = uniform(-15.0, 15.0) * kPi / 180.0;
    // Facing the camera head-on along the optical axis: E's x -> camera x, y (up) -> -y, z -> -z.
    Eigen::Matrix3d facing = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
    const Eigen::Matrix3d turn = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                                  Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()))
                                     .toRotationMatrix();
    // Rotate the optical axis onto the line of sight so yaw/pitch are relative to it.
    const Eigen::Matrix3d to_los =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), los).toRotationMatrix();
    p.R = to_los * turn * facing;
    p.t = range_m * los;
    finishProblem(p);
    return p;
  }

 private:
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform01_(rng_); }

  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform01_{0.0, 1.0};
  std::normal_distribution<double> gauss_{0.0, 1.0};
};

/// Rotation angle between two rotation matrices, radians (accurate for small angles).
inline double rotationError(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double frob = (a - b).norm();  // = 2 sqrt(2) sin(angle / 2) for rotations
  return 2.0 * std::asin(std::min(1.0, frob / (2.0 * std::sqrt(2.0))));
}

/// True when (R, t) matches the ground truth: rotation error < 1e-6 rad and relative
/// translation error < 1e-6.
inline bool matchesGroundTruth(const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                               const P3PProblem& p, double rot_tol = 1e-6,
                               double rel_t_tol = 1e-6) {
  return rotationError(R, p.R) < rot_tol && (t - p.t).norm() < rel_t_tol * p.t.norm();
}

}  // namespace signloc::test
