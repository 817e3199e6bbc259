// GroundVisualOdometry on frames rendered here from a procedural ground (value noise, three
// octaves): known robot motions -> (v, omega); textureless ground, too-fast motion, a dropped
// frame and a gap are detected; no heap allocation per frame.
#include "signloc/odometry/ground_visual_odometry.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "alloc_counter.hpp"

namespace signloc::odometry {
namespace {

std::uint32_t hash2(std::int64_t x, std::int64_t y) {
  std::uint64_t h = static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ull ^
                    (static_cast<std::uint64_t>(y) + 0x632BE59BD9B4E019ull) * 0xC2B2AE3D27D4EB4Full;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 32;
  return static_cast<std::uint32_t>(h);
}

/// Bilinear value noise with cells of `cell_m`, in [0, 1).
double valueNoise(double x_m, double y_m, double cell_m) {
  const double x = x_m / cell_m, y = y_m / cell_m;
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  const double tx = x - fx, ty = y - fy;
  const auto n = [](std::int64_t a, std::int64_t b) { return (hash2(a, b) & 0xFFFF) / 65536.0; };
  const double top = n(ix, iy) * (1 - tx) + n(ix + 1, iy) * tx;
  const double bot = n(ix, iy + 1) * (1 - tx) + n(ix + 1, iy + 1) * tx;
  return top * (1 - ty) + bot * ty;
}

double groundGray(double x_m, double y_m) {
  return 128.0 + 90.0 * (valueNoise(x_m, y_m, 0.004) - 0.5) +
         50.0 * (valueNoise(x_m, y_m, 0.011) - 0.5) + 30.0 * (valueNoise(x_m, y_m, 0.031) - 0.5);
}

GroundVoConfig testConfig() {
  GroundVoConfig c;
  c.camera.x_m = 0.25;
  c.camera.y_m = 0.0;
  c.camera.height_m = 0.2;
  return c;
}

/// Renders the camera's view with the robot at (x, y, yaw) in the map (the header's frames).
/// `contrast` 0 = a uniform ground; `noise` adds a per-pixel pattern from `seed`.
void render(const GroundCameraModel& m, double x, double y, double yaw, std::vector<std::uint8_t>* px,
            double contrast = 1.0, int seed = 0) {
  px->assign(static_cast<std::size_t>(m.width) * m.height, 0);
  for (int v = 0; v < m.height; ++v)
    for (int u = 0; u < m.width; ++u) {
      const double qf = -(v - m.cy_px) * m.height_m / m.fy_px;
      const double ql = -(u - m.cx_px) * m.height_m / m.fx_px;
      const double rx = m.x_m + std::cos(m.yaw_rad) * qf - std::sin(m.yaw_rad) * ql;
      const double ry = m.y_m + std::sin(m.yaw_rad) * qf + std::cos(m.yaw_rad) * ql;
      const double gx = x + std::cos(yaw) * rx - std::sin(yaw) * ry;
      const double gy = y + std::sin(yaw) * rx + std::cos(yaw) * ry;
      double g = 128.0 + contrast * (groundGray(gx, gy) - 128.0);
      if (seed != 0) g += 2.0 * ((hash2(u + 1000 * seed, v) & 0xFF) / 128.0 - 1.0);
      (*px)[static_cast<std::size_t>(v) * m.width + u] =
          static_cast<std::uint8_t>(std::lround(std::fmin(255.0, std::fmax(0.0, g))));
    }
}

GrayView view(const GroundCameraModel& m, const std::vector<std::uint8_t>& px) {
  return GrayView(px.data(), m.width, m.height);
}

constexpr std::int64_t kPeriodNs = 33333333;  // 30 Hz

TEST(GroundVisualOdometry, StraightAndTurningMotionGiveTheRobotVelocities) {
  auto vo = std::make_unique<GroundVisualOdometry>();
  ASSERT_TRUE(vo->configure(testConfig()).isOk());
  const GroundCameraModel& m = vo->config().camera;
  std::vector<std::uint8_t> px;
  struct Motion {
    double v_mps, omega_radps;
  };
  const Motion motions[] = {{0.0, 0.0}, {0.45, 0.0}, {0.6, 0.1}, {0.2, -0.3}, {0.0, 0.6},
                            {-0.3, 0.0}};
  double x = 1.0, y = 2.0, yaw = 0.3;
  double turned_rad = 0.0, estimated_rad = 0.0, driven_m = 0.0, estimated_m = 0.0;
  render(m, x, y, yaw, &px);
  std::int64_t t = 0;
  ASSERT_EQ(vo->update(view(m, px), t).verdict, GroundVoVerdict::kFirstFrame);
  for (const Motion& mo : motions) {
    for (int k = 0; k < 3; ++k) {
      const double dt = kPeriodNs * 1e-9;
      // Exact arc over dt (unicycle).
      const double dth = mo.omega_radps * dt;
      const double chord = std::fabs(dth) > 1e-12 ? 2.0 * mo.v_mps / mo.omega_radps * std::sin(0.5 * dth)
                                                  : mo.v_mps * dt;
      x += chord * std::cos(yaw + 0.5 * dth);
      y += chord * std::sin(yaw + 0.5 * dth);
      yaw += dth;
      t += kPeriodNs;
      render(m, x, y, yaw, &px);
      const GroundVoEstimate e = vo->update(view(m, px), t);
      ASSERT_TRUE(e.ok()) << toString(e.verdict) << " v=" << mo.v_mps << " w=" << mo.omega_radps
                          << " peak " << e.min_peak;
      EXPECT_NEAR(e.velocity.v_mps, mo.v_mps, 0.01 + 0.01 * std::fabs(mo.v_mps));
      EXPECT_NEAR(e.velocity.omega_radps, mo.omega_radps, 0.06);  // 0.002 rad per frame
      turned_rad += mo.omega_radps * dt;
      estimated_rad += e.velocity.omega_radps * e.dt_s;
      driven_m += mo.v_mps * dt;
      estimated_m += e.velocity.v_mps * e.dt_s;
      EXPECT_NEAR(e.lateral_mps, 0.0, 0.03);  // the rigid fit alone (diagnostic)
      EXPECT_GT(e.min_peak, 0.3);
      EXPECT_GT(e.v_sigma_mps, 0.0);
      EXPECT_GT(e.omega_sigma_radps, 0.0);
    }
  }
  EXPECT_EQ(vo->acceptedCount(), 18u);
  // Integrated over the 18 frames: the heading and the distance.
  EXPECT_NEAR(estimated_rad, turned_rad, 0.004);
  EXPECT_NEAR(estimated_m, driven_m, 0.002);
}

TEST(GroundVisualOdometry, HeightBumpsAreInTheUncertainty) {
  GroundVoConfig c = testConfig();
  c.height_sigma_m = 0.01;  // 5 % of 0.2 m
  auto vo = std::make_unique<GroundVisualOdometry>();
  ASSERT_TRUE(vo->configure(c).isOk());
  const GroundCameraModel& m = vo->config().camera;
  std::vector<std::uint8_t> px;
  render(m, 0.0, 0.0, 0.0, &px);
  (void)vo->update(view(m, px), 0);
  render(m, 0.02, 0.0, 0.0, &px);
  const GroundVoEstimate e = vo->update(view(m, px), 40000000);  // 0.5 m/s
  ASSERT_TRUE(e.ok());
  EXPECT_NEAR(e.velocity.v_mps, 0.5, 0.01);
  EXPECT_GE(e.v_sigma_mps, 0.5 * 0.05);  // the scale term alone
  EXPECT_LT(e.v_sigma_mps, 0.5 * 0.05 + 0.01);
}

TEST(GroundVisualOdometry, TexturelessGroundIsRejected) {
  auto vo = std::make_unique<GroundVisualOdometry>();
  ASSERT_TRUE(vo->configure(testConfig()).isOk());
  const GroundCameraModel& m = vo->config().camera;
  std::vector<std::uint8_t> px;
  // A uniform ground with sensor noise only: below the texture figure.
  render(m, 0.0, 0.0, 0.0, &px, 0.0, 1);
  (void)vo->update(view(m, px), 0);
  render(m, 0.01, 0.0, 0.0, &px, 0.0, 2);
  GroundVoEstimate e = vo->update(view(m, px), kPeriodNs);
  EXPECT_EQ(e.verdict, GroundVoVerdict::kTextureless) << e.min_texture_gray;
  // Faint texture above the threshold but buried in independent noise: no correlation peak.
  GroundVoConfig c = testConfig();
  c.min_texture_gray = 0.0;
  ASSERT_TRUE(vo->configure(c).isOk());
  render(m, 0.0, 0.0, 0.0, &px, 0.0, 3);
  (void)vo->update(view(m, px), 0);
  render(m, 0.01, 0.0, 0.0, &px, 0.0, 4);
  e = vo->update(view(m, px), kPeriodNs);
  EXPECT_EQ(e.verdict, GroundVoVerdict::kWeakPeak) << e.min_peak;
  EXPECT_LT(e.min_peak, c.min_peak);
}

TEST(GroundVisualOdometry, TooFastMotionIsRejected) {
  auto vo = std::make_unique<GroundVisualOdometry>();
  ASSERT_TRUE(vo->configure(testConfig()).isOk());
  const GroundCameraModel& m = vo->config().camera;
  std::vector<std::uint8_t> px;
  for (const double step_m : {0.045, 0.06, 0.1}) {  // 27, 36, 60 px at 1.67 mm / px
    vo->reset();
    render(m, 0.0, 0.0, 0.0, &px);
    (void)vo->update(view(m, px), 0);
    render(m, step_m, 0.0, 0.0, &px);
    const GroundVoEstimate e = vo->update(view(m, px), kPeriodNs);
    EXPECT_FALSE(e.ok()) << step_m << " m: v " << e.velocity.v_mps;
    EXPECT_TRUE(e.verdict == GroundVoVerdict::kTooFast || e.verdict == GroundVoVerdict::kWeakPeak ||
                e.verdict == GroundVoVerdict::kInconsistent)
        << toString(e.verdict);
  }
}

TEST(GroundVisualOdometry, DroppedFrameIsDetectedAndBridged) {
  auto vo = std::make_unique<GroundVisualOdometry>();
  ASSERT_TRUE(vo->configure(testConfig()).isOk());
  const GroundCameraModel& m = vo->config().camera;
  std::vector<std::uint8_t> px;
  const double v = 0.3, dt = kPeriodNs * 1e-9;
  for (int k = 0; k < 6; ++k) {
    if (k == 3) continue;  // frame 3 lost
    render(m, v * dt * k, 0.0, 0.0, &px);
    const GroundVoEstimate e = vo->update(view(m, px), kPeriodNs * k);
    if (k == 0) continue;
    ASSERT_TRUE(e.ok()) << k;
    EXPECT_EQ(e.after_drop, k == 4);
    EXPECT_NEAR(e.velocity.v_mps, v, 0.01);
  }
  EXPECT_EQ(vo->droppedFrameCount(), 1u);
  // A gap longer than max_dt_s restarts: no velocity across it.
  render(m, 1.0, 0.0, 0.0, &px);
  EXPECT_EQ(vo->update(view(m, px), kPeriodNs * 5 + 500000000).verdict, GroundVoVerdict::kGap);
  render(m, 1.0 + v * dt, 0.0, 0.0, &px);
  EXPECT_TRUE(vo->update(view(m, px), kPeriodNs * 6 + 500000000).ok());
}

// Phase correlation measures a patch shift modulo the 64 px patch, and within max_dt_s the
// ground can move much further (0.6 m/s x 0.25 s = 90 px at 1.67 mm / px): after a long
// interval (lost frames) at speed, a frame whose shift may alias (>= 64 - max_shift_px = 44 px
// at the acceleration bound) restarts (kGap) instead of giving a small wrong velocity.
TEST(GroundVisualOdometry, LongIntervalsAtSpeedRestartInsteadOfAliasing) {
  auto vo = std::make_unique<GroundVisualOdometry>();
  ASSERT_TRUE(vo->configure(testConfig()).isOk());
  const GroundCameraModel& m = vo->config().camera;
  const double px_m = m.height_m / m.fx_px, dt = kPeriodNs * 1e-9;
  std::vector<std::uint8_t> px;
  int accepted = 0, restarted = 0;
  for (const double v : {-0.3, 0.15, 0.6, 0.8})
    for (const std::int64_t gap_ns : {100000000, 200000000, 240000000})
      for (const double turn_rad : {0.0, 0.03}) {
        vo->reset();
        double x = 0.17 * gap_ns * 1e-9 + 3.0 * v;  // a new place each time
        for (int k = 0; k < 2; ++k) {  // at speed v
          render(m, x + v * dt * k, 0.1, 0.0, &px);
          (void)vo->update(view(m, px), kPeriodNs * k);
        }
        x += v * dt;
        const double dx = v * gap_ns * 1e-9;
        render(m, x + dx, 0.1, turn_rad, &px);
        const GroundVoEstimate e = vo->update(view(m, px), kPeriodNs + gap_ns);
        const double shift_px = std::fabs(dx) / px_m;
        if (e.ok()) {
          ++accepted;
          EXPECT_NEAR(e.velocity.v_mps * e.dt_s, dx, 0.005) << v << " m/s over " << gap_ns;
        }
        if (shift_px >= 44.0) {
          EXPECT_EQ(e.verdict, GroundVoVerdict::kGap) << shift_px << " px";
        }
        if (e.verdict == GroundVoVerdict::kGap) ++restarted;
      }
  EXPECT_GT(accepted, 0);  // the short, slow intervals are bridged
  EXPECT_GT(restarted, 0);
}

TEST(GroundVisualOdometry, BadFramesAndConfigurationsAreReported) {
  auto vo = std::make_unique<GroundVisualOdometry>();
  GroundVoConfig c = testConfig();
  c.camera.width = 200;
  EXPECT_EQ(vo->configure(c).code(), StatusCode::kOutOfRange);
  c = testConfig();
  c.camera.height_m = 0.0;
  EXPECT_EQ(vo->configure(c).code(), StatusCode::kInvalidArgument);
  c = testConfig();
  c.camera.fx_px = std::nan("");
  EXPECT_EQ(vo->configure(c).code(), StatusCode::kInvalidArgument);
  c = testConfig();
  c.max_shift_px = 40.0;
  EXPECT_EQ(vo->configure(c).code(), StatusCode::kInvalidArgument);
  ASSERT_TRUE(vo->configure(testConfig()).isOk());
  std::vector<std::uint8_t> small(100 * 100, 128);
  EXPECT_EQ(vo->update(GrayView(small.data(), 100, 100), 0).verdict, GroundVoVerdict::kBadFrame);
  const GroundCameraModel& m = vo->config().camera;
  std::vector<std::uint8_t> px;
  render(m, 0.0, 0.0, 0.0, &px);
  (void)vo->update(view(m, px), 1000);
  EXPECT_EQ(vo->update(view(m, px), 1000).verdict, GroundVoVerdict::kBadFrame);  // same time
}

TEST(GroundVisualOdometry, NoHeapAllocationPerFrame) {
  auto vo = std::make_unique<GroundVisualOdometry>();
  ASSERT_TRUE(vo->configure(testConfig()).isOk());
  const GroundCameraModel& m = vo->config().camera;
  std::vector<std::uint8_t> a, b;
  render(m, 0.0, 0.0, 0.0, &a);
  render(m, 0.01, 0.0, 0.01, &b);
  GroundVoEstimate e;
  SIGNLOC_EXPECT_NO_ALLOCATIONS(e = vo->update(view(m, a), 0); e = vo->update(view(m, b), kPeriodNs);
                                e = vo->update(view(m, a), 2 * kPeriodNs));
  EXPECT_TRUE(e.ok());
}

TEST(GroundVisualOdometry, SubPixelShiftsAreUnbiased) {
  auto vo = std::make_unique<GroundVisualOdometry>();
  ASSERT_TRUE(vo->configure(testConfig()).isOk());
  const GroundCameraModel& m = vo->config().camera;
  std::vector<std::uint8_t> px;
  const double mpp = 0.2 / 120.0;
  for (double s = 0.0; s <= 2.01; s += 0.1) {
    vo->reset();
    render(m, 0.0, 0.0, 0.0, &px);
    (void)vo->update(view(m, px), 0);
    render(m, s * mpp, 0.0, 0.0, &px);
    const GroundVoEstimate e = vo->update(view(m, px), 1000000000/10);
    ASSERT_TRUE(e.ok());
    EXPECT_NEAR(e.velocity.v_mps * 0.1 / mpp, s, 0.025) << "shift " << s << " px";
  }
}
}  // namespace
}  // namespace signloc::odometry
