// Golden rendered frames through the whole detector (SIFT + shipped perceptron + verifier + P3P),
// and the per-frame zero-allocation contract.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include <Eigen/Geometry>

#include "alloc_counter.hpp"
#include "shipped_detector_inputs.hpp"
#include "signloc/detector/detector.hpp"
#include "signloc/platform/perceptron_file.hpp"
#include "signloc/platform/sign_spec_file.hpp"
#include "signloc/sim/renderer.hpp"
#include "signloc/sim/scenes.hpp"

using namespace signloc;

namespace {

struct Fixture : test::ShippedDetectorInputs {
  std::unique_ptr<Detector> det = std::make_unique<Detector>();
  std::unique_ptr<FixedVector<Detection, limits::kMaxDetectionsPerFrame>> found =
      std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
  Fixture() {
    EXPECT_TRUE(
        det->configure(spec, DetectorCamera{}, DetectorConfig{}, perceptron, nullptr).isOk());
  }
};

struct Golden {
  double distance_m, u, v, yaw_deg, pitch_deg, roll_deg, noise;
  sim::BackgroundKind bg;
};

sim::Gray8Image render(const Golden& g, sim::GroundTruth& gt) {
  sim::RenderParams p;
  const double d2r = M_PI / 180.0;
  p.R = sim::signRotation(g.yaw_deg * d2r, g.pitch_deg * d2r, g.roll_deg * d2r);
  p.t = Eigen::Vector3d((g.u - p.camera.cx) / p.camera.fx * g.distance_m,
                        (g.v - p.camera.cy) / p.camera.fy * g.distance_m, g.distance_m);
  p.noise_sigma = g.noise;
  p.seed = 5;
  std::mt19937_64 rng(9);
  const sim::Gray8Image bg = sim::proceduralBackground(g.bg, 640, 480, rng);
  sim::Gray8Image img;
  gt = sim::renderSign(SignSpec{}, p, bg, img);
  return img;
}

}  // namespace

TEST(DetectorFrames, GoldenRendersGiveCornersAndTheTruePose) {
  Fixture f;
  const Golden frames[] = {
      {3.0, 320, 240, 0, 0, 0, 1.0, sim::BackgroundKind::kNoise},
      {4.0, 200, 150, 30, 5, 10, 2.0, sim::BackgroundKind::kFlat},
      {2.0, 450, 300, -40, -10, -15, 1.0, sim::BackgroundKind::kStripes},
      {6.0, 300, 350, 20, 0, 5, 1.0, sim::BackgroundKind::kNoise},
  };
  for (const Golden& g : frames) {
    sim::GroundTruth gt;
    const sim::Gray8Image img = render(g, gt);
    ASSERT_TRUE(f.det->detect(img.view(), *f.found).isOk());
    ASSERT_EQ(f.found->size(), 1u) << "distance " << g.distance_m << " yaw " << g.yaw_deg;
    const Detection& d = (*f.found)[0];
    for (int i = 0; i < 4; ++i)
      EXPECT_LT((d.corners[i].cast<double>() - gt.corners_px[i]).norm(), 0.7)
          << "p" << i << " distance " << g.distance_m;
    EXPECT_GT(d.ncc, 0.9f);
    ASSERT_GE(d.pose.count, 1);
    bool pose_found = false;
    for (int k = 0; k < d.pose.count; ++k) {
      const PoseSolution& p = d.pose.solutions[static_cast<std::size_t>(k)];
      const double ang = Eigen::AngleAxisd(p.R * gt.R.transpose()).angle();
      if (ang < 5.0 * M_PI / 180.0 && (p.t - gt.t).norm() < 0.05 * gt.t.norm()) pose_found = true;
    }
    EXPECT_TRUE(pose_found) << "distance " << g.distance_m << " yaw " << g.yaw_deg;
  }
}

// Es of 10-16 px (8-12 m at f = 520 px) on procedural backgrounds with the sampler's gain,
// offset, noise, defocus and motion blur: the finest DoG layers of trainedDetectorSiftParams()
// give their middle arm a keypoint the perceptron accepts (docs/sift.md): 14 of these 16 are
// found; without the two extra first-octave layers (and weights trained without them) 8.
TEST(DetectorFrames, SmallSignsAtEightToTwelveMetresAreFound) {
  Fixture f;
  sim::SceneRanges ranges;
  ranges.e_height_min_px = 10.0;
  ranges.e_height_max_px = 16.0;
  ranges.max_yaw_deg = 40.0;
  sim::SceneSampler sampler(sim::SimCamera{}, ranges, {}, 16);
  constexpr int kFrames = 16;
  int found = 0;
  for (int k = 0; k < kFrames; ++k) {
    const sim::Scene s = sampler.next();
    sim::Gray8Image img;
    const sim::GroundTruth gt = sim::renderSign(f.spec, s.params, s.background, img);
    ASSERT_TRUE(f.det->detect(img.view(), *f.found).isOk());
    for (const Detection& d : *f.found) {
      double e2 = 0.0;
      for (int i = 0; i < 4; ++i)
        e2 += (d.corners[i].cast<double>() - gt.corners_px[i]).squaredNorm();
      if (std::sqrt(e2 / 4.0) < 0.15 * gt.e_height_px) {
        ++found;
        break;
      }
    }
  }
  EXPECT_GE(found, 12) << "of " << kFrames;
}

TEST(DetectorFrames, SignFreeFrameHasNoDetection) {
  Fixture f;
  std::mt19937_64 rng(4);
  for (auto kind :
       {sim::BackgroundKind::kNoise, sim::BackgroundKind::kStripes, sim::BackgroundKind::kFlat}) {
    const sim::Gray8Image bg = sim::proceduralBackground(kind, 640, 480, rng);
    ASSERT_TRUE(f.det->detect(bg.view(), *f.found).isOk());
    EXPECT_EQ(f.found->size(), 0u);
  }
}

TEST(DetectorFrames, NoHeapAllocationPerFrame) {
  Fixture f;
  sim::GroundTruth gt;
  const sim::Gray8Image img =
      render({3.0, 320, 240, 10, 0, 0, 1.0, sim::BackgroundKind::kNoise}, gt);
  ASSERT_TRUE(f.det->detect(img.view(), *f.found).isOk());  // warm-up
  Status s;
  SIGNLOC_EXPECT_NO_ALLOCATIONS(s = f.det->detect(img.view(), *f.found));
  EXPECT_TRUE(s.isOk());
  EXPECT_EQ(f.found->size(), 1u);
}

TEST(DetectorFrames, BadInputIsAnError) {
  Fixture f;
  EXPECT_EQ(f.det->detect(GrayView(), *f.found).code(), StatusCode::kInvalidArgument);
  std::uint8_t px[4] = {0, 0, 0, 0};
  EXPECT_FALSE(f.det->detect(GrayView(px, 2, 2, 1), *f.found).isOk());  // stride < width
  auto unconfigured = std::make_unique<Detector>();
  EXPECT_FALSE(unconfigured->detect(GrayView(px, 2, 2), *f.found).isOk());
  Perceptron nan_weights;
  nan_weights.weights[3] = NAN;
  EXPECT_FALSE(
      unconfigured->configure(SignSpec{}, DetectorCamera{}, DetectorConfig{}, nan_weights, nullptr)
          .isOk());
  SignSpec bad;
  bad.white_radius_m = 0.3;
  EXPECT_FALSE(
      unconfigured->configure(bad, DetectorCamera{}, DetectorConfig{}, f.perceptron, nullptr)
          .isOk());
  DetectorCamera cam;
  cam.fx = -1;
  EXPECT_FALSE(
      unconfigured->configure(SignSpec{}, cam, DetectorConfig{}, f.perceptron, nullptr).isOk());
}
