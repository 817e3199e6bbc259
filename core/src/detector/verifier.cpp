#include "signloc/detector/verifier.hpp"

#include <cmath>

namespace signloc {

Status SignVerifier::configure(const SignSpec& spec, const DetectorCamera& camera,
                               const VerifierConfig& config, PerfRegistry* perf) noexcept {
  SIGNLOC_RETURN_IF_ERROR(spec.validate());
  SIGNLOC_RETURN_IF_ERROR(camera.validate());
  if (!(config.blob.alpha > 0.0f) || !std::isfinite(config.blob.alpha))
    return Status(StatusCode::kInvalidArgument, "blob alpha must be positive");
  if (!(config.ncc_threshold <= 1.0f) || !(config.ncc_threshold >= -1.0f))
    return Status(StatusCode::kInvalidArgument, "NCC threshold must be in [-1, 1]");
  SIGNLOC_RETURN_IF_ERROR(config.ring.validate());
  spec_ = spec;
  camera_ = camera;
  camera_model_ = camera.model();
  config_ = config;
  renderTemplate(spec_, template_);
  if (perf != nullptr) {
    perf_blob_ = perf->add("detector.blob", PerfKind::kElapsed);
    perf_corners_ = perf->add("detector.corners", PerfKind::kElapsed);
    perf_resample_ = perf->add("detector.resample", PerfKind::kElapsed);
    perf_ncc_ = perf->add("detector.ncc", PerfKind::kElapsed);
    perf_ring_ = perf->add("detector.ring", PerfKind::kElapsed);
    perf_pose_ = perf->add("detector.pose", PerfKind::kElapsed);
  }
  configured_ = true;
  return Status::ok();
}

Status SignVerifier::verify(const GrayView& image, float centre_u, float centre_v, int roi_half_px,
                            Detection& out) noexcept {
  if (!configured_) return Status(StatusCode::kInvalidArgument, "verifier not configured");
  out = Detection{};
  out.centre = Eigen::Vector2f(centre_u, centre_v);
  Blob& b = last_blob_;
  {
    PerfScope scope(perf_blob_);
    SIGNLOC_RETURN_IF_ERROR(blob_.extract(image, centre_u, centre_v, roi_half_px, config_.blob, b));
  }
  out.g_l = b.g_l;
  out.threshold = b.threshold;
  out.blob_pixels = b.pixel_count;
  {
    PerfScope scope(perf_corners_);
    SIGNLOC_RETURN_IF_ERROR(findCorners(blob_, out.centre, config_.corners, out.corners));
    if (config_.refine_corners) {
      for (int pass = 0; pass < config_.refine_passes; ++pass) refineCorners(image, out.corners);
    }
  }
  const float e_height =
      0.5f * ((out.corners[0] - out.corners[2]).norm() + (out.corners[1] - out.corners[3]).norm());
  if (e_height < config_.min_e_height_px)
    return Status(StatusCode::kNotFound, "E too small to verify");
  {
    PerfScope scope(perf_resample_);
    resampleQuad(image, out.corners, patch_);
  }
  {
    PerfScope scope(perf_ncc_);
    out.ncc = normalizedCrossCorrelation(patch_, template_);
  }
  if (!(out.ncc >= config_.ncc_threshold))
    return Status(StatusCode::kNotFound, "patch does not match the template (NCC)");
  if (config_.ring.enabled) {
    PerfScope scope(perf_ring_);
    RingCheckResult ring;
    const Status s =
        checkRing(image, camera_model_, spec_, out.corners, patch_, template_, config_.ring, ring);
    out.ring_failed_arc = ring.failed_arc;
    if (!s) return s.code() == StatusCode::kInvalidArgument
                       ? Status(StatusCode::kNotFound, "corners give no ring geometry")
                       : s;
  }
  if (config_.solve_pose && poseSolverAvailable()) {
    PerfScope scope(perf_pose_);
    const Status s = solveSignPose(spec_, camera_, out.corners, out.pose,
                                   config_.refine_pose_on_rim ? &image : nullptr);
    if (!s) return s;
  }
  return Status::ok();
}

}  // namespace signloc
