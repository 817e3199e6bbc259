// Guest side of the libcamera VM test (tests/vm/run-vimc.sh): the part of udevd that libcamera
// relies on, for a guest that has no udevd.
//
// libcamera enumerates cameras through libudev, and libudev (systemd 252) treats a device node as
// usable only when udevd has written its database entry /run/udev/data/c<major>:<minor>; it
// learns of hot-plug only from udevd's re-broadcast of each kernel uevent on the netlink group
// "udev" (2), never from the kernel's group (1). This bridge does both: it writes an
// "initialized" entry (I:1) for every character device that exists or is added (and removes it
// on removal), and re-broadcasts every kernel uevent to group 2 in libudev's message format, so
// libcamera's own hot-plug path (media device removed -> Camera::disconnected) runs as on a board
// with udevd.
//
//   signloc_vm_probe udev-bridge      prints UDEV_BRIDGE_READY, then runs until killed
#include <arpa/inet.h>
#include <dirent.h>
#include <linux/netlink.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "vm_probe.hpp"

namespace signloc::vmprobe {
namespace {

// libudev's monitor header (systemd src/libsystemd/sd-device/device-monitor.c).
struct MonitorNetlinkHeader {
  char prefix[8];                     ///< "libudev"
  std::uint32_t magic;                ///< htobe32(0xfeedcafe)
  std::uint32_t header_size;          ///< sizeof(MonitorNetlinkHeader)
  std::uint32_t properties_off;       ///< offset of the NUL-separated KEY=VALUE list
  std::uint32_t properties_len;
  std::uint32_t filter_subsystem_hash;  ///< htobe32(MurmurHash2(subsystem, seed 0)): libudev's
                                        ///< socket filter matches subscriptions against it
  std::uint32_t filter_devtype_hash;
  std::uint32_t filter_tag_bloom_hi;
  std::uint32_t filter_tag_bloom_lo;
};
static_assert(sizeof(MonitorNetlinkHeader) == 40, "libudev header layout");

constexpr unsigned kGroupKernel = 1;
constexpr unsigned kGroupUdev = 2;

// MurmurHash2 (Austin Appleby), as systemd's string_hash32().
std::uint32_t murmurHash2(const char* key, std::size_t len, std::uint32_t seed) {
  constexpr std::uint32_t m = 0x5bd1e995;
  constexpr int r = 24;
  std::uint32_t h = seed ^ static_cast<std::uint32_t>(len);
  const auto* data = reinterpret_cast<const unsigned char*>(key);
  while (len >= 4) {
    std::uint32_t k;
    std::memcpy(&k, data, 4);
    k *= m;
    k ^= k >> r;
    k *= m;
    h *= m;
    h ^= k;
    data += 4;
    len -= 4;
  }
  switch (len) {
    case 3:
      h ^= static_cast<std::uint32_t>(data[2]) << 16;
      [[fallthrough]];
    case 2:
      h ^= static_cast<std::uint32_t>(data[1]) << 8;
      [[fallthrough]];
    case 1:
      h ^= data[0];
      h *= m;
      break;
    default:
      break;
  }
  h ^= h >> 13;
  h *= m;
  h ^= h >> 15;
  return h;
}

std::string dbPath(const std::string& major, const std::string& minor) {
  return "/run/udev/data/c" + major + ":" + minor;
}

void markInitialized(const std::string& path) {
  if (FILE* f = std::fopen(path.c_str(), "w")) {
    std::fputs("I:1\n", f);
    std::fclose(f);
  }
}

// Entries for the nodes that exist before the bridge starts ("major:minor" in each dev file).
void markExisting(const char* dir) {
  DIR* d = opendir(dir);
  if (d == nullptr) return;
  while (dirent* e = readdir(d)) {
    if (e->d_name[0] == '.') continue;
    const std::string dev_file = std::string(dir) + "/" + e->d_name + "/dev";
    FILE* f = std::fopen(dev_file.c_str(), "r");
    if (f == nullptr) continue;
    unsigned major = 0, minor = 0;
    if (std::fscanf(f, "%u:%u", &major, &minor) == 2)
      markInitialized(dbPath(std::to_string(major), std::to_string(minor)));
    std::fclose(f);
  }
  closedir(d);
}

}  // namespace

int runUdevBridge(int /*argc*/, char** /*argv*/) {
  mkdir("/run/udev", 0755);
  mkdir("/run/udev/data", 0755);
  const int sock = socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_KOBJECT_UEVENT);
  if (sock < 0) {
    std::printf("UDEV_BRIDGE socket: %s\n", std::strerror(errno));
    return 1;
  }
  sockaddr_nl local{};
  local.nl_family = AF_NETLINK;
  local.nl_groups = kGroupKernel;
  if (bind(sock, reinterpret_cast<sockaddr*>(&local), sizeof local) < 0) {
    std::printf("UDEV_BRIDGE bind: %s\n", std::strerror(errno));
    return 1;
  }
  // After the bind, so a device added between the scan and the first recv is not missed.
  for (const char* dir : {"/sys/class/video4linux", "/sys/bus/media/devices", "/sys/class/dma_heap"})
    markExisting(dir);
  std::printf("UDEV_BRIDGE_READY\n");
  std::fflush(stdout);

  std::vector<char> buf(16384);
  for (;;) {
    const ssize_t n = recv(sock, buf.data(), buf.size() - 1, 0);
    if (n < 0) {
      if (errno == EINTR || errno == ENOBUFS) continue;
      std::printf("UDEV_BRIDGE recv: %s\n", std::strerror(errno));
      return 1;
    }
    buf[static_cast<std::size_t>(n)] = '\0';
    // Kernel message: "ACTION@DEVPATH\0KEY=VALUE\0...".
    const std::size_t head_len = std::strlen(buf.data()) + 1;
    if (head_len >= static_cast<std::size_t>(n) || std::strchr(buf.data(), '@') == nullptr)
      continue;
    std::string action, subsystem, major, minor, devtype;
    std::string props(buf.data() + head_len, static_cast<std::size_t>(n) - head_len);
    for (std::size_t at = 0; at < props.size();) {
      const std::size_t end = props.find('\0', at);
      const std::string kv = props.substr(at, end == std::string::npos ? std::string::npos : end - at);
      const auto value = [&](const char* key) {
        const std::size_t k = std::strlen(key);
        return kv.compare(0, k, key) == 0 ? kv.substr(k) : std::string();
      };
      if (kv.rfind("ACTION=", 0) == 0) action = value("ACTION=");
      if (kv.rfind("SUBSYSTEM=", 0) == 0) subsystem = value("SUBSYSTEM=");
      if (kv.rfind("MAJOR=", 0) == 0) major = value("MAJOR=");
      if (kv.rfind("MINOR=", 0) == 0) minor = value("MINOR=");
      if (kv.rfind("DEVTYPE=", 0) == 0) devtype = value("DEVTYPE=");
      if (end == std::string::npos) break;
      at = end + 1;
    }
    if (!major.empty() && !minor.empty()) {
      if (action == "remove")
        unlink(dbPath(major, minor).c_str());
      else
        markInitialized(dbPath(major, minor));
    }
    std::printf("UDEV_BRIDGE %s %s\n", action.c_str(), subsystem.c_str());
    std::fflush(stdout);

    MonitorNetlinkHeader h{};
    std::memcpy(h.prefix, "libudev", 8);
    h.magic = htonl(0xfeedcafe);
    h.header_size = sizeof h;
    h.properties_off = sizeof h;
    h.properties_len = static_cast<std::uint32_t>(props.size());
    h.filter_subsystem_hash = htonl(murmurHash2(subsystem.data(), subsystem.size(), 0));
    if (!devtype.empty()) h.filter_devtype_hash = htonl(murmurHash2(devtype.data(), devtype.size(), 0));
    iovec iov[2] = {{&h, sizeof h}, {props.data(), props.size()}};
    sockaddr_nl dest{};
    dest.nl_family = AF_NETLINK;
    dest.nl_groups = kGroupUdev;
    msghdr msg{};
    msg.msg_name = &dest;
    msg.msg_namelen = sizeof dest;
    msg.msg_iov = iov;
    msg.msg_iovlen = 2;
    // ECONNREFUSED: nobody listens on the group yet (no camera manager running).
    if (sendmsg(sock, &msg, 0) < 0 && errno != ECONNREFUSED)
      std::printf("UDEV_BRIDGE send: %s\n", std::strerror(errno));
  }
}

}  // namespace signloc::vmprobe
