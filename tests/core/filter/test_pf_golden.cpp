// Seed determinism across architectures: a fixed, seeded scenario (uniform init, prediction
// from both odometry sources, multi-beacon multi-solution corrections, both resampling methods,
// augmented-MCL injection, estimates) must end in the same particle set, bit for bit, on
// x86-64, aarch64 and armhf. The expected hash was generated on the x86-64 host and committed;
// the cross presets run this test under qemu-user.
//
// The scenario's inputs are computed with deterministic_math.hpp too (libm could differ per
// platform).
#include <gtest/gtest.h>

#include <cinttypes>
#include <cmath>
#include <cstring>
#include <memory>

#include "signloc/filter/particle_filter.hpp"
#include "signloc/math/deterministic_math.hpp"

namespace signloc {
namespace {

std::uint64_t mix(std::uint64_t h, std::uint64_t word) {
  for (int b = 0; b < 8; ++b) {
    h ^= (word >> (8 * b)) & 0xffu;
    h *= 0x100000001b3ULL;
  }
  return h;
}
std::uint64_t mixD(std::uint64_t h, double d) {
  std::uint64_t u;
  std::memcpy(&u, &d, sizeof u);
  return mix(h, u);
}

bool sees(const PolarPose& p) {
  const double view = det::wrapAngle(p.bearing_rad + det::kPi - p.heading_rad);
  return p.range_m < 20.0 && std::fabs(p.bearing_rad) < 1.3 && std::fabs(view) < 0.6;
}

std::uint64_t runScenario(ResampleMethod method, std::uint64_t seed, bool uniform_init) {
  const Pose2 map[3] = {{0.0, 0.0, 0.0}, {4.0, 5.0, -2.0}, {-5.0, 3.0, -0.6}};
  auto pf = std::make_unique<ParticleFilter>();
  ParticleFilterConfig c;
  c.num_particles = 500;
  c.seed = seed;
  c.resample_method = method;
  c.likelihood_floor = 1e-4;
  c.alpha_slow = 0.02;
  c.alpha_fast = 0.3;
  c.injection_region = {-8.0, -8.0, 8.0, 8.0};
  c.sigma_range_m = 0.3, c.sigma_bearing_rad = 0.15, c.sigma_heading_rad = 0.15;
  EXPECT_TRUE(pf->configure(c).isOk());
  // Truth: 3 m in front of sign A, looking at it.
  Pose2 truth{3.0, 0.5, det::wrapAngle(det::kPi - 0.1)};
  if (uniform_init) {
    EXPECT_TRUE(pf->initUniform(c.injection_region).isOk());
  } else {
    EXPECT_TRUE(pf->initAtPose(truth, 0.5, 0.2).isOk());
  }
  std::uint64_t h = 0xcbf29ce484222325ULL;
  FilterEstimate e;
  int corrections = 0;
  for (int k = 0; k < 40; ++k) {
    const double v = 0.3;
    const double w = (k / 10) % 2 == 0 ? 0.15 : -0.15;
    const double dt = 0.1;
    double s;
    double cy;
    det::detSinCos(truth.yaw_rad, &s, &cy);
    truth.x_m += v * dt * cy;
    truth.y_m += v * dt * s;
    truth.yaw_rad = det::wrapAngle(truth.yaw_rad + w * dt);
    const OdometrySource src = (k / 5) % 2 == 0 ? OdometrySource::kWheel : OdometrySource::kVisual;
    EXPECT_TRUE(pf->predictDt(v, w, dt, src).isOk());
    for (const Pose2& b : map) {
      const PolarPose p = detPolarOf(truth, b);
      if (!sees(p)) continue;
      const PolarPose sols[2] = {p, {p.range_m * 1.01, -p.bearing_rad, -p.heading_rad}};
      auto r = pf->correct(map, sols);
      EXPECT_TRUE(r.isOk());
      h = mixD(h, r.value().log_mean_likelihood);
      ++corrections;
    }
    h = mix(h, pf->resampleIfNeeded() ? 1u : 0u);
    if (k % 10 == 9) {
      EXPECT_TRUE(pf->estimate(&e).isOk());
      h = mixD(mixD(mixD(h, e.mean.pose.x_m), e.mode.pose.y_m), e.mode.covariance(2, 2));
    }
  }
  EXPECT_GT(corrections, 20);
  EXPECT_GT(pf->counters().resamples, 0u);
  h = mix(h, pf->stateHash());
  h = mix(h, pf->rng().nextU64());
  h = mix(h, pf->counters().injected_particles);
  return h;
}

TEST(ParticleFilterGolden, SeededScenarioIsBitIdenticalAcrossArchitectures) {
  const std::uint64_t multinomial = runScenario(ResampleMethod::kMultinomial, 2024, true);
  const std::uint64_t systematic = runScenario(ResampleMethod::kSystematic, 2025, false);
  // Same seed, same bits within one run too.
  EXPECT_EQ(runScenario(ResampleMethod::kMultinomial, 2024, true), multinomial);
  std::printf("golden hashes: multinomial 0x%016" PRIx64 "ULL systematic 0x%016" PRIx64 "ULL\n",
              multinomial, systematic);
  EXPECT_EQ(multinomial, 0xd457aa99a99c006fULL);
  EXPECT_EQ(systematic, 0xaee6f575e1f73923ULL);
}

TEST(ParticleFilterGolden, RngAndDetMathSequencesAreFixed) {
  Rng rng(123);
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (int i = 0; i < 10000; ++i) {
    h = mix(h, rng.nextU64());
    h = mixD(h, rng.normal());
    const double x = rng.uniform(-20.0, 20.0);
    double s;
    double c;
    det::detSinCos(x, &s, &c);
    h = mixD(mixD(mixD(h, s), c), det::detAtan2(x, rng.uniform(-5.0, 5.0)));
    h = mixD(mixD(h, det::detExp(x)), det::detLog(std::fabs(x) + 1e-3));
    h = mix(h, static_cast<std::uint64_t>(
                   static_cast<std::int64_t>(det::detAtan2f(static_cast<float>(x), 1.5f) * 1e6f)));
  }
  std::printf("golden rng/det-math hash: 0x%016" PRIx64 "ULL\n", h);
  EXPECT_EQ(h, 0xfc78e7c6c60b809bULL);
}

}  // namespace
}  // namespace signloc
