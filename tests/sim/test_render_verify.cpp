#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <string>

#include <Eigen/Geometry>

#include "signloc/detector/verifier.hpp"
#include "signloc/sim/renderer.hpp"

using namespace signloc;

namespace {
DetectorCamera toDetectorCamera(const sim::SimCamera& c) {
  DetectorCamera d;
  d.width = c.width;
  d.height = c.height;
  d.fx = c.fx;
  d.fy = c.fy;
  d.cx = c.cx;
  d.cy = c.cy;
  d.k1 = c.k1;
  d.k2 = c.k2;
  d.p1 = c.p1;
  d.p2 = c.p2;
  d.k3 = c.k3;
  return d;
}
}  // namespace

TEST(RenderVerify, FrontalSignIsVerifiedWithAccurateCorners) {
  SignSpec spec;
  sim::RenderParams p;
  p.t = Eigen::Vector3d(0.1, -0.05, 3.0);
  p.R = sim::signRotation(0.3, 0.1, 0.2);
  std::mt19937_64 rng(3);
  const sim::Gray8Image bg = sim::proceduralBackground(sim::BackgroundKind::kNoise, 640, 480, rng);
  sim::Gray8Image img;
  const sim::GroundTruth gt = sim::renderSign(spec, p, bg, img);
  auto v = std::make_unique<SignVerifier>();
  VerifierConfig cfg;
  ASSERT_TRUE(v->configure(spec, toDetectorCamera(p.camera), cfg, nullptr).isOk());
  Detection d;
  const Status s = v->verify(img.view(), static_cast<float>(gt.centre_px.x()),
                             static_cast<float>(gt.centre_px.y()), 100, d);
  ASSERT_TRUE(s.isOk()) << s.message() << " ncc " << d.ncc;
  for (int i = 0; i < 4; ++i) {
    const double err = (d.corners[i].cast<double>() - gt.corners_px[i]).norm();
    EXPECT_LT(err, 0.7) << "corner " << i << " at " << d.corners[i].transpose() << " truth "
                        << gt.corners_px[i].transpose();
  }
  EXPECT_GT(d.ncc, 0.9f);
}

namespace {
/// A frontal sign of E height ~`e_px` at gain `gain`, over a noise background.
sim::GroundTruth renderFrontal(const SignSpec& spec, double e_px, double gain, double blur_px,
                               sim::Gray8Image& img, double blur_angle_rad = 0.0) {
  sim::RenderParams p;
  p.t = Eigen::Vector3d(0.02, 0.01, spec.e_height_m * p.camera.fy / e_px);
  p.R = sim::signRotation(0.1, 0.05, 0.03);
  p.gain = gain;
  p.motion_length_px = blur_px;
  p.motion_angle_rad = blur_angle_rad;
  std::mt19937_64 rng(5);
  const sim::Gray8Image bg = sim::proceduralBackground(sim::BackgroundKind::kNoise, 640, 480, rng);
  return sim::renderSign(spec, p, bg, img);
}
Status verifyAtTruth(const SignSpec& spec, const VerifierConfig& cfg, const sim::Gray8Image& img,
                     const sim::GroundTruth& gt, Detection& d) {
  auto v = std::make_unique<SignVerifier>();
  sim::SimCamera cam;
  const Status c = v->configure(spec, toDetectorCamera(cam), cfg, nullptr);
  if (!c) return c;
  return v->verify(img.view(), static_cast<float>(gt.centre_px.x()),
                   static_cast<float>(gt.centre_px.y()), 120, d);
}
double maxCornerError(const Detection& d, const sim::GroundTruth& gt) {
  double worst = 0.0;
  for (int i = 0; i < 4; ++i)
    worst = std::max(worst, (d.corners[i].cast<double>() - gt.corners_px[i]).norm());
  return worst;
}
// With the blur fit on, `config` verifies the E at the truth's centre with its quad fitted and
// its worst corner less than `factor` times `unrefined_error` off.
void expectBlurFitImproves(const SignSpec& spec, VerifierConfig config, const sim::Gray8Image& img,
                           const sim::GroundTruth& gt, double unrefined_error, double factor) {
  config.blur_refine.enabled = true;
  Detection d;
  const Status r = verifyAtTruth(spec, config, img, gt, d);
  ASSERT_TRUE(r.isOk()) << r.message();
  EXPECT_TRUE(d.blur_refined);
  EXPECT_LT(maxCornerError(d, gt), factor * unrefined_error);
}
}  // namespace

TEST(RenderVerify, LocalLightFindsASignWithAShadedHalf) {
  // LocalLightConfig::after_leak on. The sign's right half (u beyond the centre, inside the disc) at 0.4 of the light, the frame
  // at gain 0.6: the shaded white (~58) is below the paper's threshold floor (80), so the blob
  // at alpha g_L leaks into the shaded disc and ring; the threshold from the local white does
  // not, and the halves-normalized NCC accepts the two-tone patch.
  const SignSpec spec;
  sim::Gray8Image img;
  const sim::GroundTruth gt = renderFrontal(spec, 40.0, 0.6, 0.0, img);
  const double disc_px = gt.e_height_px * spec.disc_radius_m / spec.e_height_m + 2.0;
  for (int v = 0; v < img.height; ++v)
    for (int u = 0; u < img.width; ++u)
      if (u > gt.centre_px.x() && std::hypot(u - gt.centre_px.x(), v - gt.centre_px.y()) < disc_px)
        img.at(u, v) = static_cast<std::uint8_t>(std::lround(0.4 * img.at(u, v)));
  VerifierConfig paper;
  paper.local_light.enabled = false;
  paper.halves_ncc = false;
  Detection d;
  EXPECT_FALSE(verifyAtTruth(spec, paper, img, gt, d).isOk());
  VerifierConfig local;
  local.local_light.after_leak = true;
  const Status s = verifyAtTruth(spec, local, img, gt, d);
  ASSERT_TRUE(s.isOk()) << s.message() << " ncc " << d.ncc;
  EXPECT_LT(d.threshold, 58.0f);
  EXPECT_LT(maxCornerError(d, gt), 0.7);
}

TEST(RenderVerify, LocalLightJoinsTheArmsOfABlurredE) {
  // 7 px of horizontal motion blur on a 28 px E (stem 5.2 px): the smeared stem is lighter than
  // alpha g_L's floor, so the paper's blob is three separate arms; at 0.6 of the way to the local
  // white the stem joins them.
  const SignSpec spec;
  sim::Gray8Image img;
  const sim::GroundTruth gt = renderFrontal(spec, 28.0, 1.0, 7.0, img);
  VerifierConfig paper;
  paper.local_light.enabled = false;
  Detection d;
  EXPECT_FALSE(verifyAtTruth(spec, paper, img, gt, d).isOk());
  // The smear check, when on, rejects this near-frontal sign smeared by 0.2 E heights unless
  // the blur refinement fitted its corners.
  VerifierConfig smear;
  smear.smear.enabled = true;
  smear.blur_refine.enabled = false;
  EXPECT_FALSE(verifyAtTruth(spec, smear, img, gt, d).isOk());
  VerifierConfig unrefined;
  unrefined.blur_refine.enabled = false;
  const Status s = verifyAtTruth(spec, unrefined, img, gt, d);
  ASSERT_TRUE(s.isOk()) << s.message() << " ncc " << d.ncc;
  EXPECT_GT(d.threshold, 80.0f);
  EXPECT_LT(maxCornerError(d, gt), 1.5);
  expectBlurFitImproves(spec, smear, img, gt, maxCornerError(d, gt), 0.5);
}

TEST(RenderVerify, LocalLightBridgeJoinsTheArmsOfAnEBlurredPastItsStem) {
  // 9 px of horizontal motion blur on a 24 px E (stem 4.5 px): the smeared stem is lighter than
  // both alpha g_L and 0.6 of the way to the local white, so both blobs are the middle arm alone
  // (no single open side); the bridge at 0.9 of the way joins the three arms. This near-frontal
  // E is smeared by 0.3 E heights, so its bridged detection is kept only with the blur refinement.
  const SignSpec spec;
  sim::Gray8Image img;
  const sim::GroundTruth gt = renderFrontal(spec, 24.0, 1.0, 9.0, img);
  VerifierConfig unrefined;
  unrefined.blur_refine.enabled = false;
  VerifierConfig no_bridge = unrefined;
  no_bridge.local_light.bridge_level = 0.0f;
  Detection d;
  const Status s0 = verifyAtTruth(spec, no_bridge, img, gt, d);
  EXPECT_FALSE(s0.isOk());
  EXPECT_STREQ(s0.message(), "blob has no single open side");
  const Status gated = verifyAtTruth(spec, unrefined, img, gt, d);
  EXPECT_STREQ(gated.message(), "blob has no single open side");  // the paper blob's verdict
  VerifierConfig ungated = unrefined;
  ungated.local_light.bridge_check_smear = false;
  const Status s = verifyAtTruth(spec, ungated, img, gt, d);
  ASSERT_TRUE(s.isOk()) << s.message() << " ncc " << d.ncc;
  EXPECT_GT(d.threshold, 150.0f);
  EXPECT_LT(maxCornerError(d, gt), 0.6);
  EXPECT_GT(d.smear.across_left_px - SmearCheckConfig{}.sharp_width_px,
            SmearCheckConfig{}.max_smear_per_height * d.smear.height_px);
  expectBlurFitImproves(spec, VerifierConfig{}, img, gt, maxCornerError(d, gt), 1.0);
}

TEST(RenderVerify, SmearBridgeJoinsTheArmsOfASmallEBlurredPastItsMargin) {
  // 9 px of horizontal motion blur on an 18 px E (stem 3.4 px, margin to the ring 9 px): every
  // single threshold either leaves the arms apart or joins the ring. The smear bridge joins the
  // arms through the stem's short vertical runs, and the template smeared by the measured smear
  // passes the NCC; near frontal, the view check then rejects it unless the blur refinement
  // fitted its corners (`blur_refine.enabled`).
  const SignSpec spec;
  sim::Gray8Image img;
  const sim::GroundTruth gt = renderFrontal(spec, 18.0, 1.0, 9.0, img);
  VerifierConfig unrefined;
  unrefined.blur_refine.enabled = false;
  VerifierConfig off = unrefined;
  off.local_light.smear_bridge_level = 0.0f;
  Detection d;
  EXPECT_FALSE(verifyAtTruth(spec, off, img, gt, d).isOk());
  VerifierConfig sharp_template = unrefined;
  sharp_template.local_light.smear_bridge_check_view = false;
  sharp_template.local_light.smear_template_sharp_px = -1.0f;
  EXPECT_STREQ(verifyAtTruth(spec, sharp_template, img, gt, d).message(),
               "quad side too short");  // the paper blob's verdict
  VerifierConfig ungated = unrefined;
  ungated.local_light.smear_bridge_check_view = false;
  const Status s = verifyAtTruth(spec, ungated, img, gt, d);
  ASSERT_TRUE(s.isOk()) << s.message() << " ncc " << d.ncc;
  EXPECT_GT(d.ncc, 0.85f);
  EXPECT_LT(maxCornerError(d, gt), 1.3);
  const double unrefined_error = maxCornerError(d, gt);
  EXPECT_FALSE(verifyAtTruth(spec, unrefined, img, gt, d).isOk());
  expectBlurFitImproves(spec, VerifierConfig{}, img, gt, unrefined_error, 0.5);
}

TEST(RenderVerify, VerticalSmearPassVerifiesAnEWhoseGapsFilled) {
  // 7 px of vertical motion blur on a 24 px E (gaps 5.3 px): the gaps fill and the patch no
  // longer matches the sharp template at any threshold. The vertical smear pass compares it with
  // the template smeared along its columns by the measured smear.
  const SignSpec spec;
  sim::Gray8Image img;
  const sim::GroundTruth gt = renderFrontal(spec, 24.0, 1.0, 7.0, img, M_PI / 2.0);
  VerifierConfig off;
  off.local_light.vertical_smear_min_px = 0.0f;
  Detection d;
  EXPECT_STREQ(verifyAtTruth(spec, off, img, gt, d).message(),
               "patch does not match the template (NCC)");
  VerifierConfig sharp_template;
  sharp_template.local_light.smear_template_sharp_px = -1.0f;
  EXPECT_FALSE(verifyAtTruth(spec, sharp_template, img, gt, d).isOk());
  const Status s = verifyAtTruth(spec, VerifierConfig{}, img, gt, d);
  ASSERT_TRUE(s.isOk()) << s.message() << " ncc " << d.ncc;
  EXPECT_GT(d.ncc, 0.85f);
  EXPECT_LT(maxCornerError(d, gt), 1.2);
  // The same E blurred along u is not the vertical pass's (its seed's edges are wider along u).
  const sim::GroundTruth gh = renderFrontal(spec, 24.0, 1.0, 7.0, img, 0.0);
  Detection dh_on, dh_off;
  const Status on_h = verifyAtTruth(spec, VerifierConfig{}, img, gh, dh_on);
  const Status off_h = verifyAtTruth(spec, off, img, gh, dh_off);
  EXPECT_EQ(on_h.isOk(), off_h.isOk());
  EXPECT_EQ(dh_on.ncc, dh_off.ncc);
}

TEST(RenderVerify, LocalLightConfigIsChecked) {
  VerifierConfig cfg;
  cfg.local_light.level = 1.0f;
  Detection d;
  sim::Gray8Image img(640, 480);
  const Status s = verifyAtTruth(SignSpec{}, cfg, img, sim::GroundTruth{}, d);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("local_light.level"), std::string::npos);
  cfg.local_light.level = 0.6f;
  cfg.local_light.min_delta_gray = NAN;
  EXPECT_EQ(verifyAtTruth(SignSpec{}, cfg, img, sim::GroundTruth{}, d).code(),
            StatusCode::kInvalidArgument);
  cfg.local_light.min_delta_gray = 8.0f;
  for (const float bad : {0.5f, 1.0f, NAN}) {  // at or below `level`, at 1, not a number
    cfg.local_light.bridge_level = bad;
    const Status b = verifyAtTruth(SignSpec{}, cfg, img, sim::GroundTruth{}, d);
    EXPECT_EQ(b.code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(std::string(b.message()).find("local_light.bridge_level"), std::string::npos);
  }
  cfg.local_light.bridge_level = 0.9f;
  for (const float bad : {0.5f, 1.0f, NAN}) {
    cfg.local_light.smear_bridge_level = bad;
    const Status b = verifyAtTruth(SignSpec{}, cfg, img, sim::GroundTruth{}, d);
    EXPECT_NE(std::string(b.message()).find("local_light.smear_bridge_level"), std::string::npos)
        << bad;
  }
  cfg.local_light.smear_bridge_level = 0.9f;
  cfg.local_light.smear_bridge_min_px = -1.0f;
  EXPECT_NE(std::string(verifyAtTruth(SignSpec{}, cfg, img, sim::GroundTruth{}, d).message())
                .find("local_light.smear_bridge_min_px"),
            std::string::npos);
  cfg.local_light.smear_bridge_min_px = 3.0f;
  cfg.local_light.smear_bridge_run_strokes = 0.0f;
  EXPECT_NE(std::string(verifyAtTruth(SignSpec{}, cfg, img, sim::GroundTruth{}, d).message())
                .find("local_light.smear_bridge_run_strokes"),
            std::string::npos);
  cfg.local_light.smear_bridge_run_strokes = 1.6f;
  cfg.local_light.smear_template_sharp_px = NAN;
  EXPECT_NE(std::string(verifyAtTruth(SignSpec{}, cfg, img, sim::GroundTruth{}, d).message())
                .find("local_light.smear_template_sharp_px"),
            std::string::npos);
  cfg.local_light.smear_template_sharp_px = 1.0f;
  for (const float bad : {-1.0f, NAN}) {
    cfg.local_light.vertical_smear_min_px = bad;
    EXPECT_NE(std::string(verifyAtTruth(SignSpec{}, cfg, img, sim::GroundTruth{}, d).message())
                  .find("local_light.vertical_smear_min_px"),
              std::string::npos);
  }
  cfg.local_light.vertical_smear_min_px = 2.0f;
  for (const float bad : {0.5f, NAN}) {
    cfg.local_light.vertical_smear_min_ratio = bad;
    EXPECT_NE(std::string(verifyAtTruth(SignSpec{}, cfg, img, sim::GroundTruth{}, d).message())
                  .find("local_light.vertical_smear_min_ratio"),
              std::string::npos);
  }
  cfg.local_light.vertical_smear_min_ratio = 1.5f;
  for (const float bad : {-0.1f, 1.0f, NAN}) {
    cfg.corners.smear_open_side_margin = bad;
    EXPECT_NE(std::string(verifyAtTruth(SignSpec{}, cfg, img, sim::GroundTruth{}, d).message())
                  .find("corners.smear_open_side_margin"),
              std::string::npos);
  }
}

namespace {
/// A frontal 32 px E over a noise background with `blur_px` of motion blur at `angle_rad`.
SmearEstimate smearOfRender(double blur_px, double angle_rad) {
  const SignSpec spec;
  sim::RenderParams p;
  p.t = Eigen::Vector3d(0.02, 0.01, spec.e_height_m * p.camera.fy / 32.0);
  p.R = sim::signRotation(0.1, 0.05, 0.03);
  p.motion_length_px = blur_px;
  p.motion_angle_rad = angle_rad;
  std::mt19937_64 rng(5);
  const sim::Gray8Image bg = sim::proceduralBackground(sim::BackgroundKind::kNoise, 640, 480, rng);
  sim::Gray8Image img;
  const sim::GroundTruth gt = sim::renderSign(spec, p, bg, img);
  Quad q;
  for (int k = 0; k < 4; ++k) q[k] = gt.corners_px[k].cast<float>();
  return measureSmear(img.view(), spec, q, 20.0f);
}
}  // namespace

TEST(RenderVerify, SmearIsMeasuredAcrossTheBlurredSidesOnly) {
  // A box blur of L px along a side's normal widens its edge to L px (contrast / steepest fall).
  const SmearEstimate sharp = smearOfRender(0.0, 0.0);
  EXPECT_LT(sharp.across_left_px, 2.5f);
  EXPECT_LT(sharp.across_top_px, 2.5f);
  const SmearEstimate h = smearOfRender(9.0, 0.0);
  EXPECT_NEAR(h.across_left_px, 9.0f, 2.0f);
  EXPECT_LT(h.across_top_px, 2.5f);
  const SmearEstimate v = smearOfRender(9.0, 0.5 * M_PI);
  EXPECT_NEAR(v.across_top_px, 9.0f, 2.0f);
  EXPECT_LT(v.across_left_px, 2.5f);
  SmearCheckConfig cfg;  // smeared: beyond 4 px or 0.15 E heights (32 px: 4.8)
  cfg.enabled = true;
  EXPECT_FALSE(isSmeared(sharp, cfg));
  EXPECT_FALSE(isSmeared(smearOfRender(4.0, 0.0), cfg));
  EXPECT_TRUE(isSmeared(h, cfg));
  EXPECT_TRUE(isSmeared(v, cfg));
  SmearCheckConfig off;
  off.enabled = false;
  EXPECT_FALSE(isSmeared(h, off));
  // A smeared sign stays only when every pose views it at least min_view_deg (40) off frontal.
  PoseSolution frontal, oblique;
  frontal.t = Eigen::Vector3d(0.3, 0.0, 3.0);
  oblique.R = Eigen::AngleAxisd(50.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  oblique.t = Eigen::Vector3d(0.0, 0.0, 3.0);
  const PoseSolution both[2] = {oblique, frontal};
  EXPECT_EQ(checkSmear(h, cfg, &frontal, 1).code(), StatusCode::kNotFound);
  EXPECT_TRUE(checkSmear(h, cfg, &oblique, 1).isOk());
  EXPECT_EQ(checkSmear(h, cfg, both, 2).code(), StatusCode::kNotFound);
  EXPECT_EQ(checkSmear(h, cfg, nullptr, 0).code(), StatusCode::kNotFound);
  EXPECT_TRUE(checkSmear(sharp, cfg, nullptr, 0).isOk());
}

TEST(RenderVerify, SmearConfigIsChecked) {
  VerifierConfig cfg;
  cfg.smear.max_smear_per_height = 0.0f;
  Detection d;
  sim::Gray8Image img(640, 480);
  Status s = verifyAtTruth(SignSpec{}, cfg, img, sim::GroundTruth{}, d);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("smear.max_smear_per_height"), std::string::npos);
  cfg.smear.max_smear_per_height = 0.15f;
  cfg.smear.min_view_deg = 91.0f;
  EXPECT_EQ(verifyAtTruth(SignSpec{}, cfg, img, sim::GroundTruth{}, d).code(),
            StatusCode::kInvalidArgument);
  cfg.smear.min_view_deg = 40.0f;
  cfg.smear.sharp_width_px = NAN;
  s = verifyAtTruth(SignSpec{}, cfg, img, sim::GroundTruth{}, d);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("smear.sharp_width_px"), std::string::npos);
}

TEST(RenderVerify, MotionBlurSmearsWithoutShiftingTheImage) {
  // The motion kernel is a box centred on the pixel: over a black background the image's
  // first moment along the smear (about the sign's centre, so that the 8-bit rounding weighs
  // little) stays where the sharp render has it (rounding each sample to
  // the nearest pixel instead moved it by 0.08-0.14 px at 3, 6 and 9 px).
  const SignSpec spec;
  const sim::Gray8Image black(640, 480, 0);
  for (const double angle : {0.0, M_PI / 2.0})
    for (const double length_px : {3.0, 5.0, 6.0, 7.0, 9.0}) {
      double moment[2] = {0.0, 0.0}, mass = 0.0;
      for (int k = 0; k < 2; ++k) {
        sim::RenderParams p;
        p.t = Eigen::Vector3d(0.02, 0.01, spec.e_height_m * p.camera.fy / 30.0);
        p.R = sim::signRotation(0.1, 0.05, 0.03);
        p.motion_length_px = k == 0 ? 0.0 : length_px;
        p.motion_angle_rad = angle;
        sim::Gray8Image img;
        const sim::GroundTruth gt = sim::renderSign(spec, p, black, img);
        for (int v = 0; v < img.height; ++v)
          for (int u = 0; u < img.width; ++u) {
            const double g = img.at(u, v);
            moment[k] += g * (angle == 0.0 ? u - gt.centre_px.x() : v - gt.centre_px.y());
            if (k == 0) mass += g;
          }
      }
      EXPECT_NEAR((moment[1] - moment[0]) / mass, 0.0, 0.01)
          << length_px << " px at " << angle << " rad";
    }
}

TEST(RenderVerify, BlurRefinementFitsTheQuadOfAHorizontallySmearedE) {
  // A 9 px horizontal smear; the fit starts from the truth's corners pushed 1 px outward along
  // u (as edge fits biased by the smear give them) and must come back within 0.25 px.
  SignSpec spec;
  BlurRefineTemplate tmpl;
  renderBlurRefineTemplate(spec, tmpl);
  auto work = std::make_unique<BlurRefineWorkspace>();
  // E 60 and 90 px are taller than max_rows (48): fitted on 2 x 2 box means.
  for (const double e_px : {20.0, 32.0, 60.0, 90.0}) {
    sim::Gray8Image img;
    const sim::GroundTruth gt = renderFrontal(spec, e_px, 1.0, 9.0, img);
    Quad start;
    for (int k = 0; k < 4; ++k)
      start[static_cast<std::size_t>(k)] =
          gt.corners_px[k].cast<float>() + Eigen::Vector2f(k % 2 == 0 ? -1.0f : 1.0f, 0.4f);
    BlurRefineResult fit;
    ASSERT_TRUE(
        refineQuadUnderBlur(img.view(), tmpl, start, 6.0f, BlurRefineConfig{}, *work, fit).isOk());
    double worst = 0.0;
    for (int k = 0; k < 4; ++k)
      worst = std::max(worst, (fit.corners[static_cast<std::size_t>(k)].cast<double>() -
                               gt.corners_px[k]).norm());
    EXPECT_TRUE(fit.kept) << "r2 " << fit.r2;
    EXPECT_NEAR(fit.smear_px, 9.0f, 1.0f);
    EXPECT_LT(worst, 0.25) << "E " << e_px << " px, smear " << fit.smear_px << " r2 " << fit.r2
                           << " iterations " << fit.iterations;
  }
}

TEST(RenderVerify, BlurRefineConfigIsChecked) {
  EXPECT_TRUE(BlurRefineConfig{}.validate().isOk());
  BlurRefineConfig c;
  c.max_rows = 2;
  EXPECT_NE(std::string(c.validate().message()).find("blur_refine.max_rows"), std::string::npos);
  c = BlurRefineConfig{};
  c.min_r2 = 1.5f;
  EXPECT_FALSE(c.validate().isOk());
  c = BlurRefineConfig{};
  c.max_rows = BlurRefineWorkspace::kMaxRows + 1;  // past the box means' buffer
  EXPECT_FALSE(c.validate().isOk());
  c = BlurRefineConfig{};
  c.ring_first_below_smear_px = NAN;
  EXPECT_NE(std::string(c.validate().message()).find("blur_refine.ring_first_below_smear_px"),
            std::string::npos);
  VerifierConfig v;
  v.blur_refine.converged_px = 0.0f;
  auto verifier = std::make_unique<SignVerifier>();
  EXPECT_FALSE(verifier->configure(SignSpec{}, toDetectorCamera(sim::SimCamera{}), v, nullptr).isOk());
}

namespace {
/// Paints columns [u0, u1] of `img` the gray of a dark post over the whole frame height.
void paintPost(sim::Gray8Image& img, int u0, int u1, std::uint8_t gray = 60) {
  for (int v = 0; v < img.height; ++v)
    for (int u = std::max(0, u0); u <= std::min(img.width - 1, u1); ++u) img.at(u, v) = gray;
}
/// The E's leftmost and rightmost corner columns.
double eLeft(const sim::GroundTruth& gt) {
  return std::min(gt.corners_px[0].x(), gt.corners_px[2].x());
}
double eRight(const sim::GroundTruth& gt) {
  return std::max(gt.corners_px[1].x(), gt.corners_px[3].x());
}
}  // namespace

TEST(RenderVerify, PostCutVerifiesAnEBesideAPost) {
  // A post 3 px right of the E's arms (joined to the middle arm's end by a bracket), and one
  // 3 px left of its stem (joined at 0.4 of its height), over the whole frame: at any
  // threshold the blob runs down the post to the ROI's edge.
  const SignSpec spec;
  for (const bool right : {true, false}) {
    sim::Gray8Image img;
    const sim::GroundTruth gt = renderFrontal(spec, 40.0, 1.0, 0.0, img);
    const int u0 = right ? static_cast<int>(std::ceil(eRight(gt))) + 3
                         : static_cast<int>(std::floor(eLeft(gt))) - 3 - 14;
    paintPost(img, u0, u0 + 14);
    const double scale_px = gt.e_height_px / spec.e_height_m;
    const Eigen::Vector2d at =
        right ? Eigen::Vector2d(
                    gt.centre_px +
                    Eigen::Vector2d((spec.middle_arm_length_m - 0.5 * spec.e_width_m) * scale_px,
                                    0.0))
              : Eigen::Vector2d(gt.corners_px[0] + 0.4 * (gt.corners_px[2] - gt.corners_px[0]));
    const int bv = static_cast<int>(std::lround(at.y()));
    const int ba = static_cast<int>(std::lround(at.x()));
    for (int v = bv - 1; v <= bv; ++v)
      for (int u = std::min(ba, u0); u <= std::max(ba, u0 + 14); ++u) img.at(u, v) = 60;
    VerifierConfig off;
    off.post_cut = false;
    Detection d;
    const Status s_off = verifyAtTruth(spec, off, img, gt, d);
    EXPECT_FALSE(s_off.isOk()) << (right ? "right" : "left");
    const Status s = verifyAtTruth(spec, VerifierConfig{}, img, gt, d);
    ASSERT_TRUE(s.isOk()) << (right ? "right: " : "left: ") << s.message();
    EXPECT_LT(maxCornerError(d, gt), 0.7) << (right ? "right" : "left");
  }
}

TEST(RenderVerify, PostCutRejectsAnEThePostCovers) {
  // The post over the arms' right tenth, or over the stem's left third: the window's E ends at
  // the post, and its corners would be the post's edge.
  const SignSpec spec;
  for (const bool right : {true, false}) {
    sim::Gray8Image img;
    const sim::GroundTruth gt = renderFrontal(spec, 60.0, 1.0, 0.0, img);
    const double w = eRight(gt) - eLeft(gt);
    const double stem = spec.stroke_m / spec.e_width_m * w;
    const int u0 = right ? static_cast<int>(std::lround(eRight(gt) - 0.1 * w))
                         : static_cast<int>(std::lround(eLeft(gt) + stem / 3.0)) - 14;
    paintPost(img, u0, u0 + 14);
    Detection d;
    const Status s = verifyAtTruth(spec, VerifierConfig{}, img, gt, d);
    EXPECT_FALSE(s.isOk()) << (right ? "right" : "left") << ", corner error "
                           << maxCornerError(d, gt);
    VerifierConfig no_gap_test;
    no_gap_test.post_gap_min_gray = 0.0f;  // the gap test's premise: the window alone passes
    const Status s0 = verifyAtTruth(spec, no_gap_test, img, gt, d);
    ASSERT_TRUE(s0.isOk()) << (right ? "right: " : "left: ") << s0.message();
    EXPECT_GT(maxCornerError(d, gt), 0.05 * w) << (right ? "right" : "left");
  }
}

TEST(RenderVerify, PostCutConfigIsChecked) {
  Detection d;
  sim::Gray8Image img(640, 480);
  const auto rejects = [&](const VerifierConfig& cfg, const char* field) {
    const Status s = verifyAtTruth(SignSpec{}, cfg, img, sim::GroundTruth{}, d);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << field;
    EXPECT_NE(std::string(s.message()).find(field), std::string::npos) << s.message();
  };
  for (const float bad : {0.0f, 1.5f, NAN}) {
    VerifierConfig cfg;
    cfg.post_window.min_dark_fraction = bad;
    rejects(cfg, "post_window.min_dark_fraction");
  }
  VerifierConfig step;
  step.post_window.row_step = 0;
  rejects(step, "post_window.row_step");
  for (const float bad : {-0.1f, 1.0f, NAN}) {
    VerifierConfig cfg;
    cfg.post_window.min_window_fraction = bad;
    rejects(cfg, "post_window.min_window_fraction");
  }
  for (const float bad : {-1.0f, INFINITY, NAN}) {
    VerifierConfig cfg;
    cfg.post_gap_min_gray = bad;
    rejects(cfg, "post_gap_min_gray");
  }
}
