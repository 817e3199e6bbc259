// Each detector stage on its own, on synthetic images drawn here (no renderer).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <utility>
#include <vector>

#include "alloc_counter.hpp"
#include "signloc/detector/blob.hpp"
#include "signloc/detector/corners.hpp"
#include "signloc/detector/detector.hpp"
#include "signloc/detector/patch_ncc.hpp"
#include "signloc/detector/sign_spec.hpp"
#include "signloc/detector/smear_check.hpp"
#include "signloc/detector/verifier.hpp"
#include "signloc/profiling.hpp"

using namespace signloc;

namespace {

/// An axis-aligned E rotated by `angle` about (cu, cv), E height h px, 4x4 supersampled, ink 20
/// on paper 240. Returns the true corners p0..p3.
Quad drawE(std::vector<std::uint8_t>& img, int w, int hgt, float cu_f, float cv_f, float h_f,
           float angle_f) {
  const double cu = static_cast<double>(cu_f), cv = static_cast<double>(cv_f);
  const double h = static_cast<double>(h_f), angle = static_cast<double>(angle_f);
  const SignSpec spec;
  const double scale = h / spec.e_height_m;  // px per metre
  const double c = std::cos(angle), s = std::sin(angle);
  img.assign(static_cast<std::size_t>(w) * hgt, 240);
  for (int v = 0; v < hgt; ++v)
    for (int u = 0; u < w; ++u) {
      int ink = 0;
      for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) {
          const double du = u - 0.375 + 0.25 * b - cu, dv = v - 0.375 + 0.25 * a - cv;
          // image -> sign frame: rotate back, y up.
          const double x = (c * du + s * dv) / scale, y = -(-s * du + c * dv) / scale;
          ink += spec.insideE(x, y) ? 1 : 0;
        }
      img[static_cast<std::size_t>(v) * w + u] =
          static_cast<std::uint8_t>(std::lround(240.0 - (240.0 - 20.0) * ink / 16.0));
    }
  Quad q;
  const auto X = spec.corners();
  for (int i = 0; i < 4; ++i) {
    const double x = X[i].x() * scale, y = -X[i].y() * scale;
    q[i] = Eigen::Vector2f(static_cast<float>(cu + c * x - s * y),
                           static_cast<float>(cv + s * x + c * y));
  }
  return q;
}

}  // namespace

TEST(DetectorBlob, GrowsTheSyntheticE) {
  std::vector<std::uint8_t> img;
  drawE(img, 160, 120, 80.0f, 60.0f, 60.0f, 0.0f);
  auto blob = std::make_unique<BlobExtractor>();
  Blob b;
  ASSERT_TRUE(
      blob->extract(GrayView(img.data(), 160, 120), 80.0f, 60.0f, 60, BlobConfig{}, b).isOk());
  EXPECT_FALSE(b.touches_roi_edge);
  EXPECT_FLOAT_EQ(b.g_l, 20.0f);
  EXPECT_FLOAT_EQ(b.threshold, 80.0f);  // alpha * 20 = 50 -> floor 80
  // E area = 0.024975 m^2 of 0.0384 m^2 box; box 40 x 60 px.
  // Pixels < 80 are those >= 73 % covered by ink: a little less than the E area.
  EXPECT_NEAR(b.pixel_count, 0.024975 / 0.0384 * 40 * 60, 120);
  EXPECT_TRUE(blob->contains(80, 60));   // middle arm
  EXPECT_FALSE(blob->contains(95, 45));  // gap between arms
}

TEST(DetectorBlob, LocalWhiteLevelIsTheDarkerNeighbouringWhite) {
  // The synthetic E with its right half (u >= 80) at 0.4 of the light: the rays from the middle
  // arm see the lit white (240) on the left and the shaded white (96) on the right.
  std::vector<std::uint8_t> img;
  drawE(img, 160, 120, 80.0f, 60.0f, 60.0f, 0.0f);
  for (int v = 0; v < 120; ++v)
    for (int u = 80; u < 160; ++u) {
      std::uint8_t& g = img[static_cast<std::size_t>(v) * 160 + u];
      g = static_cast<std::uint8_t>(std::lround(0.4 * g));
    }
  const GrayView view(img.data(), 160, 120);
  EXPECT_NEAR(localWhiteLevel(view, 78, 60, 20.0f, 60), 96.0f, 1.0f);
  // Unshaded: the white of the gap / disc.
  drawE(img, 160, 120, 80.0f, 60.0f, 60.0f, 0.0f);
  EXPECT_NEAR(localWhiteLevel(GrayView(img.data(), 160, 120), 78, 60, 20.0f, 60), 240.0f, 1.0f);
  // All dark: no ray rises, no white.
  std::vector<std::uint8_t> dark(160 * 120, 15);
  EXPECT_EQ(localWhiteLevel(GrayView(dark.data(), 160, 120), 80, 60, 15.0f, 60), 256.0f);
  EXPECT_EQ(localWhiteLevel(GrayView(img.data(), 160, 120), -1, 60, 20.0f, 60),
            256.0f);  // outside the image
}

TEST(DetectorBlob, RejectsSeedOnPaperAndRoiEdge) {
  std::vector<std::uint8_t> img;
  drawE(img, 160, 120, 80.0f, 60.0f, 60.0f, 0.0f);
  auto blob = std::make_unique<BlobExtractor>();
  Blob b;
  EXPECT_EQ(blob->extract(GrayView(img.data(), 160, 120), 10.0f, 10.0f, 30, BlobConfig{}, b).code(),
            StatusCode::kNotFound);
  const Status s = blob->extract(GrayView(img.data(), 160, 120), 80.0f, 60.0f, 10, BlobConfig{}, b);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_TRUE(b.touches_roi_edge);
  EXPECT_FALSE(blob->extract(GrayView(), 1.0f, 1.0f, 10, BlobConfig{}, b).isOk());
  EXPECT_FALSE(
      blob->extract(GrayView(img.data(), 160, 120), NAN, 1.0f, 10, BlobConfig{}, b).isOk());
}

TEST(DetectorBlob, PostWindowConfinesTheBlobBesideAPost) {
  // The synthetic E (u 60..100) and a post over the frame's height at u 104..110, joined to the
  // top arm by a bridge: the blob runs down the post to the ROI's edge.
  std::vector<std::uint8_t> img;
  drawE(img, 160, 120, 80.0f, 60.0f, 60.0f, 0.0f);
  for (int v = 0; v < 120; ++v)
    for (int u = 104; u <= 110; ++u) img[static_cast<std::size_t>(v) * 160 + u] = 40;
  for (int v = 32; v <= 36; ++v)
    for (int u = 99; u <= 103; ++u) img[static_cast<std::size_t>(v) * 160 + u] = 20;
  const GrayView view(img.data(), 160, 120);
  auto blob = std::make_unique<BlobExtractor>();
  Blob b;
  EXPECT_FALSE(blob->extract(view, 80.0f, 60.0f, 60, BlobConfig{}, b).isOk());
  EXPECT_TRUE(b.touches_roi_edge);
  int u0 = -7, u1 = -7;
  ASSERT_TRUE(findPostWindow(view, 80, 60, 60, 80.0f, PostWindowConfig{}, u0, u1));
  EXPECT_EQ(u0, 20);   // no post on the left: the ROI's edge
  EXPECT_EQ(u1, 103);  // the column before the post
  BlobConfig c;
  c.column_min_u = u0;
  c.column_max_u = u1;
  const Status s = blob->extract(view, 80.0f, 60.0f, 60, c, b);
  ASSERT_TRUE(s.isOk()) << s.message();
  EXPECT_TRUE(blob->contains(80, 60));
  EXPECT_TRUE(blob->contains(101, 34));    // the bridge, inside the window
  EXPECT_FALSE(blob->contains(105, 60));   // the post
  EXPECT_FALSE(blob->contains(105, 100));
  // A seed on the post, or outside the window: no window, no blob.
  EXPECT_FALSE(findPostWindow(view, 106, 60, 60, 80.0f, PostWindowConfig{}, u0, u1));
  c.column_max_u = 70;
  EXPECT_FALSE(blob->extract(view, 80.0f, 60.0f, 60, c, b).isOk());
  // Without the post no window (u0, u1 untouched).
  drawE(img, 160, 120, 80.0f, 60.0f, 60.0f, 0.0f);
  u0 = u1 = -7;
  EXPECT_FALSE(findPostWindow(view, 80, 60, 60, 80.0f, PostWindowConfig{}, u0, u1));
  EXPECT_EQ(u0, -7);
  EXPECT_EQ(u1, -7);
}

TEST(DetectorBlob, AcrossSmearJoinsShortVerticalRunsBetweenInkOnly) {
  // Two dark bars (rows 50-52, 58-60) joined by a light "stem" (rows 53-57, gray 150) at
  // columns 40-42; beside them a light run of the same gray from bar 1 down to row 70 (ending
  // in paper, like the smeared margin beside an arm's end).
  std::vector<std::uint8_t> img(120 * 100, 240);
  auto at = [&](int u, int v) -> std::uint8_t& { return img[static_cast<std::size_t>(v) * 120 + u]; };
  for (int u = 40; u < 70; ++u)
    for (int v : {50, 51, 52, 58, 59, 60}) at(u, v) = 20;
  for (int v = 53; v < 58; ++v)
    for (int u = 40; u < 43; ++u) at(u, v) = 150;
  for (int v = 61; v < 70; ++v) at(66, v) = 150;
  const GrayView view(img.data(), 120, 100);
  auto blob = std::make_unique<BlobExtractor>();
  BlobConfig c;
  c.fixed_threshold_gray = 100.0f;
  Blob b;
  ASSERT_TRUE(blob->extract(view, 50.0f, 51.0f, 40, c, b).isOk());
  EXPECT_EQ(b.pixel_count, 90);  // the seed's bar alone
  c.across_threshold_gray = 200.0f;
  c.across_run_max_px = 5;
  ASSERT_TRUE(blob->extract(view, 50.0f, 51.0f, 40, c, b).isOk());
  EXPECT_EQ(b.pixel_count, 195);  // both bars and the 15 stem pixels, not the open run
  EXPECT_TRUE(blob->contains(41, 55));
  EXPECT_FALSE(blob->contains(66, 62));
  c.across_run_max_px = 4;  // the stem's run (5 rows) is too long
  ASSERT_TRUE(blob->extract(view, 50.0f, 51.0f, 40, c, b).isOk());
  EXPECT_EQ(b.pixel_count, 90);
}

TEST(DetectorBlob, SeedEdgeWidthIsTheRampLength) {
  // Ink 20 up to column 30, a linear ramp to 240 over 9 px, paper; sharp vertically.
  std::vector<std::uint8_t> img(80 * 40, 240);
  for (int v = 15; v < 25; ++v)
    for (int u = 0; u < 80; ++u) {
      const double g = u <= 30 ? 20.0 : std::min(240.0, 20.0 + 220.0 * (u - 30) / 9.0);
      img[static_cast<std::size_t>(v) * 80 + u] = static_cast<std::uint8_t>(std::lround(g));
    }
  const GrayView view(img.data(), 80, 40);
  EXPECT_NEAR(seedEdgeWidthPx(view, 25, 20, 1, 0, 20.0f, 48), 9.0f, 0.5f);
  EXPECT_NEAR(seedEdgeWidthPx(view, 25, 20, 0, 1, 20.0f, 48), 1.0f, 0.01f);
  EXPECT_EQ(seedEdgeWidthPx(view, 25, 20, -1, 0, 20.0f, 48), -1.0f);  // never rises
}

TEST(DetectorNcc, SmearAlongRowsIsABoxAlongTheRows) {
  Patch in{}, out{};
  for (int i = 0; i < kPatchSide; ++i)
    for (int j = 0; j < kPatchSide; ++j)
      in[static_cast<std::size_t>(i) * kPatchSide + j] = j < 32 ? 20.0f : 240.0f;
  smearAlongRows(in, 8.0f, 240.0f, out);
  const float* row = &out[5 * kPatchSide];
  EXPECT_NEAR(row[0], 20.0f + 220.0f * 3.5f / 8.0f, 1e-3f);  // 3.5 px of paper beyond column 0
  EXPECT_NEAR(row[10], 20.0f, 1e-3f);
  EXPECT_NEAR(row[31], 20.0f + 220.0f * 3.5f / 8.0f, 1e-3f);  // the step, a ramp of 8 columns
  EXPECT_NEAR(row[32], 20.0f + 220.0f * 4.5f / 8.0f, 1e-3f);
  EXPECT_NEAR(row[40], 240.0f, 1e-3f);
  smearAlongRows(in, 0.0f, 240.0f, out);  // no smear: unchanged
  for (std::size_t k = 0; k < in.size(); ++k) ASSERT_NEAR(out[k], in[k], 1e-3f);
}

// The reference the extractor must reproduce exactly: one breadth-first fill from the seed
// (neighbours +u, -u, +v, -v) over gray < ceil(th) inside the ROI, rejected at the first edge
// pixel dequeued. Returns the status code; `order` gets the blob's pixels in visiting order.
StatusCode referenceBlob(const GrayView& img, int cu, int cv, int half, const BlobConfig& c,
                         std::vector<std::pair<int, int>>& order) {
  order.clear();
  const int u0 = std::max(0, cu - half), v0 = std::max(0, cv - half);
  const int u1 = std::min(img.width - 1, cu + half), v1 = std::min(img.height - 1, cv + half);
  int su = cu, sv = cv, g = 256;
  for (int dv = -1; dv <= 1; ++dv)
    for (int du = -1; du <= 1; ++du)
      if (cu + du >= u0 && cu + du <= u1 && cv + dv >= v0 && cv + dv <= v1 &&
          img.at(cu + du, cv + dv) < g) {
        g = img.at(cu + du, cv + dv);
        su = cu + du;
        sv = cv + dv;
      }
  const float th = std::min(c.threshold_max, std::max(c.threshold_min, c.alpha * g));
  if (!(static_cast<float>(g) < th)) return StatusCode::kNotFound;
  const int ith = static_cast<int>(std::ceil(th));
  std::vector<char> seen(static_cast<std::size_t>(img.width) * img.height, 0);
  seen[static_cast<std::size_t>(sv) * img.width + su] = 1;
  order.emplace_back(su, sv);
  for (std::size_t head = 0; head < order.size(); ++head) {
    const int u = order[head].first, v = order[head].second;
    if (u == u0 || u == u1 || v == v0 || v == v1) {
      order.clear();
      return StatusCode::kNotFound;
    }
    const int nu[4] = {u + 1, u - 1, u, u}, nv[4] = {v, v, v + 1, v - 1};
    for (int k = 0; k < 4; ++k) {
      char& s = seen[static_cast<std::size_t>(nv[k]) * img.width + nu[k]];
      if (s || img.at(nu[k], nv[k]) >= ith) continue;
      s = 1;
      order.emplace_back(nu[k], nv[k]);
    }
  }
  if (static_cast<int>(order.size()) < c.min_pixels) return StatusCode::kNotFound;
  return StatusCode::kOk;
}

TEST(DetectorBlob, MatchesABreadthFirstFillOnRandomImages) {
  // Random dark blobs on a noisy background, random centres and ROI sizes: the extractor's
  // verdict, pixel count, pixel order and contains() equal the reference fill's. More calls than
  // the extractor has mask stamps, so the stamp reset is exercised too.
  const int w = 96, h = 80;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(w) * h);
  std::uint32_t rng = 12345u;
  auto next = [&rng](int n) {
    rng = rng * 1664525u + 1013904223u;
    return static_cast<int>((rng >> 8) % static_cast<std::uint32_t>(n));
  };
  auto blob = std::make_unique<BlobExtractor>();
  std::vector<std::pair<int, int>> order;
  int ok = 0, touched = 0, compared = 0;
  for (int image = 0; image < 60; ++image) {
    for (std::uint8_t& p : img) p = static_cast<std::uint8_t>(120 + next(120));
    for (int k = 0; k < 12; ++k) {  // dark discs and bars of random size and ink
      const int cu = next(w), cv = next(h), r = 2 + next(14), ink = next(70);
      const bool bar = next(2) == 1;
      for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u)
          if (bar ? (std::abs(u - cu) <= r && std::abs(v - cv) <= 2)
                  : ((u - cu) * (u - cu) + (v - cv) * (v - cv) <= r * r))
            img[static_cast<std::size_t>(v) * w + u] = static_cast<std::uint8_t>(ink + next(30));
    }
    const GrayView view(img.data(), w, h);
    for (int call = 0; call < 400; ++call) {
      const int cu = next(w), cv = next(h), half = 2 + next(40);
      Blob b;
      const Status s = blob->extract(view, static_cast<float>(cu), static_cast<float>(cv), half,
                                     BlobConfig{}, b);
      const StatusCode want = referenceBlob(view, cu, cv, half, BlobConfig{}, order);
      ASSERT_EQ(s.code(), want) << image << " " << call;
      ++compared;
      if (b.touches_roi_edge) ++touched;
      if (!order.empty()) {
        ASSERT_EQ(blob->pixels().size(), order.size());
        for (std::size_t i = 0; i < order.size(); ++i) {
          ASSERT_EQ(blob->pixels()[i].u, order[i].first);
          ASSERT_EQ(blob->pixels()[i].v, order[i].second);
        }
        int inside = 0;
        for (int v = 0; v < h; ++v)
          for (int u = 0; u < w; ++u) inside += blob->contains(u, v) ? 1 : 0;
        ASSERT_EQ(inside, static_cast<int>(order.size()));
        ok += s.isOk() ? 1 : 0;
      } else {
        ASSERT_TRUE(blob->pixels().empty());
      }
    }
  }
  EXPECT_GT(compared, 0xFFFF / 3);  // more calls than stamps
  EXPECT_GT(ok, 1000);
  EXPECT_GT(touched, 1000);
}

TEST(DetectorCorners, OrderIsKeptUnderInPlaneRotation) {
  auto blob = std::make_unique<BlobExtractor>();
  auto refiner = std::make_unique<CornerRefiner>();
  std::vector<std::uint8_t> img;
  for (int deg = -170; deg <= 180; deg += 10) {
    const float a = static_cast<float>(deg) * 3.14159265f / 180.0f;
    const Quad truth = drawE(img, 200, 200, 100.3f, 99.6f, 60.0f, a);
    const GrayView view(img.data(), 200, 200);
    Blob b;
    ASSERT_TRUE(blob->extract(view, 100.3f, 99.6f, 90, BlobConfig{}, b).isOk()) << deg;
    Quad q;
    ASSERT_TRUE(findCorners(*blob, Eigen::Vector2f(100.3f, 99.6f), CornerConfig{}, q).isOk())
        << deg;
    for (int i = 0; i < 4; ++i)
      EXPECT_LT((q[i] - truth[i]).norm(), 3.0f) << "deg " << deg << " p" << i;
    refiner->refine(view, q);
    for (int i = 0; i < 4; ++i)
      EXPECT_LT((q[i] - truth[i]).norm(), 0.35f) << "deg " << deg << " p" << i;
  }
}

namespace {

// A box motion blur of `length_px` (odd) pixels along u (horizontal) or v, as a camera
// integrating a steady image motion; the border repeats.
std::vector<std::uint8_t> boxBlur(const std::vector<std::uint8_t>& img, int w, int h, int length_px,
                                  bool horizontal) {
  std::vector<std::uint8_t> out(img.size());
  const int r = length_px / 2;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      int sum = 0;
      for (int k = -r; k <= r; ++k) {
        const int uu = horizontal ? std::clamp(u + k, 0, w - 1) : u;
        const int vv = horizontal ? v : std::clamp(v + k, 0, h - 1);
        sum += img[static_cast<std::size_t>(vv) * w + uu];
      }
      out[static_cast<std::size_t>(v) * w + u] =
          static_cast<std::uint8_t>((sum + length_px / 2) / length_px);
    }
  return out;
}

}  // namespace

// Motion blur wider than the edge profiles' 3.5 px minimum reach: a quad inside the smeared ink
// is refined to the true corners (within 0.4 px; measured <= 0.30), because the profiles reach
// past the ramp and the strokes narrower than the smear cross at the quad's ink mid-level.
// A 3.5 px reach with each profile's own darkest sample leaves the 9 px cases 0.5-1.1 px off.
TEST(DetectorCorners, RefinementFindsTheTrueCornersUnderMotionBlur) {
  struct Case {
    int length_px;
    bool horizontal;
    float e_height_px;
  };
  for (const Case c :
       {Case{9, true, 30.0f}, Case{9, true, 40.0f}, Case{5, false, 24.0f}, Case{5, false, 32.0f}}) {
    std::vector<std::uint8_t> sharp;
    const int w = 160, h = 140;
    const Quad truth = drawE(sharp, w, h, 80.3f, 69.6f, c.e_height_px, 0.05f);
    const std::vector<std::uint8_t> img = boxBlur(sharp, w, h, c.length_px, c.horizontal);
    const GrayView view(img.data(), w, h);
    auto refiner = std::make_unique<CornerRefiner>();
    // Start as a threshold's blob does on a smeared E: shrunk toward the centre by 1.5-2 px.
    const Eigen::Vector2f centre = 0.25f * (truth[0] + truth[1] + truth[2] + truth[3]);
    Quad q;
    for (int i = 0; i < 4; ++i) q[i] = centre + 0.9f * (truth[i] - centre);
    for (int pass = 0; pass < VerifierConfig{}.refine_passes; ++pass) refiner->refine(view, q);
    for (int i = 0; i < 4; ++i)
      EXPECT_LT((q[i] - truth[i]).norm(), 0.4f)
          << c.length_px << " px " << (c.horizontal ? "horizontal" : "vertical") << ", E "
          << c.e_height_px << " px, p" << i;
  }
}

TEST(DetectorResample, KnownQuadrilateralMapsToItsGrid) {
  // A linear ramp image: gray = u + v. Bicubic reproduces linear functions exactly, so
  // each patch sample equals the ramp at the intersection point of the paper's grid lines.
  const int w = 120, h = 100;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(w) * h);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
      img[static_cast<std::size_t>(v) * w + u] = static_cast<std::uint8_t>(u + v);  // exact ints
  // Parallelogram: then the line intersections are exactly p0 + (j/63) e1 + (i/63) e2.
  const Eigen::Vector2f p0(20.0f, 10.0f), e1(63.0f, 6.3f), e2(-6.3f, 63.0f);
  const Quad q = {p0, p0 + e1, p0 + e2, p0 + e1 + e2};
  Patch patch;
  resampleQuad(GrayView(img.data(), w, h), q, patch);
  for (int i = 0; i < kPatchSide; i += 7)
    for (int j = 0; j < kPatchSide; j += 9) {
      const Eigen::Vector2f p =
          p0 + (static_cast<float>(j) / 63.0f) * e1 + (static_cast<float>(i) / 63.0f) * e2;
      EXPECT_NEAR(patch[static_cast<std::size_t>(i) * kPatchSide + j], p.x() + p.y(), 1e-3f)
          << i << "," << j;
    }
  // A general (non-parallelogram) quad: the corners of the patch are the corners of the quad.
  const Quad g = {Eigen::Vector2f(30, 20), Eigen::Vector2f(90, 25), Eigen::Vector2f(25, 80),
                  Eigen::Vector2f(100, 90)};
  resampleQuad(GrayView(img.data(), w, h), g, patch);
  EXPECT_NEAR(patch[0], 50.0f, 1e-3f);
  EXPECT_NEAR(patch[kPatchSide - 1], 115.0f, 1e-3f);
  EXPECT_NEAR(patch[static_cast<std::size_t>(kPatchSide - 1) * kPatchSide], 105.0f, 1e-3f);
  EXPECT_NEAR(patch[patch.size() - 1], 190.0f, 1e-3f);
}

// resampleQuad samples four points at once; each sample must have the bits of sampleBicubic at
// the patch point (the intersection of the quad's row and column segments), on random images
// and quads inside, across and outside the image's edges, and on degenerate quads.
TEST(DetectorResample, FourLaneSamplesHaveTheBitsOfSampleBicubic) {
  constexpr int w = 97, h = 83, n = kPatchSide;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(w) * h);
  std::uint32_t rng = 12345u;
  const auto next = [&rng] {
    rng = rng * 1664525u + 1013904223u;
    return rng >> 8;
  };
  for (std::uint8_t& g : img) g = static_cast<std::uint8_t>(next() & 0xff);
  const GrayView view(img.data(), w, h);
  const auto coord = [&](float lo, float hi) {
    return lo + (hi - lo) * static_cast<float>(next() & 0xffff) / 65535.0f;
  };
  const float inv = 1.0f / static_cast<float>(n - 1);
  const auto cross = [](const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
    return a.x() * b.y() - a.y() * b.x();
  };
  Patch patch;
  int differing = 0;
  for (int trial = 0; trial < 40; ++trial) {
    Quad q;
    for (Eigen::Vector2f& c : q)
      c = Eigen::Vector2f(coord(-20.0f, w + 20.0f), coord(-20.0f, h + 20.0f));
    if (trial % 10 == 9) q[3] = q[2] = q[1] = q[0];  // degenerate: one point
    resampleQuad(view, q, patch);
    for (int i = 0; i < n; ++i) {
      const float fi = static_cast<float>(i) * inv;
      const Eigen::Vector2f left = q[0] + fi * (q[2] - q[0]);
      const Eigen::Vector2f hdir = q[1] + fi * (q[3] - q[1]) - left;
      for (int j = 0; j < n; ++j) {
        const float fj = static_cast<float>(j) * inv;
        const Eigen::Vector2f top = q[0] + fj * (q[1] - q[0]);
        const Eigen::Vector2f vdir = q[2] + fj * (q[3] - q[2]) - top;
        const float den = cross(hdir, vdir);
        const Eigen::Vector2f p =
            std::fabs(den) > 1e-9f ? Eigen::Vector2f(left + (cross(top - left, vdir) / den) * hdir)
                                   : Eigen::Vector2f(left + static_cast<float>(j) * inv * hdir);
        const float want = sampleBicubic(view, p.x(), p.y());
        const float got = patch[static_cast<std::size_t>(i) * n + j];
        if (std::memcmp(&want, &got, sizeof want) != 0 && ++differing <= 5)
          ADD_FAILURE() << "trial " << trial << " sample " << i << "," << j << ": " << got
                        << " != " << want;
      }
    }
  }
  EXPECT_EQ(differing, 0);
}

TEST(DetectorNcc, IdenticalInvertedAndConstant) {
  Patch t;
  renderTemplate(SignSpec{}, t);
  Patch same = t, inverted, scaled, flat;
  for (std::size_t i = 0; i < t.size(); ++i) {
    inverted[i] = 255.0f - t[i];
    scaled[i] = 0.5f * t[i] + 30.0f;
    flat[i] = 100.0f;
  }
  EXPECT_NEAR(normalizedCrossCorrelation(t, same), 1.0f, 1e-5f);
  EXPECT_NEAR(normalizedCrossCorrelation(t, inverted), -1.0f, 1e-5f);
  EXPECT_NEAR(normalizedCrossCorrelation(t, scaled), 1.0f, 1e-5f);  // gain/offset invariant
  EXPECT_EQ(normalizedCrossCorrelation(t, flat), 0.0f);
}

TEST(DetectorStages, TemplateIsTheE) {
  Patch t;
  renderTemplate(SignSpec{}, t);
  EXPECT_NEAR(t[32 * kPatchSide + 32], 20.0f, 1.0f);   // centre: middle arm
  EXPECT_NEAR(t[20 * kPatchSide + 50], 240.0f, 1.0f);  // gap between top and middle arms
  EXPECT_NEAR(t[32 * kPatchSide + 5], 20.0f, 1.0f);    // vertical stroke
}

TEST(DetectorStages, NoHeapAllocation) {
  std::vector<std::uint8_t> img;
  drawE(img, 160, 120, 80.0f, 60.0f, 50.0f, 0.3f);
  auto blob = std::make_unique<BlobExtractor>();
  auto patch = std::make_unique<Patch>();
  auto refiner = std::make_unique<CornerRefiner>();
  Patch t;
  renderTemplate(SignSpec{}, t);
  const GrayView view(img.data(), 160, 120);
  Blob b;
  Quad q;
  float ncc = 0.0f;
  SIGNLOC_EXPECT_NO_ALLOCATIONS({
    if (blob->extract(view, 80.0f, 60.0f, 70, BlobConfig{}, b).isOk() &&
        findCorners(*blob, Eigen::Vector2f(80.0f, 60.0f), CornerConfig{}, q).isOk()) {
      refiner->refine(view, q);
      resampleQuad(view, q, *patch);
      ncc = normalizedCrossCorrelation(*patch, t);
    }
  });
  EXPECT_GT(ncc, 0.95f);
}

// A perceptron candidate beside the E (as SIFT finds on the bright gap right of small Es) fails
// at the blob's seed; the detector then verifies from the darkest pixel nearby (seed search).
TEST(DetectorSeedSearch, CandidateBesideTheEIsVerifiedFromADarkerSeed) {
  std::vector<std::uint8_t> img;
  const Quad truth = drawE(img, 200, 160, 100.0f, 80.0f, 40.0f, 0.0f);
  const GrayView view(img.data(), 200, 160);
  Perceptron accept_all;  // zero weights: score = bias > 0 for every descriptor
  accept_all.bias = 1.0f;
  auto kps = std::make_unique<KeypointVector>();
  Keypoint beside;  // 0.5 E heights right of the centre, on paper, scale 0.25 E heights
  beside.u = 120.0f;
  beside.v = 80.0f;
  beside.scale = 10.0f;
  ASSERT_TRUE(kps->push_back(beside));
  auto found = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
  for (const float scales : {0.0f, 3.0f}) {
    DetectorConfig config;
    config.seed_search_scales = scales;
    config.verifier.ring.enabled = false;  // drawE draws the E on paper, without the ring
    auto det = std::make_unique<Detector>();
    ASSERT_TRUE(det->configure(SignSpec{}, DetectorCamera{}, config, accept_all, nullptr).isOk());
    ASSERT_TRUE(det->detectFromKeypoints(view, kps->span(), *found).isOk());
    if (scales == 0.0f) {
      EXPECT_EQ(found->size(), 0u);  // the seed on paper is not darker than the threshold
      EXPECT_EQ(det->stats().seed_retries, 0u);
      continue;
    }
    EXPECT_EQ(det->stats().seed_retries, 1u);
    ASSERT_EQ(found->size(), 1u);
    for (int i = 0; i < 4; ++i) EXPECT_LT(((*found)[0].corners[i] - truth[i]).norm(), 0.35f) << i;
  }
  // A candidate with nothing dark nearby stays rejected.
  Keypoint far;
  far.u = 20.0f;
  far.v = 20.0f;
  far.scale = 3.0f;
  (*kps)[0] = far;
  auto det = std::make_unique<Detector>();
  ASSERT_TRUE(
      det->configure(SignSpec{}, DetectorCamera{}, DetectorConfig{}, accept_all, nullptr).isOk());
  ASSERT_TRUE(det->detectFromKeypoints(view, kps->span(), *found).isOk());
  EXPECT_EQ(found->size(), 0u);
  DetectorConfig bad;
  bad.seed_search_scales = -1.0f;
  EXPECT_FALSE(det->configure(SignSpec{}, DetectorCamera{}, bad, accept_all, nullptr).isOk());
}

namespace {
bool sameKeypoint(const Keypoint& a, const Keypoint& b) {
  return a.u == b.u && a.v == b.v && a.scale == b.scale && a.orientation_rad == b.orientation_rad &&
         a.octave == b.octave && a.layer == b.layer && a.descriptor == b.descriptor;
}
}  // namespace

// DetectorConfig::prefilter_keypoints drops keypoints inside SIFT whose blob stage cannot pass.
// It must never drop a keypoint the verifier would accept (e.g. a true E centre, also one whose
// blob needs the larger ROI or the seed search): each keypoint of the unfiltered run is
// verified on its own, and every one that verifies must be among the prefiltered keypoints.
TEST(DetectorPrefilter, NeverDropsAKeypointTheVerifierAccepts) {
  const int w = 320, h = 240;
  std::vector<std::uint8_t> a, b;
  drawE(a, w, h, 110.0f, 120.0f, 60.0f, 0.2f);
  drawE(b, w, h, 250.0f, 70.0f, 22.0f, -0.4f);
  std::vector<std::uint8_t> img(a.size());
  std::uint32_t rng = 77u;
  auto next = [&rng](int n) {
    rng = rng * 1664525u + 1013904223u;
    return static_cast<int>((rng >> 8) % static_cast<std::uint32_t>(n));
  };
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * w + u;
      const bool paper =
          std::hypot(u - 110.0, v - 120.0) < 54.0 || std::hypot(u - 250.0, v - 70.0) < 20.0;
      // Outside the two signs' paper: a smooth grey texture with noise (keypoints whose blob
      // touches the ROI's edge or whose seed is not dark).
      const double t =
          128.0 + 70.0 * std::sin(0.35 * u + 0.8 * std::sin(0.07 * v)) * std::cos(0.23 * v);
      img[i] =
          paper ? std::min(a[i], b[i]) : static_cast<std::uint8_t>(std::lround(t) + next(21) - 10);
    }
  for (int k = 0; k < 25; ++k) {  // dark specks and discs on the texture (small blobs)
    const int cu = next(w), cv = next(h), r = 1 + next(7), ink = 10 + next(50);
    if (std::hypot(cu - 110.0, cv - 120.0) < 60.0 || std::hypot(cu - 250.0, cv - 70.0) < 26.0)
      continue;
    for (int v = std::max(0, cv - r); v <= std::min(h - 1, cv + r); ++v)
      for (int u = std::max(0, cu - r); u <= std::min(w - 1, cu + r); ++u)
        if ((u - cu) * (u - cu) + (v - cv) * (v - cv) <= r * r)
          img[static_cast<std::size_t>(v) * w + u] = static_cast<std::uint8_t>(ink);
  }
  const GrayView view(img.data(), w, h);
  Perceptron accept_all;  // zero weights: score = bias > 0 for every descriptor
  accept_all.bias = 1.0f;
  DetectorConfig off;
  off.prefilter_keypoints = false;
  auto det_off = std::make_unique<Detector>();
  auto det_on = std::make_unique<Detector>();
  DetectorConfig no_leak;  // the local-light retry after a leak: below
  no_leak.verifier.local_light.after_leak = false;
  ASSERT_TRUE(det_off->configure(SignSpec{}, DetectorCamera{}, off, accept_all, nullptr).isOk());
  ASSERT_TRUE(det_on->configure(SignSpec{}, DetectorCamera{}, no_leak, accept_all, nullptr).isOk());
  auto found = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
  auto found_on = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
  ASSERT_TRUE(det_off->detect(view, *found).isOk());
  EXPECT_EQ(det_off->stats().prefiltered, 0u);
  ASSERT_TRUE(det_on->detect(view, *found_on).isOk());
  const KeypointVector& all = det_off->keypoints();
  const KeypointVector& kept = det_on->keypoints();
  EXPECT_GT(det_on->stats().prefiltered, 0u);
  EXPECT_LT(kept.size(), all.size() / 2);  // most keypoints of this frame cannot verify
  {
    // The local-light retry after a leak (a lower threshold in the keypoint's ROI; the
    // default) keeps the dark specks in the texture's troughs too, and still only keypoints
    // that may verify.
    DetectorConfig leak;
    auto det_l = std::make_unique<Detector>();
    auto found_l = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
    ASSERT_TRUE(det_l->configure(SignSpec{}, DetectorCamera{}, leak, accept_all, nullptr).isOk());
    ASSERT_TRUE(det_l->detect(view, *found_l).isOk());
    EXPECT_LT(det_l->keypoints().size(), all.size() * 11 / 20);
    EXPECT_LE(kept.size(), det_l->keypoints().size());
    DetectorConfig leak_off = leak;
    leak_off.prefilter_keypoints = false;
    auto det_lo = std::make_unique<Detector>();
    auto found_lo = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
    ASSERT_TRUE(
        det_lo->configure(SignSpec{}, DetectorCamera{}, leak_off, accept_all, nullptr).isOk());
    ASSERT_TRUE(det_lo->detect(view, *found_lo).isOk());
    for (const Detection& d : *found_lo) {
      bool present = false;
      for (const Detection& e : *found_l) present = present || d.corners == e.corners;
      EXPECT_TRUE(present);
    }
  }
  // Every detection without the prefilter is found with it (more may be: fewer candidates
  // compete for the candidate cap).
  for (const Detection& d : *found) {
    bool present = false;
    for (const Detection& e : *found_on) present = present || d.corners == e.corners;
    EXPECT_TRUE(present);
  }
  // The prefiltered keypoints are a subsequence of the unfiltered ones.
  std::size_t j = 0;
  for (const Keypoint& k : all)
    if (j < kept.size() && sameKeypoint(k, kept[j])) ++j;
  EXPECT_EQ(j, kept.size());
  // Every keypoint that verifies on its own survived the prefilter.
  int verifying = 0, retried = 0;
  for (const Keypoint& k : all) {
    ASSERT_TRUE(det_off->detectFromKeypoints(view, Span<const Keypoint>(&k, 1), *found).isOk());
    if (found->empty()) continue;
    ++verifying;
    retried += static_cast<int>(det_off->stats().seed_retries);
    bool present = false;
    for (const Keypoint& q : kept) present = present || sameKeypoint(k, q);
    EXPECT_TRUE(present) << "verifying keypoint dropped at (" << k.u << ", " << k.v << ") scale "
                         << k.scale;
  }
  EXPECT_GT(verifying, 2);
  EXPECT_GT(retried, 0);  // some verify only through the seed search: the prefilter follows it
}

namespace {
std::int64_t zeroClock() noexcept { return 0; }
}  // namespace

// Within beginImage() .. endImage() recurring pixel corners (and g_L) reuse the stages after
// findCorners: the same result as computing them, and they are not run again.
TEST(DetectorVerifier, ImageMemoReusesTheSameResultsWithinOneImage) {
  std::vector<std::uint8_t> img;
  drawE(img, 200, 160, 100.0f, 80.0f, 40.0f, 0.2f);
  const GrayView view(img.data(), 200, 160);
  VerifierConfig config;
  config.ring.enabled = false;  // drawE draws the E on paper, without the ring
  PerfRegistry perf(&zeroClock);
  auto v = std::make_unique<SignVerifier>();
  ASSERT_TRUE(v->configure(SignSpec{}, DetectorCamera{}, config, &perf).isOk());
  const PerfCounter* resample = perf.find("detector.resample");
  ASSERT_NE(resample, nullptr);
  const auto same = [](const Detection& a, const Detection& b) {
    bool eq = a.centre == b.centre && a.ncc == b.ncc && a.g_l == b.g_l &&
              a.threshold == b.threshold && a.blob_pixels == b.blob_pixels &&
              a.pose.count == b.pose.count;
    for (int i = 0; i < 4; ++i) eq = eq && a.corners[i] == b.corners[i];
    for (int i = 0; i < a.pose.count && eq; ++i)
      eq = a.pose.solutions[i].R == b.pose.solutions[i].R &&
           a.pose.solutions[i].t == b.pose.solutions[i].t;
    return eq;
  };
  // On the E (verified) and on paper beside it (rejected at the blob, before the memo).
  for (const Eigen::Vector2f& c : {Eigen::Vector2f(100.0f, 80.0f), Eigen::Vector2f(92.0f, 70.0f),
                                  Eigen::Vector2f(160.0f, 20.0f)}) {
    Detection fresh, first, again;
    const Status s0 = v->verify(view, c.x(), c.y(), 40, fresh);
    const std::uint64_t n0 = resample->count();
    v->beginImage();
    const Status s1 = v->verify(view, c.x(), c.y(), 40, first);
    const std::uint64_t n1 = resample->count();
    const Status s2 = v->verify(view, c.x(), c.y(), 60, again);  // larger ROI, same blob
    const std::uint64_t n2 = resample->count();
    v->endImage();
    EXPECT_EQ(s0.code(), s1.code());
    EXPECT_EQ(s1.code(), s2.code());
    EXPECT_TRUE(same(fresh, first));
    EXPECT_TRUE(same(first, again));
    EXPECT_EQ(n2, n1) << "the second verification resampled again at " << c.transpose();
    if (s0.isOk()) {
      EXPECT_EQ(n1, n0 + 1);
    }
  }
  // endImage() forgets: the same E on a darker paper (the same blob and pixel corners, other
  // refined corners and NCC) in the same buffer is verified afresh.
  v->beginImage();
  Detection d;
  ASSERT_TRUE(v->verify(view, 100.0f, 80.0f, 40, d).isOk());
  v->endImage();
  std::replace(img.begin(), img.end(), std::uint8_t{240}, std::uint8_t{200});
  v->beginImage();
  const std::uint64_t before = resample->count();
  Detection other;
  ASSERT_TRUE(v->verify(view, 100.0f, 80.0f, 40, other).isOk());
  v->endImage();
  EXPECT_EQ(resample->count(), before + 1);
  EXPECT_FALSE(same(d, other));
}

// A vertical smear longer than the gaps between the arms fills them: the blob at a threshold
// holding the whole E is a solid quad, no side open, its stem darkest and its arm ends lightest
// (drawn here as such, upright and turned by 180 deg). Labelled by gray (findCorners with the
// image), the side opposite the stem is the open one.
TEST(DetectorCorners, VerticalSmearBlobIsLabelledByItsDarkestSide) {
  const int w = 80, h = 80;
  for (const bool turned : {false, true}) {
    std::vector<std::uint8_t> img(static_cast<std::size_t>(w) * h, 240);
    for (int v = 28; v <= 51; ++v)
      for (int u = 30; u <= 45; ++u) {
        const int g = u < 34 ? 30 : 100 + 40 * (u - 34) / 11;
        const int x = turned ? w - 1 - u : u, y = turned ? h - 1 - v : v;
        img[static_cast<std::size_t>(y) * w + x] = static_cast<std::uint8_t>(g);
      }
    const GrayView view(img.data(), w, h);
    auto blob = std::make_unique<BlobExtractor>();
    BlobConfig c;
    c.fixed_threshold_gray = 180.0f;
    Blob b;
    ASSERT_TRUE(blob->extract(view, 39.5f, 39.5f, 30, c, b).isOk()) << turned;
    const Eigen::Vector2f centre(39.5f, 39.5f);
    Quad q;
    EXPECT_STREQ(findCorners(*blob, centre, CornerConfig{}, q).message(),
                 "blob has no single open side");
    ASSERT_TRUE(findCorners(*blob, centre, CornerConfig{}, &view, q).isOk()) << turned;
    const Eigen::Vector2f truth[4] = {{30, 28}, {45, 28}, {30, 51}, {45, 51}};
    for (int i = 0; i < 4; ++i) {
      const Eigen::Vector2f t =
          turned ? Eigen::Vector2f(w - 1 - truth[i].x(), h - 1 - truth[i].y()) : truth[i];
      EXPECT_LT((q[i] - t).norm(), 1.5f) << turned << " p" << i;
    }
    CornerConfig strict;  // the open side must stand out from the other three by this much
    strict.smear_open_side_margin = 0.9f;
    EXPECT_FALSE(findCorners(*blob, centre, strict, &view, q).isOk()) << turned;
  }
  // A sharp E keeps its ink labelling with the image given (the same corners).
  std::vector<std::uint8_t> sharp;
  drawE(sharp, 120, 120, 60.3f, 59.6f, 20.0f, 0.1f);
  const GrayView view(sharp.data(), 120, 120);
  auto blob = std::make_unique<BlobExtractor>();
  Blob b;
  ASSERT_TRUE(blob->extract(view, 60.3f, 59.6f, 40, BlobConfig{}, b).isOk());
  Quad q_ink, q_gray;
  ASSERT_TRUE(findCorners(*blob, Eigen::Vector2f(60.3f, 59.6f), CornerConfig{}, q_ink).isOk());
  ASSERT_TRUE(
      findCorners(*blob, Eigen::Vector2f(60.3f, 59.6f), CornerConfig{}, &view, q_gray).isOk());
  for (int i = 0; i < 4; ++i) EXPECT_EQ(q_ink[i], q_gray[i]);
}

TEST(DetectorNcc, SmearAlongColumnsIsSmearAlongRowsTransposed) {
  Patch in{}, in_t{}, out{}, out_t{};
  for (int i = 0; i < kPatchSide; ++i)
    for (int j = 0; j < kPatchSide; ++j) {
      const float g = static_cast<float>((i * 37 + j * 11) % 200) + 20.0f;
      in[static_cast<std::size_t>(i) * kPatchSide + j] = g;
      in_t[static_cast<std::size_t>(j) * kPatchSide + i] = g;
    }
  smearAlongColumns(in, 6.5f, 240.0f, out);
  smearAlongRows(in_t, 6.5f, 240.0f, out_t);
  for (int i = 0; i < kPatchSide; ++i)
    for (int j = 0; j < kPatchSide; ++j)
      ASSERT_NEAR(out[static_cast<std::size_t>(i) * kPatchSide + j],
                  out_t[static_cast<std::size_t>(j) * kPatchSide + i], 1e-3f);
  EXPECT_GT(std::fabs(out[5 * kPatchSide + 5] - in[5 * kPatchSide + 5]), 1.0f);  // smeared
}
