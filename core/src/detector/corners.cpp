#include "signloc/detector/corners.hpp"

#include <algorithm>
#include <cmath>

namespace signloc {

namespace {

inline float cross2(const Eigen::Vector2f& a, const Eigen::Vector2f& b) noexcept {
  return a.x() * b.y() - a.y() * b.x();
}

/// The pixel of side a->b's k-th sample (k = 0..8): 30..70 % of the way along the side, moved
/// 12 % of the way toward the quad's centre `inner`.
void sideSample(const Eigen::Vector2f& a, const Eigen::Vector2f& b, const Eigen::Vector2f& inner,
                int k, int& u, int& v) noexcept {
  const float f = 0.3f + 0.05f * static_cast<float>(k);
  const Eigen::Vector2f q = a + f * (b - a);
  const Eigen::Vector2f p = q + 0.12f * (inner - q);
  u = static_cast<int>(std::lround(p.x()));
  v = static_cast<int>(std::lround(p.y()));
}

/// Fraction of side a->b's samples (sideSample) that are blob pixels.
float sideInk(const BlobExtractor& blob, const Eigen::Vector2f& a, const Eigen::Vector2f& b,
              const Eigen::Vector2f& inner) noexcept {
  int ink = 0;
  for (int k = 0; k <= 8; ++k) {
    int u = 0, v = 0;
    sideSample(a, b, inner, k, u, v);
    if (blob.contains(u, v)) ++ink;
  }
  return static_cast<float>(ink) / 9.0f;
}

/// Mean gray at the points where sideInk() samples side a->b; -1 when all are outside the image.
float sideGray(const GrayView& image, const Eigen::Vector2f& a, const Eigen::Vector2f& b,
               const Eigen::Vector2f& inner) noexcept {
  float sum = 0.0f;
  int n = 0;
  for (int k = 0; k <= 8; ++k) {
    int u = 0, v = 0;
    sideSample(a, b, inner, k, u, v);
    if (u < 0 || v < 0 || u >= image.width || v >= image.height) continue;
    sum += static_cast<float>(image.at(u, v));
    ++n;
  }
  return n > 0 ? sum / static_cast<float>(n) : -1.0f;
}

}  // namespace

Status findCorners(const BlobExtractor& blob, const Eigen::Vector2f& centre,
                   const CornerConfig& config, Quad& out) noexcept {
  return findCorners(blob, centre, config, nullptr, out);
}

Status findCorners(const BlobExtractor& blob, const Eigen::Vector2f& centre,
                   const CornerConfig& config, const GrayView* smear_image,
                   Quad& out) noexcept {
  const Span<const BlobExtractor::Pixel> px = blob.pixels();
  if (px.size() < 4) return Status(StatusCode::kNotFound, "blob too small for corners");
  auto pos = [&](std::size_t i) {
    return Eigen::Vector2f(static_cast<float>(px[i].u), static_cast<float>(px[i].v));
  };
  auto farthestFrom = [&](const Eigen::Vector2f& q) {
    std::size_t best = 0;
    float best_d = -1.0f;
    for (std::size_t i = 0; i < px.size(); ++i) {
      const float d = (pos(i) - q).squaredNorm();
      if (d > best_d) {
        best_d = d;
        best = i;
      }
    }
    return pos(best);
  };
  const Eigen::Vector2f A = farthestFrom(centre);
  const Eigen::Vector2f B = farthestFrom(A);
  const Eigen::Vector2f ab = B - A;
  if (ab.norm() < config.min_side_px) return Status(StatusCode::kNotFound, "blob too small");
  float best_pos = 0.0f, best_neg = 0.0f;
  Eigen::Vector2f C = A, D = A;
  for (std::size_t i = 0; i < px.size(); ++i) {
    const float s = cross2(ab, pos(i) - A);
    if (s > best_pos) {
      best_pos = s;
      C = pos(i);
    } else if (s < best_neg) {
      best_neg = s;
      D = pos(i);
    }
  }
  if (best_pos <= 0.0f || best_neg >= 0.0f)
    return Status(StatusCode::kNotFound, "blob is a line, not an E");
  // Cyclic order A, C, B, D (C on the positive side of AB). Make it clockwise in the image
  // (positive shoelace area with v down).
  Eigen::Vector2f q[4] = {A, C, B, D};
  float area2 = 0.0f;
  for (int i = 0; i < 4; ++i) area2 += cross2(q[i], q[(i + 1) % 4]);
  if (area2 < 0.0f) {
    const Eigen::Vector2f t = q[1];
    q[1] = q[3];
    q[3] = t;
  }
  // Convex, with plausible sides.
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2f e0 = q[(i + 1) % 4] - q[i];
    const Eigen::Vector2f e1 = q[(i + 2) % 4] - q[(i + 1) % 4];
    if (e0.norm() < config.min_side_px) return Status(StatusCode::kNotFound, "quad side too short");
    if (cross2(e0, e1) <= 0.0f) return Status(StatusCode::kNotFound, "corner quad not convex");
  }
  const Eigen::Vector2f inner = 0.25f * (q[0] + q[1] + q[2] + q[3]);
  int open_side = -1;
  int n_open = 0;
  bool ambiguous = false;  // a side neither open nor closed
  for (int i = 0; i < 4; ++i) {
    const float ink = sideInk(blob, q[i], q[(i + 1) % 4], inner);
    if (ink <= config.max_open_side_ink) {
      open_side = i;
      ++n_open;
    } else if (ink < config.min_closed_side_ink) {
      ambiguous = true;
    }
  }
  if (ambiguous) n_open = 0;  // only the smeared image's gray can label such a blob
  if (n_open != 1 && smear_image != nullptr && smear_image->width > 0) {
    // A vertical smear fills the gaps: the stem, the only vertical stroke, stays the darkest
    // side, the arm ends opposite it the lightest.
    float gray[4];
    int darkest = 0, lightest = 0;
    for (int i = 0; i < 4; ++i) {
      gray[i] = sideGray(*smear_image, q[i], q[(i + 1) % 4], inner);
      if (!(gray[i] >= 0.0f)) return Status(StatusCode::kNotFound, "blob has no single open side");
      if (gray[i] < gray[darkest]) darkest = i;
      if (gray[i] > gray[lightest]) lightest = i;
    }
    const float span = gray[lightest] - gray[darkest];
    float second = -1.0f;  // the second lightest
    for (int i = 0; i < 4; ++i)
      if (i != lightest) second = std::max(second, gray[i]);
    if (lightest == (darkest + 2) % 4 && span > 0.0f &&
        gray[lightest] - second >= config.smear_open_side_margin * span) {
      open_side = lightest;
      n_open = 1;
    }
  }
  if (ambiguous && n_open != 1)
    return Status(StatusCode::kNotFound, "blob sides do not look like an E");
  if (n_open != 1) return Status(StatusCode::kNotFound, "blob has no single open side");
  // Clockwise p0, p1, p3, p2 with the open side p1 -> p3.
  out[1] = q[open_side];
  out[3] = q[(open_side + 1) % 4];
  out[2] = q[(open_side + 2) % 4];
  out[0] = q[(open_side + 3) % 4];
  return Status::ok();
}

namespace {

float bilinear(const GrayView& img, float x, float y) noexcept {
  if (x < 0.0f) x = 0.0f;
  if (y < 0.0f) y = 0.0f;
  const float xmax = static_cast<float>(img.width - 1), ymax = static_cast<float>(img.height - 1);
  if (x > xmax) x = xmax;
  if (y > ymax) y = ymax;
  int ix = static_cast<int>(x), iy = static_cast<int>(y);
  if (ix > img.width - 2) ix = img.width - 2 < 0 ? 0 : img.width - 2;
  if (iy > img.height - 2) iy = img.height - 2 < 0 ? 0 : img.height - 2;
  const float ax = x - static_cast<float>(ix), ay = y - static_cast<float>(iy);
  const int ix1 = ix + 1 < img.width ? ix + 1 : ix, iy1 = iy + 1 < img.height ? iy + 1 : iy;
  const float g00 = img.at(ix, iy), g10 = img.at(ix1, iy), g01 = img.at(ix, iy1),
              g11 = img.at(ix1, iy1);
  return (1.0f - ay) * ((1.0f - ax) * g00 + ax * g10) + ay * ((1.0f - ax) * g01 + ax * g11);
}

struct Line {
  Eigen::Vector2f point;
  Eigen::Vector2f dir;  // unit
  bool ok = false;
};

using SideProfiles = CornerRefiner::SideProfiles;

/// Fills `out` with the profiles perpendicular to side a->b at the given fractions (outward
/// normal `n`), from `inward_px` inside the ink to `outward_px` outside it.
void sampleSide(const GrayView& img, const Eigen::Vector2f& a, const Eigen::Vector2f& b,
                const Eigen::Vector2f& n, const float* fractions, int n_fractions, float inward_px,
                float outward_px, SideProfiles& out) noexcept {
  const int steps = static_cast<int>((inward_px + outward_px) / SideProfiles::kStep);
  out.steps = steps < SideProfiles::kMaxSteps ? steps : SideProfiles::kMaxSteps;
  out.inward_px = inward_px;
  out.n = n;
  out.count = n_fractions < SideProfiles::kMaxProfiles ? n_fractions : SideProfiles::kMaxProfiles;
  for (int k = 0; k < out.count; ++k) {
    const Eigen::Vector2f q = a + fractions[k] * (b - a);
    out.q[k] = q;
    float paper = 0.0f, ink = 255.0f;
    float* const g_row = out.gray[k];
    for (int s = 0; s <= out.steps; ++s) {
      const float off = -inward_px + SideProfiles::kStep * static_cast<float>(s);
      const float g = bilinear(img, q.x() + off * n.x(), q.y() + off * n.y());
      g_row[s] = g;
      if (g > paper) paper = g;
      if (g < ink) ink = g;
    }
    out.paper[k] = paper;
    out.ink[k] = ink;
  }
}

/// Outward reach of the edge profiles, past a smeared edge's ramp (half the smear beyond the
/// edge, plus the quad's own shrinkage) yet inside the white margin between the E and the ring,
/// which is 0.26 E heights above / below the corners and 0.5 E widths beside them: this fraction
/// of the E's image extent along the profiles (its height for the top and bottom sides, its
/// width for the left and right: an oblique view narrows the margin with the E), clamped to
/// [kMinOutwardPx, kMaxOutwardPx] pixels. Smaller fractions (0.18 / 0.3) keep oblique views
/// (> 50 deg) corners off the ring's edge but lose correct poses under smear (bench_detector
/// --defects: pose ok "all" 96.6 -> 95.2 %).
constexpr float kOutwardPerHeight = 0.25f;
constexpr float kOutwardPerWidth = 0.4f;
constexpr float kMinOutwardPx = 3.5f;
constexpr float kMaxOutwardPx = 8.0f;
/// Profiles with less contrast than this (gray levels) carry no edge.
constexpr float kMinContrastGray = 20.0f;
/// A profile whose contrast is at least this fraction of the ink's keeps its own ink level.
constexpr float kReachedInk = 0.9f;
/// A profile whose contrast is below this fraction of the ink's gives no edge point: a stroke
/// narrower than half the smear, whose mid-level crossing is not at its edge.
constexpr float kMinInkFraction = 0.55f;
/// The quantile of ink / paper over a quad's profiles taken as its ink: low enough that the
/// sides a smear spares (a quarter of the profiles or more) set it.
constexpr float kInkQuantile = 0.25f;

/// A profile still rising at its outer end by more than this fraction of its contrast over its
/// last pixel has not reached the paper (a smear longer than the outward reach: its ramp is cut
/// short by the margin before the ring).
constexpr float kCutRise = 0.03f;

bool paperCut(const SideProfiles& p, int k) noexcept {
  const int last = p.steps, back = static_cast<int>(1.0f / SideProfiles::kStep);
  if (last < back) return false;
  const float* const g = p.gray[k];
  const float contrast = p.paper[k] - p.ink[k];
  return contrast >= kMinContrastGray && g[last] >= p.paper[k] - 0.5f &&
         g[last] - g[last - back] > kCutRise * contrast;
}

/// The quad's paper: the median paper of the profiles with contrast that reached it (not
/// paperCut); 0 when fewer than four did.
float quadPaper(const SideProfiles* sides, int n_sides) noexcept {
  float v[4 * SideProfiles::kMaxProfiles];
  int n = 0;
  for (int i = 0; i < n_sides && i < 4; ++i)
    for (int k = 0; k < sides[i].count; ++k)
      if (sides[i].paper[k] - sides[i].ink[k] >= kMinContrastGray && !paperCut(sides[i], k))
        v[n++] = sides[i].paper[k];
  if (n < 4) return 0.0f;
  std::nth_element(v, v + n / 2, v + n);
  return v[n / 2];
}

/// Edge points of one side's profiles, each the LAST dark -> bright crossing going outward
/// (the first could be the inner side of a thin stroke when the profile starts in the gap
/// between arms) of the mid-level between the profile's paper and the ink. A symmetric smear
/// (motion, defocus) of length L across an edge turns it into a ramp whose crossing of the
/// mid-level between the UNBLURRED ink and paper is the edge itself, for any stroke wider than
/// L / 2; a narrower stroke never reaches its ink, and the mid-level of its own darkest sample
/// lies outside the edge by (L - stroke) / 2. So a profile shallower than kReachedInk of the
/// ink's depth crosses at the ink's mid-level (`ink_ratio` x its paper: the ink's reflectance
/// follows the light like the paper's), one shallower than kMinInkFraction gives no point.
/// Likewise a profile that did not reach its paper (paperCut) takes the quad's paper when
/// brighter (the ramp's mid-level is still the edge).
/// Least-squares line through the points.
Line fitEdge(const SideProfiles& p, const Eigen::Vector2f& side, float ink_ratio,
             float quad_paper) noexcept {
  Eigen::Vector2f pts[SideProfiles::kMaxProfiles];
  int count = 0;
  for (int k = 0; k < p.count; ++k) {
    const float paper = quad_paper > p.paper[k] && paperCut(p, k) ? quad_paper : p.paper[k];
    const float contrast = paper - p.ink[k];
    if (p.paper[k] - p.ink[k] < kMinContrastGray) continue;  // no contrast: no edge here
    const float ref_ink = ink_ratio * paper;
    const float ref_contrast = paper - ref_ink;
    if (contrast < kMinInkFraction * ref_contrast) continue;
    const float level =
        0.5f * (paper + (contrast >= kReachedInk * ref_contrast ? p.ink[k] : ref_ink));
    int found = -1;
    float t_found = 0.0f;
    const float* const g_row = p.gray[k];
    float g0 = g_row[0];
    for (int s = 0; s < p.steps; ++s) {
      const float g1 = g_row[s + 1];
      if (g0 < level && g1 >= level) {
        found = s;
        t_found = (level - g0) / (g1 - g0);
      }
      g0 = g1;
    }
    if (found >= 0) {
      const float off = -p.inward_px + SideProfiles::kStep * (static_cast<float>(found) + t_found);
      pts[count++] = p.q[k] + off * p.n;
    }
  }
  Line line;
  if (count < 2) return line;
  Eigen::Vector2f mean = Eigen::Vector2f::Zero();
  for (int i = 0; i < count; ++i) mean += pts[i];
  mean /= static_cast<float>(count);
  float sxx = 0.0f, sxy = 0.0f, syy = 0.0f;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector2f d = pts[i] - mean;
    sxx += d.x() * d.x();
    sxy += d.x() * d.y();
    syy += d.y() * d.y();
  }
  // Principal direction of the 2x2 scatter matrix.
  const float angle = 0.5f * std::atan2(2.0f * sxy, sxx - syy);
  line.dir = Eigen::Vector2f(std::cos(angle), std::sin(angle));
  // With few points the principal direction is poor: keep the side's direction if it disagrees.
  if (count < 4 || std::fabs(line.dir.dot(side)) < 0.97f) line.dir = side;
  line.point = mean;
  line.ok = true;
  return line;
}

/// The ink's gray as a fraction of its paper's: the `quantile` of ink / paper over the
/// profiles with contrast, all sides together; 1 (every profile keeps its own ink) when fewer
/// than four have contrast.
float inkRatio(const SideProfiles* sides, int n_sides, float quantile) noexcept {
  float r[4 * SideProfiles::kMaxProfiles];
  int n = 0;
  for (int i = 0; i < n_sides && i < 4; ++i)
    for (int k = 0; k < sides[i].count; ++k)
      if (sides[i].paper[k] - sides[i].ink[k] >= kMinContrastGray)
        r[n++] = sides[i].ink[k] / sides[i].paper[k];
  if (n < 4) return 1.0f;
  const int kth = static_cast<int>(quantile * static_cast<float>(n - 1));
  std::nth_element(r, r + kth, r + n);
  return r[kth];
}

bool intersect(const Line& l0, const Line& l1, Eigen::Vector2f& out) noexcept {
  const float den = cross2(l0.dir, l1.dir);
  if (std::fabs(den) < 0.1f) return false;
  const float s = cross2(l1.point - l0.point, l1.dir) / den;
  out = l0.point + s * l0.dir;
  return true;
}

}  // namespace

int CornerRefiner::refine(const GrayView& image, Quad& quad, bool cut_take_quad_paper) noexcept {
  const Eigen::Vector2f centre = 0.25f * (quad[0] + quad[1] + quad[2] + quad[3]);
  auto outward = [&](const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
    const Eigen::Vector2f d = (b - a).normalized();
    Eigen::Vector2f n(-d.y(), d.x());
    if (n.dot(0.5f * (a + b) - centre) < 0.0f) n = -n;
    return n;
  };
  static constexpr float kFull[] = {0.08f, 0.13f, 0.18f, 0.23f, 0.28f, 0.33f, 0.38f, 0.43f, 0.48f,
                                    0.53f, 0.58f, 0.63f, 0.68f, 0.73f, 0.78f, 0.83f, 0.88f, 0.92f};
  // Right side: only the arm ends (each 0.1875 of the E height) are ink edges.
  static constexpr float kRight[] = {0.04f, 0.065f, 0.09f, 0.115f, 0.14f,
                                     0.86f, 0.885f, 0.91f, 0.935f, 0.96f};
  constexpr int kNumFull = static_cast<int>(sizeof kFull / sizeof kFull[0]);
  constexpr int kNumRight = static_cast<int>(sizeof kRight / sizeof kRight[0]);
  // Profiles start inside the ink by at most ~80 % of the stroke (0.19 of the E height).
  const float e_height = 0.5f * ((quad[0] - quad[2]).norm() + (quad[1] - quad[3]).norm());
  float inward = 0.15f * e_height + 1.0f;
  if (inward > 6.0f) inward = 6.0f;
  const float e_width = 0.5f * ((quad[0] - quad[1]).norm() + (quad[2] - quad[3]).norm());
  const float outward_px[2] = {
      std::clamp(kOutwardPerHeight * e_height, kMinOutwardPx, kMaxOutwardPx),  // top, bottom
      std::clamp(kOutwardPerWidth * e_width, kMinOutwardPx, kMaxOutwardPx)};   // left, right
  // Top, bottom, left, right.
  const Eigen::Vector2f ends[4][2] = {
      {quad[0], quad[1]}, {quad[2], quad[3]}, {quad[0], quad[2]}, {quad[1], quad[3]}};
  for (int i = 0; i < 4; ++i) {
    const bool right = i == 3;
    sampleSide(image, ends[i][0], ends[i][1], outward(ends[i][0], ends[i][1]),
               right ? kRight : kFull, right ? kNumRight : kNumFull, inward, outward_px[i / 2],
               sides_[i]);
  }
  const float ink_ratio = inkRatio(sides_, 4, kInkQuantile);
  const float quad_paper = cut_take_quad_paper ? quadPaper(sides_, 4) : 0.0f;
  Line lines[4];
  for (int i = 0; i < 4; ++i)
    lines[i] = fitEdge(sides_[i], (ends[i][1] - ends[i][0]).normalized(), ink_ratio, quad_paper);
  const Line &top = lines[0], &bottom = lines[1], &left = lines[2], &right = lines[3];
  const Line* pairs[4][2] = {{&top, &left}, {&top, &right}, {&bottom, &left}, {&bottom, &right}};
  int refined = 0;
  for (int i = 0; i < 4; ++i) {
    if (!pairs[i][0]->ok || !pairs[i][1]->ok) continue;
    Eigen::Vector2f c;
    if (!intersect(*pairs[i][0], *pairs[i][1], c)) continue;
    const float max_move_px = std::max(inward, std::max(outward_px[0], outward_px[1])) + 1.0f;
    if ((c - quad[i]).norm() > max_move_px) continue;  // implausible move: keep the pixel corner
    quad[i] = c;
    ++refined;
  }
  return refined;
}

}  // namespace signloc
