// Stage 1 of sign verification (paper §3.1): binarize around a candidate "centre of the E" at
// th = alpha * g_L and grow the dark blob that contains the centre ("blob colouring").
//
// g_L is the gray level at the candidate centre p_c. The centre of the E's bounding box lies on
// the E's middle arm, so g_L is the E's (dark) ink level and pixels with gray < alpha * g_L are
// "ink". alpha > 1: with the spec's colours (ink 20, white 240) alpha = 2.5 keeps the threshold
// well below the white level even when blur or a bright illumination offset lifts g_L. To make
// g_L robust to a keypoint landing one pixel off the thin middle arm, g_L is the minimum of the
// 3x3 pixels around round(p_c) (documented deviation from "the pixel at p_c"); the blob seed is
// that darkest pixel. The threshold is clamped to [threshold_min, threshold_max] gray levels:
// when a dark exposure clips the ink to ~0, alpha * g_L would sit at the ink level itself and
// blur would break the thin arms off the blob (measured on renders: floor 24 -> 94.5 %, floor
// 80 -> 97.3 % of E >= 10 px verified at the true centre).
//
// The blob is grown 4-connected inside a square ROI centred on p_c, with a fixed-capacity queue
// that can hold every ROI pixel (so it never overflows). Heap-free; the extractor is large
// (~384 KiB): create it at initialisation, not on the stack.
#pragma once

#include <array>
#include <cstdint>
#include <limits>

#include "signloc/fixed_vector.hpp"
#include "signloc/image.hpp"
#include "signloc/limits.hpp"
#include "signloc/status.hpp"

namespace signloc {

struct BlobConfig {
  float alpha = 2.5f;           ///< th = alpha * g_L (see header comment)
  float threshold_min = 80.0f;  ///< clamp of th, gray levels
  float threshold_max = 200.0f;
  int min_pixels = 12;  ///< smaller blobs are implausible (noise, a dark speck)
  /// > 0: binarize at this gray level instead of alpha * g_L (the verifier's local-light retry,
  /// verifier.hpp); 0 = the paper's rule above.
  float fixed_threshold_gray = 0.0f;
  /// Growth across a smear along u (a turning camera; the verifier's smear bridge): when above
  /// the threshold, a pixel lighter than the threshold but darker than this gray is ink when it
  /// lies on a vertical run of such pixels, at most `across_run_max_px` long, with a pixel below
  /// the threshold at both ends (a smeared stem between two arms; not the smeared margin beside
  /// an arm's end, whose vertical runs end in white). 0 = off.
  float across_threshold_gray = 0.0f;
  int across_run_max_px = 0;
  /// Pixels left of column `column_min_u` or right of `column_max_u` (image columns) are not
  /// ink: the blob is confined to a column window (the verifier's post cut, findPostWindow).
  /// The defaults leave every column.
  int column_min_u = 0;
  int column_max_u = std::numeric_limits<int>::max();
};

/// A dark vertical band beside the E (a post, a person) joins the E's blob to the ROI's edge.
/// findPostWindow scans the ROI of half-size roi_half_px around the seed (clipped to the image
/// and to kMaxBlobRoiSide as BlobExtractor clips it) on every `row_step`-th row: a column is a post column
/// when at least `min_dark_fraction` of its sampled pixels are darker than `threshold_gray`
/// (an E spans a sixth of its ROI's height, a post all of it; the post's blur ramp is as tall as
/// the post, so its columns count too). From the seed's column outwards, the first post column
/// on each side bounds the window [u0, u1] (the ROI's edge where there is none). True when a
/// post column bounds at least one side, the seed's column is not one, and the window keeps at
/// least `min_window_fraction` of the ROI's width; false (u0, u1 untouched) otherwise.
struct PostWindowConfig {
  float min_dark_fraction = 0.8f;   ///< in (0, 1]
  int row_step = 2;                 ///< >= 1
  float min_window_fraction = 0.2f; ///< in [0, 1)
};
bool findPostWindow(const GrayView& image, int seed_u, int seed_v, int roi_half_px,
                    float threshold_gray, const PostWindowConfig& config, int& u0,
                    int& u1) noexcept;

/// The local white level next to a dark seed: along the 8 rays from (u, v) (at most max_r
/// pixels, inside the image), the running maximum up to the first fall of more than
/// max(12, 0.25 (max - g_l)) gray levels after it rose 24 above g_l, i.e. the first bright
/// plateau beside the ink (the E's gap or the white disc, lit as the ink next to it); the
/// second smallest over the rays that rose to a plateau of at least 2 pixels (a ray may clip
/// an inner corner of the E). 256 when fewer than two did (no white nearby).
float localWhiteLevel(const GrayView& image, int u, int v, float g_l, int max_r) noexcept;

struct Blob {
  int roi_u0 = 0, roi_v0 = 0, roi_w = 0, roi_h = 0;  ///< ROI in image pixels
  int seed_u = 0, seed_v = 0;                        ///< darkest pixel of the 3x3 at p_c
  float g_l = 0.0f;                                  ///< gray at the seed
  float threshold = 0.0f;                            ///< th actually used
  int pixel_count = 0;  ///< partial when touches_roi_edge (the search stops at the edge)
  bool touches_roi_edge = false;
};

class BlobExtractor {
 public:
  static constexpr int kMaxRoiSide = limits::kMaxBlobRoiSide;
  struct Pixel {
    std::int16_t u, v;  ///< image coordinates
  };

  /// Grows the blob around (centre_u, centre_v) inside the ROI of half-size roi_half_px
  /// (clipped to the image and to kMaxRoiSide). Fails with kNotFound when the seed is not darker
  /// than the threshold, or the blob is smaller than min_pixels or touches the ROI edge (then
  /// the fill stops at the first edge pixel, or does not start when the seed's row or column
  /// already reaches the edge: pixels() is then empty). pixels() lists a blob breadth first from
  /// the seed (neighbours +u, -u, +v, -v).
  [[nodiscard]] Status extract(const GrayView& image, float centre_u, float centre_v,
                               int roi_half_px, const BlobConfig& config, Blob& out) noexcept;
  /// The verdict of extract() (same status and `out`, except pixel_count when the blob touches
  /// the ROI's edge) without listing the blob: pixels() is empty and contains() false
  /// afterwards. Cheaper; for rejecting candidates early. max_pixels > 0: gives up after
  /// finding more blob pixels than that without reaching the edge and returns kOk (undecided,
  /// i.e. "may pass"); <= 0: no limit.
  [[nodiscard]] Status probe(const GrayView& image, float centre_u, float centre_v, int roi_half_px,
                             const BlobConfig& config, int max_pixels, Blob& out) noexcept;

  /// True when image pixel (u, v) belongs to the last blob.
  bool contains(int u, int v) const noexcept {
    const int x = u - roi_u0_, y = v - roi_v0_;
    if (x < 0 || y < 0 || x >= roi_w_ || y >= roi_h_) return false;
    return mask_[static_cast<std::size_t>(y) * kMaxRoiSide + x] == in_blob_;
  }
  /// Pixels of the last blob, in visiting order.
  Span<const Pixel> pixels() const noexcept { return Span<const Pixel>(queue_.data(), count_); }

 private:
  Status grow(const GrayView& image, float centre_u, float centre_v, int roi_half_px,
              const BlobConfig& config, int probe_pixels, Blob& out) noexcept;
  /// Per-call mask stamps (see extract()): the mask is cleared only when they run out.
  static constexpr std::uint16_t kMaxStamp = 0xFFFF - 3;
  std::array<std::uint16_t, static_cast<std::size_t>(kMaxRoiSide) * kMaxRoiSide> mask_{};
  std::uint16_t next_stamp_ = 1;
  static constexpr std::uint16_t kNoStamp = 0xFFFF;  ///< never a stamp
  std::uint16_t in_blob_ = kNoStamp;
  std::array<Pixel, static_cast<std::size_t>(kMaxRoiSide) * kMaxRoiSide> queue_{};
  std::size_t count_ = 0;
  int roi_u0_ = 0, roi_v0_ = 0, roi_w_ = 0, roi_h_ = 0;
};

}  // namespace signloc
