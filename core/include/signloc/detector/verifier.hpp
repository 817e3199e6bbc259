// Verification of one "centre of the E" candidate (paper §3.1 after the classifier): blob at
// th = alpha * g_L -> corners p0..p3 (+ sub-pixel refinement) -> 64 x 64 bicubic resample ->
// NCC against the template -> threshold -> the red ring around the white disc (ring_check.hpp)
// -> P3P on p0, p1, p2 with the p3 check. Heap-free.
// Perf counters: detector.blob, detector.corners, detector.resample, detector.ncc,
// detector.ring, detector.pose (one sample per verified candidate).
#pragma once

#include <array>
#include <cstdint>

#include <Eigen/Core>

#include "signloc/detector/blob.hpp"
#include "signloc/detector/corners.hpp"
#include "signloc/detector/patch_ncc.hpp"
#include "signloc/detector/ring_check.hpp"
#include "signloc/detector/sign_pose.hpp"
#include "signloc/detector/sign_spec.hpp"
#include "signloc/detector/blur_refine.hpp"
#include "signloc/detector/smear_check.hpp"
#include "signloc/image.hpp"
#include "signloc/profiling.hpp"
#include "signloc/recent_cache.hpp"
#include "signloc/status.hpp"

namespace signloc {

/// A second verification with a binarization threshold that follows the light around the seed:
/// th = g_L + level (W - g_L), W = localWhiteLevel() (the darkest bright plateau beside the
/// ink). Run when the paper's th = alpha g_L lost a candidate with a dark seed: at a lower
/// threshold when its blob leaked to the ROI's edge (a shaded half whose white is below
/// alpha g_L), at any other when the blob passed but the corner or NCC stage failed (blur: the
/// smeared stem lighter than alpha g_L, the arms apart). docs/detector.md.
struct LocalLightConfig {
  bool enabled = true;
  /// Fraction of the way from the seed's black to the local white, in (0, 1).
  float level = 0.6f;
  /// The retry runs only when its threshold differs from the first by at least this (gray).
  float min_delta_gray = 8.0f;
  /// Retry (at a lower threshold, in the keypoint's ROI) also after the blob leaked to the
  /// ROI's edge: a shade edge across the sign, or a white below the threshold floor (dark frame,
  /// vignetting; bench_detector --defects: the shade and "all" rows). The prefilter then keeps
  /// the dark specks of dark textures too (113 -> 171 keypoints described per frame, median
  /// frame +0.7 ms, within the 5 ms budget).
  bool after_leak = true;
  /// Longest ray of localWhiteLevel(), pixels (the same for every ROI, so the keypoint
  /// prefilter and the verifier agree).
  int ray_px = 48;
  /// A closed blob whose corners failed at every threshold so far (horizontal blur: a stem
  /// smeared lighter than both thresholds, the arms apart) is verified once more at
  /// th = g_L + bridge_level (W - g_L), in (level, 1); 0 = off. Higher leaks into the ring
  /// through the smeared margin (bench_detector --defects, 9 px: 0.7 / 0.8 / 0.9 recover 3 / 4 /
  /// 5 of 148 signs).
  float bridge_level = 0.9f;
  /// Keep a bridged detection only when isSmeared() with `smear`'s limits (enabled or not) is
  /// false: the bridged blob spans the smear, and a smeared near-frontal E's corners give wrong
  /// poses (ungated, 5 px horizontal: 5 correct and 3 wrong added).
  bool bridge_check_smear = true;
  /// The smear bridge, after the bridge failed (or in its place when off): when the seed's edges
  /// along u are at least `smear_bridge_min_px` wide and twice as wide as along v
  /// (seedEdgeWidthPx: a turn smears horizontally), the blob is grown at the last threshold plus,
  /// up to th = g_L + smear_bridge_level (W - g_L), the vertical runs between ink at most
  /// `smear_bridge_run_strokes` seed strokes long (BlobConfig::across_threshold_gray: the smeared
  /// stem between the arms, not the margin between the arms' ends and the ring, where a single
  /// threshold leaks). 0 = off.
  float smear_bridge_level = 0.9f;
  float smear_bridge_min_px = 3.0f;
  /// The seed stroke: the seed's vertical run below the last threshold (the middle arm), pixels.
  float smear_bridge_run_strokes = 1.6f;
  /// Keep a smear-bridged detection only when checkSmear() with `smear`'s limits (enabled or not)
  /// passes: smeared beyond them and viewed within `smear.min_view_deg` of frontal, rejected.
  bool smear_bridge_check_view = true;
  /// A smear-bridged quad whose NCC falls short is compared with the template smeared along its
  /// rows by the measured smear (measureSmear's left-side width less this, image pixels, scaled
  /// by 63 / the E's width): the sharp template under-rates a smeared E. < 0: off.
  float smear_template_sharp_px = 1.0f;
  /// The vertical smear pass (a camera pitching or bouncing: the gaps between the arms fill, so
  /// the blob has no open side): when the last closed blob failed the corner stage and the
  /// seed's edges along v are at least this wide (pixels, seedEdgeWidthPx) and
  /// `vertical_smear_min_ratio` times as wide as along u, that blob is labelled by gray
  /// (findCorners with the image: the side opposite the stem is open), its cut profiles take
  /// the quad's paper, and a short NCC is retried against
  /// the template smeared along its columns by the measured smear (measureSmear's top / bottom
  /// width less smear_template_sharp_px). 0 = off.
  float vertical_smear_min_px = 2.0f;
  /// Along v over along u, >= 1 (bench_detector --defects, 5 px vertical: 2 -> 89.2 %, 1.5 ->
  /// 90.5 % of E >= 16 px).
  float vertical_smear_min_ratio = 1.5f;
  /// Keep a vertical-smear detection only when checkSmear() with `smear`'s limits passes (as
  /// smear_bridge_check_view).
  bool vertical_smear_check_view = false;
};

struct VerifierConfig {
  BlobConfig blob;
  LocalLightConfig local_light;
  CornerConfig corners;
  /// NCC of the resampled patch against the template needed to accept a sign.
  float ncc_threshold = 0.80f;
  /// When the NCC falls short, also try it with the patch's halves normalized separately
  /// (halvesNormalizedCrossCorrelation: a lit and a shaded half).
  bool halves_ncc = true;
  /// The red ring must surround an E that passed the NCC (ring_check.hpp).
  RingCheckConfig ring;
  /// Implausible E heights (mean of |p0p2|, |p1p3|, pixels) are rejected before resampling.
  float min_e_height_px = 5.0f;
  bool refine_corners = true;
  /// Refinement passes; each places its edge profiles on the previous pass's corners.
  int refine_passes = 2;
  /// With `smear.enabled`, signs smeared too far for reliable corners are rejected (smear_check.hpp).
  SmearCheckConfig smear;
  /// A candidate smeared along u that passed the NCC: its quad fitted to the image under the
  /// blur (blur_refine.hpp) before the ring and the pose.
  BlurRefineConfig blur_refine;
  /// The post cut: when every pass failed and the first blob reached its ROI's edge, a dark
  /// vertical band beside the E (a post, a person; findPostWindow in the keypoint's ROI) bounds
  /// a column window the blob is grown in once more (BlobConfig::column_min_u / column_max_u),
  /// every later stage unchanged. probeBlob tries it too.
  bool post_cut = true;
  PostWindowConfig post_window;
  /// A post-cut E is kept only when it ends in a lighter gap before the post: on the top and
  /// bottom arms' rows (post on the right) and at 1/4, 1/2, 3/4 of the stem (post on the left),
  /// the brightest pixel between the quad's side and the post's first column is at least this
  /// many gray levels above the post two columns in. An E the post covers part of ends at the
  /// post (its corners would be the post's edge). bench_detector --defects 300, "beside the E":
  /// 12 -> 80.4 % of E >= 16 px, pose ok 98.4 %; 30 -> 79.1 %; no test: 87.2 %, pose ok 96.5 %
  /// (and a 7.6 px-wrong quad in the "all" row).
  float post_gap_min_gray = 12.0f;
  /// Run P3P on accepted signs (needs the geometry module; see poseSolverAvailable()).
  bool solve_pose = true;
  /// Refine each P3P solution on the four corners plus the white disc's rim edge points
  /// (solveSignPose with the image; docs/detector.md, "Pose").
  bool refine_pose_on_rim = true;
};

struct Detection {
  Eigen::Vector2f centre = Eigen::Vector2f::Zero();  ///< the candidate point p_c'
  Quad corners = zeroQuad();                         ///< p0..p3, image pixels
  float ncc = 0.0f;
  /// Ring check: smallest arc (of kRingDirections) holding every direction without the ring.
  int ring_failed_arc = 0;
  float score = 0.0f;  ///< perceptron score of the candidate keypoint (0 if none)
  float g_l = 0.0f;
  float threshold = 0.0f;
  int blob_pixels = 0;
  SmearEstimate smear;  ///< the E's edge widths (measured after the ring check)
  bool blur_refined = false;  ///< corners fitted under the blur (blur_refine.hpp)
  PoseSolutions pose;  ///< all P3P solutions, best p3 reprojection first
};

/// A frame budget's gate on verification steps (a step: one blob threshold in one ROI, i.e. the
/// blob and every stage after it; verify() runs 1-3, the detector's ROI and seed retries more).
/// A step starts only when clock() + cost_ns <= deadline_ns; cost_ns is the running estimate of a
/// step's worst cost: the slowest step measured (the owner decays it once per frame). A refused
/// step closes the gate until the owner reopens it: verify() then returns kNotFound at once.
struct VerifyStepGate {
  MonotonicClockFn clock = nullptr;
  std::int64_t deadline_ns = 0;  ///< 0: open (no clock reads)
  std::int64_t cost_ns = 0;
  bool closed = false;
  /// True when a step starting now would end by the deadline (false once closed).
  bool admits(std::int64_t now_ns) const noexcept {
    return !closed && now_ns + cost_ns <= deadline_ns;
  }
};

class SignVerifier {
 public:
  SignVerifier() noexcept = default;
  SignVerifier(const SignVerifier&) = delete;
  SignVerifier& operator=(const SignVerifier&) = delete;

  [[nodiscard]] Status configure(const SignSpec& spec, const DetectorCamera& camera,
                                 const VerifierConfig& config, PerfRegistry* perf) noexcept;

  /// kOk: a verified sign in `out`. kNotFound: not a sign (message = the stage that rejected
  /// it; `out` filled as far as the stages went). Other codes: bad input.
  [[nodiscard]] Status verify(const GrayView& image, float centre_u, float centre_v,
                              int roi_half_px, Detection& out) noexcept {
    return verify(image, centre_u, centre_v, roi_half_px, roi_half_px, out);
  }
  /// The same; the local-light retry after a leak runs in the ROI of half-size
  /// `leak_retry_roi_half_px` (the detector passes the keypoint's own, whatever the first ROI).
  [[nodiscard]] Status verify(const GrayView& image, float centre_u, float centre_v,
                              int roi_half_px, int leak_retry_roi_half_px,
                              Detection& out) noexcept;

  /// Only the blob stage of verify() (BlobExtractor::probe with this verifier's BlobConfig and
  /// that max_pixels): kOk when verify() might get past it. Leaves lastBlob() alone;
  /// blob().pixels() is empty afterwards (until the next verify()).
  /// With the local-light retry: kOk when either threshold's blob may pass; `out` is the
  /// paper threshold's blob.
  [[nodiscard]] Status probeBlob(const GrayView& image, float centre_u, float centre_v,
                                 int roi_half_px, int leak_retry_roi_half_px, int max_pixels,
                                 Blob& out) noexcept;
  const BlobExtractor& blob() const noexcept { return blob_; }
  /// Between beginImage() and endImage() (one image, unchanged), verify() reuses the stages
  /// after findCorners when its pixel corners and g_L recur (every later stage is a function of
  /// them and the image: the same result, bit for bit): keypoints on one E or on one large dark
  /// region, the local-light retry at the larger ROI of a blob the smaller one held.
  /// lastPatch() is then the last patch resampled.
  void beginImage() noexcept {
    memo_.clear();
    fit_memo_.clear();
    memo_on_ = true;
  }
  void endImage() noexcept {
    memo_.clear();
    fit_memo_.clear();
    memo_on_ = false;
  }
  /// Steps of verify() pass `gate` (null: ungated); the caller owns it and resets it per frame.
  void setStepGate(VerifyStepGate* gate) noexcept { gate_ = gate; }
  /// The last verify() stopped because the blob reached its ROI's edge (try a larger ROI).
  bool lastBlobTouchedRoiEdge() const noexcept { return last_blob_.touches_roi_edge; }
  const Blob& lastBlob() const noexcept { return last_blob_; }
  const Patch& lastPatch() const noexcept { return patch_; }
  const Patch& templatePatch() const noexcept { return template_; }
  const VerifierConfig& config() const noexcept { return config_; }
  const SignSpec& spec() const noexcept { return spec_; }
  const DetectorCamera& camera() const noexcept { return camera_; }

 private:
  enum class Stage { kBlob, kCorners, kNcc, kLater };
  /// verify() without the post cut.
  [[nodiscard]] Status verifyPasses(const GrayView& image, float centre_u, float centre_v,
                                    int roi_half_px, int leak_retry_roi_half_px,
                                    Detection& out) noexcept;
  /// The post cut's blob config: config_.blob confined to the window beside a post around the
  /// seed of `leaked` (a blob that reached its ROI's edge), at leaked.threshold, in the ROI of
  /// half-size roi_half_px. False when there is no such window.
  bool postCutBlob(const GrayView& image, const Blob& leaked, int roi_half_px,
                   BlobConfig& out) const noexcept;
  /// verify() at one blob configuration; `failed` is the stage that rejected (kLater, `b` empty,
  /// when the step gate refused the step). Timed into the gate's cost estimate.
  [[nodiscard]] Status verifyWith(const GrayView& image, float centre_u, float centre_v,
                                  int roi_half_px, const BlobConfig& blob, Blob& b,
                                  Detection& out, Stage& failed) noexcept;
  /// verifyWith's stages, ungated.
  [[nodiscard]] Status verifyStep(const GrayView& image, float centre_u, float centre_v,
                                  int roi_half_px, const BlobConfig& blob, Blob& b,
                                  Detection& out, Stage& failed) noexcept;
  /// verifyWith's stages after the corners' refinement (out.corners, out.g_l set).
  [[nodiscard]] Status verifyRefined(const GrayView& image, Detection& out, Stage& failed) noexcept;
  /// NCC of patch_ with the template smeared by `smear_px` image pixels along its rows (or
  /// columns) over a side `extent_px` long; -1 when either is too small to smear.
  float smearedTemplateNcc(float smear_px, float extent_px, bool along_rows) noexcept;
  /// `d`'s corners were fitted under the blur, and that replaces the smear checks.
  bool skipSmearChecks(const Detection& d) const noexcept {
    return d.blur_refined && config_.blur_refine.replaces_smear_checks;
  }
  /// The local-light retry's threshold for blob `b` (<= 0: no retry); `white` = W.
  float localLightThreshold(const GrayView& image, const Blob& b, float& white) const noexcept;
  SignSpec spec_;
  DetectorCamera camera_;
  CameraModel camera_model_;  ///< camera_.model(), for the ring check
  VerifierConfig config_;
  bool configured_ = false;
  VerifyStepGate* gate_ = nullptr;
  PerfCounter* perf_blob_ = nullptr;
  PerfCounter* perf_corners_ = nullptr;
  PerfCounter* perf_resample_ = nullptr;
  PerfCounter* perf_ncc_ = nullptr;
  PerfCounter* perf_ring_ = nullptr;
  PerfCounter* perf_pose_ = nullptr;
  PerfCounter* perf_blur_refine_ = nullptr;
  Patch template_{};
  Patch smeared_template_{};
  /// The smear bridge's verifyWith: cut profiles take the quad's paper (CornerRefiner), the
  /// NCC also tries smeared_template_, no memo.
  bool smear_pass_ = false;
  /// The vertical smear pass's verifyWith: labelled by gray, cut profiles take the quad's
  /// paper, the NCC also against the template smeared along its columns, no memo.
  bool vertical_pass_ = false;
  BlurRefineTemplate blur_template_{};
  BlurRefineWorkspace blur_work_{};
  /// The current verifyStep's blob seed passes blur_refine's smear test.
  bool seed_smeared_u_ = false;
  Patch patch_{};
  Blob last_blob_;
  Blob retry_blob_;
  Detection retry_detection_;
  BlobExtractor blob_;
  CornerRefiner refiner_;
  /// Results of the stages after findCorners in this image (beginImage()), keyed by what
  /// determines them: findCorners' corners and g_L.
  struct MemoEntry {
    Quad corners = zeroQuad();
    float g_l = 0.0f;
    Status status;
    Stage failed = Stage::kBlob;
    Detection detection;
  };
  static constexpr int kMemoEntries = 8;  ///< the latest, replaced round robin
  RecentCache<MemoEntry, kMemoEntries> memo_;
  bool memo_on_ = false;
  /// Blur fits in this image, keyed by their start quad (the stage memo's key holds g_L too).
  struct FitMemoEntry {
    Quad start = zeroQuad();
    BlurRefineResult fit;
  };
  RecentCache<FitMemoEntry, kMemoEntries> fit_memo_;
};

}  // namespace signloc
