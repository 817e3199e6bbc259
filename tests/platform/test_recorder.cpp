// The live recorder writes the recording format that `signloc localize` replays.
#include "signloc/platform/recorder.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

#include "signloc/platform/recording.hpp"

namespace signloc::platform {
namespace {

std::string tempPath(const char* name) {
  return std::string(::testing::TempDir()) + name + std::to_string(::getpid()) + ".mcap";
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
