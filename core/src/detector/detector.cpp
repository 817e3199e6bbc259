#include "signloc/detector/detector.hpp"

#include <cmath>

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
  SIGNLOC_RETURN_IF_ERROR(verifier_.configure(spec, camera, config.verifier, perf));
  config_ = config;
  perceptron_ = perceptron;
  // SiftDetector has no setter for its parameters: rebuild it in place (no allocation).
  sift_.~SiftDetector();
  new (&sift_) SiftDetector(config.sift, perf);
  if (perf != nullptr) {
    perf_total_ = perf->add("detector.total", PerfKind::kElapsed);
    perf_sift_ = perf->add("detector.sift", PerfKind::kElapsed);
    perf_classify_ = perf->add("detector.classify", PerfKind::kElapsed);
  }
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
  {
    PerfScope scope(perf_sift_);
    SIGNLOC_RETURN_IF_ERROR(sift_.detect(image, keypoints_));
  }
  return detectFromKeypoints(image, keypoints_.span(), out);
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
}  // namespace

Status Detector::detectFromKeypoints(const GrayView& image, Span<const Keypoint> keypoints,
                                     IVector<Detection>& out) noexcept {
  out.clear();
  if (!configured_) return Status(StatusCode::kInvalidArgument, "detector not configured");
  SIGNLOC_RETURN_IF_ERROR(checkImage(image));
  stats_ = DetectorStats{};
  stats_.keypoints = static_cast<std::uint32_t>(keypoints.size());
  candidates_.clear();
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
  for (const Candidate& c : candidates_) {
    const Keypoint& kp = keypoints[c.index];
    const Eigen::Vector2f p(kp.u, kp.v);
    bool duplicate = false;
    for (const Detection& d : out)
      if (insideQuad(d.corners, p)) duplicate = true;
    if (duplicate) {
      ++stats_.duplicates;
      continue;
    }
    ++stats_.verified;
    Detection d;
    const int roi = roiHalfFor(kp.scale);
    Status s = verifier_.verify(image, kp.u, kp.v, roi, d);
    if (!s && roi < config_.roi_max_half_px && s.code() == StatusCode::kNotFound &&
        verifier_.lastBlobTouchedRoiEdge())
      s = verifier_.verify(image, kp.u, kp.v, config_.roi_max_half_px, d);
    if (!s) {
      ++stats_.rejected;
      continue;
    }
    d.score = c.score;
    if (!out.push_back(d)) ++stats_.detections_dropped;
  }
  return Status::ok();
}

}  // namespace signloc
