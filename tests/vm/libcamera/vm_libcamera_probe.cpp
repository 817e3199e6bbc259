// signloc_vm_libcamera_probe: guest side of the x86-64 + vimc VM test (tests/vm/run-vimc.sh).
// Drives signloc's libcamera backend on the kernel's vimc driver through libcamera's own Vimc
// pipeline handler (media graph, pipeline configuration, buffer allocation, requests), and the
// frames through the capture thread -> SPSC queue -> time-ordered merger -> Localizer::onFrame
// path signlocd runs (the sensor timestamp and exposure each frame arrives with are checked
// against what the backend set for it).
// Dynamically linked (libcamera ships no static library): run-vimc.sh copies its libraries.
//
//   signloc_vm_libcamera_probe SYSFS_DRIVER SYSFS_DEVICE     e.g. /sys/bus/platform/drivers/vimc vimc.0
//
// Prints "CHECK ok|FAIL ..." per assertion, "FIGURE ..." lines, and LIBCAMERATEST PASS|FAIL.
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "../vm_probe.hpp"
#include "localizer.hpp"
#include "signloc/platform/camera.hpp"
#include "signloc/platform/clock.hpp"
#include "signloc/platform/libcamera_camera.hpp"
#include "signloc/platform/sensor_threads.hpp"

using namespace signloc::platform;
using signloc::vmprobe::Checker;
using signloc::vmprobe::printLatency;
using signloc::vmprobe::writeSysfs;

namespace {

struct StreamResult {
  int frames = 0;
  bool size_ok = true;
  bool monotonic = true;  ///< timestamps strictly increasing
  double fps = 0.0;       ///< from the first and last timestamp
  std::int64_t first_frame_ns = 0;  ///< CLOCK_MONOTONIC when the first frame was ready
};

// Streams `n` frames straight from the Camera (no thread); appends the buffer timestamp ->
// gray-ready latency.
StreamResult streamDirect(Camera& cam, int n, int width, int height,
                          std::vector<double>& latency_ms) {
  StreamResult r;
  std::int64_t first_ns = 0, last_ns = 0;
  for (int attempts = 0; r.frames < n && attempts < n + 20; ++attempts) {
    CameraFrame f;
    const DeviceStatus s = cam.next(3000, f);
    if (!s) {
      std::printf("  next: %s\n", s.message.c_str());
      continue;
    }
    if (f.image.width != width || f.image.height != height) r.size_ok = false;
    unsigned sum = 0;  // read the gray image: it is really mapped
    for (int v = 0; v < f.image.height; v += 16) sum += f.image.row(v)[v % f.image.width];
    (void)sum;
    if (r.frames > 0 && f.timestamp_ns <= last_ns) r.monotonic = false;
    if (r.frames == 0) {
      first_ns = f.timestamp_ns;
      r.first_frame_ns = f.dequeued_ns;
    }
    last_ns = f.timestamp_ns;
    latency_ms.push_back(static_cast<double>(f.dequeued_ns - f.timestamp_ns) / 1e6);
    ++r.frames;
  }
  if (r.frames > 1) r.fps = (r.frames - 1) / (static_cast<double>(last_ns - first_ns) / 1e9);
  return r;
}

// Passes a camera through and remembers, per sequence number, the sensor timestamp, exposure and
// gain the backend set in each frame (read by the capture thread, checked by the consumer).
class BackendValues final : public Camera {
 public:
  struct Values {
    std::int64_t t_ns;
    std::int32_t exposure_us;
    float gain;
  };
  explicit BackendValues(Camera& cam) : cam_(cam) {}
  DeviceStatus open(const CameraConfig& c) override { return cam_.open(c); }
  DeviceStatus start() override { return cam_.start(); }
  DeviceStatus next(int timeout_ms, CameraFrame& f) override {
    const DeviceStatus s = cam_.next(timeout_ms, f);
    if (s) {
      std::lock_guard<std::mutex> lock(mutex_);
      values_[f.sequence] = {f.timestamp_ns, f.exposure_us, f.analogue_gain};
    }
    return s;
  }
  void stop() override { cam_.stop(); }
  void close() override { cam_.close(); }
  CameraStats stats() const override { return cam_.stats(); }
  std::string describe() const override { return cam_.describe(); }
  bool find(std::uint32_t sequence, Values& out) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = values_.find(sequence);
    if (it == values_.end()) return false;
    out = it->second;
    return true;
  }

 private:
  Camera& cam_;
  mutable std::mutex mutex_;
  std::map<std::uint32_t, Values> values_;
};

// The frames through CameraThread -> FramePool -> SampleQueue -> TimeOrderedMerger ->
// Localizer::onFrame, as signlocd consumes them: buffer timestamp -> core input latency, rate,
// monotonic stamps, gray size, and the stamp / exposure / gain the localizer received with each
// frame equal to what the backend set (from libcamera's request metadata).
void streamPipeline(Camera& backend, const CameraConfig& c, int n, Checker& check) {
  BackendValues cam(backend);
  signloc::firmware::Localizer localizer;  // not configured: keeps the frame's exposure only
  int values_equal = 0, exposure_reported = 0;
  auto pool = std::make_unique<FramePool>(4, c.width, c.height);
  auto thread = std::make_unique<CameraThread>("camera", 0, cam, *pool);
  ThreadPolicy policy;
  policy.fifo_priority = 20;
  thread->start(policy);
  TimeOrderedMerger merger(20000000);
  check.expect(merger.addSource(&thread->queue()), "merger source");
  std::vector<double> to_core_ms;
  bool monotonic = true, size_ok = true;
  std::int64_t first_ns = 0, last_ns = 0, first_in_ns = 0, last_in_ns = 0;
  const std::int64_t deadline = monotonicNowNs() + 60000000000LL;
  while (static_cast<int>(to_core_ms.size()) < n && monotonicNowNs() < deadline) {
    SensorSample sample;
    if (!merger.next(sample, monotonicNowNs())) {
      timespec ts{0, 500000};  // the consumer's 0.5 ms polling period
      nanosleep(&ts, nullptr);
      continue;
    }
    const std::int64_t core_ns = monotonicNowNs();
    const signloc::GrayView img = pool->view(sample.slot);
    if (img.width != c.width || img.height != c.height) size_ok = false;
    (void)localizer.onFrame(sample.t_ns, img,
                            {sample.t_ns, sample.exposure_us, sample.analogue_gain});
    const signloc::firmware::FrameExposure& e = localizer.lastFrameExposure();
    BackendValues::Values set{};
    if (cam.find(sample.sequence, set) && e.stamp_ns == set.t_ns &&
        e.exposure_us == set.exposure_us && e.analogue_gain == set.gain)
      ++values_equal;
    if (e.exposure_us > 0) ++exposure_reported;
    if (!to_core_ms.empty() && sample.t_ns <= last_ns) monotonic = false;
    if (to_core_ms.empty()) {
      first_ns = sample.t_ns;
      first_in_ns = core_ns;
    }
    last_ns = sample.t_ns;
    last_in_ns = core_ns;
    to_core_ms.push_back(static_cast<double>(core_ns - sample.t_ns) / 1e6);
    pool->release(sample.slot);
  }
  thread->requestStop();
  thread->join();
  const int got = static_cast<int>(to_core_ms.size());
  const double fps = got > 1 ? (got - 1) / (static_cast<double>(last_ns - first_ns) / 1e9) : 0.0;
  const double fps_in =
      got > 1 ? (got - 1) / (static_cast<double>(last_in_ns - first_in_ns) / 1e9) : 0.0;
  std::printf("FIGURE libcamera_pipeline_frames n=%d fps=%.1f (sensor timestamps) %.1f (arrival)\n",
              got, fps, fps_in);
  check.expect(got == n, std::to_string(got) + " of " + std::to_string(n) +
                             " frames through thread + queue + merger");
  check.expect(size_ok, "every gray frame is " + std::to_string(c.width) + "x" +
                            std::to_string(c.height));
  check.expect(monotonic, "sensor timestamps strictly increasing");
  // vimc has no frame-rate control: its streamer thread paces frames at <= 60 fps, and the
  // emulated guest renders them slower (2-6 fps, depending on the host's load). So the rate is
  // checked for being real, not for a value: within vimc's bound, and the sensor timestamps
  // advance as fast as the frames arrive (within 30 %: they are stamps of real time).
  check.expect(fps >= 0.5 && fps <= 65.0, "frame rate " + std::to_string(fps) + " in 0.5..65 fps");
  check.expect(fps_in > 0.0 && fps / fps_in > 0.7 && fps / fps_in < 1.3,
               "timestamp rate " + std::to_string(fps) + " matches the arrival rate " +
                   std::to_string(fps_in));
  check.expect(thread->stats().queue_full.load() == 0, "no queue overflow");
  std::printf("FIGURE libcamera_frame_metadata frames=%d stamp_exposure_gain_as_set=%d "
              "exposure_reported=%d last_exposure_us=%d last_gain=%.2f\n",
              got, values_equal, exposure_reported, localizer.lastFrameExposure().exposure_us,
              static_cast<double>(localizer.lastFrameExposure().analogue_gain));
  check.expect(got > 0 && values_equal == got,
               "the localizer received every frame with the sensor timestamp, exposure and gain "
               "the backend set (" + std::to_string(values_equal) + " of " + std::to_string(got) +
                   ")");
  printLatency("libcamera_latency_ms buffer_timestamp->core_input", to_core_ms);
}

CameraConfig vimcConfig() {
  CameraConfig c;
  c.device = "";  // the first camera: vimc's "Sensor B" pipeline
  // libcamera 0.0.3's Vimc pipeline handler aligns sizes to 6 pixels (640x480 becomes 636x480,
  // which the backend rejects as an adjusted configuration): the largest such size within the
  // build's 640x480 image limit.
  c.width = 636;
  c.height = 480;
  c.fps = 30;
  c.buffers = 4;
  // Frames take up to ~0.7 s under TCG on a loaded host; 3 s keeps a slow frame from looking
  // like a lost camera.
  c.stall_timeout_ms = 3000;
  return c;
}

[[noreturn]] void quickExit(int rc) {
  std::fflush(stdout);
  std::_Exit(rc);
}

// A fresh process after the device came back: open, start and the first frames, timed from the
// bind (CLOCK_MONOTONIC ns printed by the first run).
int runReopen(std::int64_t bind_ns) {
  Checker check;
  auto cam = makeLibcameraCamera();
  const CameraConfig c = vimcConfig();
  DeviceStatus s;
  // The media graph of the rebound vimc appears a little after the bind returns.
  for (int i = 0; i < 50; ++i) {
    s = cam->open(c);
    if (s.code != -ENODEV) break;
    timespec ts{0, 100000000};
    nanosleep(&ts, nullptr);
  }
  if (s) s = cam->start();
  check.expect(s.ok(), "reopen in a new process: open + start " + s.message);
  std::vector<double> latency_ms;
  if (s) {
    const StreamResult r = streamDirect(*cam, 5, c.width, c.height, latency_ms);
    std::printf("FIGURE reopen_to_first_frame_ms %.0f (bind -> new process -> 5th frame: %.0f)\n",
                r.first_frame_ns > 0 ? static_cast<double>(r.first_frame_ns - bind_ns) / 1e6 : -1.0,
                static_cast<double>(monotonicNowNs() - bind_ns) / 1e6);
    check.expect(r.frames == 5 && r.size_ok && r.monotonic, "5 frames after reopen");
  }
  cam->stop();
  cam->close();
  return check.finish("LIBCAMERAREOPEN");
}

}  // namespace

int main(int argc, char** argv) {
  setvbuf(stdout, nullptr, _IOLBF, 0);
  if (argc > 2 && std::string(argv[1]) == "reopen") return runReopen(std::atoll(argv[2]));
  const std::string sysfs_driver = argc > 1 ? argv[1] : "/sys/bus/platform/drivers/vimc";
  const std::string sysfs_device = argc > 2 ? argv[2] : "vimc.0";
  Checker check;
  std::vector<double> latency_ms;

  auto cam = makeLibcameraCamera();
  const CameraConfig c = vimcConfig();
  DeviceStatus s = cam->open(c);
  check.expect(s.ok(), "open the first libcamera camera " + s.message);
  if (!s) return check.finish("LIBCAMERA");
  std::printf("  %s\n", cam->describe().c_str());
  s = cam->start();
  check.expect(s.ok(), "start " + s.message);
  if (!s) return check.finish("LIBCAMERA");
  std::printf("  %s\n", cam->describe().c_str());

  // 1. Stream through the sensor-thread path.
  streamPipeline(*cam, c, 30, check);

  // 2. Stop and start again: frames resume, stamps still increase.
  cam->stop();
  s = cam->start();
  check.expect(s.ok(), "start again after stop " + s.message);
  if (s) {
    const StreamResult r = streamDirect(*cam, 10, c.width, c.height, latency_ms);
    check.expect(r.frames == 10 && r.size_ok && r.monotonic,
                 "10 frames after restart (" + std::to_string(r.frames) + ", size " +
                     (r.size_ok ? "ok" : "wrong") + ", stamps " +
                     (r.monotonic ? "increasing" : "NOT increasing") + ")");
  }

  // 3. Unplug: unbind vimc while streaming -> -ENODEV naming the camera (the Vimc pipeline
  // handler never reports the removal, so it shows as requests that stop completing), then
  // bind again. libcamera 0.0.3 cannot stop or replace a camera that vanished while streaming
  // in the same process (libcamera_camera.cpp, park()): the reopen is a new process, timed
  // from the bind by `signloc_vm_libcamera_probe reopen BIND_NS`.
  check.expect(writeSysfs(sysfs_driver + "/unbind", sysfs_device),
               "unbind " + sysfs_device + " via " + sysfs_driver + "/unbind");
  const std::int64_t unbind_ns = monotonicNowNs();
  bool saw_enodev = false;
  CameraFrame f;
  for (int i = 0; i < 20 && !saw_enodev; ++i) {
    const DeviceStatus n = cam->next(500, f);
    if (!n.ok() && n.code != -ENODEV) std::printf("  next: %s\n", n.message.c_str());
    if (n.code == -ENODEV) {
      saw_enodev = true;
      std::printf("  unplug reported: %s\n", n.message.c_str());
      check.expect(n.message.find("libcamera") != std::string::npos &&
                       n.message.find("camera lost") != std::string::npos &&
                       n.message.find("restart") != std::string::npos,
                   "ENODEV message names the libcamera camera, the loss and the remedy");
    }
  }
  check.expect(saw_enodev, "unplug reported as -ENODEV");
  std::printf("FIGURE unbind_to_enodev_ms %.0f (stall_timeout_ms %d)\n",
              static_cast<double>(monotonicNowNs() - unbind_ns) / 1e6, c.stall_timeout_ms);
  const DeviceStatus gone = cam->next(300, f);
  check.expect(gone.code == -ENODEV, "still -ENODEV while gone: " + gone.message);
  const CameraStats stats = cam->stats();
  check.expect(stats.disconnects == 1, "stats: disconnects=" + std::to_string(stats.disconnects));
  cam->stop();
  cam->close();  // releases nothing into libcamera: must not abort
  check.expect(true, "stop + close of the lost camera returned");
  check.expect(writeSysfs(sysfs_driver + "/bind", sysfs_device), "bind " + sysfs_device + " again");
  std::printf("BIND_NS=%lld\n", static_cast<long long>(monotonicNowNs()));
  // The returning device's hot-plug events must not reach the abandoned camera's pipeline
  // handlers (libcamera 0.0.3 crashes there): this process lives on while they arrive.
  const DeviceStatus after = cam->next(1500, f);
  check.expect(after.code == -ENODEV, "parked camera survives the device's return: " + after.message);
  printLatency("libcamera_latency_ms buffer_timestamp->gray_ready (direct)", latency_ms);
  // The abandoned camera and its CameraManager are never destroyed: leave without static
  // destructors.
  quickExit(check.finish("LIBCAMERA"));
}
