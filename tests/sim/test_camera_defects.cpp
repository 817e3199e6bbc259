// Camera defects and scene effects of the simulator (sim/camera_defects.hpp): each scenario key
// shows its physical effect on a small frame.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "signloc/sim/camera_defects.hpp"
#include "signloc/sim/occlusion_stats.hpp"
#include "signloc/sim/renderer.hpp"
#include "signloc/sim/scenario.hpp"
#include "signloc/sim/simulator.hpp"

namespace signloc::sim {
namespace {

constexpr double kFx = 300.0;
constexpr int kW = 240, kH = 180;

/// One sign 3 m straight ahead of a camera on the robot's axis (no offset, no tilt, no
/// distortion); the ideal camera of a 240 x 180 frame.
Scenario testScenario() {
  Scenario s;
  s.name = "defects";
  s.motion.sample_rate_hz = 1000.0;
  s.camera.width = kW;
  s.camera.height = kH;
  s.camera.fx = s.camera.fy = kFx;
  s.camera.cx = (kW - 1) * 0.5;
  s.camera.cy = (kH - 1) * 0.5;
  s.camera.x_m = 0.0;
  s.camera.z_m = 0.9;
  s.signs.push_back(SignPlacement{3.0, 0.0, 0.9, M_PI});
  s.camera_defects.enabled = true;
  s.camera_defects.sensor.white_exposure_s = 0.02;
  return s;
}

/// The robot at the origin turning in place at omega (heading 0 at t_mid_s), or still.
SimulationResult turningRun(const Scenario& s, double omega_radps, double t_mid_s) {
  SimulationResult r;
  const double dt = 1.0 / s.motion.sample_rate_hz;
  for (int i = 0; i <= 5000; ++i) {
    TruthSample t;
    t.t_s = i * dt;
    t.theta_rad = omega_radps * (t.t_s - t_mid_s);
    t.pose = Pose2{0.0, 0.0, t.theta_rad};
    t.omega_radps = omega_radps;
    r.truth.push_back(t);
  }
  r.duration_s = 5.0;
  return r;
}

std::vector<double> renderFrame(const Scenario& s, const SimulationResult& run, double t0_s,
                               DefectCameraRenderer::FrameInfo* info = nullptr,
                               std::uint64_t seed = 7) {
  const SignSpec spec;
  DefectCameraRenderer r(spec, s, run, 128.0);
  std::vector<std::uint8_t> px(static_cast<std::size_t>(kW) * kH);
  FrameRequest q;
  q.camera = intrinsicsOf(s.camera);
  q.exposure_start_s = t0_s;
  q.noise_seed = seed;
  std::string why;
  EXPECT_TRUE(r.render(q, MutableGrayView(px.data(), kW, kH), &why)) << why;
  if (info) *info = r.lastFrame();
  return std::vector<double>(px.begin(), px.end());
}

std::vector<double> row(const std::vector<double>& img, int v) {
  return std::vector<double>(img.begin() + v * kW, img.begin() + (v + 1) * kW);
}

/// `a` convolved with a centred box of length L pixels (linear interpolation, 40 samples).
std::vector<double> boxBlur(const std::vector<double>& a, double L) {
  std::vector<double> out(a.size());
  for (std::size_t u = 0; u < a.size(); ++u) {
    double acc = 0.0;
    for (int k = 0; k < 40; ++k) {
      const double x = std::clamp(static_cast<double>(u) + (k + 0.5) / 40.0 * L - 0.5 * L, 0.0,
                                  static_cast<double>(a.size() - 1));
      const auto i = std::min(static_cast<std::size_t>(x), a.size() - 2);
      const double f = x - static_cast<double>(i);
      acc += (1.0 - f) * a[i] + f * a[i + 1];
    }
    out[u] = acc / 40.0;
  }
  return out;
}

/// Box length (0.1 px steps) that best turns `sharp` into `blurred` (least squares).
double fittedBlurLength(const std::vector<double>& sharp, const std::vector<double>& blurred) {
  double best_l = 0.0, best = 1e30;
  for (double L = 0.0; L <= 12.0; L += 0.1) {
    const std::vector<double> b = boxBlur(sharp, L);
    double e = 0.0;
    for (std::size_t i = 0; i < b.size(); ++i) e += (b[i] - blurred[i]) * (b[i] - blurred[i]);
    if (e < best) {
      best = e;
      best_l = L;
    }
  }
  return best_l;
}

/// Centroid of |I - background| of a row (where the sign's content sits).
double rowCentroid(const std::vector<double>& r) {
  double s = 0.0, su = 0.0;
  for (std::size_t u = 0; u < r.size(); ++u) {
    const double w = std::fabs(r[u] - 128.0);
    s += w;
    su += w * static_cast<double>(u);
  }
  return su / s;
}

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

TEST(CameraDefects, MotionBlurLengthIsTurnRateTimesExposureTimesFocalLength) {
  Scenario s = testScenario();
  const double omega = 0.6, exposure = 0.02, t_mid = 1.0;
  s.camera_defects.exposure.exposure_s = exposure;
  const SimulationResult turning = turningRun(s, omega, t_mid);
  const std::vector<double> blurred = renderFrame(s, turning, t_mid - 0.5 * exposure);
  // The same instant with an instantaneous shutter (white_exposure_s scales 1:1 either way).
  Scenario sharp_s = s;
  sharp_s.camera_defects.exposure.exposure_s = 0.0;
  const std::vector<double> sharp = renderFrame(sharp_s, turning, t_mid);
  const double expected_px = omega * exposure * kFx;  // 3.6 px
  for (int v : {kH / 2 - 10, kH / 2 + 5}) {
    const double L = fittedBlurLength(row(sharp, v), row(blurred, v));
    EXPECT_NEAR(L, expected_px, 0.1 * expected_px) << "row " << v;
  }
  // Still robot: no blur at all.
  const SimulationResult still = turningRun(s, 0.0, t_mid);
  EXPECT_EQ(renderFrame(s, still, t_mid), renderFrame(sharp_s, still, t_mid));
}

TEST(CameraDefects, RollingShutterShearsByTurnRateTimesLineTime) {
  Scenario s = testScenario();
  const double omega = 0.6, line_s = 100e-6, t0 = 1.0;
  s.camera_defects.sensor.line_readout_s = line_s;
  const SimulationResult turning = turningRun(s, omega, t0);
  const std::vector<double> rs = renderFrame(s, turning, t0);
  Scenario global = s;
  global.camera_defects.sensor.line_readout_s = 0.0;
  const std::vector<double> gs = renderFrame(global, turning, t0);
  const int va = kH / 2 - 20, vb = kH / 2 + 20;
  const double shift_a = rowCentroid(row(rs, va)) - rowCentroid(row(gs, va));
  const double shift_b = rowCentroid(row(rs, vb)) - rowCentroid(row(gs, vb));
  // Turning left (omega > 0) moves the scene right in the image as time goes on.
  const double expected_px = omega * kFx * line_s * (vb - va);  // 0.72 px
  EXPECT_NEAR(shift_b - shift_a, expected_px, 0.1 * expected_px);
}

TEST(CameraDefects, AutoExposureFollowsALightDropWithItsLag) {
  Scenario s = testScenario();
  s.signs.clear();  // a uniform scene
  ExposureSpec& x = s.camera_defects.exposure;
  x.auto_exposure = true;
  x.target_gray = 100.0;
  x.time_constant_s = 0.3;
  x.delay_frames = 2;
  x.max_exposure_s = 0.1;
  s.scene.illumination.dusk_start_s = 1.0;
  s.scene.illumination.dusk_duration_s = 1e-3;
  s.scene.illumination.dusk_factor = 0.5;
  const SimulationResult still = turningRun(s, 0.0, 0.0);
  const SignSpec spec;
  DefectCameraRenderer r(spec, s, still, 128.0);
  std::vector<std::uint8_t> px(static_cast<std::size_t>(kW) * kH);
  std::vector<DefectCameraRenderer::FrameInfo> info;
  for (int k = 0; k < 40; ++k) {  // 10 Hz for 4 s
    FrameRequest q;
    q.camera = intrinsicsOf(s.camera);
    q.exposure_start_s = 0.1 * k;
    ASSERT_TRUE(r.render(q, MutableGrayView(px.data(), kW, kH), nullptr));
    info.push_back(r.lastFrame());
  }
  EXPECT_NEAR(info[9].mean_gray, 100.0, 2.0);                  // settled before the drop
  EXPECT_NEAR(info[11].mean_gray, 50.0, 2.0);                  // the light halves at t = 1 s
  EXPECT_DOUBLE_EQ(info[12].exposure_s, info[10].exposure_s);  // 2 frames of register delay
  EXPECT_LT(info[14].mean_gray, 80.0);                         // still catching up (lag)
  EXPECT_NEAR(info[39].mean_gray, 100.0, 2.0);                 // settled again
  EXPECT_NEAR(info[39].exposure_s / info[9].exposure_s, 2.0, 0.05);
}

TEST(CameraDefects, AutoExposureSpendsExposureTimeThenGain) {
  Scenario s = testScenario();
  s.signs.clear();
  ExposureSpec& x = s.camera_defects.exposure;
  x.auto_exposure = true;
  x.target_gray = 100.0;
  x.max_exposure_s = 0.01;  // the settled EV (0.0156 s) needs gain 1.56
  DefectCameraRenderer::FrameInfo info;
  (void)renderFrame(s, turningRun(s, 0.0, 0.0), 0.5, &info);
  EXPECT_DOUBLE_EQ(info.exposure_s, 0.01);
  EXPECT_NEAR(info.gain, 0.02 * 100.0 / 128.0 / 0.01, 1e-9);
}

TEST(CameraDefects, ShotAndReadNoiseHaveTheirVariance) {
  Scenario s = testScenario();
  s.signs.clear();
  SensorSpec& sen = s.camera_defects.sensor;
  sen.full_well_e = 2000.0;
  sen.read_noise_e = 10.0;
  s.camera_defects.exposure.exposure_s = 0.02;  // = white_exposure_s: gray = reflectance
  const double e = 128.0 / 255.0 * sen.full_well_e;
  const std::vector<double> img1 = renderFrame(s, turningRun(s, 0.0, 0.0), 0.5);
  const double m1 = mean(img1);
  double var1 = 0.0;
  for (double p : img1) var1 += (p - m1) * (p - m1);
  var1 /= static_cast<double>(img1.size());
  const double dn1 = 255.0 / sen.full_well_e;
  const double expected1 = (e + sen.read_noise_e * sen.read_noise_e) * dn1 * dn1 + 1.0 / 12.0;
  EXPECT_NEAR(m1, 128.0, 0.5);
  EXPECT_NEAR(var1, expected1, 0.1 * expected1);
}

TEST(CameraDefects, QuantisationRoundsTheSignalToEightBits) {
  Scenario s = testScenario();
  s.signs.clear();
  s.camera_defects.exposure.exposure_s = 0.02 * 100.4 / 128.0;  // flat field of 100.4 gray
  const std::vector<double> img = renderFrame(s, turningRun(s, 0.0, 0.0), 0.5);
  for (double p : img) ASSERT_EQ(p, 100.0);
}

TEST(CameraDefects, VignettingDimsTheCornersByItsFraction) {
  Scenario s = testScenario();
  s.signs.clear();
  s.camera_defects.sensor.vignetting_corner = 0.4;
  const std::vector<double> img = renderFrame(s, turningRun(s, 0.0, 0.0), 0.5);
  const double centre = img[(kH / 2) * kW + kW / 2];
  EXPECT_NEAR(img[0] / centre, 0.6, 0.02);
  EXPECT_NEAR(img[kW * kH - 1] / centre, 0.6, 0.02);
}

TEST(CameraDefects, DefocusBlursByTheThinLensCircle) {
  OpticsSpec o;
  o.aperture_mm = 2.0;
  o.focus_distance_m = 1.0;
  EXPECT_NEAR(defocusDiameterPx(o, 500.0, 4.0), 2e-3 * 500.0 * 0.75, 1e-12);
  EXPECT_DOUBLE_EQ(defocusDiameterPx(o, 500.0, 1.0), 0.0);
  Scenario s = testScenario();
  const SimulationResult still = turningRun(s, 0.0, 0.0);
  const std::vector<double> sharp = renderFrame(s, still, 0.5);
  s.camera_defects.optics.aperture_mm = 20.0;  // 20 mm at 1 m focus: 4 px at 3 m
  s.camera_defects.optics.focus_distance_m = 1.0;
  const std::vector<double> blurred = renderFrame(s, still, 0.5);
  auto maxStep = [](const std::vector<double>& r) {
    double m = 0.0;
    for (std::size_t i = 1; i < r.size(); ++i) m = std::max(m, std::fabs(r[i] - r[i - 1]));
    return m;
  };
  EXPECT_LT(maxStep(row(blurred, kH / 2)), 0.5 * maxStep(row(sharp, kH / 2)));
}

TEST(CameraDefects, ShadeDuskAndGradientScaleTheLight) {
  IlluminationSpec il;
  il.dusk_start_s = 10.0;
  il.dusk_duration_s = 10.0;
  il.dusk_factor = 0.2;
  il.shade_regions.push_back(ShadeRegion{5.0, 0.0, 1.0, 0.5});
  EXPECT_DOUBLE_EQ(sceneLight(il, 5.0, 0.0, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(sceneLight(il, 15.0, 0.0, 0.0), 0.6);
  EXPECT_DOUBLE_EQ(sceneLight(il, 30.0, 5.5, 0.0), 0.1);
  // A sign in shade: its white disc is dimmed, the lit surroundings are not.
  Scenario s = testScenario();
  const SimulationResult still = turningRun(s, 0.0, 0.0);
  const std::vector<double> lit = renderFrame(s, still, 0.5);
  s.scene.illumination.shade_regions.push_back(ShadeRegion{3.0, 0.0, 0.5, 0.4});
  const std::vector<double> shaded = renderFrame(s, still, 0.5);
  const int white_px = (kH / 2) * kW + kW / 2 + 17;  // inside the white disc, right of the E
  EXPECT_NEAR(shaded[white_px] / lit[white_px], 0.4, 0.02);
  EXPECT_EQ(shaded[0], lit[0]);
  // The gradient across the frame.
  Scenario g = testScenario();
  g.signs.clear();
  g.scene.illumination.horizontal_gradient = 0.5;
  const std::vector<double> img = renderFrame(g, still, 0.5);
  EXPECT_NEAR(img[kW - 1] / img[0], 1.25 / 0.75, 0.02);
}

TEST(CameraDefects, AnOccluderCoversTheSignWhileItIsThere) {
  Scenario s = testScenario();
  s.scene.occluders.push_back(Occluder{1.5, 0.0, 0.3, 2.0, 30.0, 0.0, 0.0, 1.0, 2.0});
  const SimulationResult still = turningRun(s, 0.0, 0.0);
  const int centre = (kH / 2) * kW + kW / 2;
  EXPECT_EQ(renderFrame(s, still, 1.5)[centre], 30.0);  // in front of the E's centre
  EXPECT_NE(renderFrame(s, still, 0.5)[centre], 30.0);  // not yet there
  EXPECT_NE(renderFrame(s, still, 2.5)[centre], 30.0);  // gone
}

TEST(CameraDefects, OcclusionStatsCountThePlacesAPostCovers) {
  Scenario s = testScenario();
  // A: 0.3 m wide halfway to the sign over t in [1, 2): the whole E, seen 0.6 m wide at the sign.
  s.scene.occluders.push_back(Occluder{1.5, 0.0, 0.3, 2.0, 30.0, 0.0, 0.0, 1.0, 2.0});
  // B: 5 cm wide halfway, 8.5 cm aside: at the sign 0.12 ... 0.22 m from the centre, over the
  // disc (radius 0.25 m) beside the E (half width 0.08 m), always there.
  s.scene.occluders.push_back(Occluder{1.5, 0.085, 0.05, 2.0, 30.0});
  // C: behind the sign, wide: never in front of it.
  s.scene.occluders.push_back(Occluder{4.0, 0.0, 2.0, 2.0, 30.0});
  SimulationResult run = turningRun(s, 0.0, 0.0);
  for (const double t : {0.5, 1.5, 2.5}) {
    FrameSample f;
    f.exposure_start_s = t;
    f.T_map_cam = cameraPoseAt(s, run, t);
    f.signs = signsInView(s, f.T_map_cam);
    run.frames.push_back(f);
  }
  const SignViewOcclusionStats st = countSignViewOcclusion(SignSpec{}, s, run, 50.0 * M_PI / 180.0);
  EXPECT_EQ(st.e_ge_16.views, 3);  // E 24 px tall
  EXPECT_EQ(st.e_ge_16.over_disc, 3);
  EXPECT_EQ(st.e_ge_16.over_e, 1);
  EXPECT_EQ(st.e_ge_16.over_corner, 1);
  EXPECT_EQ(st.e_10_16.views, 0);
  // Beyond the view-angle limit: no views.
  EXPECT_EQ(countSignViewOcclusion(SignSpec{}, s, run, -1.0).e_ge_16.views, 0);
}

TEST(CameraDefects, AFaceJustInFrontOfTheLensHasAFootprintInTheImage) {
  // A person passing beside the camera: the billboard's far edge 0.1 m ahead, 5 m aside, i.e.
  // 50 normalised units out; short.yaml's lens (k1 -0.12, k2 0.05) takes that to ~1e10 px.
  SimCamera cam;
  cam.k1 = -0.12;
  cam.k2 = 0.05;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const SurfaceFootprint aside =
      rectangleFootprint(cam, R, Eigen::Vector3d(5.0, 0.0, 0.1), 0.5, 0.5);
  EXPECT_FALSE(aside.drawable);  // all of it beyond the image's right edge
  // The same distance ahead, 5.2 m wide from 0.1 m left of the axis: in the image and beyond.
  const SurfaceFootprint f = rectangleFootprint(cam, R, Eigen::Vector3d(2.5, 0.0, 0.1), 2.6, 0.5);
  ASSERT_TRUE(f.drawable);
  EXPECT_FALSE(f.fully_visible);
  EXPECT_GE(f.u0, 0);
  EXPECT_LE(f.u1, cam.width - 1);
  EXPECT_LE(f.u0, f.u1);
  EXPECT_EQ(f.u1, cam.width - 1);
  EXPECT_GE(f.v0, 0);
  EXPECT_LE(f.v1, cam.height - 1);
}

TEST(CameraDefects, DistractorsDifferFromTheSignWhereTheyShould) {
  const SignSpec spec;
  // R-6a: the bar crosses the white disc from upper left to lower right, the rest is the sign.
  EXPECT_GT(spec.grayAt(-0.12, 0.12), 200.0f);
  EXPECT_FLOAT_EQ(distractorGrayAt(spec, DistractorKind::kNoParking, -0.12, 0.12),
                  grayOf(spec.ring));
  EXPECT_FLOAT_EQ(distractorGrayAt(spec, DistractorKind::kNoParking, 0.12, 0.12),
                  spec.grayAt(0.12, 0.12));
  // No stopping: blue inside the ring, never the sign's white.
  EXPECT_LT(distractorGrayAt(spec, DistractorKind::kNoStopping, 0.12, 0.0), 100.0f);
  EXPECT_FLOAT_EQ(distractorGrayAt(spec, DistractorKind::kNoStopping, 0.3, 0.0), -1.0f);
  // EXIT: the sign's own E, without a ring, on a white plate.
  EXPECT_GT(distractorRadius(spec, DistractorKind::kTextE), 0.5);
  DistractorKind k;
  EXPECT_TRUE(distractorKindFromName("text_e", &k));
  EXPECT_FALSE(distractorKindFromName("text-e", &k));
  // Rendered in place of the sign, a no-stopping sign draws no white disc.
  Scenario s = testScenario();
  s.signs.clear();
  s.scene.distractors.push_back(Distractor{DistractorKind::kNoStopping, 3.0, 0.0, 0.9, M_PI});
  const std::vector<double> img = renderFrame(s, turningRun(s, 0.0, 0.0), 0.5);
  EXPECT_LT(img[(kH / 2) * kW + kW / 2 + 12], 100.0);
}

TEST(CameraDefects, FrameTimingAddsLatencyJitterAndDrops) {
  CameraDefectsSpec d;
  d.timing.latency_s = 0.04;
  d.timing.jitter_s = 0.003;
  d.timing.drop_probability = 0.05;
  std::vector<FrameSample> frames(4000);
  for (std::size_t k = 0; k < frames.size(); ++k) frames[k].exposure_start_s = 0.1 * k;
  applyFrameTiming(d, 0.1, 3, &frames);
  EXPECT_NEAR(static_cast<double>(frames.size()) / 4000.0, 0.95, 0.01);
  double sum = 0.0, sum2 = 0.0;
  std::uint64_t last = 0;
  for (const FrameSample& f : frames) {
    const double delay = static_cast<double>(f.stamp_ns) * 1e-9 - f.exposure_start_s;
    sum += delay;
    sum2 += delay * delay;
    EXPECT_GT(f.stamp_ns, last);
    last = f.stamp_ns;
  }
  const double m = sum / static_cast<double>(frames.size());
  EXPECT_NEAR(m, 0.04, 0.0005);
  EXPECT_NEAR(std::sqrt(sum2 / static_cast<double>(frames.size()) - m * m), 0.003, 0.0003);
}

TEST(CameraDefects, ScenarioKeysParseAndBadValuesAreNamed) {
  const ScenarioResult real =
      loadScenario(SIGNLOC_SOURCE_DIR "/data/scenarios/paper-5-real.yaml");
  ASSERT_TRUE(real.ok()) << real.error;
  EXPECT_TRUE(real.scenario.camera_defects.exposure.auto_exposure);
  EXPECT_DOUBLE_EQ(real.scenario.camera_defects.sensor.line_readout_s, 50e-6);
  EXPECT_EQ(real.scenario.scene.distractors.size(), 3u);
  EXPECT_TRUE(hasCameraModel(real.scenario));
  const ScenarioResult clean = loadScenario(SIGNLOC_SOURCE_DIR "/data/scenarios/paper-5.yaml");
  ASSERT_TRUE(clean.ok()) << clean.error;
  EXPECT_FALSE(hasCameraModel(clean.scenario));

  const std::string base = R"(name: t
control_points: [{name: A, x_m: 0, y_m: 0}, {name: B, x_m: 5, y_m: 0}]
path: [A, B]
signs: []
motion: {max_speed_mps: 0.5, accel_mps2: 0.3, turn_rate_radps: 0.5, turn_accel_radps2: 1}
robot: {wheel_radius_left_m: 0.1, wheel_radius_right_m: 0.1, track_width_m: 0.4,
        nominal_wheel_radius_m: 0.1, nominal_track_width_m: 0.4, ticks_per_revolution: 1000}
visual_odometry: {rate_hz: 10, v_sigma_mps: 0.01, omega_sigma_radps: 0.01}
camera: {width: 64, height: 48, rate_hz: 5, fx: 50, fy: 50, cx: 31.5, cy: 23.5,
         extrinsics: {x_m: 0, y_m: 0, z_m: 0.5}}
)";
  struct Case {
    const char* yaml;
    const char* field;
  };
  const Case cases[] = {
      {"camera_defects: {sensor: {line_readout_s: -1}}", "camera_defects.sensor.line_readout_s"},
      {"camera_defects: {exposure: {auto: maybe}}", "camera_defects.exposure.auto"},
      {"camera_defects: {exposure: {exposure_s: .nan}}", "camera_defects.exposure.exposure_s"},
      {"camera_defects: {timing: {drop_probability: 1.5}}", "camera_defects.timing.drop_probability"},
      {"camera_defects: {sensr: {}}", "camera_defects.sensr"},
      {"scene: {distractors: [{kind: stop, x_m: 0, y_m: 0, z_m: 1, yaw_deg: 0}]}",
       "scene.distractors[0].kind"},
      {"scene: {occluders: [{x_m: 0, y_m: 0, width_m: 0, height_m: 1}]}",
       "scene.occluders[0].width_m"},
      {"scene: {illumination: {shade_regions: [{x_m: 0, y_m: 0, radius_m: 1}]}}",
       "scene.illumination.shade_regions[0].factor"},
  };
  for (const Case& c : cases) {
    const ScenarioResult r = parseScenario(base + c.yaml, "t.yaml");
    EXPECT_FALSE(r.ok()) << c.yaml;
    EXPECT_NE(r.error.find(c.field), std::string::npos) << r.error;
  }
  EXPECT_TRUE(parseScenario(base + "camera_defects: {exposure: {auto: true}}", "t.yaml").ok());
}

}  // namespace
}  // namespace signloc::sim
