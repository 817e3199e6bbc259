// The whole sign detector of the paper's §3.1 on one frame, heap-free, every stage timed:
//   SIFT keypoints (prefiltered inside SIFT by the blob stage below, before their descriptors:
//   DetectorConfig::prefilter_keypoints) -> perceptron "centre of the E?" on each descriptor ->
//   the best candidates (by score, at most limits::kMaxCandidatesPerFrame) -> SignVerifier
//   (blob at th = alpha g_L, corners, 64 x 64 bicubic resample, NCC, P3P with the p3 check).
//
//   auto det = std::make_unique<signloc::Detector>();      // init (~6 MB: SIFT pyramid, blob)
//   det->configure(spec, camera, config, perceptron, &perf);
//   signloc::FixedVector<signloc::Detection, signloc::limits::kMaxDetectionsPerFrame> found;
//   det->detect(gray, found);                              // per frame: no heap allocation
//
// Perf counters: detector.total, detector.sift, detector.classify, plus the verifier's.
// DetectorConfig::frame_budget_ms bounds the work per frame (docs/realtime.md); with a budget,
// kCount counters detector.budget_skipped_{keypoints,octaves,candidates} sum what it skipped.
#pragma once

#include <cstdint>

#include "signloc/detector/perceptron.hpp"
#include "signloc/detector/verifier.hpp"
#include "signloc/features/sift.hpp"
#include "signloc/fixed_vector.hpp"
#include "signloc/limits.hpp"

namespace signloc {

/// The SIFT operating point the shipped perceptron weights were trained on: Lowe's / OpenCV's
/// settings without upsampling but with two finer first-octave layers (ladder from 1.0 px),
/// every-second-pixel decimation, 3 descriptor samples per cell. The two extra layers give
/// Es of 10-16 px (middle arm ~h/14 = 0.7-1.1 px) a keypoint on the E; at 0 the finest DoG
/// layer is 2 px and most of them have none (docs/sift.md). The perceptron classifies
/// descriptors, so the detector must compute them as in training (`signloc train` uses
/// DetectorConfig{}.sift too). SiftParams{} differs (one extra layer, a lower contrast
/// threshold, centred decimation, a cheaper descriptor and orientation window; docs/sift.md);
/// any change here needs retrained weights (docs/detector.md).
inline SiftParams trainedDetectorSiftParams() noexcept {
  SiftParams p;
  p.first_octave_extra_layers = 2;
  p.contrast_threshold = 0.04f;
  p.centred_decimation = false;
  p.orientation_radius_sigmas = 3.0f;
  p.orientation_half_resolution_sigma = 100.0f;
  p.descriptor_samples_per_cell = 3;
  return p;
}

struct DetectorConfig {
  VerifierConfig verifier;
  SiftParams sift = trainedDetectorSiftParams();
  /// Perceptron score above which a keypoint is a candidate (0 = the trained decision). -1
  /// verifies more candidates (recall E >= 10 px 78.05 -> 81.10 % on 1000 frames with the shipped
  /// weights, still 0 false detections in 1000 sign-free photos; the verifier rejects the rest;
  /// docs/detector.md). Re-measure after retraining: the score scale is the weights'.
  float perceptron_threshold = -1.0f;
  /// Blob ROI half-size = roi_scale_factor * keypoint scale, clamped to [min, max] px; a blob
  /// touching that ROI's edge is retried once with the maximum.
  float roi_scale_factor = 12.0f;
  int roi_min_half_px = 16;
  int roi_max_half_px = (limits::kMaxBlobRoiSide - 1) / 2;
  /// A candidate whose blob fails at the seed (centre not dark, blob too small) is verified
  /// once more from the darkest pixel within this many keypoint scales (at most
  /// seed_search_max_px): small Es are often found by a keypoint on the bright gap beside the
  /// E rather than on it (docs/detector.md). 0 disables the retry.
  float seed_search_scales = 3.0f;
  float seed_search_max_px = 12.0f;
  /// Drop a keypoint inside SIFT, before its orientations and descriptors are computed, when
  /// its blob stage cannot pass (from the keypoint or from the seed search's darker pixel; the
  /// same rules as the verification below). Exact: every keypoint it drops would have been
  /// rejected by the verifier whatever its perceptron score, so detections are unchanged.
  bool prefilter_keypoints = true;
  /// The prefilter's blob walk gives up (keeps the keypoint) after this many blob pixels
  /// without reaching the ROI's edge; <= 0: no limit.
  int prefilter_max_pixels = 32;
  /// Frame budget, milliseconds per detect(); 0 = unbounded (every keypoint described, every
  /// candidate verified, every octave searched). With a budget the work per stage is bounded:
  /// at most budget_max_filtered keypoints prefiltered and budget_max_described described
  /// (SiftBudget: by |response| within a layer, a reserve per layer for the coarser scales;
  /// the prefilter then runs after each layer's search), at most budget_max_verified candidates
  /// verified (best perceptron score first), each verification step (VerifyStepGate) started
  /// only when it ends budget_reserve_ms before the budget at the slowest step measured (a
  /// maximum decaying by 1/8 per frame), and SIFT skips
  /// its remaining (coarsest) octaves once budget_sift_share of the budget has passed. The
  /// deadlines need the PerfRegistry's clock (configure()); without one only the counts bound.
  /// What was skipped is in DetectorStats (budget_*). docs/realtime.md.
  float frame_budget_ms = 0.0f;
  /// K: refined keypoints described per frame under a budget. Normal 640 x 480 frames describe
  /// far fewer after the prefilter (docs/realtime.md), so the bound binds on clutter only.
  int budget_max_described = 512;
  /// F: refined keypoints passed to the prefilter per frame under a budget (the blob probe, ~1 us
  /// each on cluttered texture), most promising first, the same per-layer shares as K; each
  /// layer's stop once its K share has passed. Binds on clutter only (docs/realtime.md).
  int budget_max_filtered = 1024;
  /// C: candidates verified per frame under a budget, [1, limits::kMaxCandidatesPerFrame].
  int budget_max_verified = 24;
  /// Fraction of the budget after which SIFT starts no further octave, (0, 1].
  float budget_sift_share = 0.6f;
  /// Time kept free at the end of the budget, ms, [0, frame_budget_ms): no verification step
  /// starts that would end later at the estimated step cost. It pays for what follows the last
  /// step (detect()'s tail) and for a step slower than any measured so far (docs/realtime.md).
  float budget_reserve_ms = 0.1f;
};

/// What happened to the candidates of the last frame (evaluation / debugging).
struct DetectorStats {
  std::uint32_t keypoints = 0;
  std::uint32_t candidates = 0;          ///< keypoints the perceptron accepted
  std::uint32_t candidates_dropped = 0;  ///< accepted but beyond kMaxCandidatesPerFrame
  std::uint32_t verified = 0;            ///< candidates passed to the verifier
  std::uint32_t rejected = 0;            ///< verifier said "not a sign"
  std::uint32_t duplicates = 0;          ///< inside an already detected sign
  std::uint32_t detections_dropped = 0;  ///< beyond the output's capacity
  std::uint32_t seed_retries = 0;        ///< candidates verified again from a darker seed
  /// Not verified: a keypoint at the position and scale of one rejected (or found a duplicate
  /// after its seed search) earlier in the frame, e.g. another orientation: verifyKeypoint()
  /// reads only those, so the same result. Counted in `rejected` (`duplicates`), not `verified`.
  std::uint32_t repeats = 0;
  std::uint32_t prefiltered = 0;         ///< keypoints dropped inside SIFT (prefilter_keypoints)
  // Frame budget (DetectorConfig::frame_budget_ms): what it skipped.
  std::uint32_t described = 0;                  ///< SIFT keypoints described (<= K)
  std::uint32_t budget_skipped_keypoints = 0;   ///< refined but not described (K)
  std::uint32_t budget_skipped_octaves = 0;     ///< SIFT octaves not searched (late)
  std::uint32_t budget_skipped_candidates = 0;  ///< candidates not verified (C, or late)
  std::uint32_t budget_cut_candidates = 0;  ///< verified in part: a later step was not started
};

class Detector {
 public:
  Detector() noexcept = default;
  Detector(const Detector&) = delete;
  Detector& operator=(const Detector&) = delete;

  /// `perf` may be null. Fails on an invalid spec, camera, thresholds or SIFT parameters.
  [[nodiscard]] Status configure(const SignSpec& spec, const DetectorCamera& camera,
                                 const DetectorConfig& config, const Perceptron& perceptron,
                                 PerfRegistry* perf) noexcept;

  /// Whole frame. `out` is cleared first; detections sorted by perceptron score.
  [[nodiscard]] Status detect(const GrayView& image, IVector<Detection>& out) noexcept;
  /// Same from keypoints computed elsewhere (descriptors needed).
  [[nodiscard]] Status detectFromKeypoints(const GrayView& image, Span<const Keypoint> keypoints,
                                           IVector<Detection>& out) noexcept;

  const DetectorStats& stats() const noexcept { return stats_; }
  const KeypointVector& keypoints() const noexcept { return keypoints_; }
  SignVerifier& verifier() noexcept { return verifier_; }
  const DetectorConfig& config() const noexcept { return config_; }
  const Perceptron& perceptron() const noexcept { return perceptron_; }
  /// ROI half-size used for a keypoint of this scale.
  int roiHalfFor(float keypoint_scale) const noexcept;

 private:
  /// One verification attempt from (u, v) with the ROI half-size `roi`, retried once with the
  /// largest ROI when the blob touched its ROI's edge. d == nullptr: the blob stage only
  /// (SignVerifier::probeBlob). `blob` is set to the attempt's last blob.
  [[nodiscard]] Status attempt(const GrayView& image, float u, float v, int roi, Detection* d,
                               const Blob*& blob) noexcept;
  /// The keypoint's attempt, then, when its blob failed at the seed, the seed search's attempt
  /// from the darkest pixel near it (d as in attempt()).
  [[nodiscard]] Status verifyKeypoint(const GrayView& image, const Keypoint& kp, Detection* d,
                                      bool& retried) noexcept;
  bool blobFailedAtSeed(const Blob& b) const noexcept;
  /// SiftKeypointFilter of prefilter_keypoints: the blob stage of verifyKeypoint() on `frame_`.
  static bool keepKeypoint(void* self, const Keypoint& kp) noexcept;
  bool darkestNear(const GrayView& image, float u, float v, float radius, float& out_u,
                   float& out_v) const noexcept;
  DetectorConfig config_;
  Perceptron perceptron_;
  DetectorStats stats_;
  GrayView frame_;  ///< the frame SIFT is working on (for keepKeypoint)
  Blob probe_blob_;
  bool configured_ = false;
  MonotonicClockFn clock_ = nullptr;  ///< the PerfRegistry's (frame budget deadlines)
  VerifyStepGate gate_;  ///< the verifier's steps under a budget (deadline 0 otherwise)
  PerfCounter* perf_total_ = nullptr;
  PerfCounter* perf_sift_ = nullptr;
  PerfCounter* perf_classify_ = nullptr;
  PerfCounter* perf_skipped_keypoints_ = nullptr;  ///< kCount, with a frame budget only
  PerfCounter* perf_skipped_octaves_ = nullptr;
  PerfCounter* perf_skipped_candidates_ = nullptr;
  struct Candidate {
    float score;
    std::uint32_t index;
  };
  FixedVector<Candidate, limits::kMaxCandidatesPerFrame> candidates_;
  struct Place {  ///< what verifyKeypoint() reads of a keypoint, and its outcome
    float u, v, scale;
    bool rejected;  ///< else a duplicate found by the seed search
  };
  FixedVector<Place, limits::kMaxCandidatesPerFrame> places_;  ///< this frame's, not detections
  SignVerifier verifier_;
  KeypointVector keypoints_;
  SiftDetector sift_;
};

}  // namespace signloc
