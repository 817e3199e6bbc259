#include "signloc/detector/ring_check.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace signloc {

namespace {
constexpr double kTwoPi = 6.283185307179586;

/// H (3 x 3, H(2,2) = 1) with m_i ~ H (x_i, y_i, 1) for the four corners.
bool homographyFromCorners(const std::array<Eigen::Vector3d, 4>& sign_xy,
                           const std::array<Eigen::Vector2d, 4>& m, Eigen::Matrix3d& H) noexcept {
  Eigen::Matrix<double, 8, 8> A;
  Eigen::Matrix<double, 8, 1> b;
  for (int i = 0; i < 4; ++i) {
    const double x = sign_xy[static_cast<std::size_t>(i)].x();
    const double y = sign_xy[static_cast<std::size_t>(i)].y();
    const double u = m[static_cast<std::size_t>(i)].x(), v = m[static_cast<std::size_t>(i)].y();
    A.row(2 * i) << x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y;
    A.row(2 * i + 1) << 0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y;
    b(2 * i) = u;
    b(2 * i + 1) = v;
  }
  // Gaussian elimination with partial pivoting (Eigen's LU decompositions reference the heap).
  double scale = 0.0;
  for (int i = 0; i < 8; ++i) scale = std::fmax(scale, A.row(i).cwiseAbs().maxCoeff());
  if (!(scale > 0.0)) return false;
  for (int c = 0; c < 8; ++c) {
    int pivot = c;
    for (int r = c + 1; r < 8; ++r)
      if (std::fabs(A(r, c)) > std::fabs(A(pivot, c))) pivot = r;
    if (!(std::fabs(A(pivot, c)) > 1e-12 * scale)) return false;  // degenerate corners
    if (pivot != c) {
      A.row(c).swap(A.row(pivot));
      std::swap(b(c), b(pivot));
    }
    for (int r = c + 1; r < 8; ++r) {
      const double f = A(r, c) / A(c, c);
      A.row(r).tail(8 - c) -= f * A.row(c).tail(8 - c);
      b(r) -= f * b(c);
    }
  }
  Eigen::Matrix<double, 8, 1> h;
  for (int r = 7; r >= 0; --r) {
    double acc = b(r);
    for (int c = r + 1; c < 8; ++c) acc -= A(r, c) * h(c);
    h(r) = acc / A(r, r);
  }
  if (!h.allFinite()) return false;
  H << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), 1.0;
  return true;
}

/// Gray level at the sign-plane point (x, y), or -1 when it does not project into the image.
float sampleSignPoint(const GrayView& image, const CameraModel& camera, const Eigen::Matrix3d& H,
                      double x, double y) noexcept {
  Eigen::Vector3d p = H * Eigen::Vector3d(x, y, 1.0);
  if (!(p.z() > 0.0)) return -1.0f;
  double u = 0.0, v = 0.0;
  if (!camera.bearingToPixel(p, u, v)) return -1.0f;
  if (!(u >= 0.0) || !(v >= 0.0) || !(u <= image.width - 1.0) || !(v <= image.height - 1.0))
    return -1.0f;
  return sampleBicubic(image, static_cast<float>(u), static_cast<float>(v));
}
}  // namespace

Status RingCheckConfig::validate() const noexcept {
  if (!(min_ring_depth > 0.0f && min_ring_depth < 1.0f))
    return Status(StatusCode::kInvalidArgument, "ring check min_ring_depth must be in (0, 1)");
  if (!(clipped_white_gray > 0.0f && clipped_white_gray <= 256.0f))
    return Status(StatusCode::kInvalidArgument,
                  "ring check clipped_white_gray must be in (0, 256]");
  if (!(ring_band_fraction >= 0.0f && ring_band_fraction < 0.5f))
    return Status(StatusCode::kInvalidArgument,
                  "ring check ring_band_fraction must be in [0, 0.5)");
  if (!(min_white_contrast >= 0.0f && min_white_contrast < 1.0f))
    return Status(StatusCode::kInvalidArgument,
                  "ring check min_white_contrast must be in [0, 1)");
  if (!(min_no_ring_white_contrast >= min_white_contrast && min_no_ring_white_contrast <= 1.0f))
    return Status(StatusCode::kInvalidArgument,
                  "ring check min_no_ring_white_contrast must be in [min_white_contrast, 1]");
  if (max_failed_arc_directions < 0 || max_failed_arc_directions >= kRingDirections)
    return Status(StatusCode::kInvalidArgument,
                  "ring check max_failed_arc_directions must be in [0, kRingDirections)");
  return Status::ok();
}

Status checkRing(const GrayView& image, const CameraModel& camera, const SignSpec& spec,
                 const Quad& corners, const Patch& patch, const Patch& templ,
                 const RingCheckConfig& config, RingCheckResult& out) noexcept {
  out = RingCheckResult{};
  // B and P_W: the patch over the template's black and white pixels.
  const float mid = 0.5f * (grayOf(spec.black) + grayOf(spec.white));
  double sum_black = 0.0, sum_white = 0.0;
  int n_black = 0, n_white = 0;
  for (std::size_t i = 0; i < patch.size(); ++i) {
    if (templ[i] < mid) {
      sum_black += static_cast<double>(patch[i]);
      ++n_black;
    } else {
      sum_white += static_cast<double>(patch[i]);
      ++n_white;
    }
  }
  if (n_black == 0 || n_white == 0)
    return Status(StatusCode::kInvalidArgument, "ring check: template has no black or white");
  out.black = static_cast<float>(sum_black / n_black);
  out.white = static_cast<float>(sum_white / n_white);

  const std::array<Eigen::Vector3d, 4> sign_xy = spec.corners();
  std::array<Eigen::Vector2d, 4> m;
  for (std::size_t i = 0; i < 4; ++i) {
    Eigen::Vector3d bearing;
    if (!camera.pixelToBearing(static_cast<double>(corners[i].x()),
                               static_cast<double>(corners[i].y()), bearing) ||
        !(bearing.z() > 0.0))
      return Status(StatusCode::kInvalidArgument, "ring check: corner does not undistort");
    m[i] = bearing.head<2>() / bearing.z();
  }
  Eigen::Matrix3d H;
  if (!homographyFromCorners(sign_xy, m, H))
    return Status(StatusCode::kInvalidArgument, "ring check: corners give no homography");

  const double r_corner = std::hypot(0.5 * spec.e_width_m, 0.5 * spec.e_height_m);
  const double r_white = 0.5 * (r_corner + spec.white_radius_m);
  const double r_ring = 0.5 * (spec.white_radius_m + spec.disc_radius_m);
  const double band_m =
      static_cast<double>(config.ring_band_fraction) * (spec.disc_radius_m - spec.white_radius_m);
  const float e_contrast = out.white - out.black;
  // Per direction: the ring seen, no ring (the disc is seen, bright, and nothing darker beyond
  // it), or unknown (the disc sample is not white: occluder, shade edge, outside the frame; or
  // without the ring but dim: a dark occluder over disc and ring alike).
  std::array<bool, kRingDirections> no_ring{};
  int seen = 0;
  for (int k = 0; k < kRingDirections; ++k) {
    const double phi = kTwoPi * (k + 0.5) / kRingDirections;
    const double c = std::cos(phi), s = std::sin(phi);
    const float w = sampleSignPoint(image, camera, H, r_white * c, r_white * s);
    float r = sampleSignPoint(image, camera, H, r_ring * c, r_ring * s);
    for (const double dr : {-band_m, band_m}) {
      if (!(band_m > 0.0) || !(r >= 0.0f) || !(w >= config.clipped_white_gray)) break;
      const float rb = sampleSignPoint(image, camera, H, (r_ring + dr) * c, (r_ring + dr) * s);
      if (rb >= 0.0f) r = std::min(r, rb);
    }
    const float disc_contrast = w - out.black;
    if (!(w >= 0.0f && r >= 0.0f && disc_contrast > 0.0f &&
          disc_contrast >= config.min_white_contrast * e_contrast))
      continue;  // unknown
    if (w - r >= config.min_ring_depth * disc_contrast) {
      ++seen;
    } else if (disc_contrast >= config.min_no_ring_white_contrast * e_contrast) {
      no_ring[static_cast<std::size_t>(k)] = true;
      ++out.failed_directions;
    }
  }
  out.ring_directions = seen;
  // Smallest arc holding every no-ring direction = N - the longest circular run without one.
  int longest_pass = kRingDirections;
  if (out.failed_directions > 0) {
    longest_pass = 0;
    int run = 0;
    for (int k = 0; k < 2 * kRingDirections; ++k) {
      if (!no_ring[static_cast<std::size_t>(k % kRingDirections)]) {
        ++run;
        if (run > longest_pass) longest_pass = run;
      } else {
        run = 0;
      }
    }
  }
  out.failed_arc = kRingDirections - longest_pass;
  if (out.failed_arc > config.max_failed_arc_directions)
    return Status(StatusCode::kNotFound, "no red ring around the E");
  if (2 * seen < kRingDirections)
    return Status(StatusCode::kNotFound, "red ring seen in fewer than half the directions");
  return Status::ok();
}

}  // namespace signloc
