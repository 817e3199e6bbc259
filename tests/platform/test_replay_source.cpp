#include "signloc/platform/replay_source.hpp"

#include <gtest/gtest.h>

#include <cerrno>
#include <cstdio>
#include <string>
#include <vector>

#include "signloc/platform/recording.hpp"

namespace signloc::platform {
namespace {

/// A 0.2 s recording: frames (64x48) every 50 ms, ticks every 20 ms, visual odometry every 40 ms.
std::string writeRecording(const char* name) {
  const std::string path = ::testing::TempDir() + name;
  RecordingWriter w;
  EXPECT_TRUE(w.open(path).ok());
  std::vector<std::uint8_t> pixels(64 * 48);
  for (std::uint64_t t_ms = 0; t_ms <= 200; t_ms += 10) {
    const std::uint64_t t_ns = 1'000'000'000 + t_ms * 1'000'000;  // starts at 1 s, not 0
    if (t_ms % 50 == 0) {
      pixels[0] = static_cast<std::uint8_t>(t_ms);
      EXPECT_TRUE(w.writeFrame(t_ns, GrayView(pixels.data(), 64, 48)).ok());
    }
    if (t_ms % 20 == 0) {
      const auto k = static_cast<std::int64_t>(t_ms / 20);
      EXPECT_TRUE(w.write(WheelTicks{t_ns, 10 * k, -7 * k}).ok());
    }
    if (t_ms % 40 == 0) {
      EXPECT_TRUE(w.write(VisualOdometry{t_ns, 0.5, -0.1}).ok());
    }
  }
  EXPECT_TRUE(w.close().ok());
  return path;
}

TEST(ReplaySource, PlaysFramesTicksAndVisualOdometryOnOneTimeline) {
  const std::string path = writeRecording("replay_source.mcap");
  std::shared_ptr<ReplayTimeline> timeline;
  ReplayConfig rc;
  rc.path = path;
  rc.speed = 4.0;  // 0.2 s of recording in 50 ms
  rc.lead_ns = 10'000'000;
  ASSERT_TRUE(ReplayTimeline::create(rc, timeline));

  auto camera = makeReplayCamera(timeline);
  CameraConfig cc;
  cc.width = 64;
  cc.height = 48;
  ASSERT_TRUE(camera->open(cc));
  ASSERT_TRUE(camera->start());
  auto right = makeReplayEncoder(timeline, 1);
  ASSERT_TRUE(right->open(EncoderConfig{}));
  auto vo = makeReplayVisualOdometry(timeline);
  ASSERT_TRUE(vo->open());

  std::vector<std::int64_t> frame_sensor_ns;
  CameraFrame f;
  while (camera->next(100, f)) {
    EXPECT_EQ(f.image.width, 64);
    EXPECT_EQ(f.image.row(0)[0], static_cast<std::uint8_t>(50 * frame_sensor_ns.size()));
    frame_sensor_ns.push_back(timeline->sensorNs(f.timestamp_ns));
  }
  ASSERT_EQ(frame_sensor_ns.size(), 5u);
  for (std::size_t i = 0; i < frame_sensor_ns.size(); ++i)  // back on the recording's time base
    EXPECT_NEAR(static_cast<double>(frame_sensor_ns[i]), 1e9 + 50e6 * static_cast<double>(i), 10.0);

  int readings = 0, edges = 0;
  while (right->poll(100, edges) && edges > 0) ++readings;
  EXPECT_EQ(readings, 11);  // one reading per recorded message, none batched
  EXPECT_EQ(right->reading().counts.ticks, -70);
  EXPECT_EQ(right->reading().counts.direction, -1);
  EXPECT_NEAR(static_cast<double>(timeline->sensorNs(right->reading().counts.last_edge_ns)), 1.2e9,
              10.0);

  VisualOdometryReading r;
  int vo_count = 0;
  while (vo->next(100, r)) {
    EXPECT_DOUBLE_EQ(r.v_mps, 0.5);
    ++vo_count;
  }
  EXPECT_EQ(vo_count, 6);
  EXPECT_TRUE(timeline->allFinished());
  std::remove(path.c_str());
}

TEST(ReplaySource, ErrorsNameTheRecording) {
  std::shared_ptr<ReplayTimeline> timeline;
  ReplayConfig rc;
  rc.path = "/no/such/recording.mcap";
  DeviceStatus s = ReplayTimeline::create(rc, timeline);
  EXPECT_FALSE(s);
  EXPECT_NE(s.message.find("/no/such/recording.mcap"), std::string::npos) << s.message;

  rc.path = writeRecording("replay_size.mcap");
  ASSERT_TRUE(ReplayTimeline::create(rc, timeline));
  auto camera = makeReplayCamera(timeline);
  s = camera->open(CameraConfig{});  // 640x480 configured, the frames are 64x48
  EXPECT_EQ(s.code, -EINVAL);
  EXPECT_NE(s.message.find("frames are 64x48"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find(rc.path), std::string::npos) << s.message;
  rc.speed = 0.0;
  EXPECT_FALSE(ReplayTimeline::create(rc, timeline));
  std::remove(rc.path.c_str());
}


// The ground camera (`role: ground`, backend replay) plays /camera/ground/image, not
// /camera/image; a recording without ground frames is an error naming it and the channel.
TEST(ReplaySource, GroundCameraPlaysTheGroundChannel) {
  const std::string path = ::testing::TempDir() + "replay_ground.mcap";
  {
    RecordingWriter w;
    ASSERT_TRUE(w.open(path).ok());
    ASSERT_TRUE(w.addGroundCamera().ok());
    std::vector<std::uint8_t> sign(64 * 48, 1), ground(16 * 12);
    for (int i = 0; i < 3; ++i) {
      const std::uint64_t t_ns = 1'000'000'000 + static_cast<std::uint64_t>(i) * 20'000'000;
      ground[0] = static_cast<std::uint8_t>(10 + i);
      ASSERT_TRUE(w.writeGroundFrame(t_ns, GrayView(ground.data(), 16, 12)).ok());
      if (i == 1) {
        ASSERT_TRUE(w.writeFrame(t_ns, GrayView(sign.data(), 64, 48)).ok());
      }
    }
    ASSERT_TRUE(w.close().ok());
  }
  ReplayConfig rc;
  rc.path = path;
  rc.lead_ns = 10'000'000;
  std::shared_ptr<ReplayTimeline> timeline;
  ASSERT_TRUE(ReplayTimeline::create(rc, timeline));
  auto camera = makeReplayGroundCamera(timeline);
  CameraConfig cc;
  cc.width = 16;
  cc.height = 12;
  ASSERT_TRUE(camera->open(cc));
  EXPECT_NE(camera->describe().find("/camera/ground/image (16x12)"), std::string::npos)
      << camera->describe();
  for (int i = 0; i < 3; ++i) {
    CameraFrame f;
    DeviceStatus s = camera->next(100, f);
    for (int tries = 0; tries < 20 && !s; ++tries) s = camera->next(100, f);
    ASSERT_TRUE(s) << s.message;
    EXPECT_EQ(f.image.width, 16);
    EXPECT_EQ(f.image.at(0, 0), 10 + i);
    EXPECT_NEAR(static_cast<double>(timeline->sensorNs(f.timestamp_ns)), 1e9 + 2e7 * i, 1000.0);
  }
  camera->close();
  const std::string plain = writeRecording("replay_no_ground.mcap");
  rc.path = plain;
  ASSERT_TRUE(ReplayTimeline::create(rc, timeline));
  auto none = makeReplayGroundCamera(timeline);
  const DeviceStatus s = none->open(cc);
  EXPECT_EQ(s.code, -ENODATA);
  EXPECT_NE(s.message.find(plain + ": no /camera/ground/image frames"), std::string::npos)
      << s.message;
  std::remove(path.c_str());
  std::remove(plain.c_str());
}

}  // namespace
}  // namespace signloc::platform
