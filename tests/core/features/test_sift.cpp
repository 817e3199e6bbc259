#include "signloc/features/sift.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <vector>

#include "alloc_counter.hpp"
#include "sift_test_images.hpp"

namespace signloc {
namespace {

using test::TestImage;

constexpr double kPiD = 3.14159265358979323846;

struct Fixture {
  std::unique_ptr<SiftDetector> sift;
  std::unique_ptr<KeypointVector> kps = std::make_unique<KeypointVector>();
  explicit Fixture(const SiftParams& p = SiftParams{}) : sift(std::make_unique<SiftDetector>(p)) {}
  void run(const TestImage& img) {
    const Status s = sift->detect(img.view(), *kps);
    ASSERT_TRUE(s.isOk()) << s.message();
  }
};

double angleDiff(double a, double b) {
  double d = std::fmod(a - b, 2.0 * kPiD);
  if (d > kPiD) d -= 2.0 * kPiD;
  if (d < -kPiD) d += 2.0 * kPiD;
  return d;
}

double descriptorDistance(const Keypoint& a, const Keypoint& b) {
  double s = 0.0;
  for (std::size_t i = 0; i < a.descriptor.size(); ++i) {
    const double d = static_cast<double>(a.descriptor[i]) - static_cast<double>(b.descriptor[i]);
    s += d * d;
  }
  return std::sqrt(s);
}

const Keypoint* nearest(const IVector<Keypoint>& kps, double u, double v, double* dist_px) {
  const Keypoint* best = nullptr;
  double best_d = 1e30;
  for (const Keypoint& k : kps) {
    const double d = std::hypot(static_cast<double>(k.u) - u, static_cast<double>(k.v) - v);
    if (d < best_d) {
      best_d = d;
      best = &k;
    }
  }
  if (dist_px != nullptr) *dist_px = best_d;
  return best;
}

TEST(Sift, BlobOfKnownScaleIsFoundAtItsScale) {
  // A bright Gaussian blob of std sigma_b: the scale-normalised DoG peaks at sigma ~ sigma_b.
  for (double sigma_b : {2.5, 4.0, 7.0, 12.0}) {
    const double cu = 100.3, cv = 90.6;
    const TestImage img = test::render(200, 180, [&](double u, double v) {
      return 40.0 + 180.0 * test::gaussBlob(u, v, cu, cv, sigma_b);
    });
    Fixture f;
    f.run(img);
    double dist = 0.0;
    const Keypoint* k = nearest(*f.kps, cu, cv, &dist);
    ASSERT_NE(k, nullptr) << "sigma " << sigma_b;
    EXPECT_LT(dist, 0.35 * sigma_b / 2.5) << "sigma " << sigma_b;
    EXPECT_NEAR(static_cast<double>(k->scale) / sigma_b, 1.0, 0.15)
        << "sigma " << sigma_b << " found " << k->scale;
    EXPECT_GT(k->response, 0.01f);
  }
}

// Two intervals per octave: incremental blurs of sigma up to 4.5 px (kernel radius 14), beyond the
// unrolled kernels, so the generic blur loops build the scale space. With levels sigma and
// k sigma (k = 2^(1/s)) the DoG at the centre of a Gaussian blob of sigma_b is proportional to
// t / ((sigma_b^2 + t) (sigma_b^2 + k^2 t)), t = sigma^2, which peaks at sigma = sigma_b / sqrt(k).
TEST(Sift, BlobOfKnownScaleIsFoundWithLargeBlurKernels) {
  for (double sigma_b : {4.0, 7.0, 12.0}) {
    const double cu = 100.3, cv = 90.6;
    const TestImage img = test::render(200, 180, [&](double u, double v) {
      return 40.0 + 180.0 * test::gaussBlob(u, v, cu, cv, sigma_b);
    });
    SiftParams p;
    p.intervals = 2;
    Fixture f(p);
    f.run(img);
    double dist = 0.0;
    const Keypoint* k = nearest(*f.kps, cu, cv, &dist);
    ASSERT_NE(k, nullptr) << "sigma " << sigma_b;
    EXPECT_LT(dist, 0.35 * sigma_b / 2.5) << "sigma " << sigma_b;
    EXPECT_NEAR(static_cast<double>(k->scale) / sigma_b, std::pow(2.0, -0.25), 0.06)
        << "sigma " << sigma_b << " found " << k->scale;
  }
}

TEST(Sift, DarkBlobIsAMinimum) {
  const TestImage img = test::render(160, 160, [](double u, double v) {
    return 200.0 - 150.0 * test::gaussBlob(u, v, 80, 80, 5.0);
  });
  Fixture f;
  f.run(img);
  double dist = 0.0;
  const Keypoint* k = nearest(*f.kps, 80, 80, &dist);
  ASSERT_NE(k, nullptr);
  EXPECT_LT(dist, 0.5);
  EXPECT_NEAR(static_cast<double>(k->scale) / 5.0, 1.0, 0.15);
}

// A 90-degree rotation of the pixel grid (one octave, so no decimation phase issue):
// every keypoint moves with the grid and its orientation turns by +pi/2 (image frame, v down).
// rot(u', v') = img(u, v) with u' = H - 1 - v, v' = u: an exact 90-degree rotation.
TestImage rotateRightAngle(const TestImage& img) {
  TestImage rot{img.height, img.width, std::vector<std::uint8_t>(img.pixels.size())};
  for (int v = 0; v < img.height; ++v)
    for (int u = 0; u < img.width; ++u)
      rot.pixels[static_cast<std::size_t>(u) * rot.width + (img.height - 1 - v)] =
          img.pixels[static_cast<std::size_t>(v) * img.width + u];
  return rot;
}

TEST(Sift, OrientationFollowsExactRightAngleRotation) {
  const TestImage img = test::integerScene(200, 160, 21u);
  const TestImage rot = rotateRightAngle(img);
  SiftParams p;
  p.max_octaves = 1;
  Fixture a(p), b(p);
  a.run(img);
  b.run(rot);
  ASSERT_GT(a.kps->size(), 30u);
  std::size_t matched = 0;
  for (const Keypoint& k : *a.kps) {
    const double eu = (img.height - 1) - static_cast<double>(k.v);
    const double ev = static_cast<double>(k.u);
    const double want = static_cast<double>(k.orientation_rad) + kPiD / 2.0;
    for (const Keypoint& c : *b.kps) {
      // Not bit-exact: the transposed blur sums in another order and levels are rounded to
      // 8.8 fixed point, so a few ties break differently.
      if (std::hypot(static_cast<double>(c.u) - eu, static_cast<double>(c.v) - ev) < 0.02 &&
          std::fabs(angleDiff(static_cast<double>(c.orientation_rad), want)) < 0.01 &&
          descriptorDistance(c, k) < 8.0) {
        ++matched;
        break;
      }
    }
  }
  EXPECT_GT(static_cast<double>(matched), 0.95 * static_cast<double>(a.kps->size()));
}

// Fraction of the keypoints of `img` in octaves >= 1 found again at the rotated place (0.02 px),
// scale (0.1 %) and orientation (0.01 rad) in the rotated image.
double coarseOctavesFollowingRightAngleRotation(const SiftParams& p, const TestImage& img,
                                                std::size_t* considered) {
  const TestImage rot = rotateRightAngle(img);
  Fixture a(p), b(p);
  a.run(img);
  b.run(rot);
  std::size_t n = 0, matched = 0;
  for (const Keypoint& k : *a.kps) {
    if (k.octave < 1) continue;
    ++n;
    const double eu = (img.height - 1) - static_cast<double>(k.v);
    const double ev = static_cast<double>(k.u);
    const double want = static_cast<double>(k.orientation_rad) + kPiD / 2.0;
    for (const Keypoint& c : *b.kps)
      if (std::hypot(static_cast<double>(c.u) - eu, static_cast<double>(c.v) - ev) < 0.02 &&
          std::fabs(static_cast<double>(c.scale / k.scale) - 1.0) < 1e-3 &&
          std::fabs(angleDiff(static_cast<double>(c.orientation_rad), want)) < 0.01) {
        ++matched;
        break;
      }
  }
  *considered = n;
  return n == 0 ? 0.0 : static_cast<double>(matched) / static_cast<double>(n);
}

// Centred decimation (2 x 2 means, octave pixel x at 2x + 0.5): every octave's grid maps onto
// itself under an exact 90-degree rotation, so the coarse octaves' keypoints follow it as the
// first octave's do. Every-second-pixel decimation samples other points after the rotation
// (even columns become odd rows), so most of them move or vanish: the control.
TEST(Sift, CentredDecimationMakesCoarseOctavesFollowExactRightAngleRotation) {
  const TestImage img = test::integerScene(256, 192, 7u);
  SiftParams centred;
  ASSERT_TRUE(centred.centred_decimation);  // the default
  std::size_t n_centred = 0, n_every = 0;
  const double f_centred = coarseOctavesFollowingRightAngleRotation(centred, img, &n_centred);
  SiftParams every = centred;
  every.centred_decimation = false;
  const double f_every = coarseOctavesFollowingRightAngleRotation(every, img, &n_every);
  ASSERT_GT(n_centred, 20u);
  ASSERT_GT(n_every, 20u);
  EXPECT_GT(f_centred, 0.9) << "of " << n_centred;
  EXPECT_LT(f_every, 0.5) << "of " << n_every;
}

// Coarse-octave keypoints sit where the structure is, in input pixels: a blob at a non-integer
// position found in octaves 1-3 (centred decimation offsets each octave by half a pixel of the
// one before; a missing offset would show as 0.5 - 3.5 px).
TEST(Sift, CoarseOctaveKeypointsAreAtTheBlobCentre) {
  for (const double sigma_b : {6.0, 12.0, 24.0}) {
    const double cu = 300.3, cv = 200.7;
    const TestImage img = test::render(640, 480, [&](double u, double v) {
      return 200.0 - 150.0 * test::gaussBlob(u, v, cu, cv, sigma_b);
    });
    Fixture f;
    f.run(img);
    double dist = 0.0;
    const Keypoint* k = nearest(*f.kps, cu, cv, &dist);
    ASSERT_NE(k, nullptr);
    EXPECT_GE(k->octave, 1) << "sigma " << sigma_b;
    EXPECT_LT(dist, 0.1 * sigma_b / 6.0 + 0.05) << "sigma " << sigma_b;
    EXPECT_NEAR(static_cast<double>(k->scale) / sigma_b, 0.89, 0.1) << "sigma " << sigma_b;
  }
}

// The half-resolution orientation window (an option) keeps orientations exact under a
// 90-degree rotation: its [1 2 1] low-pass is centred on the keypoint's pixel.
TEST(Sift, HalfResolutionOrientationFollowsExactRightAngleRotation) {
  const TestImage img = test::integerScene(256, 192, 7u);
  SiftParams p;
  p.orientation_half_resolution_sigma = 2.0f;
  std::size_t n = 0;
  EXPECT_GT(coarseOctavesFollowingRightAngleRotation(p, img, &n), 0.9) << "of " << n;
}

// Any angle: an analytic blob texture rendered rotated by alpha about the centre. Keypoints
// found at the rotated place and scale carry the rotated orientation and a similar descriptor.
TEST(Sift, OrientationFollowsArbitraryRotation) {
  struct Blob {
    double u, v, sigma, amp;
  };
  std::vector<Blob> blobs;
  std::uint32_t st = 99u;
  const auto rnd = [&st]() {
    st = st * 1664525u + 1013904223u;
    return static_cast<double>(st >> 8) / 16777216.0;
  };
  for (int i = 0; i < 60; ++i)
    blobs.push_back({(rnd() - 0.5) * 170.0, (rnd() - 0.5) * 170.0, 2.5 + 6.0 * rnd(),
                     (rnd() < 0.5 ? -1.0 : 1.0) * (40.0 + 60.0 * rnd())});
  const double cu = 120.0, cv = 120.0;
  const auto scene = [&](double alpha) {
    return test::render(240, 240, [&, alpha](double u, double v) {
      const double c = std::cos(alpha), s = std::sin(alpha);
      const double du = u - cu, dv = v - cv;
      const double qu = c * du + s * dv, qv = -s * du + c * dv;  // R(-alpha) * (p - centre)
      double value = 128.0;
      for (const Blob& b : blobs) value += b.amp * test::gaussBlob(qu, qv, b.u, b.v, b.sigma);
      return value;
    });
  };
  Fixture f0;
  f0.run(scene(0.0));
  for (double alpha : {0.3, 1.0, 2.2, -2.0}) {
    Fixture f;
    f.run(scene(alpha));
    std::size_t considered = 0;
    std::vector<double> errs, dists;
    for (const Keypoint& r : *f0.kps) {
      const double ru = static_cast<double>(r.u) - cu, rv = static_cast<double>(r.v) - cv;
      if (std::hypot(ru, rv) > 70.0 || r.scale < 2.0f) continue;
      ++considered;
      const double eu = cu + std::cos(alpha) * ru - std::sin(alpha) * rv;
      const double ev = cv + std::sin(alpha) * ru + std::cos(alpha) * rv;
      const double want = static_cast<double>(r.orientation_rad) + alpha;
      double best = 1e9;
      const Keypoint* m = nullptr;
      for (const Keypoint& k : *f.kps) {
        if (std::hypot(static_cast<double>(k.u) - eu, static_cast<double>(k.v) - ev) > 1.0 ||
            std::fabs(static_cast<double>(k.scale / r.scale) - 1.0) > 0.1)
          continue;
        const double e = std::fabs(angleDiff(static_cast<double>(k.orientation_rad), want));
        if (e < best) {
          best = e;
          m = &k;
        }
      }
      if (m == nullptr) continue;
      errs.push_back(best);
      dists.push_back(descriptorDistance(*m, r));
    }
    ASSERT_GT(considered, 20u);
    EXPECT_GT(static_cast<double>(errs.size()), 0.7 * static_cast<double>(considered))
        << "alpha " << alpha;
    std::sort(errs.begin(), errs.end());
    std::sort(dists.begin(), dists.end());
    ASSERT_FALSE(errs.empty());
    // Median error ~0.01 rad; some keypoints flip to another histogram peak (inherent to SIFT
    // when two peaks are close in height), so only 70 % are held to 0.05 rad.
    EXPECT_LT(errs[errs.size() / 2], 0.02) << "alpha " << alpha;
    EXPECT_LT(errs[errs.size() * 7 / 10], 0.05) << "alpha " << alpha;
    EXPECT_LT(dists[dists.size() / 2], 0.2 * 512.0) << "alpha " << alpha;
  }
}

TEST(Sift, DescriptorInvariantToBrightnessGainAndOffset) {
  const TestImage base = test::integerScene(320, 240, 7u);
  TestImage bright = base;
  for (auto& p : bright.pixels) {
    // Gain 1.2, offset +10, scene range stays inside [0, 255] (no saturation).
    p = static_cast<std::uint8_t>(std::clamp(std::lround(1.2 * p * 0.75 + 10.0), 0L, 255L));
  }
  TestImage dim = base;
  for (auto& p : dim.pixels) p = static_cast<std::uint8_t>(std::lround(p * 0.75));
  Fixture a, b;
  a.run(dim);
  b.run(bright);
  ASSERT_GT(a.kps->size(), 50u);
  std::size_t matched = 0;
  std::vector<double> dists;
  for (const Keypoint& k : *a.kps) {
    double d = 0.0;
    const Keypoint* m = nullptr;
    double best = 1e9;
    for (const Keypoint& c : *b.kps) {
      d = std::hypot(c.u - k.u, c.v - k.v);
      if (d < 0.1 && std::fabs(angleDiff(c.orientation_rad, k.orientation_rad)) < 0.05 &&
          d < best) {
        best = d;
        m = &c;
      }
    }
    if (m == nullptr) continue;
    ++matched;
    dists.push_back(descriptorDistance(k, *m));
  }
  // Most keypoints survive (the contrast threshold is absolute, so gain changes a few).
  EXPECT_GT(static_cast<double>(matched), 0.8 * static_cast<double>(a.kps->size()));
  std::sort(dists.begin(), dists.end());
  ASSERT_FALSE(dists.empty());
  EXPECT_LT(dists[dists.size() / 2], 10.0);  // median, out of a norm of ~512
  EXPECT_LT(dists[dists.size() * 9 / 10], 40.0);
}

TEST(Sift, DescriptorIsNormalisedAndClamped) {
  Fixture f;
  f.run(test::integerScene(320, 240, 3u));
  ASSERT_GT(f.kps->size(), 10u);
  for (const Keypoint& k : *f.kps) {
    double n2 = 0.0;
    int max_v = 0;
    for (std::uint8_t v : k.descriptor) {
      n2 += static_cast<double>(v) * v;
      max_v = std::max<int>(max_v, v);
    }
    EXPECT_NEAR(std::sqrt(n2), 512.0, 12.0);
    // Clamped at 0.2 of the first norm, renormalised: entries stay well below 255.
    EXPECT_LE(max_v, 255);
    EXPECT_GE(k.orientation_rad, -3.1416f);
    EXPECT_LT(k.orientation_rad, 3.1416f);
  }
}

TEST(Sift, CapacityOverflowKeepsTheStrongest) {
  const TestImage img = test::integerScene(320, 240, 11u);
  Fixture all;
  all.run(img);
  ASSERT_EQ(all.sift->stats().overflow, 0u);
  const std::size_t n = all.kps->size();
  ASSERT_GT(n, 40u);
  std::vector<float> responses;
  for (const Keypoint& k : *all.kps) responses.push_back(k.response);
  std::sort(responses.begin(), responses.end(), std::greater<float>());

  auto few = std::make_unique<FixedVector<Keypoint, 16>>();
  ASSERT_TRUE(all.sift->detect(img.view(), *few).isOk());
  EXPECT_EQ(few->size(), 16u);
  EXPECT_EQ(all.sift->stats().overflow, n - 16u);
  EXPECT_EQ(few->overflowCount(), 0u);  // never pushed past capacity
  std::vector<float> kept;
  for (const Keypoint& k : *few) kept.push_back(k.response);
  std::sort(kept.begin(), kept.end(), std::greater<float>());
  for (std::size_t i = 0; i < 16; ++i) EXPECT_EQ(kept[i], responses[i]) << i;
}

TEST(Sift, DetectDoesNotAllocate) {
  const TestImage img = test::integerScene(limits::kMaxImageWidth, limits::kMaxImageHeight, 5u);
  Fixture f;
  f.run(img);  // warm-up (nothing to warm, but the same call twice)
  const std::size_t n = f.kps->size();
  EXPECT_GT(n, 100u);
  SIGNLOC_EXPECT_NO_ALLOCATIONS(ASSERT_TRUE(f.sift->detect(img.view(), *f.kps).isOk()));
  EXPECT_EQ(f.kps->size(), n);  // deterministic
}

TEST(Sift, ProfilingCountersGetOneSamplePerFrame) {
  PerfRegistry perf(+[]() noexcept -> std::int64_t {
    static std::int64_t t = 0;
    return t += 1000;
  });
  auto sift = std::make_unique<SiftDetector>(SiftParams{}, &perf);
  auto kps = std::make_unique<KeypointVector>();
  const TestImage img = test::integerScene(160, 120, 1u);
  ASSERT_TRUE(sift->detect(img.view(), *kps).isOk());
  ASSERT_TRUE(sift->detect(img.view(), *kps).isOk());
  for (const char* name :
       {"sift.total", "sift.pyramid", "sift.extrema", "sift.orientation", "sift.descriptor"}) {
    PerfCounter* c = perf.find(name);
    ASSERT_NE(c, nullptr) << name;
    EXPECT_EQ(c->count(), 2u) << name;
  }
}

// The stage timers read the clock per batch of keypoints, not per keypoint: the profiling clock
// may be the thread CPU clock, a system call (~1.4 us on the development VM), and three reads
// per keypoint once added ~1.6 ms to a profiled frame.
std::int64_t g_clock_reads = 0;
TEST(Sift, ProfiledDetectReadsTheClockPerBatchNotPerKeypoint) {
  PerfRegistry perf(+[]() noexcept -> std::int64_t { return ++g_clock_reads * 1000; });
  auto sift = std::make_unique<SiftDetector>(SiftParams{}, &perf);
  auto kps = std::make_unique<KeypointVector>();
  const TestImage img = test::integerScene(limits::kMaxImageWidth, limits::kMaxImageHeight, 5u);
  g_clock_reads = 0;
  ASSERT_TRUE(sift->detect(img.view(), *kps).isOk());
  const std::int64_t reads = g_clock_reads;
  ASSERT_GT(kps->size(), 300u);
  // Per layer: its own two reads plus three per batch of up to 32 refined keypoints (one
  // partial batch per layer); plus a few per octave for the pyramid.
  const std::int64_t layers = sift->stats().octaves * sift->params().intervals;
  const std::int64_t bound =
      8 * sift->stats().octaves + 5 * layers + 3 * static_cast<std::int64_t>(kps->size() / 32 + 1);
  EXPECT_LE(reads, bound) << kps->size() << " keypoints";
  EXPECT_LT(reads, static_cast<std::int64_t>(kps->size()));
}

TEST(Sift, RejectsBadInputAndParameters) {
  auto kps = std::make_unique<KeypointVector>();
  std::vector<std::uint8_t> px(static_cast<std::size_t>(limits::kMaxImageWidth + 1) * 20, 0);
  {
    auto sift = std::make_unique<SiftDetector>();
    EXPECT_EQ(sift->detect(GrayView(), *kps).code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(sift->detect(GrayView(px.data(), 10, 10), *kps).code(),
              StatusCode::kInvalidArgument);  // too small
    EXPECT_EQ(sift->detect(GrayView(px.data(), limits::kMaxImageWidth + 1, 20), *kps).code(),
              StatusCode::kCapacityExceeded);
    EXPECT_EQ(sift->detect(GrayView(px.data(), 20, 20, 10), *kps).code(),
              StatusCode::kInvalidArgument);  // stride < width
    // A flat image is fine and has no keypoints.
    EXPECT_TRUE(sift->detect(GrayView(px.data(), 64, 64), *kps).isOk());
    EXPECT_EQ(kps->size(), 0u);
  }
  SiftParams p;
  p.upsample = true;
  auto up = std::make_unique<SiftDetector>(p);
  EXPECT_EQ(up->detect(GrayView(px.data(), limits::kMaxImageWidth, 20), *kps).code(),
            StatusCode::kCapacityExceeded);
  const std::vector<std::function<void(SiftParams&)>> breakers = {
      [](SiftParams& q) { q.intervals = 0; },
      [](SiftParams& q) { q.sigma0 = std::nanf(""); },
      [](SiftParams& q) { q.assumed_blur = 2.0f; },
      [](SiftParams& q) { q.contrast_threshold = -1.0f; },
      [](SiftParams& q) { q.edge_threshold = 0.5f; },
      [](SiftParams& q) { q.max_refine_iterations = 0; },
      [](SiftParams& q) { q.orientation_peak_ratio = 0.0f; },
      [](SiftParams& q) { q.descriptor_clamp = std::nanf(""); },
      [](SiftParams& q) { q.kernel_radius_sigmas = 1.0f; },
      [](SiftParams& q) { q.descriptor_samples_per_cell = 4; },
      [](SiftParams& q) { q.orientation_radius_sigmas = 0.5f; },
      [](SiftParams& q) { q.orientation_half_resolution_sigma = 0.0f; },
  };
  for (const auto& breaker : breakers) {
    SiftParams q;
    breaker(q);
    EXPECT_EQ(SiftDetector::checkParams(q).code(), StatusCode::kInvalidArgument);
    auto s = std::make_unique<SiftDetector>(q);
    EXPECT_FALSE(s->detect(GrayView(px.data(), 64, 64), *kps).isOk());
  }
}

// A small bright blob of std sigma_b at (60, 50) in a 120 x 100 image: the keypoint nearest to
// its centre under `p` (null if none) and its distance.
const Keypoint* smallBlobKeypoint(Fixture& f, double sigma_b, double* dist) {
  const TestImage img = test::render(120, 100, [&](double u, double v) {
    return 40.0 + 180.0 * test::gaussBlob(u, v, 60.0, 50.0, sigma_b);
  });
  f.run(img);
  return nearest(*f.kps, 60.0, 50.0, dist);
}

TEST(Sift, UpsamplingFindsSmallerScalesAtInputCoordinates) {
  SiftParams p;
  p.upsample = true;
  Fixture f(p);
  double dist = 0.0;
  const Keypoint* k = smallBlobKeypoint(f, 1.6, &dist);
  ASSERT_NE(k, nullptr);
  EXPECT_LT(dist, 0.3);
  EXPECT_EQ(k->octave, -1);
  EXPECT_NEAR(static_cast<double>(k->scale) / 1.6, 1.0, 0.2);
}

// DoG maxima are dark blobs (more blur raises a dark centre), minima bright ones.
TEST(Sift, PolarityKeepsOnlyDarkOrBrightBlobs) {
  const TestImage img = test::render(160, 100, [](double u, double v) {
    return 128.0 - 90.0 * test::gaussBlob(u, v, 50, 50, 4.0) +
           90.0 * test::gaussBlob(u, v, 110, 50, 4.0);
  });
  const auto foundAt = [](const KeypointVector& kps, double u, double v) {
    double dist = 0.0;
    return nearest(kps, u, v, &dist) != nullptr && dist < 1.0;
  };
  for (int polarity : {0, 1, -1}) {
    SiftParams p;
    p.polarity = polarity;
    Fixture f(p);
    f.run(img);
    EXPECT_EQ(foundAt(*f.kps, 50, 50), polarity >= 0) << "dark blob, polarity " << polarity;
    EXPECT_EQ(foundAt(*f.kps, 110, 50), polarity <= 0) << "bright blob, polarity " << polarity;
  }
}

TEST(Sift, ExtraFirstOctaveLayersFindFinerScalesWithoutUpsampling) {
  // Default ladder: DoG layers 1..3 of octave 0 are sigma 2.0 .. 3.2 (refined down to ~1.45);
  // two extra layers add 1.27 and 1.6.
  const double sigma_b = 1.4;
  SiftParams p;
  p.first_octave_extra_layers = 2;
  Fixture fine(p);
  double dist = 0.0;
  const Keypoint* k = smallBlobKeypoint(fine, sigma_b, &dist);
  ASSERT_NE(k, nullptr);
  EXPECT_LT(dist, 0.3);
  EXPECT_EQ(k->octave, 0);
  EXPECT_LE(k->layer, 0);
  EXPECT_NEAR(static_cast<double>(k->scale) / sigma_b, 1.0, 0.2);
  SiftParams p0;
  p0.first_octave_extra_layers = 0;
  Fixture coarse(p0);
  const Keypoint* c = smallBlobKeypoint(coarse, sigma_b, &dist);
  if (c != nullptr) {
    EXPECT_GE(c->scale, 1.43f);
  }
  p.first_octave_extra_layers = 3;
  EXPECT_EQ(SiftDetector::checkParams(p).code(), StatusCode::kInvalidArgument);
  p.first_octave_extra_layers = 0;
  p.polarity = 2;
  EXPECT_EQ(SiftDetector::checkParams(p).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace signloc
