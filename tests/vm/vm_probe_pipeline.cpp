// Guest side, x86-64 + vivid: the capture thread -> SPSC queue -> time-ordered merger path, as
// signlocd runs it. Measures the capture latency from the V4L2 buffer timestamp (and from the
// moment the capture thread published the frame) to the consumer, i.e. to core input.
#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include "signloc/platform/camera.hpp"
#include "signloc/platform/clock.hpp"
#include "signloc/platform/sensor_threads.hpp"
#include "vm_probe.hpp"

namespace signloc::vmprobe {

using namespace signloc::platform;

// vivid stamps buffers with computed frame times; by default the *end* of the frame period,
// which lies in the future when the frame is handed out early. Its "Timestamp Source" control
// switches to start of exposure, which is what a real sensor's latency is measured from.
bool setVividStartOfExposure(const std::string& dev) {
  const int fd = ::open(dev.c_str(), O_RDWR);
  if (fd < 0) return false;
  bool done = false;
  v4l2_queryctrl q{};
  q.id = V4L2_CTRL_FLAG_NEXT_CTRL;
  while (ioctl(fd, VIDIOC_QUERYCTRL, &q) == 0) {
    if (std::strcmp(reinterpret_cast<const char*>(q.name), "Timestamp Source") == 0) {
      v4l2_control c{};
      c.id = q.id;
      c.value = 1;  // "Start of Exposure"
      done = ioctl(fd, VIDIOC_S_CTRL, &c) == 0;
      break;
    }
    q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
  }
  ::close(fd);
  return done;
}

int runPipeline(int argc, char** argv) {
  Checker check;
  const std::string dev = argc > 0 ? argv[0] : "/dev/video0";
  check.expect(setVividStartOfExposure(dev), "vivid timestamp source = start of exposure");
  auto cam = makeV4l2Camera();
  CameraConfig c;
  c.device = dev;
  c.format = PixelFormat::kYuyv;
  c.fps = 30;
  DeviceStatus s = cam->open(c);
  if (s) s = cam->start();
  check.expect(s.ok(), "camera open+start " + s.message);
  if (!s) return check.finish("PIPELINE");

  auto pool = std::make_unique<FramePool>(4, c.width, c.height);
  auto thread = std::make_unique<CameraThread>("camera", 0, *cam, *pool);
  ThreadPolicy policy;
  policy.fifo_priority = 20;  // the guest runs as root: SCHED_FIFO must be permitted
  policy.cpu = 0;
  thread->start(policy);
  TimeOrderedMerger merger(20000000);
  check.expect(merger.addSource(&thread->queue()), "merger source");

  std::vector<double> from_buffer_ms, from_publish_ms;
  std::uint32_t last_seq = 0;
  bool in_order = true;
  const std::int64_t deadline = monotonicNowNs() + 20000000000LL;
  while (from_buffer_ms.size() < 30 && monotonicNowNs() < deadline) {
    SensorSample sample;
    if (!merger.next(sample, monotonicNowNs())) {
      struct timespec ts {
        0, 500000
      };  // 0.5 ms: the consumer's polling period
      nanosleep(&ts, nullptr);
      continue;
    }
    const std::int64_t core_input_ns = monotonicNowNs();  // where core would be called
    from_buffer_ms.push_back(static_cast<double>(core_input_ns - sample.t_ns) / 1e6);
    from_publish_ms.push_back(static_cast<double>(core_input_ns - sample.published_ns) / 1e6);
    if (from_buffer_ms.size() > 1 && sample.sequence <= last_seq) in_order = false;
    last_seq = sample.sequence;
    pool->release(sample.slot);
  }
  thread->requestStop();
  thread->join();
  const std::string policy_message = thread->lastMessage();
  check.expect(policy_message.empty(), "SCHED_FIFO 20 + CPU 0 applied as root" +
                                           (policy_message.empty() ? "" : ": " + policy_message));
  check.expect(from_buffer_ms.size() == 30, "30 frames through thread + queue + merger");
  check.expect(in_order, "frames in sequence order");
  check.expect(thread->stats().queue_full.load() == 0, "no queue overflow");
  std::printf("  camera stats: dropped=%llu no_free_slot=%llu\n",
              static_cast<unsigned long long>(cam->stats().dropped),
              static_cast<unsigned long long>(thread->stats().no_free_slot.load()));
  cam->stop();
  cam->close();
  printLatency("pipeline_latency_ms buffer_timestamp->core_input", from_buffer_ms);
  printLatency("pipeline_latency_ms published->core_input", from_publish_ms);
  return check.finish("PIPELINE");
}

}  // namespace signloc::vmprobe
