// The live recorder writes the recording format that `signloc localize` replays.
#include "signloc/platform/recorder.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

#include "signloc/platform/recording.hpp"
#include "temp_path.hpp"

namespace signloc::platform {
namespace {

std::string tempPath(const std::string& name) {
  return signloc::test::tempPath("recorder", name + ".mcap");
}

TEST(Recorder, DisabledRecordsNothing) {
  RecorderConfig config;
  config.enabled = false;
  auto recorder = makeRecorder(config);
  EXPECT_NE(recorder->describe().find("not recording"), std::string::npos);
}

TEST(Recorder, McapRoundTripOfFramesAndTicks) {
  RecorderConfig config;
  config.enabled = true;
  config.path = tempPath("recorder_roundtrip");
  auto recorder = makeRecorder(config);
  ASSERT_TRUE(recorder->open(config)) << recorder->describe();
  std::vector<std::uint8_t> pixels(64 * 48, 77);
  const GrayView image(pixels.data(), 64, 48);
  for (int i = 0; i < 3; ++i) {
    SensorSample frame;
    frame.kind = SampleKind::kFrame;
    frame.t_ns = 1'000'000 * (10 * i + 1);
    ASSERT_TRUE(recorder->write(frame, &image));
    SensorSample left;
    left.kind = SampleKind::kEncoder;
    left.source = 1;
    left.ticks = 100 + i;
    left.t_ns = frame.t_ns + 1000;
    ASSERT_TRUE(recorder->write(left, nullptr));
    SensorSample right = left;
    right.source = 2;
    right.ticks = -(200 + i);
    right.t_ns = left.t_ns + 1000;
    ASSERT_TRUE(recorder->write(right, nullptr));
  }
  SensorSample decimated;
  decimated.kind = SampleKind::kFrame;
  decimated.t_ns = 99'000'000;
  ASSERT_TRUE(recorder->write(decimated, nullptr));  // decimated frames are not stored
  ASSERT_TRUE(recorder->flush());
  recorder->close();

  RecordingReader reader;
  ASSERT_TRUE(reader.open(config.path).ok());
  RecordingEvent event;
  int frames = 0, ticks = 0;
  WheelTicks last;
  while (reader.next(&event)) {
    if (event.kind == RecordingEvent::Kind::kFrame) {
      ++frames;
      EXPECT_EQ(event.frame.width, 64);
      EXPECT_EQ(event.frame.pixels[10], 77);
    } else if (event.kind == RecordingEvent::Kind::kWheelTicks) {
      ++ticks;
      last = event.ticks;
    }
  }
  EXPECT_TRUE(reader.issues().empty());
  EXPECT_EQ(frames, 3);
  EXPECT_EQ(ticks, 6);
  EXPECT_EQ(last.left_ticks, 102);
  EXPECT_EQ(last.right_ticks, -202);
  std::remove(config.path.c_str());
}

// The exposure a live frame carried (SensorSample::exposure_us / analogue_gain) is recorded in
// /camera/exposure and read back with its frame; a frame without one reads as unknown (0).
TEST(Recorder, FrameExposureIsRecordedWithItsFrame) {
  RecorderConfig config;
  config.enabled = true;
  config.path = tempPath("recorder_exposure");
  auto recorder = makeRecorder(config);
  ASSERT_TRUE(recorder->open(config)) << recorder->describe();
  std::vector<std::uint8_t> pixels(16 * 8, 9);
  const GrayView image(pixels.data(), 16, 8);
  for (int i = 0; i < 3; ++i) {
    SensorSample frame;
    frame.kind = SampleKind::kFrame;
    frame.t_ns = 1'000'000 * (i + 1);
    frame.exposure_us = i == 1 ? 0 : 2000 * (i + 1);
    frame.analogue_gain = i == 1 ? 0.0f : 1.25f;
    ASSERT_TRUE(recorder->write(frame, &image));
  }
  recorder->close();
  RecordingReader reader;
  ASSERT_TRUE(reader.open(config.path).ok());
  RecordingEvent event;
  std::vector<std::int32_t> exposures;
  std::vector<float> gains;
  while (reader.next(&event)) {
    ASSERT_EQ(event.kind, RecordingEvent::Kind::kFrame);
    exposures.push_back(event.frame.exposure_us);
    gains.push_back(event.frame.analogue_gain);
  }
  EXPECT_TRUE(reader.issues().empty());
  EXPECT_EQ(exposures, (std::vector<std::int32_t>{2000, 0, 6000}));
  EXPECT_EQ(gains, (std::vector<float>{1.25f, 0.0f, 1.25f}));
  std::remove(config.path.c_str());
}

TEST(Recorder, WheelsOfOneTimestampBecomeOneMessageAndVisualOdometryIsRecorded) {
  RecorderConfig config;
  config.enabled = true;
  config.path = tempPath("recorder_coalesce");
  auto recorder = makeRecorder(config);
  ASSERT_TRUE(recorder->open(config)) << recorder->describe();
  for (int i = 0; i < 4; ++i) {  // a replayed log: both wheels published with the same stamp
    SensorSample left;
    left.kind = SampleKind::kEncoder;
    left.source = 1;
    left.ticks = 10 * i;
    left.t_ns = 20'000'000 * (i + 1);
    ASSERT_TRUE(recorder->write(left, nullptr));
    SensorSample right = left;
    right.source = 2;
    right.ticks = -10 * i;
    ASSERT_TRUE(recorder->write(right, nullptr));
  }
  SensorSample vo;
  vo.kind = SampleKind::kVisualOdometry;
  vo.t_ns = 90'000'000;
  vo.v_mps = 0.25;
  vo.omega_radps = -0.5;
  ASSERT_TRUE(recorder->write(vo, nullptr));
  ASSERT_TRUE(recorder->flush());
  recorder->close();

  RecordingReader reader;
  ASSERT_TRUE(reader.open(config.path).ok());
  RecordingEvent event;
  std::vector<WheelTicks> ticks;
  int vos = 0;
  while (reader.next(&event)) {
    if (event.kind == RecordingEvent::Kind::kWheelTicks) ticks.push_back(event.ticks);
    if (event.kind == RecordingEvent::Kind::kVisualOdometry) {
      ++vos;
      EXPECT_DOUBLE_EQ(event.vo.v_mps, 0.25);
      EXPECT_DOUBLE_EQ(event.vo.omega_radps, -0.5);
    }
  }
  ASSERT_EQ(ticks.size(), 4u);  // not 8: one message per timestamp, both wheels current
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(ticks[static_cast<std::size_t>(i)].left_ticks, 10 * i);
    EXPECT_EQ(ticks[static_cast<std::size_t>(i)].right_ticks, -10 * i);
  }
  EXPECT_EQ(vos, 1);
  std::remove(config.path.c_str());
}

TEST(Recorder, UnwritablePathIsAClearError) {
  RecorderConfig config;
  config.enabled = true;
  config.path = "/nonexistent-dir/signloc.mcap";
  auto recorder = makeRecorder(config);
  const DeviceStatus s = recorder->open(config);
  EXPECT_FALSE(s);
  EXPECT_NE(s.message.find("/nonexistent-dir/signloc.mcap"), std::string::npos) << s.message;
}

}  // namespace
}  // namespace signloc::platform
