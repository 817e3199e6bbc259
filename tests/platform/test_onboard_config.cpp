#include "signloc/platform/onboard_config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include <cerrno>

namespace signloc::platform {
namespace {

const char* kGood = R"(
camera:
  backend: v4l2
  device: /dev/video2
  fps: 15
  format: YUYV
  thread: {fifo_priority: 40, cpu: 1}
encoders:
  - {name: left, chip: gpiochip0, line_a: 17, line_b: 18, ticks_per_metre: 4096}
  - {name: right, mode: pulse_direction, line_a: 22, line_b: 23, invert: true}
status_period_s: 0.5
recording: {enabled: true, path: /tmp/x.mcap, frame_decimation: 5}
lock_memory: true
)";

TEST(OnboardConfig, ParsesEveryField) {
  OnboardConfig c;
  const DeviceStatus s = parseOnboardConfig(kGood, "onboard.yaml", c);
  ASSERT_TRUE(s) << s.message;
  EXPECT_EQ(c.cameras[0].backend, CameraBackend::kV4l2);
  EXPECT_EQ(c.cameras[0].camera.device, "/dev/video2");
  EXPECT_EQ(c.cameras[0].camera.fps, 15);
  EXPECT_EQ(c.cameras[0].camera.width, 640);
  EXPECT_EQ(c.cameras[0].camera.format, PixelFormat::kYuyv);
  EXPECT_EQ(c.cameras[0].thread.fifo_priority, 40);
  EXPECT_EQ(c.cameras[0].thread.cpu, 1);
  ASSERT_EQ(c.encoders.size(), 2u);
  EXPECT_EQ(c.encoders[0].encoder.name, "left");
  EXPECT_EQ(c.encoders[0].encoder.line_a, 17u);
  EXPECT_DOUBLE_EQ(c.encoders[0].ticks_per_metre, 4096.0);
  EXPECT_EQ(c.encoders[1].encoder.mode, EncoderMode::kPulseDirection);
  EXPECT_TRUE(c.encoders[1].encoder.invert);
  EXPECT_DOUBLE_EQ(c.status_period_s, 0.5);
  EXPECT_TRUE(c.recording.enabled);
  EXPECT_EQ(c.recording.frame_decimation, 5);
  EXPECT_TRUE(c.lock_memory);
  OnboardConfig d;
  ASSERT_TRUE(parseOnboardConfig("camera: {backend: none}\n", "min.yaml", d));
  EXPECT_FALSE(d.lock_memory);
}

void expectError(const char* yaml, const char* fragment) {
  OnboardConfig c;
  const DeviceStatus s = parseOnboardConfig(yaml, "bad.yaml", c);
  EXPECT_EQ(s.code, -EINVAL) << yaml;
  EXPECT_NE(s.message.find("bad.yaml: "), std::string::npos) << s.message;
  EXPECT_NE(s.message.find(fragment), std::string::npos) << s.message;
}

TEST(OnboardConfig, MalformedInputIsAClearError) {
  expectError("camera: [unclosed", "malformed YAML");
  expectError("", "empty document");
  expectError("camera:\n  fps: fast\n", "camera.fps: expected an integer (line 2)");
  expectError("camera:\n  fsp: 30\n", "camera.fsp: unknown key (line 2)");
  expectError("camera: {backend: usb}",
              "camera.backend: 'usb' is not one of v4l2, libcamera, none, replay");
  expectError("camera: {width: 100000}", "camera.width: 100000 is outside 1..");
  expectError("camera: {format: MJPG}", "camera.format: unknown pixel format 'MJPG'");
  expectError("camera: {thread: {fifo_priority: 200}}",
              "camera.thread.fifo_priority: 200 is outside 0..99");
  expectError("encoders: {left: 1}", "encoders: expected a list");
  expectError("encoders: [{name: l, line_a: 1}]", "encoders[0]: line_a and line_b are required");
  expectError("encoders: [{line_a: 1, line_b: 1}]", "line_a and line_b must differ");
  expectError("encoders: [{name: a, line_a: 1, line_b: 2}, {name: a, line_a: 3, line_b: 4}]",
              "encoders[1].name: duplicate name 'a'");
  expectError("status_period_s: .nan", "status_period_s: expected a finite number");
  expectError("recording: {enabled: maybe}", "recording.enabled: expected true or false");
  expectError("- 1\n- 2\n", "config: expected a mapping");
  expectError("lock_memory: sometimes", "lock_memory: expected true or false");
}

TEST(OnboardConfig, ReplayFaultPlanIsParsedAndRangeChecked) {
  OnboardConfig c;
  ASSERT_TRUE(parseOnboardConfig("camera: {backend: replay}\nreplay: {path: r.mcap, loop: true, "
                                 "faults: {camera_unplug_every_s: 3, tick_counter_bits: 32, "
                                 "tick_offset: -5, nonfinite_every: 4}}\n",
                                 "/etc/x.yaml", c));
  EXPECT_TRUE(c.replay.loop);
  EXPECT_EQ(c.replay.faults.camera_unplug_every_s, 3.0);
  EXPECT_EQ(c.replay.faults.tick_counter_bits, 32);
  EXPECT_EQ(c.replay.faults.tick_offset, -5);
  EXPECT_EQ(c.replay.faults.nonfinite_every, 4);
  EXPECT_EQ(c.replay.faults.encoder_stop_index, -1);
  expectError("replay: {path: r.mcap, faults: {tick_counter_bits: 65}}",
              "replay.faults.tick_counter_bits: 65 is outside 2..64");
  expectError("replay: {path: r.mcap, faults: {camera_unplug_every_s: 1, camera_unplug_for_s: 2}}",
              "replay.faults.camera_unplug_for_s: must be shorter than camera_unplug_every_s");
  expectError("replay: {path: r.mcap, faults: {camera_stall_for_s: .inf}}",
              "replay.faults.camera_stall_for_s: expected a finite number");
  expectError("replay: {path: r.mcap, faults: {unplug: 1}}", "replay.faults.unplug: unknown key");
}

TEST(ReplayFaultPlan, DecisionsFollowThePlan) {
  ReplayFaultPlan p;
  EXPECT_FALSE(cameraUnpluggedAt(p, 3.0));
  p.camera_unplug_every_s = 3.0;
  p.camera_unplug_for_s = 0.6;
  EXPECT_FALSE(cameraUnpluggedAt(p, 0.1));  // not before the first period ends
  EXPECT_TRUE(cameraUnpluggedAt(p, 3.0));
  EXPECT_TRUE(cameraUnpluggedAt(p, 6.5));
  EXPECT_FALSE(cameraUnpluggedAt(p, 6.7));
  p.tick_counter_bits = 32;
  p.tick_offset = 4294967290;  // 2^32 - 6
  EXPECT_EQ(tickRegister(p, 5), 4294967295);
  EXPECT_EQ(tickRegister(p, 6), 0);
  p.tick_counter_bits = 64;
  p.tick_offset = INT64_MAX;
  EXPECT_EQ(tickRegister(p, 1), INT64_MIN);
  p.stamp_backwards_every = 3;
  p.stamp_duplicate_every = 2;
  EXPECT_EQ(encoderStamp(p, 3, 500, 400, false, 1.0), 400 - 1'000'000);
  EXPECT_EQ(encoderStamp(p, 2, 500, 400, false, 1.0), 400);
  EXPECT_EQ(encoderStamp(p, 1, 500, 400, false, 1.0), 500);
  p.stamp_jump_s = 2.0;
  EXPECT_EQ(encoderStamp(p, 5, 500, 400, true, 4.0), 500 + 500'000'000);
  EXPECT_TRUE(std::isnan(nonfiniteValue(1)));
  EXPECT_TRUE(std::isinf(nonfiniteValue(2)) && nonfiniteValue(2) > 0.0);
  EXPECT_TRUE(std::isinf(nonfiniteValue(3)) && nonfiniteValue(3) < 0.0);
}

TEST(OnboardConfig, ReplayAndLocalizationSections) {
  OnboardConfig c;
  const DeviceStatus s = parseOnboardConfig(R"(
camera: {backend: replay}
encoders: [{name: left, backend: replay}, {name: right, backend: replay}]
visual_odometry: {backend: replay}
replay: {path: run/log.mcap, speed: 4, stop_at_end: false}
localization:
  map: map.yaml
  calib: /abs/calib.yaml
  robot: robot.yaml
  sign: sign.yaml
  weights: w.txt
  particles: 500
  wheel_period_ms: 20
  frame_budget_ms: 8
  frame_budget_reserve_ms: 0.25
  odometry_calibration: false
  alpha_slow: 0.02
  alpha_fast: 0.4
  kidnap_sigma_m: 0
  inject_after_collapses: 1
  init: global
  region: [-2, -3, 20, 15]
)",
                                            "/etc/signloc/onboard.yaml", c);
  ASSERT_TRUE(s) << s.message;
  EXPECT_EQ(c.cameras[0].backend, CameraBackend::kReplay);
  EXPECT_EQ(c.encoders[1].backend, EncoderBackend::kReplay);
  EXPECT_TRUE(c.visual_odometry_replay);
  EXPECT_EQ(c.replay.path, "/etc/signloc/run/log.mcap");  // relative to the config's directory
  EXPECT_DOUBLE_EQ(c.replay.speed, 4.0);
  EXPECT_FALSE(c.replay.stop_at_end);
  EXPECT_TRUE(c.localization.enabled);
  EXPECT_EQ(c.localization.map, "/etc/signloc/map.yaml");
  EXPECT_EQ(c.localization.calib, "/abs/calib.yaml");
  EXPECT_EQ(c.localization.particles, 500);
  EXPECT_DOUBLE_EQ(c.localization.wheel_period_ms, 20.0);
  EXPECT_DOUBLE_EQ(c.localization.frame_budget_ms, 8.0);
  EXPECT_DOUBLE_EQ(c.localization.frame_budget_reserve_ms, 0.25);
  EXPECT_FALSE(c.localization.odometry_calibration);
  EXPECT_DOUBLE_EQ(c.localization.alpha_slow, 0.02);
  EXPECT_DOUBLE_EQ(c.localization.alpha_fast, 0.4);
  EXPECT_DOUBLE_EQ(c.localization.kidnap_sigma_m, 0.0);
  EXPECT_EQ(c.localization.inject_after_collapses, 1);
  EXPECT_TRUE(c.localization.global_init);
  EXPECT_TRUE(c.localization.has_region);
  EXPECT_DOUBLE_EQ(c.localization.region[1], -3.0);
  EXPECT_DOUBLE_EQ(c.localization.region[2], 20.0);
  OnboardConfig none;
  ASSERT_TRUE(parseOnboardConfig("camera: {backend: none}", "x.yaml", none));
  EXPECT_FALSE(none.localization.enabled);
  // The defaults are `signloc localize`'s (firmware::LocalizerOptions).
  EXPECT_DOUBLE_EQ(none.localization.noise_scale, 2.0);
  EXPECT_TRUE(none.localization.odometry_calibration);
  EXPECT_DOUBLE_EQ(none.localization.alpha_slow, 0.05);
  EXPECT_DOUBLE_EQ(none.localization.alpha_fast, 0.5);
  EXPECT_DOUBLE_EQ(none.localization.kidnap_sigma_m, 5.0);
  EXPECT_EQ(none.localization.inject_after_collapses, 3);
  EXPECT_FALSE(none.localization.global_init);
  EXPECT_FALSE(none.localization.has_region);
  EXPECT_DOUBLE_EQ(none.localization.frame_budget_ms, 0.0);
  EXPECT_DOUBLE_EQ(none.localization.frame_budget_reserve_ms, 0.1);
  EXPECT_FALSE(none.replay.present);
}

TEST(OnboardConfig, BadReplayOrLocalizationIsAClearError) {
  expectError("camera: {backend: replay}", "a replay backend is selected but there is no replay:");
  expectError("camera: {backend: v4l2}\nvisual_odometry: {backend: replay}\nreplay: {path: x}",
              "cannot be mixed");
  expectError("replay: {speed: 2}", "replay.path: required");
  expectError("replay: {path: x, speed: 0}", "replay.speed: 0 is outside");
  expectError("visual_odometry: {backend: slam}", "visual_odometry.backend: 'slam' is not one of");
  expectError("localization: {map: m, calib: c, robot: r, sign: s}",
              "localization.weights: required");
  expectError("localization: {map: '', calib: c, robot: r, sign: s, weights: w}",
              "localization.map: empty path");
  expectError("localization: {map: m, calib: c, robot: r, sign: s, weights: w, particles: 0}",
              "localization.particles: 0 is outside");
  expectError("localization: {mapp: m}", "localization.mapp: unknown key");
  expectError(
      "localization: {map: m, calib: c, robot: r, sign: s, weights: w, alpha_slow: 0.5, "
      "alpha_fast: 0.1}",
      "localization.alpha_fast: must be greater than alpha_slow");
  expectError("localization: {map: m, calib: c, robot: r, sign: s, weights: w, alpha_slow: 2}",
              "localization.alpha_slow: 2 is outside");
  expectError(
      "localization: {map: m, calib: c, robot: r, sign: s, weights: w, inject_after_collapses: 0}",
      "localization.inject_after_collapses: 0 is outside");
  expectError("localization: {map: m, calib: c, robot: r, sign: s, weights: w, frame_budget_ms: -2}",
              "localization.frame_budget_ms: -2 is outside");
  expectError(
      "localization: {map: m, calib: c, robot: r, sign: s, weights: w, frame_budget_reserve_ms: -1}",
      "localization.frame_budget_reserve_ms: -1 is outside");
  expectError(
      "localization: {map: m, calib: c, robot: r, sign: s, weights: w, frame_budget_ms: 4, "
      "frame_budget_reserve_ms: 4}",
      "localization.frame_budget_reserve_ms: 4 must be less than frame_budget_ms (4)");
  expectError("localization: {map: m, calib: c, robot: r, sign: s, weights: w, kidnap_sigma_m: -1}",
              "localization.kidnap_sigma_m: -1 is outside");
  expectError(
      "localization: {map: m, calib: c, robot: r, sign: s, weights: w, "
      "odometry_calibration: maybe}",
      "localization.odometry_calibration");
  expectError("localization: {map: m, calib: c, robot: r, sign: s, weights: w, init: here}",
              "localization.init: expected pose or global, got 'here'");
  expectError("localization: {map: m, calib: c, robot: r, sign: s, weights: w, region: [1, 2]}",
              "localization.region: expected [x0, y0, x1, y1]");
  expectError(
      "localization: {map: m, calib: c, robot: r, sign: s, weights: w, region: [1, 2, 0, 5]}",
      "localization.region: need x1 > x0 and y1 > y0");
  expectError(
      "localization: {map: m, calib: c, robot: r, sign: s, weights: w, region: [1, a, 3, 5]}",
      "localization.region[1]: expected a number");
}

// localization.mode: localize (default) | slam, with the slam map's write period and particles.
TEST(OnboardConfig, LocalizationModeSlam) {
  const std::string files = "map: m, calib: c, robot: r, sign: s, weights: w";
  OnboardConfig d;
  ASSERT_TRUE(parseOnboardConfig("localization: {" + files + "}", "x.yaml", d));
  EXPECT_FALSE(d.localization.slam_mode);
  EXPECT_EQ(d.localization.particles, 1000);
  OnboardConfig c;
  const DeviceStatus s = parseOnboardConfig(
      "localization: {" + files + ", mode: slam, map_period_s: 2.5}", "x.yaml", c);
  ASSERT_TRUE(s) << s.message;
  EXPECT_TRUE(c.localization.slam_mode);
  EXPECT_DOUBLE_EQ(c.localization.map_period_s, 2.5);
  EXPECT_EQ(c.localization.particles, 300);
  EXPECT_DOUBLE_EQ(c.localization.noise_scale, 1.0);  // SlamMapperOptions::noise_scale
  expectError(("localization: {" + files + ", mode: mapping}").c_str(),
              "localization.mode: expected localize or slam, got 'mapping'");
  expectError(("localization: {" + files + ", mode: slam, particles: 100000}").c_str(),
              "localization.particles: 100000 is outside 1..512");
  expectError(("localization: {" + files + ", mode: slam, map_period_s: -1}").c_str(),
              "localization.map_period_s: -1 is outside");
}

TEST(OnboardConfig, MissingFileNamesThePath) {
  OnboardConfig c;
  const DeviceStatus s = loadOnboardConfig("/no/such/onboard.yaml", c);
  EXPECT_EQ(s.code, -ENOENT);
  EXPECT_NE(s.message.find("/no/such/onboard.yaml"), std::string::npos) << s.message;
}

TEST(OnboardConfig, ShippedExampleParses) {
  OnboardConfig c;
  const DeviceStatus s = loadOnboardConfig(SIGNLOC_SOURCE_DIR "/firmware/signlocd/onboard.yaml", c);
  EXPECT_TRUE(s) << s.message;
}

// camera.exposure_us / analogue_gain / stall_timeout_ms (docs/libcamera.md): defaults are
// automatic exposure and gain; out-of-range values name the field.
TEST(OnboardConfig, CameraExposureFields) {
  OnboardConfig d;
  ASSERT_TRUE(parseOnboardConfig("camera: {backend: libcamera}", "onboard.yaml", d));
  EXPECT_EQ(d.cameras[0].camera.exposure_us, 0);
  EXPECT_EQ(d.cameras[0].camera.analogue_gain, 0.0);
  EXPECT_EQ(d.cameras[0].camera.stall_timeout_ms, 2000);
  OnboardConfig c;
  const DeviceStatus s = parseOnboardConfig(
      "camera: {backend: libcamera, exposure_us: 8000, analogue_gain: 2.5, stall_timeout_ms: 900}",
      "onboard.yaml", c);
  ASSERT_TRUE(s) << s.message;
  EXPECT_EQ(c.cameras[0].camera.exposure_us, 8000);
  EXPECT_DOUBLE_EQ(c.cameras[0].camera.analogue_gain, 2.5);
  EXPECT_EQ(c.cameras[0].camera.stall_timeout_ms, 900);
  expectError("camera: {exposure_us: -5}", "camera.exposure_us: -5 is outside 0..");
  expectError("camera: {exposure_us: 1.5}", "camera.exposure_us: expected an integer");
  expectError("camera: {analogue_gain: 0.5}", "camera.analogue_gain: 0.500000 is below 1");
  expectError("camera: {analogue_gain: .nan}", "camera.analogue_gain: expected a finite number");
  expectError("camera: {stall_timeout_ms: 10}", "camera.stall_timeout_ms: 10 is outside 100..");
}

TEST(OnboardConfig, LiveStreamSection) {
  const std::string loc =
      "localization: {map: m.yaml, calib: c.yaml, robot: r.yaml, sign: s.yaml, weights: w.txt}\n";
  OnboardConfig c;
  const DeviceStatus s = parseOnboardConfig(
      loc + "live_stream: {address: 0.0.0.0, port: 0, rate_hz: 5, image_rate_hz: 2, "
            "image_downsample: 4, max_particles: 50, queue_slots: 3, max_clients: 2, client_buffer_kib: 64, "
            "wait_for_clients: 2}",
      "onboard.yaml", c);
  ASSERT_TRUE(s) << s.message;
  EXPECT_TRUE(c.live_stream.enabled);
  EXPECT_EQ(c.live_stream.address, "0.0.0.0");
  EXPECT_EQ(c.live_stream.port, 0);
  EXPECT_DOUBLE_EQ(c.live_stream.rate_hz, 5.0);
  EXPECT_DOUBLE_EQ(c.live_stream.image_rate_hz, 2.0);
  EXPECT_EQ(c.live_stream.image_downsample, 4);
  EXPECT_EQ(c.live_stream.max_particles, 50);
  EXPECT_EQ(c.live_stream.queue_slots, 3);
  EXPECT_EQ(c.live_stream.max_clients, 2);
  EXPECT_EQ(c.live_stream.client_buffer_kib, 64);
  EXPECT_EQ(c.live_stream.wait_for_clients, 2);
  OnboardConfig d;
  ASSERT_TRUE(parseOnboardConfig(loc + "live_stream: {}", "onboard.yaml", d));
  EXPECT_TRUE(d.live_stream.enabled);
  EXPECT_EQ(d.live_stream.address, "127.0.0.1");  // loopback unless asked
  EXPECT_EQ(d.live_stream.port, 8765);
  EXPECT_DOUBLE_EQ(d.live_stream.rate_hz, 5.0);
  EXPECT_DOUBLE_EQ(d.live_stream.image_rate_hz, 2.5);
  OnboardConfig off;
  ASSERT_TRUE(parseOnboardConfig("live_stream: {enabled: false}", "onboard.yaml", off));
  EXPECT_FALSE(off.live_stream.enabled);
  expectError("live_stream: {}", "live_stream: needs the localization: section");
  const std::string bad = loc + "live_stream: ";
  expectError((bad + "{rate_hz: 0}").c_str(), "live_stream.rate_hz: 0 is outside 0.1..100");
  expectError((bad + "{rate_hz: .inf}").c_str(), "live_stream.rate_hz: expected a finite number");
  expectError((bad + "{image_rate_hz: 0.01}").c_str(),
              "live_stream.image_rate_hz: 0.01 is outside 0.1..100");
  expectError((bad + "{port: 70000}").c_str(), "live_stream.port: 70000 is outside 0..65535");
  expectError((bad + "{image_downsample: 0}").c_str(), "live_stream.image_downsample: 0 is outside 1..16");
  expectError((bad + "{client_buffer_kib: 1}").c_str(), "live_stream.client_buffer_kib: 1 is outside");
  expectError((bad + "{max_clients: 2, wait_for_clients: 3}").c_str(),
              "live_stream.wait_for_clients: 3 is outside 0..2");
  expectError((bad + "{queue_slots: 100}").c_str(), "live_stream.queue_slots: 100 is outside 1..16");
  expectError((bad + "{address: ''}").c_str(), "live_stream.address: empty");
  expectError((bad + "{adress: x}").c_str(), "live_stream.adress: unknown key");
}

// `cameras:` — several cameras, each with a role and its own backend, format and rate; the
// single `camera:` section is one signs camera.
TEST(OnboardConfig, CamerasWithRoles) {
  OnboardConfig c;
  const DeviceStatus s = parseOnboardConfig(R"(
cameras:
  - {role: signs, backend: v4l2, device: /dev/video0, format: YUYV, fps: 30}
  - {name: floor, role: ground, backend: v4l2, device: /dev/video1, width: 160, height: 120,
     fps: 60, format: GREY, max_unavailable_s: 5, thread: {fifo_priority: 20}}
)",
                                            "onboard.yaml", c);
  ASSERT_TRUE(s) << s.message;
  ASSERT_EQ(c.cameras.size(), 2u);
  EXPECT_EQ(c.cameras[0].name, "signs");
  EXPECT_EQ(c.cameras[0].role, CameraRole::kSigns);
  EXPECT_EQ(c.cameras[0].key, "cameras[0]");
  EXPECT_EQ(c.cameras[1].name, "floor");
  EXPECT_EQ(c.cameras[1].role, CameraRole::kGround);
  EXPECT_EQ(c.cameras[1].camera.device, "/dev/video1");
  EXPECT_EQ(c.cameras[1].camera.width, 160);
  EXPECT_EQ(c.cameras[1].camera.fps, 60);
  EXPECT_EQ(c.cameras[1].camera.format, PixelFormat::kGrey);
  EXPECT_DOUBLE_EQ(c.cameras[1].max_unavailable_s, 5.0);
  EXPECT_EQ(c.cameras[1].thread.fifo_priority, 20);
  EXPECT_EQ(c.cameraOf(CameraRole::kGround), &c.cameras[1]);
  OnboardConfig old;
  ASSERT_TRUE(parseOnboardConfig("camera: {device: /dev/video3}", "onboard.yaml", old));
  ASSERT_EQ(old.cameras.size(), 1u);
  EXPECT_EQ(old.cameras[0].role, CameraRole::kSigns);
  EXPECT_EQ(old.cameras[0].key, "camera");
  EXPECT_EQ(old.cameras[0].camera.device, "/dev/video3");
  EXPECT_DOUBLE_EQ(old.cameras[0].max_unavailable_s, 0.0);
  OnboardConfig none;
  ASSERT_TRUE(parseOnboardConfig("status_period_s: 1", "onboard.yaml", none));
  ASSERT_EQ(none.cameras.size(), 1u);  // the default: one v4l2 signs camera
  EXPECT_EQ(none.cameras[0].camera.device, "/dev/video0");
}

TEST(OnboardConfig, BadCamerasAreAClearError) {
  expectError("camera: {}\ncameras: [{role: signs}]", "give either camera: (one signs camera) or cameras:");
  expectError("cameras: []", "cameras: expected a list of at least one camera");
  expectError("cameras: {role: signs}", "cameras: expected a list of at least one camera");
  expectError("cameras: [{role: signs}, {role: ground}, {name: a, role: signs}, {name: b, role: signs}, "
              "{name: c, role: signs}]",
              "cameras: 5 cameras, at most 4");
  expectError("cameras: [{backend: v4l2}]", "cameras[0].role: required (signs or ground)");
  expectError("cameras: [{role: sky}]", "cameras[0].role: 'sky' is not one of signs, ground");
  expectError("cameras: [{role: signs}, {role: signs}]", "cameras[1].name: duplicate name 'signs'");
  expectError("cameras: [{role: signs, name: \"\"}]", "cameras[0].name: empty");
  expectError("cameras: [{role: ground}, {name: g2, role: ground}]",
              "cameras[1].role: a second ground camera");
  expectError("cameras: [{role: ground, fps: 5000}]", "cameras[0].fps: 5000 is outside 0..1000");
  expectError("cameras: [{role: ground, colour: red}]", "cameras[0].colour: unknown key");
  expectError("camera: {role: ground}", "camera.role: unknown key");
  expectError("cameras: [{role: signs, max_unavailable_s: -1}]",
              "cameras[0].max_unavailable_s: -1 is outside 0..86400");
  expectError("camera: {max_unavailable_s: 0.1, reopen_interval_ms: 200}",
              "camera.max_unavailable_s: 0.1 s is shorter than reopen_interval_ms 200");
  expectError("cameras: [{role: signs}, {name: s2, role: signs}]\nrecording: {enabled: true}",
              "cameras: 2 signs cameras; localization: and recording: take one");
  expectError("cameras: [{role: signs, backend: replay}, {role: ground, backend: replay}]\n"
              "visual_odometry: {backend: replay}\nreplay: {path: x.mcap}",
              "visual_odometry: backend replay and a ground camera both give visual odometry");
  expectError("cameras: [{role: signs, backend: replay}, {role: ground, backend: v4l2}]\n"
              "replay: {path: x.mcap}",
              "replay and live (v4l2 / libcamera / gpiod) backends cannot be mixed");
  expectError("cameras: [{role: signs}, {role: ground}, {name: a, role: signs}, {name: b, role: signs}]\n"
              "encoders: [{line_a: 1, line_b: 2}, {line_a: 3, line_b: 4}, {line_a: 5, line_b: 6}, "
              "{line_a: 7, line_b: 8}]",
              "encoders: 4 encoders, at most 3 beside 4 camera(s)");
}

}  // namespace
}  // namespace signloc::platform
