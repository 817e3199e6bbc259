#include "signloc/detector/verifier.hpp"

#include <algorithm>
#include <cmath>

namespace signloc {

namespace {
// The seed's edge widths (seedEdgeWidthPx) along u and along v, each the narrower side's.
Eigen::Vector2f seedEdgeWidths(const GrayView& image, int su, int sv, float g_l, int r) noexcept {
  return Eigen::Vector2f(std::min(seedEdgeWidthPx(image, su, sv, 1, 0, g_l, r),
                                  seedEdgeWidthPx(image, su, sv, -1, 0, g_l, r)),
                         std::min(seedEdgeWidthPx(image, su, sv, 0, 1, g_l, r),
                                  seedEdgeWidthPx(image, su, sv, 0, -1, g_l, r)));
}
// The post cut's gap test: along the row of `side` (a point on the quad's side next to the
// post), from the pixel after it in direction `dir` (+1 right, -1 left) to the post's first
// column post_u, the brightest pixel is at least `gap_gray` above the post two columns in.
bool gapBeforePost(const GrayView& image, const Eigen::Vector2f& side, int dir, int post_u,
                   float gap_gray) noexcept {
  const int v = static_cast<int>(std::lround(side.y()));
  if (v < 0 || v >= image.height || post_u < 0 || post_u >= image.width) return false;
  float peak = -1.0f;
  for (int u = static_cast<int>(std::lround(side.x())) + dir; dir > 0 ? u <= post_u : u >= post_u;
       u += dir)
    if (u >= 0 && u < image.width) peak = std::max(peak, static_cast<float>(image.at(u, v)));
  const int inside = std::clamp(post_u + 2 * dir, 0, image.width - 1);
  return peak >= static_cast<float>(image.at(inside, v)) + gap_gray;
}
}  // namespace

Status SignVerifier::configure(const SignSpec& spec, const DetectorCamera& camera,
                               const VerifierConfig& config, PerfRegistry* perf) noexcept {
  SIGNLOC_RETURN_IF_ERROR(spec.validate());
  SIGNLOC_RETURN_IF_ERROR(camera.validate());
  if (!(config.blob.alpha > 0.0f) || !std::isfinite(config.blob.alpha))
    return Status(StatusCode::kInvalidArgument, "blob alpha must be positive");
  if (!(config.ncc_threshold <= 1.0f) || !(config.ncc_threshold >= -1.0f))
    return Status(StatusCode::kInvalidArgument, "NCC threshold must be in [-1, 1]");
  SIGNLOC_RETURN_IF_ERROR(config.ring.validate());
  if (!(config.local_light.level > 0.0f && config.local_light.level < 1.0f))
    return Status(StatusCode::kInvalidArgument, "local_light.level must be in (0, 1)");
  SIGNLOC_RETURN_IF_ERROR(config.smear.validate());
  SIGNLOC_RETURN_IF_ERROR(config.blur_refine.validate());
  if (!(config.post_window.min_dark_fraction > 0.0f && config.post_window.min_dark_fraction <= 1.0f))
    return Status(StatusCode::kInvalidArgument, "post_window.min_dark_fraction must be in (0, 1]");
  if (config.post_window.row_step < 1)
    return Status(StatusCode::kInvalidArgument, "post_window.row_step must be >= 1");
  if (!(config.post_gap_min_gray >= 0.0f) || !std::isfinite(config.post_gap_min_gray))
    return Status(StatusCode::kInvalidArgument, "post_gap_min_gray must be >= 0");
  if (!(config.post_window.min_window_fraction >= 0.0f &&
        config.post_window.min_window_fraction < 1.0f))
    return Status(StatusCode::kInvalidArgument,
                  "post_window.min_window_fraction must be in [0, 1)");
  if (!(config.local_light.min_delta_gray >= 0.0f) ||
      !std::isfinite(config.local_light.min_delta_gray))
    return Status(StatusCode::kInvalidArgument, "local_light.min_delta_gray must be >= 0");
  if (!(config.local_light.bridge_level == 0.0f ||
        (config.local_light.bridge_level > config.local_light.level &&
         config.local_light.bridge_level < 1.0f)))
    return Status(StatusCode::kInvalidArgument,
                  "local_light.bridge_level must be 0 (off) or in (local_light.level, 1)");
  if (!(config.local_light.smear_bridge_level == 0.0f ||
        (config.local_light.smear_bridge_level > config.local_light.level &&
         config.local_light.smear_bridge_level < 1.0f)))
    return Status(StatusCode::kInvalidArgument,
                  "local_light.smear_bridge_level must be 0 (off) or in (local_light.level, 1)");
  if (!(config.local_light.smear_bridge_min_px >= 0.0f) ||
      !std::isfinite(config.local_light.smear_bridge_min_px))
    return Status(StatusCode::kInvalidArgument, "local_light.smear_bridge_min_px must be >= 0");
  if (!(config.local_light.smear_bridge_run_strokes > 0.0f) ||
      !(config.local_light.smear_bridge_run_strokes <= 16.0f))
    return Status(StatusCode::kInvalidArgument,
                  "local_light.smear_bridge_run_strokes must be in (0, 16]");
  if (std::isnan(config.local_light.smear_template_sharp_px))
    return Status(StatusCode::kInvalidArgument,
                  "local_light.smear_template_sharp_px must be a number (< 0: off)");
  if (!(config.local_light.vertical_smear_min_px >= 0.0f) ||
      !std::isfinite(config.local_light.vertical_smear_min_px))
    return Status(StatusCode::kInvalidArgument,
                  "local_light.vertical_smear_min_px must be >= 0 (0: off)");
  if (!(config.corners.smear_open_side_margin >= 0.0f &&
        config.corners.smear_open_side_margin < 1.0f))
    return Status(StatusCode::kInvalidArgument, "corners.smear_open_side_margin must be in [0, 1)");
  if (!(config.local_light.vertical_smear_min_ratio >= 1.0f) ||
      !std::isfinite(config.local_light.vertical_smear_min_ratio))
    return Status(StatusCode::kInvalidArgument,
                  "local_light.vertical_smear_min_ratio must be >= 1");
  if (config.local_light.ray_px < 1)
    return Status(StatusCode::kInvalidArgument, "local_light.ray_px must be >= 1");
  spec_ = spec;
  camera_ = camera;
  camera_model_ = camera.model();
  config_ = config;
  renderTemplate(spec_, template_);
  renderBlurRefineTemplate(spec_, blur_template_);
  if (perf != nullptr) {
    perf_blob_ = perf->add("detector.blob", PerfKind::kElapsed);
    perf_corners_ = perf->add("detector.corners", PerfKind::kElapsed);
    perf_resample_ = perf->add("detector.resample", PerfKind::kElapsed);
    perf_ncc_ = perf->add("detector.ncc", PerfKind::kElapsed);
    perf_ring_ = perf->add("detector.ring", PerfKind::kElapsed);
    perf_pose_ = perf->add("detector.pose", PerfKind::kElapsed);
    perf_blur_refine_ = perf->add("detector.blur_refine", PerfKind::kElapsed);
  }
  configured_ = true;
  return Status::ok();
}

float SignVerifier::localLightThreshold(const GrayView& image, const Blob& b,
                                        float& white) const noexcept {
  white = 256.0f;
  if (!config_.local_light.enabled || !(b.g_l < b.threshold)) return 0.0f;  // seed not dark
  // A blob passing the blob stage (lost later) is retried at any other threshold; one that
  // leaked to the ROI's edge only at a lower one (a higher threshold's blob contains it); one
  // too small never (the prefilter's pixel budget could not rule a higher threshold out).
  const bool passed = !b.touches_roi_edge && b.pixel_count >= config_.blob.min_pixels;
  if (!passed && !(b.touches_roi_edge && config_.local_light.after_leak)) return 0.0f;
  white = localWhiteLevel(image, b.seed_u, b.seed_v, b.g_l, config_.local_light.ray_px);
  if (!(white <= 255.0f)) return 0.0f;
  const float th = b.g_l + config_.local_light.level * (white - b.g_l);
  if (b.touches_roi_edge ? !(th <= b.threshold - config_.local_light.min_delta_gray)
                         : !(std::fabs(th - b.threshold) >= config_.local_light.min_delta_gray))
    return 0.0f;
  return th;
}

bool SignVerifier::postCutBlob(const GrayView& image, const Blob& leaked, int roi_half_px,
                               BlobConfig& out) const noexcept {
  if (!config_.post_cut || !leaked.touches_roi_edge || !(leaked.g_l < leaked.threshold))
    return false;
  int u0 = 0, u1 = 0;
  if (!findPostWindow(image, leaked.seed_u, leaked.seed_v, roi_half_px, leaked.threshold,
                      config_.post_window, u0, u1))
    return false;
  out = config_.blob;
  out.fixed_threshold_gray = leaked.threshold;
  out.column_min_u = u0;
  out.column_max_u = u1;
  return true;
}

Status SignVerifier::probeBlob(const GrayView& image, float centre_u, float centre_v,
                               int roi_half_px, int leak_retry_roi_half_px, int max_pixels,
                               Blob& out) noexcept {
  const Status s =
      blob_.probe(image, centre_u, centre_v, roi_half_px, config_.blob, max_pixels, out);
  if (s || s.code() != StatusCode::kNotFound) return s;
  float white = 256.0f;
  const float th = localLightThreshold(image, out, white);
  BlobConfig c = config_.blob;
  // Only a leak is retried here (a closed blob passed above): in the keypoint's own ROI.
  if (th > 0.0f) {
    c.fixed_threshold_gray = th;
    if (blob_.probe(image, centre_u, centre_v, leak_retry_roi_half_px, c, max_pixels,
                    retry_blob_))
      return Status::ok();
  }
  // The post cut's verdict in full (no pixel budget): a windowed dark texture is large, and
  // the budget would let it pass.
  if (postCutBlob(image, out, leak_retry_roi_half_px, c) &&
      blob_.probe(image, centre_u, centre_v, leak_retry_roi_half_px, c, 0, retry_blob_))
    return Status::ok();
  return s;
}

Status SignVerifier::verify(const GrayView& image, float centre_u, float centre_v, int roi_half_px,
                            int leak_retry_roi_half_px, Detection& out) noexcept {
  if (!configured_) return Status(StatusCode::kInvalidArgument, "verifier not configured");
  const Status s =
      verifyPasses(image, centre_u, centre_v, roi_half_px, leak_retry_roi_half_px, out);
  if (s || s.code() != StatusCode::kNotFound || (gate_ != nullptr && gate_->closed)) return s;
  // The post cut, in the keypoint's ROI (a post spans it; the larger ROI's retry finds the same
  // window or none).
  BlobConfig c;
  if (!postCutBlob(image, last_blob_, leak_retry_roi_half_px, c)) return s;
  Stage failed = Stage::kLater;
  const Status sc = verifyWith(image, centre_u, centre_v, leak_retry_roi_half_px, c, retry_blob_,
                               retry_detection_, failed);
  if (!sc) return s;
  // An E the window cut (the post over part of it) ends at the post; beside it, in a gap.
  const int roi_u1 = retry_blob_.roi_u0 + retry_blob_.roi_w - 1;
  const Quad& q = retry_detection_.corners;
  const float gap = config_.post_gap_min_gray;
  const float arm = static_cast<float>(0.5 * spec_.stroke_m / spec_.e_height_m);  // arm centre
  if (c.column_max_u < roi_u1) {  // post on the right: the top and bottom arms' ends
    const int post_u = c.column_max_u + 1;
    if (!gapBeforePost(image, q[1] + arm * (q[3] - q[1]), 1, post_u, gap) ||
        !gapBeforePost(image, q[3] + arm * (q[1] - q[3]), 1, post_u, gap))
      return Status(StatusCode::kNotFound, "the E ends at the post beside it (occluded)");
  }
  if (c.column_min_u > retry_blob_.roi_u0) {  // post on the left: the stem
    for (const float f : {0.25f, 0.5f, 0.75f})
      if (!gapBeforePost(image, q[0] + f * (q[2] - q[0]), -1, c.column_min_u - 1, gap))
        return Status(StatusCode::kNotFound, "the E ends at the post beside it (occluded)");
  }
  out = retry_detection_;
  return sc;
}

Status SignVerifier::verifyPasses(const GrayView& image, float centre_u, float centre_v,
                                  int roi_half_px, int leak_retry_roi_half_px,
                                  Detection& out) noexcept {
  Stage failed = Stage::kLater;
  const Status s =
      verifyWith(image, centre_u, centre_v, roi_half_px, config_.blob, last_blob_, out, failed);
  if (s || s.code() != StatusCode::kNotFound || failed == Stage::kLater) return s;
  float white = 256.0f;
  const float th = localLightThreshold(image, last_blob_, white);
  if (!(th > 0.0f) && failed != Stage::kCorners) return s;
  BlobConfig c = config_.blob;
  Stage failed2 = failed;
  if (th > 0.0f) {
    c.fixed_threshold_gray = th;
    const int roi2 = last_blob_.touches_roi_edge ? leak_retry_roi_half_px : roi_half_px;
    const Status s2 =
        verifyWith(image, centre_u, centre_v, roi2, c, retry_blob_, retry_detection_, failed2);
    if (s2) {
      out = retry_detection_;
      return s2;
    }
  }
  const LocalLightConfig& ll = config_.local_light;
  // The vertical smear pass: the last blob was closed and failed at the corners.
  const bool retried = th > 0.0f;
  const Stage last_failed = retried ? failed2 : failed;
  if (ll.vertical_smear_min_px > 0.0f &&
      (last_failed == Stage::kCorners || last_failed == Stage::kNcc)) {
    const Blob& cb = retried ? retry_blob_ : last_blob_;
    const int su = cb.seed_u, sv = cb.seed_v, r = ll.ray_px;
    const Eigen::Vector2f w = seedEdgeWidths(image, su, sv, cb.g_l, r);
    const float along_u = w.x(), along_v = w.y();
    if (along_v >= ll.vertical_smear_min_px && along_v >= ll.vertical_smear_min_ratio * along_u) {
      BlobConfig cv = config_.blob;
      cv.fixed_threshold_gray = cb.threshold;
      const int roi_v =
          retried && last_blob_.touches_roi_edge ? leak_retry_roi_half_px : roi_half_px;
      Stage failed_v = Stage::kLater;
      vertical_pass_ = true;
      Status sv_status = verifyWith(image, centre_u, centre_v, roi_v, cv, retry_blob_,
                                    retry_detection_, failed_v);
      vertical_pass_ = false;
      if (sv_status && ll.vertical_smear_check_view && !skipSmearChecks(retry_detection_)) {
        SmearCheckConfig lim = config_.smear;
        lim.enabled = true;
        sv_status = checkSmear(retry_detection_.smear, lim, retry_detection_.pose.solutions.data(),
                               retry_detection_.pose.count);
      }
      if (sv_status) {
        out = retry_detection_;
        return sv_status;
      }
    }
  }
  // The bridges: every blob so far was closed and failed at the corners.
  if (failed != Stage::kCorners || failed2 != Stage::kCorners || !(white <= 255.0f)) return s;
  const float low = std::max(last_blob_.threshold, th);
  SmearCheckConfig limits = config_.smear;
  limits.enabled = true;
  const float th3 = last_blob_.g_l + ll.bridge_level * (white - last_blob_.g_l);
  if (ll.bridge_level > 0.0f && th3 >= low + ll.min_delta_gray) {
    c.fixed_threshold_gray = th3;
    Stage failed3 = Stage::kLater;
    Status s3 = verifyWith(image, centre_u, centre_v, roi_half_px, c, retry_blob_,
                           retry_detection_, failed3);
    if (s3 && ll.bridge_check_smear && !skipSmearChecks(retry_detection_) &&
        isSmeared(retry_detection_.smear, limits))
      s3 = Status(StatusCode::kNotFound, "bridged E smeared beyond reliable corners");
    if (s3) {
      out = retry_detection_;
      return s3;
    }
  }
  if (!(ll.smear_bridge_level > 0.0f)) return s;
  const int su = last_blob_.seed_u, sv = last_blob_.seed_v;
  const float g_l = last_blob_.g_l;
  const int r = ll.ray_px;
  // The paper's white along the seed's row (the disc beside the open side: a smear along u
  // lowers W, the gaps' white, but not the disc's plateau).
  float paper = white;
  for (int x = std::max(0, su - r); x <= std::min(image.width - 1, su + r); ++x)
    paper = std::max(paper, static_cast<float>(image.at(x, sv)));
  const float th4 = g_l + ll.smear_bridge_level * (paper - g_l);
  if (!(th4 >= low + ll.min_delta_gray)) return s;
  const Eigen::Vector2f w = seedEdgeWidths(image, su, sv, g_l, r);
  const float along_u = w.x(), along_v = w.y();
  if (!(along_u >= ll.smear_bridge_min_px) || !(along_u >= 2.0f * along_v)) return s;
  int stroke_px = 1;  // the seed's vertical run below `low`
  const float low_gray = std::ceil(low);
  for (int y = sv - 1; y >= 0 && sv - y <= r && image.at(su, y) < low_gray; --y) ++stroke_px;
  for (int y = sv + 1; y < image.height && y - sv <= r && image.at(su, y) < low_gray; ++y)
    ++stroke_px;
  c.fixed_threshold_gray = low;
  c.across_threshold_gray = th4;
  c.across_run_max_px =
      static_cast<int>(std::ceil(ll.smear_bridge_run_strokes * static_cast<float>(stroke_px)));
  Stage failed4 = Stage::kLater;
  smear_pass_ = true;
  Status s4 =
      verifyWith(image, centre_u, centre_v, roi_half_px, c, retry_blob_, retry_detection_, failed4);
  smear_pass_ = false;
  if (s4 && ll.smear_bridge_check_view && !skipSmearChecks(retry_detection_))
    s4 = checkSmear(retry_detection_.smear, limits, retry_detection_.pose.solutions.data(),
                    retry_detection_.pose.count);
  if (!s4) return s;
  out = retry_detection_;
  return s4;
}

Status SignVerifier::verifyWith(const GrayView& image, float centre_u, float centre_v,
                                int roi_half_px, const BlobConfig& blob, Blob& b, Detection& out,
                                Stage& failed) noexcept {
  if (gate_ == nullptr || gate_->deadline_ns <= 0)
    return verifyStep(image, centre_u, centre_v, roi_half_px, blob, b, out, failed);
  const std::int64_t t0 = gate_->closed ? 0 : gate_->clock();
  if (!gate_->admits(t0)) {
    gate_->closed = true;
    b = Blob{};
    out = Detection{};
    out.centre = Eigen::Vector2f(centre_u, centre_v);
    failed = Stage::kLater;
    return Status(StatusCode::kNotFound, "frame budget: verification step not started");
  }
  const Status s = verifyStep(image, centre_u, centre_v, roi_half_px, blob, b, out, failed);
  gate_->cost_ns = std::max(gate_->cost_ns, gate_->clock() - t0);
  return s;
}

Status SignVerifier::verifyStep(const GrayView& image, float centre_u, float centre_v,
                                int roi_half_px, const BlobConfig& blob, Blob& b, Detection& out,
                                Stage& failed) noexcept {
  out = Detection{};
  out.centre = Eigen::Vector2f(centre_u, centre_v);
  failed = Stage::kBlob;
  {
    PerfScope scope(perf_blob_);
    SIGNLOC_RETURN_IF_ERROR(blob_.extract(image, centre_u, centre_v, roi_half_px, blob, b));
  }
  failed = Stage::kCorners;
  out.g_l = b.g_l;
  out.threshold = b.threshold;
  out.blob_pixels = b.pixel_count;
  Quad found;  // findCorners' pixel corners: with g_L they determine every later stage
  const MemoEntry* hit = nullptr;
  {
    PerfScope scope(perf_corners_);
    SIGNLOC_RETURN_IF_ERROR(findCorners(blob_, out.centre, config_.corners,
                                        vertical_pass_ ? &image : nullptr, out.corners));
    found = out.corners;
    // The memo holds the other passes' verdicts.
    if (memo_on_ && !smear_pass_ && !vertical_pass_)
      hit = memo_.find(
          [&](const MemoEntry& m) { return m.corners == found && m.g_l == out.g_l; });
    if (hit == nullptr && config_.refine_corners) {
      for (int pass = 0; pass < config_.refine_passes; ++pass)
        refiner_.refine(image, out.corners, smear_pass_ || vertical_pass_);
    }
  }
  if (hit != nullptr) {
    const Eigen::Vector2f centre = out.centre;
    out = hit->detection;  // the same g_L; this blob's threshold and size
    out.centre = centre;
    out.threshold = b.threshold;
    out.blob_pixels = b.pixel_count;
    failed = hit->failed;
    return hit->status;
  }
  const BlurRefineConfig& br = config_.blur_refine;
  seed_smeared_u_ = false;
  if (br.enabled) {
    const Eigen::Vector2f w =
        seedEdgeWidths(image, b.seed_u, b.seed_v, b.g_l, config_.local_light.ray_px);
    seed_smeared_u_ = w.x() >= br.min_seed_smear_px && w.x() >= br.min_seed_smear_ratio * w.y();
  }
  const Status s = verifyRefined(image, out, failed);
  if (memo_on_ && !smear_pass_ && !vertical_pass_) {
    MemoEntry& m = memo_.slot();
    m.corners = found;
    m.g_l = out.g_l;
    m.status = s;
    m.failed = failed;
    m.detection = out;
    memo_.commit();
  }
  return s;
}

float SignVerifier::smearedTemplateNcc(float smear_px, float extent_px,
                                       bool along_rows) noexcept {
  if (!(smear_px > 0.0f && extent_px > 1.0f)) return -1.0f;
  const float paper = *std::max_element(template_.begin(), template_.end());
  const float length = smear_px * static_cast<float>(kPatchSide - 1) / extent_px;
  if (along_rows)
    smearAlongRows(template_, length, paper, smeared_template_);
  else
    smearAlongColumns(template_, length, paper, smeared_template_);
  return normalizedCrossCorrelation(patch_, smeared_template_);
}

Status SignVerifier::verifyRefined(const GrayView& image, Detection& out,
                                   Stage& failed) noexcept {
  const float e_height =
      0.5f * ((out.corners[0] - out.corners[2]).norm() + (out.corners[1] - out.corners[3]).norm());
  if (e_height < config_.min_e_height_px)
    return Status(StatusCode::kNotFound, "E too small to verify");
  failed = Stage::kNcc;
  {
    PerfScope scope(perf_resample_);
    resampleQuad(image, out.corners, patch_);
  }
  {
    PerfScope scope(perf_ncc_);
    out.ncc = normalizedCrossCorrelation(patch_, template_);
    // A shade edge across the sign: each half normalized on its own.
    if (config_.halves_ncc && !(out.ncc >= config_.ncc_threshold)) {
      const float halves = halvesNormalizedCrossCorrelation(patch_, template_);
      if (halves > out.ncc) out.ncc = halves;
    }
    if (smear_pass_ && config_.local_light.smear_template_sharp_px >= 0.0f &&
        !(out.ncc >= config_.ncc_threshold)) {
      const float smear_px =
          measureSmear(image, spec_, out.corners, out.g_l).across_left_px -
          config_.local_light.smear_template_sharp_px;
      const float width_px = 0.5f * ((out.corners[0] - out.corners[1]).norm() +
                                     (out.corners[2] - out.corners[3]).norm());
      out.ncc = std::max(out.ncc, smearedTemplateNcc(smear_px, width_px, true));
    }
    if (vertical_pass_ && config_.local_light.smear_template_sharp_px >= 0.0f &&
        !(out.ncc >= config_.ncc_threshold)) {
      // The E's black: the blob's darkest pixel (a seed on the smeared arms is lighter).
      float black = out.g_l;
      for (const BlobExtractor::Pixel& q : blob_.pixels())
        black = std::min(black, static_cast<float>(image.at(q.u, q.v)));
      const SmearEstimate e = measureSmear(image, spec_, out.corners, black);
      const float smear_px = e.across_top_px - config_.local_light.smear_template_sharp_px;
      out.ncc = std::max(out.ncc, smearedTemplateNcc(smear_px, e.height_px, false));
    }
  }
  if (!(out.ncc >= config_.ncc_threshold))
    return Status(StatusCode::kNotFound, "patch does not match the template (NCC)");
  failed = Stage::kLater;
  auto ringCheck = [&]() -> Status {
    PerfScope scope(perf_ring_);
    RingCheckResult ring;
    const Status s =
        checkRing(image, camera_model_, spec_, out.corners, patch_, template_, config_.ring, ring);
    out.ring_failed_arc = ring.failed_arc;
    if (!s) return s.code() == StatusCode::kInvalidArgument
                       ? Status(StatusCode::kNotFound, "corners give no ring geometry")
                       : s;
    return Status::ok();
  };
  bool ring_done = false;
  if (seed_smeared_u_) {
    const BlurRefineConfig& br = config_.blur_refine;
    // Keypoints on one E give its quad again at another g_L (and so another start L, by a few
    // hundredths of a pixel): the quad's first fit in this image is reused.
    const BlurRefineResult* fit = nullptr;
    if (memo_on_) {
      const FitMemoEntry* m =
          fit_memo_.find([&](const FitMemoEntry& e) { return e.start == out.corners; });
      if (m != nullptr) fit = &m->fit;
    }
    if (fit == nullptr) {
      const float smear_px = measureSmear(image, spec_, out.corners, out.g_l).across_left_px -
                             config_.local_light.smear_template_sharp_px;
      if (config_.ring.enabled && smear_px < br.ring_first_below_smear_px) {
        // A mild smear leaves the edge fits' quad good enough for the ring: an E without the
        // ring (a text's) costs no fit.
        const Status s = ringCheck();
        if (!s) return s;
        ring_done = true;
      }
      FitMemoEntry& m = fit_memo_.slot();
      m.start = out.corners;
      m.fit = BlurRefineResult{};
      if (smear_px >= br.min_smear_px) {
        PerfScope scope(perf_blur_refine_);  // the fits themselves (not the ring, not memo hits)
        if (!refineQuadUnderBlur(image, blur_template_, out.corners, smear_px, br, blur_work_,
                                 m.fit))
          m.fit.kept = false;
      }
      fit = &m.fit;
      if (memo_on_) fit_memo_.commit();
    }
    if (fit->kept) {
      out.corners = fit->corners;
      out.blur_refined = true;
      ring_done = false;  // the ring again, on the fitted quad
    }
  }
  if (config_.ring.enabled && !ring_done) {
    const Status s = ringCheck();
    if (!s) return s;
  }
  out.smear = measureSmear(image, spec_, out.corners, out.g_l);
  const bool smeared = isSmeared(out.smear, config_.smear);
  if (config_.solve_pose && poseSolverAvailable()) {
    PerfScope scope(perf_pose_);
    const Status s = solveSignPose(spec_, camera_, out.corners, out.pose,
                                   config_.refine_pose_on_rim ? &image : nullptr);
    if (!s) return s;
  }
  if (smeared && !skipSmearChecks(out)) return checkSmear(out.smear, config_.smear, out.pose.solutions.data(), out.pose.count);
  return Status::ok();
}

}  // namespace signloc
