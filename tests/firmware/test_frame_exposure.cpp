// A frame's exposure (CameraFrame::exposure_us / analogue_gain) and sensor timestamp travel with
// the frame to the localizer, along the path signlocd runs: camera -> CameraThread -> FramePool
// + SampleQueue -> TimeOrderedMerger -> Localizer::onFrame. Replayed: a recording's
// /camera/exposure messages, through the replay camera. Live: a camera that reports its
// exposure per frame as the libcamera backend does from request metadata.
#include <gtest/gtest.h>

#include <cerrno>
#include <cstdio>
#include <memory>
#include <vector>

#include "localizer.hpp"
#include "signloc/platform/clock.hpp"
#include "signloc/platform/recording.hpp"
#include "signloc/platform/replay_source.hpp"
#include "signloc/platform/sensor_threads.hpp"
#include "temp_path.hpp"

using namespace signloc;
using namespace signloc::platform;

namespace {

constexpr int kWidth = 32;
constexpr int kHeight = 24;

struct Seen {
  std::int64_t stamp_ns;
  std::int32_t exposure_us;
  float analogue_gain;
  double exposure_s;
};

// Runs `camera` through the sensor-thread path into a Localizer until `n` frames arrived (or
// 10 s), and returns what the localizer saw with each frame. `to_sensor_ns` maps the sample's
// stamp to the localizer's time base, as signlocd does.
template <typename ToSensorNs>
std::vector<Seen> runToLocalizer(Camera& camera, std::size_t n, ToSensorNs to_sensor_ns) {
  FramePool pool(4, kWidth, kHeight);
  CameraThread thread("camera", 0, camera, pool);
  thread.start(ThreadPolicy{});
  TimeOrderedMerger merger(20'000'000);
  EXPECT_TRUE(merger.addSource(&thread.queue()));
  firmware::Localizer localizer;  // not configured: onFrame() records the exposure, detects nothing
  std::vector<Seen> seen;
  const std::int64_t deadline = monotonicNowNs() + 10'000'000'000LL;
  while (seen.size() < n && monotonicNowNs() < deadline) {
    SensorSample s;
    if (!merger.next(s, monotonicNowNs())) {
      timespec ts{0, 1'000'000};
      nanosleep(&ts, nullptr);
      continue;
    }
    const std::int64_t t_ns = to_sensor_ns(s.t_ns);
    (void)localizer.onFrame(t_ns, pool.view(s.slot), {t_ns, s.exposure_us, s.analogue_gain});
    const firmware::FrameExposure& e = localizer.lastFrameExposure();
    seen.push_back({e.stamp_ns, e.exposure_us, e.analogue_gain, e.exposure_s()});
    pool.release(s.slot);
  }
  thread.requestStop();
  thread.join();
  return seen;
}

TEST(FrameExposure, ReplayedRecordingExposureReachesTheLocalizer) {
  const std::string path = test::tempPath("exposure", "replay.mcap");
  const std::uint64_t stamps[3] = {1'000'000'000, 1'040'000'000, 1'080'000'000};
  const std::int32_t exposures[3] = {4000, 16000, 0};  // the last frame: exposure not reported
  const float gains[3] = {1.0f, 4.0f, 0.0f};
  std::vector<std::uint8_t> px(kWidth * kHeight, 100);
  {
    RecordingWriter w;
    ASSERT_TRUE(w.open(path).ok());
    for (int i = 0; i < 3; ++i)
      ASSERT_TRUE(
          w.writeFrame(stamps[i], GrayView(px.data(), kWidth, kHeight), "camera", exposures[i],
                       gains[i])
              .ok());
    ASSERT_TRUE(w.close().ok());
  }
  ReplayConfig rc;
  rc.path = path;
  rc.lead_ns = 50'000'000;
  std::shared_ptr<ReplayTimeline> timeline;
  ASSERT_TRUE(ReplayTimeline::create(rc, timeline));
  std::unique_ptr<Camera> camera = makeReplayCamera(timeline);
  CameraConfig cc;
  cc.width = kWidth;
  cc.height = kHeight;
  ASSERT_TRUE(camera->open(cc));
  ASSERT_TRUE(camera->start());
  const std::vector<Seen> seen =
      runToLocalizer(*camera, 3, [&](std::int64_t t) { return timeline->sensorNs(t); });
  camera->close();
  ASSERT_EQ(seen.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    // The replayed stamp maps back to the recording's time base within the clock's rounding.
    EXPECT_NEAR(static_cast<double>(seen[i].stamp_ns), static_cast<double>(stamps[i]), 1000.0);
    EXPECT_EQ(seen[i].exposure_us, exposures[i]) << "frame " << i;
    EXPECT_DOUBLE_EQ(seen[i].exposure_s, exposures[i] * 1e-6) << "frame " << i;
    EXPECT_FLOAT_EQ(seen[i].analogue_gain, gains[i]) << "frame " << i;
  }
  std::remove(path.c_str());
}

// Reports per frame the exposure and gain it "used" and a sensor timestamp, like a backend
// reading request metadata.
class ExposureReportingCamera final : public Camera {
 public:
  DeviceStatus open(const CameraConfig&) override { return DeviceStatus::success(); }
  DeviceStatus start() override {
    t0_ns_ = monotonicNowNs();
    return DeviceStatus::success();
  }
  DeviceStatus next(int timeout_ms, CameraFrame& frame) override {
    if (index_ >= 3) {
      timespec ts{0, static_cast<long>(timeout_ms) * 1'000'000};
      nanosleep(&ts, nullptr);
      return DeviceStatus::error(ETIMEDOUT, "test camera: done");
    }
    timespec ts{0, 5'000'000};
    nanosleep(&ts, nullptr);
    frame.image = GrayView(px_.data(), kWidth, kHeight);
    frame.timestamp_ns = t0_ns_ + (index_ + 1) * 1'000'000;
    frame.dequeued_ns = monotonicNowNs();
    frame.sequence = static_cast<std::uint32_t>(index_);
    frame.exposure_us = 1000 * (index_ + 1);
    frame.analogue_gain = 1.5f * static_cast<float>(index_ + 1);
    stamps_.push_back(frame.timestamp_ns);
    ++index_;
    return DeviceStatus::success();
  }
  void stop() override {}
  void close() override {}
  CameraStats stats() const override { return {}; }
  std::string describe() const override { return "exposure-reporting test camera"; }
  std::vector<std::int64_t> stamps_;

 private:
  std::vector<std::uint8_t> px_ = std::vector<std::uint8_t>(kWidth * kHeight, 50);
  std::int64_t t0_ns_ = 0;
  int index_ = 0;
};

TEST(FrameExposure, LiveCameraExposureAndSensorTimestampReachTheLocalizer) {
  ExposureReportingCamera camera;
  ASSERT_TRUE(camera.open(CameraConfig{}));
  ASSERT_TRUE(camera.start());
  const std::vector<Seen> seen = runToLocalizer(camera, 3, [](std::int64_t t) { return t; });
  ASSERT_EQ(seen.size(), 3u);
  ASSERT_EQ(camera.stamps_.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(seen[i].stamp_ns, camera.stamps_[i]) << "frame " << i;
    EXPECT_EQ(seen[i].exposure_us, 1000 * (i + 1)) << "frame " << i;
    EXPECT_FLOAT_EQ(seen[i].analogue_gain, 1.5f * static_cast<float>(i + 1)) << "frame " << i;
  }
}

}  // namespace
