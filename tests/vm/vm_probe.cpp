// signloc_vm_probe: the test program of the kernel-driver VM tests, linked statically from the
// project's own platform code and run as the guest's init payload.
//   signloc_vm_probe camera [DEV [SYSFS_DRIVER SYSFS_DEVICE]]   V4L2 backend on vivid
//   signloc_vm_probe pipeline [DEV]                             camera thread -> merger latency
//   signloc_vm_probe encoders [CHIP]                            gpiod encoders on the PL061
//   signloc_vm_probe udev-bridge                                udevd's part libcamera needs
//   signloc_vm_probe poweroff RC                                leave the VM with status RC
#include <sys/reboot.h>
#include <termios.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

#if defined(__x86_64__)
#include <sys/io.h>
#endif

#include "vm_probe.hpp"

namespace {
// x86-64: isa-debug-exit at 0xf4 makes QEMU exit with (rc << 1) | 1. Elsewhere (and as a
// fallback) power off; the host then reads TEST_EXIT_CODE from the serial log.
int powerOff(int rc) {
  std::printf("TEST_EXIT_CODE=%d\n", rc);
  std::fflush(stdout);
  tcdrain(STDOUT_FILENO);  // the serial console has sent the line before QEMU exits
  sync();
#if defined(__x86_64__)
  if (ioperm(0xf4, 4, 1) == 0) outb(static_cast<unsigned char>(rc), 0xf4);
#endif
  reboot(RB_POWER_OFF);
  return 1;
}
}  // namespace

int main(int argc, char** argv) {
  setvbuf(stdout, nullptr, _IOLBF, 0);
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s camera|pipeline|encoders|udev-bridge|poweroff ...\n", argv[0]);
    return 2;
  }
  const char* cmd = argv[1];
  if (std::strcmp(cmd, "camera") == 0) return signloc::vmprobe::runCamera(argc - 2, argv + 2);
  if (std::strcmp(cmd, "pipeline") == 0) return signloc::vmprobe::runPipeline(argc - 2, argv + 2);
  if (std::strcmp(cmd, "encoders") == 0) return signloc::vmprobe::runEncoders(argc - 2, argv + 2);
  if (std::strcmp(cmd, "udev-bridge") == 0) return signloc::vmprobe::runUdevBridge(argc - 2, argv + 2);
  if (std::strcmp(cmd, "poweroff") == 0) return powerOff(argc > 2 ? std::atoi(argv[2]) : 1);
  std::fprintf(stderr, "%s: unknown command '%s'\n", argv[0], cmd);
  return 2;
}
