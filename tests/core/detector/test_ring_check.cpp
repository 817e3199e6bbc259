// The verifier's ring check (ring_check.hpp) on synthetic frontal signs drawn here: an E on a
// white field without the ring is rejected, the sign is accepted, also with one sector of its
// ring covered and with a shaded side; two covered sectors are rejected.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "signloc/detector/verifier.hpp"

using namespace signloc;

namespace {

constexpr int kSide = 200;
constexpr double kCentrePx = 100.0;
constexpr double kEHeightPx = 40.0;
constexpr double kAngleRad = 0.3;  // in-plane rotation of the sign
constexpr std::uint8_t kBackground = 110;

/// Draws gray(x_m, y_m) of the sign plane (negative: background) rotated by kAngleRad about the
/// image centre, 4 x 4 supersampled.
std::vector<std::uint8_t> draw(const std::function<double(double, double)>& gray,
                               double e_height_px = kEHeightPx) {
  const double scale = e_height_px / SignSpec{}.e_height_m;  // px per metre
  const double c = std::cos(kAngleRad), s = std::sin(kAngleRad);
  std::vector<std::uint8_t> img(static_cast<std::size_t>(kSide) * kSide);
  for (int v = 0; v < kSide; ++v)
    for (int u = 0; u < kSide; ++u) {
      double acc = 0.0;
      for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) {
          const double du = u - 0.375 + 0.25 * b - kCentrePx;
          const double dv = v - 0.375 + 0.25 * a - kCentrePx;
          const double x = (c * du + s * dv) / scale, y = -(-s * du + c * dv) / scale;
          const double g = gray(x, y);
          acc += g < 0.0 ? kBackground : g;
        }
      img[static_cast<std::size_t>(v) * kSide + u] = static_cast<std::uint8_t>(acc / 16.0 + 0.5);
    }
  return img;
}

struct Verified {
  Status status;
  Detection detection;
};

Verified verify(const std::vector<std::uint8_t>& img, bool ring_check = true) {
  auto verifier = std::make_unique<SignVerifier>();
  DetectorCamera camera;
  camera.width = kSide;
  camera.height = kSide;
  camera.cx = camera.cy = 99.5;
  VerifierConfig config;
  config.ring.enabled = ring_check;
  config.solve_pose = false;
  EXPECT_TRUE(verifier->configure(SignSpec{}, camera, config, nullptr).isOk());
  Verified r;
  r.status = verifier->verify(GrayView(img.data(), kSide, kSide), static_cast<float>(kCentrePx),
                              static_cast<float>(kCentrePx), 40, r.detection);
  return r;
}

double sign(double x, double y) { return SignSpec{}.grayAt(x, y); }

/// The sign's E on a white field 0.20 m beyond the E on every side (an EXIT plate's E): the
/// same E and white, no ring.
double eOnWhiteField(double x, double y) {
  const SignSpec spec;
  if (std::fabs(x) > 0.5 * spec.e_width_m + 0.20 || std::fabs(y) > 0.5 * spec.e_height_m + 0.20)
    return -1.0;
  return spec.insideE(x, y) ? grayOf(spec.black) : grayOf(spec.white);
}

}  // namespace

TEST(DetectorRingCheck, RejectsAnEWithoutTheRing) {
  const std::vector<std::uint8_t> img = draw(eOnWhiteField);
  // The E alone passes the NCC: only the ring check tells it from the sign.
  const Verified without = verify(img, false);
  ASSERT_TRUE(without.status.isOk()) << without.status.message();
  const Verified with = verify(img);
  EXPECT_EQ(with.status.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(with.status.message()).find("ring"), std::string::npos)
      << with.status.message();
  EXPECT_GT(with.detection.ring_failed_arc, 8);
}

TEST(DetectorRingCheck, RejectsAnEOnAWhiteFieldWithADarkSurround) {
  // The white field ends at the ring's inner radius and a dark surround sits where the ring
  // would be, except the field's corners: white where the ring must be.
  const std::vector<std::uint8_t> img = draw([](double x, double y) {
    const SignSpec spec;
    if (std::fabs(x) > spec.white_radius_m || std::fabs(y) > spec.white_radius_m) return 82.0;
    return spec.insideE(x, y) ? static_cast<double>(grayOf(spec.black))
                              : static_cast<double>(grayOf(spec.white));
  });
  ASSERT_TRUE(verify(img, false).status.isOk());
  EXPECT_EQ(verify(img).status.code(), StatusCode::kNotFound);
}

TEST(DetectorRingCheck, AcceptsTheSign) {
  const Verified r = verify(draw(sign));
  ASSERT_TRUE(r.status.isOk()) << r.status.message();
  EXPECT_EQ(r.detection.ring_failed_arc, 0);
}

/// The sign with a light post (gray 200) over x > 0.16 m and, when `both_sides`, x < -0.16 m:
/// each covers the ring over 90 degrees (|cos phi| > 0.16 / 0.225).
double signBehindPosts(double x, double y, bool both_sides) {
  if (x > 0.16 || (both_sides && x < -0.16)) return 200.0;
  return sign(x, y);
}

TEST(DetectorRingCheck, AcceptsTheSignWithAnOccludedSector) {
  const Verified r = verify(draw([](double x, double y) { return signBehindPosts(x, y, false); }));
  ASSERT_TRUE(r.status.isOk()) << r.status.message();
  EXPECT_GT(r.detection.ring_failed_arc, 4);
  EXPECT_LE(r.detection.ring_failed_arc, 8);
}

TEST(DetectorRingCheck, RejectsTwoOccludedSectors) {
  // The same posts on both sides: two separate arcs without the ring, as around an E on a
  // white field.
  const Verified r = verify(draw([](double x, double y) { return signBehindPosts(x, y, true); }));
  EXPECT_EQ(r.status.code(), StatusCode::kNotFound);
  EXPECT_GT(r.detection.ring_failed_arc, 8);
}

TEST(DetectorRingCheck, AcceptsTheSignBehindADarkPost) {
  // A dark vertical post (gray 60) over 0.10 m < x < 0.175 m, right of the E: it crosses the
  // ring at the top and at the bottom, where the disc sample is no longer white (unknown).
  const Verified r = verify(draw([](double x, double y) {
    if (x > 0.10 && x < 0.175) return 60.0;
    return sign(x, y);
  }));
  ASSERT_TRUE(r.status.isOk()) << r.status.message();
}

TEST(DetectorRingCheck, AWideDarkPostIsUnknownNotNoRing) {
  // A post of gray 90 over x > 0.10 m (the disc's whole right cap, past the ring): disc and ring
  // samples on it are one level, 0.32 of the E's contrast above its black. Counted as "no ring"
  // its arc spans ~10 directions (> 8); dimmer than min_no_ring_white_contrast (0.5) it is
  // unknown and the ring is seen in the other 22.
  const auto img = draw([](double x, double y) {
    const double g = sign(x, y);
    return g >= 0.0 && x > 0.10 ? 90.0 : g;
  });
  const Verified r = verify(img);
  ASSERT_TRUE(r.status.isOk()) << r.status.message();
  EXPECT_EQ(r.detection.ring_failed_arc, 0);
  // The premise: with every disc-bright-enough direction judged (0.25), the post is no ring.
  auto verifier = std::make_unique<SignVerifier>();
  DetectorCamera camera;
  camera.width = camera.height = kSide;
  camera.cx = camera.cy = 99.5;
  VerifierConfig config;
  config.solve_pose = false;
  config.ring.min_no_ring_white_contrast = config.ring.min_white_contrast;
  ASSERT_TRUE(verifier->configure(SignSpec{}, camera, config, nullptr).isOk());
  Detection d;
  const Status s = verifier->verify(GrayView(img.data(), kSide, kSide),
                                    static_cast<float>(kCentrePx), static_cast<float>(kCentrePx),
                                    40, d);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_GT(d.ring_failed_arc, 8);
}

TEST(DetectorRingCheck, AcceptsTheSignWithAShadedHalf) {
  // Light x 0.4 on the sign beyond x = 0.10 m (a shade edge between the E and the ring): the
  // shaded disc and ring are compared with each other, not with the lit E.
  const Verified r = verify(draw([](double x, double y) {
    const double g = sign(x, y);
    return g >= 0.0 && x > 0.10 ? 0.4 * g : g;
  }));
  ASSERT_TRUE(r.status.isOk()) << r.status.message();
}

TEST(DetectorRingCheck, NoHeapAllocation) {
  const std::vector<std::uint8_t> img = draw(sign);
  auto verifier = std::make_unique<SignVerifier>();
  DetectorCamera camera;
  camera.width = camera.height = kSide;
  VerifierConfig config;
  config.solve_pose = false;
  ASSERT_TRUE(verifier->configure(SignSpec{}, camera, config, nullptr).isOk());
  auto det = std::make_unique<Detection>();
  Status s;
  SIGNLOC_EXPECT_NO_ALLOCATIONS({
    s = verifier->verify(GrayView(img.data(), kSide, kSide), static_cast<float>(kCentrePx),
                         static_cast<float>(kCentrePx), 40, *det);
  });
  EXPECT_TRUE(s.isOk()) << s.message();
}

TEST(DetectorRingCheck, DegenerateOrNonFiniteCornersAreAnError) {
  const std::vector<std::uint8_t> img = draw(sign);
  Patch patch, templ;
  renderTemplate(SignSpec{}, templ);
  patch = templ;
  const CameraModel camera;
  RingCheckResult result;
  Quad corners;
  corners.fill(Eigen::Vector2f(100.0f, 100.0f));  // all four corners at one point
  EXPECT_EQ(checkRing(GrayView(img.data(), kSide, kSide), camera, SignSpec{}, corners, patch,
                      templ, RingCheckConfig{}, result)
                .code(),
            StatusCode::kInvalidArgument);
  corners[1] = Eigen::Vector2f(std::nanf(""), 0.0f);
  EXPECT_EQ(checkRing(GrayView(img.data(), kSide, kSide), camera, SignSpec{}, corners, patch,
                      templ, RingCheckConfig{}, result)
                .code(),
            StatusCode::kInvalidArgument);
}

TEST(DetectorRingCheck, TheRingBandKeepsASmallRingUnderCornersOffByAPixel) {
  // A 20 px E (its ring 4.2 px wide) over-exposed 2.4x (white clipped at 255, ring 197, E 48)
  // whose left corners sit 1.4 px inside the E (a clipped white thins it; paper-5-real's
  // 41-degree views need 0.5 px): the homography's extrapolation to the ring (0.08 -> 0.225 m)
  // moves the ring's middle by 2.7 px on the left (of a 2.1 px half-width), onto the white.
  constexpr double kE = 20.0;
  const auto clipped = [](double x, double y) {
    const double g = sign(x, y);
    return g < 0.0 ? g : std::min(255.0, 2.4 * g);
  };
  const std::vector<std::uint8_t> img = draw(clipped, kE);
  const GrayView view(img.data(), kSide, kSide);
  const SignSpec spec;
  const double scale = kE / spec.e_height_m, c = std::cos(kAngleRad), sn = std::sin(kAngleRad);
  Quad q;
  const auto corners = spec.corners();
  for (std::size_t k = 0; k < 4; ++k) {
    // draw()'s inverse: sign (x, y) -> pixel; the left corners toward the E's centre.
    const double x = corners[k].x() * scale + (k % 2 == 0 ? 1.4 : 0.0);
    const double y = -corners[k].y() * scale;
    q[k] = Eigen::Vector2f(static_cast<float>(kCentrePx + c * x - sn * y),
                           static_cast<float>(kCentrePx + sn * x + c * y));
  }
  DetectorCamera camera;
  camera.width = camera.height = kSide;
  camera.cx = camera.cy = 99.5;
  ASSERT_TRUE(camera.validate().isOk());
  const CameraModel cam = camera.model();
  Patch patch, templ;
  resampleQuad(view, q, patch);
  renderTemplate(spec, templ);
  RingCheckConfig config;
  EXPECT_EQ(config.ring_band_fraction, 0.0f);  // off by default (ring_check.hpp)
  config.ring_band_fraction = 0.3f;
  config.max_failed_arc_directions = 2;  // little room for an occluded sector
  RingCheckResult r;
  EXPECT_TRUE(checkRing(view, cam, spec, q, patch, templ, config, r).isOk()) << r.failed_arc;
  EXPECT_EQ(r.failed_directions, 0);
  config.ring_band_fraction = 0.0f;  // the ring's middle alone
  EXPECT_EQ(checkRing(view, cam, spec, q, patch, templ, config, r).code(),
            StatusCode::kNotFound);
  EXPECT_GE(r.failed_directions, 4);
  // Unclipped, the band stays off: corners that far off are not the sign's.
  const std::vector<std::uint8_t> sharp = draw(sign, kE);
  const GrayView sharp_view(sharp.data(), kSide, kSide);
  resampleQuad(sharp_view, q, patch);
  config.ring_band_fraction = 0.3f;
  EXPECT_EQ(checkRing(sharp_view, cam, spec, q, patch, templ, config, r).code(),
            StatusCode::kNotFound);
}

TEST(DetectorRingCheck, ConfigurationErrorsNameTheField) {
  auto verifier = std::make_unique<SignVerifier>();
  VerifierConfig config;
  config.ring.min_ring_depth = 1.5f;
  Status s = verifier->configure(SignSpec{}, DetectorCamera{}, config, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("min_ring_depth"), std::string::npos);
  config = VerifierConfig{};
  config.ring.max_failed_arc_directions = kRingDirections;
  s = verifier->configure(SignSpec{}, DetectorCamera{}, config, nullptr);
  EXPECT_NE(std::string(s.message()).find("max_failed_arc_directions"), std::string::npos);
  for (const float bad : {-0.1f, 0.5f, std::nanf("")}) {
    config = VerifierConfig{};
    config.ring.ring_band_fraction = bad;
    s = verifier->configure(SignSpec{}, DetectorCamera{}, config, nullptr);
    EXPECT_NE(std::string(s.message()).find("ring_band_fraction"), std::string::npos) << bad;
    config = VerifierConfig{};
    config.ring.clipped_white_gray = bad > 0.4f ? 300.0f : bad;
    s = verifier->configure(SignSpec{}, DetectorCamera{}, config, nullptr);
    EXPECT_NE(std::string(s.message()).find("clipped_white_gray"), std::string::npos) << bad;
  }
  config = VerifierConfig{};
  config.ring.min_white_contrast = std::nanf("");
  s = verifier->configure(SignSpec{}, DetectorCamera{}, config, nullptr);
  EXPECT_NE(std::string(s.message()).find("min_white_contrast"), std::string::npos);
  for (const float bad : {0.1f, 1.5f, std::nanf("")}) {  // below min_white_contrast, above 1
    config = VerifierConfig{};
    config.ring.min_no_ring_white_contrast = bad;
    s = verifier->configure(SignSpec{}, DetectorCamera{}, config, nullptr);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(std::string(s.message()).find("min_no_ring_white_contrast"), std::string::npos);
  }
}
