#include "signloc/platform/sensor_threads.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <memory>
#include <thread>
#include <vector>

#include "signloc/platform/clock.hpp"

namespace signloc::platform {
namespace {

SensorSample at(std::int64_t t, std::uint8_t source) {
  SensorSample s;
  s.t_ns = t;
  s.source = source;
  return s;
}

TEST(TimeOrderedMerger, AFutureStampDoesNotHoldItsQueueBack) {
  auto a = std::make_unique<SampleQueue>();
  auto b = std::make_unique<SampleQueue>();
  TimeOrderedMerger m(100);
  ASSERT_TRUE(m.addSource(a.get()));
  ASSERT_TRUE(m.addSource(b.get()));
  // a's clock jumped 1e6 ns ahead once; b streams samples that are always younger than hold.
  for (std::int64_t t : {1'001'000, 1010, 1020}) ASSERT_TRUE(a->tryPush(at(t, 0)));
  ASSERT_TRUE(b->tryPush(at(1150, 1)));
  SensorSample s;
  ASSERT_TRUE(m.next(s, 1200));  // the jumped head goes at once, counted out of order
  EXPECT_EQ(s.t_ns, 1'001'000);
  EXPECT_EQ(m.outOfOrder(), 1u);
  ASSERT_TRUE(m.next(s, 1200));
  EXPECT_EQ(s.t_ns, 1010);
  ASSERT_TRUE(m.next(s, 1200));
  EXPECT_EQ(s.t_ns, 1020);
  EXPECT_EQ(m.outOfOrder(), 1u);  // the later samples are in order
}

TEST(TimeOrderedMerger, InterleavesSourcesByTimestamp) {
  auto a = std::make_unique<SampleQueue>();
  auto b = std::make_unique<SampleQueue>();
  TimeOrderedMerger m(1000);
  ASSERT_TRUE(m.addSource(a.get()));
  ASSERT_TRUE(m.addSource(b.get()));
  for (std::int64_t t : {10, 30, 50}) ASSERT_TRUE(a->tryPush(at(t, 0)));
  for (std::int64_t t : {20, 40}) ASSERT_TRUE(b->tryPush(at(t, 1)));
  SensorSample s;
  std::int64_t want[] = {10, 20, 30, 40};
  for (std::int64_t w : want) {
    ASSERT_TRUE(m.next(s, 0));
    EXPECT_EQ(s.t_ns, w);
  }
  // b is empty now: 50 is held until it is hold_ns old.
  EXPECT_FALSE(m.next(s, 500));
  ASSERT_TRUE(m.next(s, 1050));
  EXPECT_EQ(s.t_ns, 50);
  EXPECT_FALSE(m.next(s, 5000));
  EXPECT_EQ(m.outOfOrder(), 0u);
  // A late sample older than one already released is delivered and counted.
  ASSERT_TRUE(b->tryPush(at(45, 1)));
  ASSERT_TRUE(m.next(s, 5000));
  EXPECT_EQ(s.t_ns, 45);
  EXPECT_EQ(m.outOfOrder(), 1u);
}

TEST(ThreadPolicy, ImpossibleAffinityIsReportedNotFatal) {
  ThreadPolicy p;
  p.cpu = CPU_SETSIZE - 1;  // no such CPU on this machine
  const DeviceStatus s = applyThreadPolicy(p, "test-thread");
  ASSERT_FALSE(s);
  EXPECT_NE(s.message.find("test-thread: CPU affinity"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("continuing with normal scheduling"), std::string::npos);
}

TEST(ThreadPolicy, FifoEitherAppliesOrExplains) {
  std::thread t([] {
    ThreadPolicy p;
    p.fifo_priority = 10;
    const DeviceStatus s = applyThreadPolicy(p, "fifo-thread");
    if (!s) {
      EXPECT_NE(s.message.find("SCHED_FIFO priority 10 not applied"), std::string::npos)
          << s.message;
    }
  });
  t.join();
}

// A camera that produces `total` synthetic 8x4 frames, one per next() call.
class FakeCamera final : public Camera {
 public:
  explicit FakeCamera(int total, int period_ms = 0) : total_(total), period_ms_(period_ms) {}
  DeviceStatus open(const CameraConfig&) override { return DeviceStatus::success(); }
  DeviceStatus start() override { return DeviceStatus::success(); }
  DeviceStatus next(int, CameraFrame& f) override {
    if (produced_ >= total_) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      return DeviceStatus::error(ETIMEDOUT, "fake: done");
    }
    if (period_ms_ > 0) std::this_thread::sleep_for(std::chrono::milliseconds(period_ms_));
    for (auto& p : pixels_) p = static_cast<std::uint8_t>(produced_);
    f.image = GrayView(pixels_, 8, 4);
    f.timestamp_ns = 1000 + produced_;
    f.sequence = static_cast<std::uint32_t>(produced_);
    ++produced_;
    return DeviceStatus::success();
  }
  void stop() override {}
  void close() override {}
  CameraStats stats() const override { return {}; }
  std::string describe() const override { return "fake"; }

 private:
  int total_;
  int period_ms_;
  int produced_ = 0;
  std::uint8_t pixels_[32] = {};
};

TEST(CameraThread, PublishesFramesThroughThePoolAndCountsExhaustion) {
  FakeCamera cam(20);
  FramePool pool(3, 8, 4);
  CameraThread thread("cam", 0, cam, pool);
  thread.start(ThreadPolicy{});
  // The consumer holds every slot for a while: frames beyond 3 are lost and counted.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  thread.requestStop();
  thread.join();
  SensorSample s;
  int got = 0;
  while (thread.queue().tryPop(s)) {
    EXPECT_EQ(s.kind, SampleKind::kFrame);
    EXPECT_EQ(pool.view(s.slot).at(0, 0), static_cast<std::uint8_t>(s.sequence));
    EXPECT_EQ(s.t_ns, 1000 + static_cast<std::int64_t>(s.sequence));
    ++got;
  }
  EXPECT_EQ(got, 3);
  EXPECT_EQ(thread.stats().samples.load(), 3u);
  EXPECT_EQ(thread.stats().no_free_slot.load(), 17u);
}

TEST(CameraThread, HeartbeatShowsARunningThreadOnly) {
  FakeCamera cam(0);  // every wait times out: the thread idles, alive
  FramePool pool(3, 8, 4);
  CameraThread thread("cam", 0, cam, pool);
  constexpr std::int64_t kMaxAgeNs = 500'000'000;
  EXPECT_FALSE(thread.alive(monotonicNowNs(), kMaxAgeNs));  // not started
  thread.start(ThreadPolicy{});
  bool seen = false;
  for (int i = 0; i < 200 && !seen; ++i) {
    seen = thread.alive(monotonicNowNs(), kMaxAgeNs);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE(seen);
  // A beat older than the allowed age (the thread stuck in one wait) is not alive.
  EXPECT_FALSE(thread.alive(monotonicNowNs() + 2 * kMaxAgeNs, kMaxAgeNs));
  thread.requestStop();
  thread.join();
  EXPECT_FALSE(thread.alive(monotonicNowNs(), kMaxAgeNs));  // run() returned
}

// A camera that delivers frames, then reports itself gone (-ENODEV, as an unplugged V4L2 device
// or a parked libcamera camera does), then comes back (-EAGAIN "reopened", frames again).
class VanishingCamera final : public Camera {
 public:
  std::atomic<int> phase{0};  ///< 0 frames, 1 gone, 2 reopened + frames
  DeviceStatus open(const CameraConfig&) override { return DeviceStatus::success(); }
  DeviceStatus start() override { return DeviceStatus::success(); }
  DeviceStatus next(int, CameraFrame& f) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    const int p = phase.load();
    if (p == 1) return DeviceStatus::error(ENODEV, "vanishing: device is gone; waiting to reopen");
    if (p == 2 && !reopened_) {
      reopened_ = true;
      return DeviceStatus::error(EAGAIN, "vanishing: reopened, streaming again");
    }
    f.image = GrayView(pixels_, 8, 4);
    f.timestamp_ns = monotonicNowNs();
    return DeviceStatus::success();
  }
  void stop() override {}
  void close() override {}
  CameraStats stats() const override { return {}; }
  std::string describe() const override { return "vanishing"; }

 private:
  bool reopened_ = false;
  std::uint8_t pixels_[32] = {};
};

TEST(CameraThread, UnavailableSinceTracksAGoneCameraUntilItIsBack) {
  VanishingCamera cam;
  FramePool pool(2, 8, 4);
  CameraThread thread("cam", 0, cam, pool);
  thread.start(ThreadPolicy{});
  const auto waitFor = [&](auto pred) {
    for (int i = 0; i < 500 && !pred(); ++i) {
      SensorSample s;
      while (thread.queue().tryPop(s)) pool.release(s.slot);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return pred();
  };
  EXPECT_TRUE(waitFor([&] { return thread.stats().samples.load() >= 3; }));
  EXPECT_EQ(thread.unavailableSinceNs(), 0);
  const std::int64_t gone_ns = monotonicNowNs();
  cam.phase = 1;
  ASSERT_TRUE(waitFor([&] { return thread.unavailableSinceNs() != 0; }));
  const std::int64_t since = thread.unavailableSinceNs();
  EXPECT_GE(since, gone_ns);
  // Further -ENODEV calls keep the first instant (the outage's start).
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_EQ(thread.unavailableSinceNs(), since);
  EXPECT_NE(thread.lastMessage().find("device is gone"), std::string::npos);
  cam.phase = 2;
  EXPECT_TRUE(waitFor([&] { return thread.unavailableSinceNs() == 0; }));
  thread.requestStop();
  thread.join();
}

TEST(CameraThread, ReleasedSlotsAreReused) {
  FakeCamera cam(50, 2);  // 500 fps: the consumer below keeps up
  FramePool pool(2, 8, 4);
  CameraThread thread("cam", 0, cam, pool);
  thread.start(ThreadPolicy{});
  int got = 0;
  const std::int64_t deadline = monotonicNowNs() + 5000000000LL;
  while (static_cast<std::uint64_t>(got) + thread.stats().no_free_slot.load() < 50 &&
         monotonicNowNs() < deadline) {
    SensorSample s;
    if (thread.queue().tryPop(s)) {
      EXPECT_EQ(pool.view(s.slot).at(7, 3), static_cast<std::uint8_t>(s.sequence));
      pool.release(s.slot);
      ++got;
    } else {
      std::this_thread::yield();
    }
  }
  thread.requestStop();
  thread.join();
  EXPECT_EQ(static_cast<std::uint64_t>(got) + thread.stats().no_free_slot.load(), 50u);
  EXPECT_GT(got, 2);  // more frames than slots: released slots were reused
}

// A frame processor in the capture thread: every frame is turned into one small sample there;
// the pool is never used, so a consumer that holds on to nothing still gets every frame.
class MeanGray final : public FrameProcessor {
 public:
  bool process(const CameraFrame& f, SensorSample& out) noexcept override {
    out.kind = SampleKind::kVisualOdometry;
    out.t_ns = f.timestamp_ns;
    out.v_mps = f.image.at(0, 0);
    return f.sequence % 4 != 3;  // every fourth frame publishes nothing
  }
};

TEST(CameraThread, AFrameProcessorPublishesItsSamplesInsteadOfFrames) {
  FakeCamera cam(20);
  FramePool pool(1, 8, 4);  // one slot, never released below: without the processor 19 lost
  MeanGray processor;
  CameraThread thread("cam", 2, cam, pool, &processor);
  thread.start(ThreadPolicy{});
  const std::int64_t deadline = monotonicNowNs() + 5000000000LL;
  while (thread.stats().samples.load() < 15 && monotonicNowNs() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  thread.requestStop();
  thread.join();
  EXPECT_EQ(thread.stats().no_free_slot.load(), 0u);
  int got = 0;
  SensorSample s;
  while (thread.queue().tryPop(s)) {
    EXPECT_EQ(s.kind, SampleKind::kVisualOdometry);
    EXPECT_EQ(s.source, 2);
    EXPECT_EQ(s.v_mps, static_cast<double>(s.t_ns - 1000));  // frame k: gray k, stamp 1000 + k
    EXPECT_NE((s.t_ns - 1000) % 4, 3);
    ++got;
  }
  EXPECT_EQ(got, 15);
}

// A downward camera over white-noise ground moving 3 px down the image per 30 Hz frame (the
// robot driving forward, GroundCameraModel's defaults: 1.67 mm / px).
class GroundCamera final : public Camera {
 public:
  static constexpr int kW = 160, kH = 120, kStepPx = 3, kFrames = 40;
  GroundCamera() : texture_(static_cast<std::size_t>(kW) * (kH + kStepPx * kFrames)) {
    std::uint32_t x = 7;
    for (auto& p : texture_) {
      x = x * 1664525u + 1013904223u;
      p = static_cast<std::uint8_t>(64 + (x >> 25));
    }
  }
  DeviceStatus open(const CameraConfig&) override { return DeviceStatus::success(); }
  DeviceStatus start() override { return DeviceStatus::success(); }
  DeviceStatus next(int, CameraFrame& f) override {
    if (produced_ >= kFrames) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      return DeviceStatus::error(ETIMEDOUT, "ground: done");
    }
    // Frame k shows texture row r at image row r + 3 k - offset: the content moves down.
    const std::size_t top = static_cast<std::size_t>(kStepPx) * (kFrames - produced_);
    f.image = GrayView(texture_.data() + top * kW, kW, kH);
    f.timestamp_ns = 1'000'000'000 + 33'333'333LL * produced_;
    f.sequence = static_cast<std::uint32_t>(produced_++);
    return DeviceStatus::success();
  }
  void stop() override {}
  void close() override {}
  CameraStats stats() const override { return {}; }
  std::string describe() const override { return "ground"; }

 private:
  std::vector<std::uint8_t> texture_;
  int produced_ = 0;
};

TEST(GroundOdometryProcessor, ComputesTheVelocitiesInTheCaptureThread) {
  GroundCamera cam;
  FramePool pool(1, GroundCamera::kW, GroundCamera::kH);
  GroundOdometryProcessor vo;
  odometry::GroundVoConfig bad;
  bad.camera.height_m = -1.0;
  EXPECT_FALSE(vo.configure(bad, nullptr).isOk());
  ASSERT_TRUE(vo.configure(odometry::GroundVoConfig{}, nullptr).isOk());
  CameraThread thread("ground", 1, cam, pool, &vo);
  thread.start(ThreadPolicy{});
  const std::int64_t deadline = monotonicNowNs() + 20000000000LL;
  while (vo.frames() < GroundCamera::kFrames && monotonicNowNs() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  thread.requestStop();
  thread.join();
  EXPECT_EQ(vo.frames(), static_cast<std::uint64_t>(GroundCamera::kFrames));
  EXPECT_EQ(vo.count(odometry::GroundVoVerdict::kFirstFrame), 1u);
  EXPECT_EQ(vo.count(odometry::GroundVoVerdict::kOk), GroundCamera::kFrames - 1u);
  const double v_expected = GroundCamera::kStepPx * (0.2 / 120.0) / 0.033333333;
  int got = 0;
  SensorSample s;
  while (thread.queue().tryPop(s)) {
    EXPECT_EQ(s.kind, SampleKind::kVisualOdometry);
    EXPECT_NEAR(s.v_mps, v_expected, 0.01 * v_expected);
    EXPECT_NEAR(s.omega_radps, 0.0, 0.01);
    EXPECT_EQ(s.t_ns, 1'000'000'000 + 33'333'333LL * (got + 1));
    ++got;
  }
  EXPECT_EQ(got, GroundCamera::kFrames - 1);
}

class FakeEncoder final : public Encoder {
 public:
  DeviceStatus open(const EncoderConfig&) override { return DeviceStatus::success(); }
  DeviceStatus poll(int, int& edges) override {
    edges = 0;
    if (step_ < 8) {
      (void)dec_.onEdge(
          step_ % 2 == 0 ? odometry::QuadratureChannel::kA : odometry::QuadratureChannel::kB,
          (step_ / 2) % 2 == 0, 100 + step_);
      // The sequence above is A1 B1 A0 B0 ...: forward.
      ++step_;
      edges = 1;
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return DeviceStatus::success();
  }
  EncoderReading reading() const override { return EncoderReading{dec_.counts(), 0}; }
  void close() override {}
  std::string describe() const override { return "fake"; }
  odometry::QuadratureDecoder dec_;
  int step_ = 0;
};

TEST(EncoderThread, PublishesCountsAfterEachBatch) {
  FakeEncoder enc;
  enc.dec_.reset(false, false, 0);
  EncoderThread thread("left", 2, enc);
  thread.start(ThreadPolicy{});
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  thread.requestStop();
  thread.join();
  SensorSample s, last;
  int got = 0;
  while (thread.queue().tryPop(s)) {
    last = s;
    ++got;
  }
  EXPECT_EQ(got, 8);
  EXPECT_EQ(last.kind, SampleKind::kEncoder);
  EXPECT_EQ(last.source, 2);
  EXPECT_EQ(last.ticks, 8);
  EXPECT_EQ(last.t_ns, 107);
  EXPECT_EQ(thread.reading().counts.ticks, 8);
}

}  // namespace
}  // namespace signloc::platform
