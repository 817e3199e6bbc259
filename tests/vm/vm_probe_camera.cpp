// Guest side of the x86-64 + vivid VM test (tests/vm/run-vivid.sh): exercises the V4L2 backend
// of signloc::platform on the kernel's own vivid driver. Prints one "CHECK ok|FAIL ..." line per
// assertion, measured figures as "FIGURE ..." lines, and returns non-zero on any failure.
#include <dirent.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "signloc/platform/camera.hpp"
#include "signloc/platform/clock.hpp"
#include "vm_probe.hpp"

namespace signloc::vmprobe {

using namespace signloc::platform;

namespace {

int countOpenFds() {
  int n = 0;
  if (DIR* d = opendir("/proc/self/fd")) {
    while (readdir(d) != nullptr) ++n;
    closedir(d);
  }
  return n;
}

int countVideoMappings() {
  int n = 0;
  if (FILE* f = std::fopen("/proc/self/maps", "r")) {
    char line[512];
    while (std::fgets(line, sizeof line, f) != nullptr)
      if (std::strstr(line, "/dev/video") != nullptr) ++n;
    std::fclose(f);
  }
  return n;
}

// Streams `n` frames; checks size and records buffer-timestamp -> gray-ready latency.
bool streamFrames(Camera& cam, int n, Checker& check, std::vector<double>& latency_ms,
                  std::uint32_t* last_sequence = nullptr) {
  int got = 0;
  std::int64_t first_ns = 0, last_ns = 0;
  for (int attempts = 0; got < n && attempts < n + 20; ++attempts) {
    CameraFrame f;
    const DeviceStatus s = cam.next(3000, f);
    if (!s) {
      std::printf("  next: %s\n", s.message.c_str());
      continue;
    }
    if (f.image.width != 640 || f.image.height != 480) {
      check.expect(false, "frame is 640x480");
      return false;
    }
    // Touch every pixel row: the gray image is really readable.
    unsigned sum = 0;
    for (int v = 0; v < f.image.height; v += 16) sum += f.image.row(v)[v % f.image.width];
    (void)sum;
    latency_ms.push_back(static_cast<double>(f.dequeued_ns - f.timestamp_ns) / 1e6);
    if (got == 0) first_ns = f.timestamp_ns;
    last_ns = f.timestamp_ns;
    if (last_sequence != nullptr) *last_sequence = f.sequence;
    ++got;
  }
  if (got > 1)
    std::printf("  %d frames, %.1f fps (buffer timestamps)\n", got,
                (got - 1) / (static_cast<double>(last_ns - first_ns) / 1e9));
  return got == n;
}

}  // namespace

int runCamera(int argc, char** argv) {
  Checker check;
  const std::string dev = argc > 0 ? argv[0] : "/dev/video0";
  const std::string sysfs_driver = argc > 1 ? argv[1] : "/sys/bus/platform/drivers/vivid";
  const std::string sysfs_device = argc > 2 ? argv[2] : "vivid.0";
  std::vector<double> latency_ms;
  check.expect(setVividStartOfExposure(dev), "vivid timestamp source = start of exposure");
  const int fds_before = countOpenFds();

  // 1. Formats: YUYV (converted) and GREY (in place), 640x480, S_PARM 30 fps, 4 MMAP buffers.
  for (PixelFormat fmt : {PixelFormat::kYuyv, PixelFormat::kGrey}) {
    auto cam = makeV4l2Camera();
    CameraConfig c;
    c.device = dev;
    c.format = fmt;
    c.fps = 30;
    c.buffers = 4;
    const DeviceStatus s = cam->open(c);
    check.expect(s.ok(), std::string("open ") + toString(fmt) + " " + s.message);
    if (!s) continue;
    std::printf("  %s\n", cam->describe().c_str());
    check.expect(cam->describe().find(std::string(toString(fmt)) + " 640x480") != std::string::npos,
                 std::string("negotiated ") + toString(fmt) + " 640x480");
    const DeviceStatus st = cam->start();
    check.expect(st.ok(), "start " + st.message);
    if (!st) continue;
    check.expect(streamFrames(*cam, 10, check, latency_ms),
                 std::string("10 frames of ") + toString(fmt));
    const CameraStats stats = cam->stats();
    std::printf("  stats: frames=%llu dropped=%llu errors=%llu\n",
                static_cast<unsigned long long>(stats.frames),
                static_cast<unsigned long long>(stats.dropped),
                static_cast<unsigned long long>(stats.error_buffers));
    cam->stop();
    cam->close();
  }
  // Auto negotiation picks GREY (no conversion) on vivid.
  {
    auto cam = makeV4l2Camera();
    CameraConfig c;
    c.device = dev;
    const DeviceStatus s = cam->open(c);
    check.expect(s.ok() && cam->describe().find("GREY") != std::string::npos,
                 "auto format prefers GREY: " + (s.ok() ? cam->describe() : s.message));
  }
  check.expect(countOpenFds() == fds_before, "no file descriptor leaked after close");

  // 2. Unplug: unbind vivid while streaming, expect -ENODEV, bind again, expect a reopen.
  {
    auto cam = makeV4l2Camera();
    CameraConfig c;
    c.device = dev;
    c.format = PixelFormat::kYuyv;
    c.reopen_interval_ms = 100;
    DeviceStatus s = cam->open(c);
    if (s) s = cam->start();
    check.expect(s.ok(), "open for unplug test " + s.message);
    std::uint32_t seq = 0;
    check.expect(streamFrames(*cam, 3, check, latency_ms, &seq), "3 frames before unplug");
    check.expect(writeSysfs(sysfs_driver + "/unbind", sysfs_device),
                 "unbind " + sysfs_device + " via " + sysfs_driver + "/unbind");
    bool saw_enodev = false;
    for (int i = 0; i < 20 && !saw_enodev; ++i) {
      CameraFrame f;
      const DeviceStatus n = cam->next(500, f);
      if (n.code == -ENODEV) {
        saw_enodev = true;
        std::printf("  unplug reported: %s\n", n.message.c_str());
        check.expect(n.message.find(dev) != std::string::npos, "ENODEV message names " + dev);
      }
    }
    check.expect(saw_enodev, "unplug reported as -ENODEV");
    check.expect(countVideoMappings() == 0, "buffers unmapped while the device is gone");
    // While gone: still -ENODEV, no crash.
    CameraFrame f;
    const DeviceStatus gone = cam->next(300, f);
    check.expect(gone.code == -ENODEV, "still -ENODEV while gone: " + gone.message);
    check.expect(writeSysfs(sysfs_driver + "/bind", sysfs_device),
                 "bind " + sysfs_device + " again");
    const std::int64_t t0 = monotonicNowNs();
    bool back = false;
    for (int i = 0; i < 100 && !back; ++i) {
      const DeviceStatus n = cam->next(500, f);
      if (n.ok())
        back = true;
      else if (n.code == -EAGAIN)
        std::printf("  %s\n", n.message.c_str());
    }
    check.expect(back, "frames again after the device came back");
    // A rebound vivid starts with default controls: stamp at start of exposure again.
    check.expect(setVividStartOfExposure(dev), "vivid timestamp source reset after rebind");
    std::printf("FIGURE reopen_to_first_frame_ms %.0f\n",
                static_cast<double>(monotonicNowNs() - t0) / 1e6);
    check.expect(streamFrames(*cam, 5, check, latency_ms), "5 frames after reopen");
    const CameraStats stats = cam->stats();
    check.expect(stats.disconnects == 1 && stats.reopens == 1,
                 "stats: disconnects=" + std::to_string(stats.disconnects) +
                     " reopens=" + std::to_string(stats.reopens));
    cam->stop();
    cam->close();
  }
  check.expect(countOpenFds() == fds_before, "no file descriptor leaked after unplug/reopen");
  check.expect(countVideoMappings() == 0, "no buffer mapping leaked");

  printLatency("capture_latency_ms (buffer timestamp -> gray frame ready)", latency_ms);
  return check.finish("V4L2");
}

}  // namespace signloc::vmprobe
