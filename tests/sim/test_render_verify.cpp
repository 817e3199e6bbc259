#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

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
