#include "vm_probe.hpp"
namespace signloc::vmprobe {
int runPipeline(int, char**) {
  std::puts("pipeline: not built yet");
  return 2;
}
int runEncoders(int, char**) {
  std::puts("encoders: not built yet");
  return 2;
}
}  // namespace signloc::vmprobe
