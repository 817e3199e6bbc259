#include "signloc/detector/detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace signloc {

Status Detector::configure(const SignSpec& spec, const DetectorCamera& camera,
                           const DetectorConfig& config, const Perceptron& perceptron,
                           PerfRegistry* perf) noexcept {
  SIGNLOC_RETURN_IF_ERROR(SiftDetector::checkParams(config.sift));
  for (float w : perceptron.weights)
    if (!std::isfinite(w))
      return Status(StatusCode::kInvalidArgument, "perceptron weight is not finite");
  if (!std::isfinite(perceptron.bias))
    return Status(StatusCode::kInvalidArgument, "perceptron bias is not finite");
  if (!(config.roi_scale_factor > 0.0f) || config.roi_min_half_px < 2 ||
      config.roi_max_half_px < config.roi_min_half_px)
    return Status(StatusCode::kInvalidArgument, "bad detector ROI settings");
  if (!(config.seed_search_scales >= 0.0f) || !std::isfinite(config.seed_search_scales) ||
      !(config.seed_search_max_px >= 1.0f) || !std::isfinite(config.seed_search_max_px))
    return Status(StatusCode::kInvalidArgument, "bad detector seed search settings");
  if (!(config.frame_budget_ms >= 0.0f) || !std::isfinite(config.frame_budget_ms))
    return Status(StatusCode::kInvalidArgument,
                  "detector frame_budget_ms must be finite and >= 0 (0 = unbounded)");
  if (config.budget_max_described < 1)
    return Status(StatusCode::kInvalidArgument, "detector budget_max_described must be >= 1");
  if (config.budget_max_filtered < 1)
    return Status(StatusCode::kInvalidArgument, "detector budget_max_filtered must be >= 1");
  if (config.budget_max_verified < 1 ||
      config.budget_max_verified > static_cast<int>(limits::kMaxCandidatesPerFrame))
    return Status(StatusCode::kInvalidArgument,
                  "detector budget_max_verified must be in [1, kMaxCandidatesPerFrame]");
  if (!(config.budget_sift_share > 0.0f) || !(config.budget_sift_share <= 1.0f))
    return Status(StatusCode::kInvalidArgument, "detector budget_sift_share must be in (0, 1]");
  if (!(config.budget_reserve_ms >= 0.0f) || !std::isfinite(config.budget_reserve_ms) ||
      (config.frame_budget_ms > 0.0f && !(config.budget_reserve_ms < config.frame_budget_ms)))
    return Status(StatusCode::kInvalidArgument,
                  "detector budget_reserve_ms must be finite, >= 0 and below frame_budget_ms");
  SIGNLOC_RETURN_IF_ERROR(verifier_.configure(spec, camera, config.verifier, perf));
  config_ = config;
  perceptron_ = perceptron;
  // SiftDetector has no setter for its parameters: rebuild it in place (no allocation).
  sift_.~SiftDetector();
  new (&sift_) SiftDetector(config.sift, perf);
  if (config.prefilter_keypoints) sift_.setKeypointFilter(&Detector::keepKeypoint, this);
  clock_ = perf != nullptr ? perf->clock() : nullptr;
  if (perf != nullptr) {
    perf_total_ = perf->add("detector.total", PerfKind::kElapsed);
    perf_sift_ = perf->add("detector.sift", PerfKind::kElapsed);
    perf_classify_ = perf->add("detector.classify", PerfKind::kElapsed);
    if (config.frame_budget_ms > 0.0f) {
      perf_skipped_keypoints_ = perf->add("detector.budget_skipped_keypoints", PerfKind::kCount);
      perf_skipped_octaves_ = perf->add("detector.budget_skipped_octaves", PerfKind::kCount);
      perf_skipped_candidates_ = perf->add("detector.budget_skipped_candidates", PerfKind::kCount);
    }
  }
  gate_ = VerifyStepGate{};
  gate_.clock = clock_;
  verifier_.setStepGate(&gate_);
  configured_ = true;
  return Status::ok();
}

int Detector::roiHalfFor(float scale) const noexcept {
  float r = config_.roi_scale_factor * scale;
  if (!(r >= static_cast<float>(config_.roi_min_half_px)))
    r = static_cast<float>(config_.roi_min_half_px);
  if (r > static_cast<float>(config_.roi_max_half_px))
    r = static_cast<float>(config_.roi_max_half_px);
  return static_cast<int>(r);
}

Status Detector::detect(const GrayView& image, IVector<Detection>& out) noexcept {
  out.clear();
  if (!configured_) return Status(StatusCode::kInvalidArgument, "detector not configured");
  PerfScope total(perf_total_);
  SIGNLOC_RETURN_IF_ERROR(checkImage(image));
  const bool budgeted = config_.frame_budget_ms > 0.0f;
  SiftBudget budget;
  struct GateScope {  // the deadline holds for this detect() only, whatever its exit
    VerifyStepGate& g;
    ~GateScope() { g.deadline_ns = 0; }
  } gate_scope{gate_};
  gate_.deadline_ns = 0;
  if (budgeted) {
    budget.max_described = config_.budget_max_described;
    budget.max_filtered = config_.budget_max_filtered;
    if (clock_ != nullptr) {  // (gate_.deadline_ns > 0 implies a clock)
      const std::int64_t t0 = clock_();
      const double budget_ns = static_cast<double>(config_.frame_budget_ms) * 1e6;
      budget.deadline_ns =
          t0 + static_cast<std::int64_t>(budget_ns * static_cast<double>(config_.budget_sift_share));
      gate_.deadline_ns = t0 + static_cast<std::int64_t>(
                                   budget_ns - 1e6 * static_cast<double>(config_.budget_reserve_ms));
      gate_.closed = false;
      // A maximum decaying by 1/8 per frame: one preempted step fades out.
      gate_.cost_ns -= gate_.cost_ns / 8;
    }
  }
  SIGNLOC_RETURN_IF_ERROR(sift_.setBudget(budget));
  {
    PerfScope scope(perf_sift_);
    frame_ = image;
    const Status s = sift_.detect(image, keypoints_);
    frame_ = GrayView();
    SIGNLOC_RETURN_IF_ERROR(s);
  }
  const Status s = detectFromKeypoints(image, keypoints_.span(), out);
  stats_.prefiltered = sift_.stats().rejected_filter;
  stats_.described = sift_.stats().described;
  stats_.budget_skipped_keypoints = sift_.stats().budget_skipped_keypoints;
  stats_.budget_skipped_octaves = sift_.stats().budget_skipped_octaves;
  const auto count = [](PerfCounter* c, std::uint32_t n) {
    if (c != nullptr) c->increment(n);
  };
  count(perf_skipped_keypoints_, stats_.budget_skipped_keypoints);
  count(perf_skipped_octaves_, stats_.budget_skipped_octaves);
  count(perf_skipped_candidates_, stats_.budget_skipped_candidates);
  return s;
}

Status Detector::attempt(const GrayView& image, float u, float v, int roi, Detection* d,
                         const Blob*& blob) noexcept {
  if (d == nullptr) {
    // The blob stage's verdict after the ROI retry is the largest ROI's: a blob inside the
    // smaller ROI is the same blob there, and one touching it is tried there anyway.
    blob = &probe_blob_;
    return verifier_.probeBlob(image, u, v, config_.roi_max_half_px, roi,
                               config_.prefilter_max_pixels, probe_blob_);
  }
  const auto once = [&](int r) {
    const Status s = verifier_.verify(image, u, v, r, roi, *d);
    blob = &verifier_.lastBlob();
    return s;
  };
  Status s = once(roi);
  // A blob touching the ROI's edge may be a sign larger than the keypoint's scale suggests.
  if (!s && roi < config_.roi_max_half_px && s.code() == StatusCode::kNotFound &&
      blob->touches_roi_edge)
    s = once(config_.roi_max_half_px);
  return s;
}

Status Detector::verifyKeypoint(const GrayView& image, const Keypoint& kp, Detection* d,
                                bool& retried) noexcept {
  retried = false;
  const int roi = roiHalfFor(kp.scale);
  const Blob* blob = nullptr;
  Status s = attempt(image, kp.u, kp.v, roi, d, blob);
  // A perceptron candidate that is not on the E itself (measured: for E heights 10-16 px the
  // accepted keypoint is often the bright gap right of the E, ~0.5 E heights = 2 keypoint
  // scales from its centre) fails at the blob's seed. Retry once from the darkest pixel
  // within seed_search_scales keypoint scales; the corner, shape and NCC checks are unchanged.
  if (!s && s.code() == StatusCode::kNotFound && config_.seed_search_scales > 0.0f &&
      !gate_.closed && blobFailedAtSeed(*blob)) {
    float su = kp.u, sv = kp.v;
    if (darkestNear(image, kp.u, kp.v, config_.seed_search_scales * kp.scale, su, sv)) {
      retried = true;
      s = attempt(image, su, sv, roi, d, blob);
    }
  }
  return s;
}

bool Detector::blobFailedAtSeed(const Blob& b) const noexcept {
  if (b.touches_roi_edge) return false;  // a real blob, too large for its ROI
  return !(b.g_l < b.threshold) || b.pixel_count < config_.verifier.blob.min_pixels;
}

bool Detector::keepKeypoint(void* self, const Keypoint& kp) noexcept {
  Detector& det = *static_cast<Detector*>(self);
  bool retried = false;
  return det.verifyKeypoint(det.frame_, kp, nullptr, retried).isOk();
}

bool Detector::darkestNear(const GrayView& image, float u, float v, float radius, float& out_u,
                           float& out_v) const noexcept {
  if (!(radius >= 1.0f)) return false;
  if (radius > config_.seed_search_max_px) radius = config_.seed_search_max_px;
  const int cu = static_cast<int>(std::lround(u)), cv = static_cast<int>(std::lround(v));
  const int r = static_cast<int>(radius);
  const float r2 = radius * radius;
  int best = 256, bu = cu, bv = cv;
  for (int dv = -r; dv <= r; ++dv) {
    const int y = cv + dv;
    if (y < 0 || y >= image.height) continue;
    // The row's part of the disc: |du| <= m (du^2 + dv^2 <= r^2 is monotone in |du|).
    int m = r;
    while (m >= 0 && static_cast<float>(m * m + dv * dv) > r2) --m;
    const int x0 = cu - m < 0 ? 0 : cu - m;
    const int x1 = cu + m > image.width - 1 ? image.width - 1 : cu + m;
    const std::uint8_t* row = image.row(y);
    for (int x = x0; x <= x1; ++x) {
      if (row[x] < best) {  // first darkest in raster order
        best = row[x];
        bu = x;
        bv = y;
      }
    }
  }
  // Only a different place is worth a second verification.
  if (std::abs(bu - cu) <= 1 && std::abs(bv - cv) <= 1) return false;
  out_u = static_cast<float>(bu);
  out_v = static_cast<float>(bv);
  return true;
}

namespace {
bool insideQuad(const Quad& q, const Eigen::Vector2f& p) noexcept {
  // Clockwise p0, p1, p3, p2 in the image (v down): inside when on the right of every edge.
  const Eigen::Vector2f c[4] = {q[0], q[1], q[3], q[2]};
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2f e = c[(i + 1) % 4] - c[i];
    const Eigen::Vector2f d = p - c[i];
    if (e.x() * d.y() - e.y() * d.x() < 0.0f) return false;
  }
  return true;
}
bool insideAny(const IVector<Detection>& found, const Eigen::Vector2f& p) noexcept {
  for (const Detection& d : found)
    if (insideQuad(d.corners, p)) return true;
  return false;
}
}  // namespace

Status Detector::detectFromKeypoints(const GrayView& image, Span<const Keypoint> keypoints,
                                     IVector<Detection>& out) noexcept {
  out.clear();
  if (!configured_) return Status(StatusCode::kInvalidArgument, "detector not configured");
  SIGNLOC_RETURN_IF_ERROR(checkImage(image));
  // The verifier may reuse its results within this image (SignVerifier::beginImage).
  struct ImageScope {
    SignVerifier& v;
    explicit ImageScope(SignVerifier& verifier) noexcept : v(verifier) { v.beginImage(); }
    ~ImageScope() { v.endImage(); }
  } image_scope(verifier_);
  stats_ = DetectorStats{};
  stats_.keypoints = static_cast<std::uint32_t>(keypoints.size());
  candidates_.clear();
  places_.clear();
  {
    PerfScope scope(perf_classify_);
    // Keep the best kMaxCandidatesPerFrame by score (replace the weakest when full).
    for (std::size_t i = 0; i < keypoints.size(); ++i) {
      const float s = perceptron_.score(keypoints[i].descriptor);
      if (!(s > config_.perceptron_threshold)) continue;
      ++stats_.candidates;
      const Candidate c{s, static_cast<std::uint32_t>(i)};
      if (!candidates_.full()) {
        candidates_.push_back(c);
        continue;
      }
      ++stats_.candidates_dropped;
      std::size_t weakest = 0;
      for (std::size_t k = 1; k < candidates_.size(); ++k)
        if (candidates_[k].score < candidates_[weakest].score) weakest = k;
      if (candidates_[weakest].score < s) candidates_[weakest] = c;
    }
    // Best first (insertion sort: at most kMaxCandidatesPerFrame entries).
    for (std::size_t i = 1; i < candidates_.size(); ++i)
      for (std::size_t j = i; j > 0 && candidates_[j].score > candidates_[j - 1].score; --j) {
        const Candidate t = candidates_[j];
        candidates_[j] = candidates_[j - 1];
        candidates_[j - 1] = t;
      }
  }
  const std::uint32_t max_verified = config_.frame_budget_ms > 0.0f
                                         ? static_cast<std::uint32_t>(config_.budget_max_verified)
                                         : static_cast<std::uint32_t>(candidates_.size());
  for (const Candidate& c : candidates_) {
    const Keypoint& kp = keypoints[c.index];
    if (insideAny(out, Eigen::Vector2f(kp.u, kp.v))) {
      ++stats_.duplicates;
      continue;
    }
    const Place* repeat = nullptr;
    for (const Place& p : places_)
      if (p.u == kp.u && p.v == kp.v && p.scale == kp.scale) repeat = &p;
    if (repeat != nullptr) {
      ++stats_.repeats;
      ++(repeat->rejected ? stats_.rejected : stats_.duplicates);
      continue;
    }
    // Late: no verification step is started that would, at the slowest step measured, end
    // after the deadline less the reserve (VerifyStepGate, also between the verifier's steps).
    if (stats_.verified >= max_verified ||
        (gate_.deadline_ns > 0 && (gate_.closed || !gate_.admits(clock_())))) {
      if (gate_.deadline_ns > 0) gate_.closed = true;
      ++stats_.budget_skipped_candidates;
      continue;
    }
    ++stats_.verified;
    Detection d;
    bool retried = false;
    const Status s = verifyKeypoint(image, kp, &d, retried);
    if (!s && gate_.closed) {  // a step was refused: incomplete, not rejected
      ++stats_.budget_cut_candidates;
      continue;
    }
    if (retried) {
      ++stats_.seed_retries;
      // The keypoint was outside the E, so the duplicate test above did not see this E.
      if (s &&
          insideAny(out, 0.25f * (d.corners[0] + d.corners[1] + d.corners[2] + d.corners[3]))) {
        ++stats_.duplicates;
        (void)places_.push_back(Place{kp.u, kp.v, kp.scale, false});  // <= one per candidate
        continue;
      }
    }
    if (!s) {
      ++stats_.rejected;
      (void)places_.push_back(Place{kp.u, kp.v, kp.scale, true});
      continue;
    }
    d.score = c.score;
    if (!out.push_back(d)) ++stats_.detections_dropped;
  }
  return Status::ok();
}

}  // namespace signloc
