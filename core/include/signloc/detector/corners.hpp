// Stage 2: the four corners of the E from its blob (paper §3.1, Fig. 2).
//
// The paper: p1, p3 (right side) are the blob points farthest from p_c; p0, p2 the farthest
// from p1 and p3. The E's corners are, in the sign frame, all at the same distance from the
// bounding-box centre, so which corner is farthest from p_c depends on where the keypoint
// landed; the labels must come from the E's shape instead. Implemented (same idea, robust):
//   A = blob pixel farthest from p_c (a corner); B = blob pixel farthest from A (the opposite
//   corner, as p2 is farthest from p1); C, D = the blob pixels farthest from the line AB on
//   either side (the other diagonal, as p0 is farthest from p3). The quadrilateral A, C, B, D is
//   then labelled by the E: the only side whose inward-offset middle is NOT ink is the open
//   right side p1 -> p3; going clockwise in the image (v down) the corners are p0, p1, p3, p2.
//   This holds for any in-plane rotation (tested) since the sign is never seen mirrored.
// Each corner is a pixel centre of the blob and so lies up to ~0.5 px inside the true ink edge;
// CornerRefiner::refine() moves it to the sub-pixel corner (see there).
// Implausible shapes (not convex, too small, no single open side) are rejected.
#pragma once

#include <array>

#include <Eigen/Core>

#include "signloc/detector/blob.hpp"
#include "signloc/image.hpp"
#include "signloc/status.hpp"

namespace signloc {

/// p0 top-left, p1 top-right, p2 bottom-left, p3 bottom-right (sign.md), image pixels.
using Quad = std::array<Eigen::Vector2f, 4>;

/// Every corner at (0, 0): `Quad{}` leaves Eigen's vectors uninitialised.
inline Quad zeroQuad() noexcept {
  const Eigen::Vector2f o = Eigen::Vector2f::Zero();
  return {o, o, o, o};
}

struct CornerConfig {
  float min_side_px = 2.5f;          ///< shorter sides are implausible
  float max_open_side_ink = 0.35f;   ///< the open side's middle may be at most this much ink
  float min_closed_side_ink = 0.6f;  ///< the three closed sides at least this much
  /// Labelling by gray (findCorners with an image): the lightest side is open when it lies
  /// opposite the darkest and is lighter than the other three by at least this fraction of the
  /// lightest-darkest span, in [0, 1).
  float smear_open_side_margin = 0.15f;
};

[[nodiscard]] Status findCorners(const BlobExtractor& blob, const Eigen::Vector2f& centre,
                                 const CornerConfig& config, Quad& out) noexcept;
/// The same; with `smear_image` (the blob's image, a vertical smear: the gaps between the arms
/// filled, no side open in the blob) a blob without a single open side is labelled by gray:
/// the side opposite the darkest (the stem) is open when it is the lightest (the arm ends and
/// the filled gaps) by CornerConfig::smear_open_side_margin.
[[nodiscard]] Status findCorners(const BlobExtractor& blob, const Eigen::Vector2f& centre,
                                 const CornerConfig& config, const GrayView* smear_image,
                                 Quad& out) noexcept;

/// Sub-pixel refinement, independent of the blob threshold: the four sides of the E (top edge,
/// bottom edge, left edge, and the right side through the two arm ends) are each located as a
/// line fitted to edge points on profiles perpendicular to the current side, reaching 0.25 E
/// heights (top, bottom) or 0.4 E widths (left, right), 3.5-8 px, outward: past a smeared
/// edge's ramp, short of the ring. Each point is the mid-level crossing between the profile's
/// paper and the ink, the ink being the profile's own darkest sample, or the quad's ink
/// (relative to the paper) on a profile that a smear keeps from reaching it (a stroke narrower
/// than the smear); corners are the intersections of adjacent lines. Corners whose refinement fails
/// (no contrast, implausible move) keep their positions. Each profile is sampled once and kept
/// (~19 KiB of samples: create the refiner at initialisation, not on the stack).
class CornerRefiner {
 public:
  /// One side's profiles, from `inward_px` inside the ink outward every kStep pixels along the
  /// outward normal `n`, at points q[k] of the side; each profile's brightest (paper) and
  /// darkest (ink) sample.
  struct SideProfiles {
    static constexpr int kMaxProfiles = 18;
    static constexpr int kMaxSteps = 64;
    static constexpr float kStep = 0.25f;
    Eigen::Vector2f q[kMaxProfiles];
    float paper[kMaxProfiles], ink[kMaxProfiles];
    float gray[kMaxProfiles][kMaxSteps + 1];  ///< the samples, bilinear gray levels
    int count = 0, steps = 0;
    float inward_px = 0.0f;
    Eigen::Vector2f n;
  };
  /// Refines `quad` in place; returns how many corners were refined. `cut_take_quad_paper`: a
  /// profile still rising at its outer end (a smear longer than the reach, cut short by the
  /// margin before the ring) takes the quad's paper when brighter than its own (the verifier's
  /// smear bridge).
  int refine(const GrayView& image, Quad& quad, bool cut_take_quad_paper = false) noexcept;

 private:
  SideProfiles sides_[4];  ///< top, bottom, left, right
};

}  // namespace signloc
