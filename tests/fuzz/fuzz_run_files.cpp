// The run files `signloc localize` reads (map.yaml, robot.yaml, trajectory TUM, control
// points); the first byte picks the reader, the rest is the file.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "fuzz_support.hpp"
#include "signloc/platform/run_files.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static signloc::fuzz::InputFile file(".yaml");
  const std::string& path = file.write(data + 1, size - 1);
  namespace p = signloc::platform;
  switch (data[0] % 4) {
    case 0: {
      auto map = std::make_unique<p::SignMap>();
      (void)p::loadSignMap(path, map.get());
      break;
    }
    case 1: {
      p::RobotDescription robot;
      (void)p::loadRobotDescription(path, &robot);
      break;
    }
    case 2: {
      std::vector<p::StampedPose> poses;
      (void)p::loadTum(path, &poses);
      break;
    }
    default: {
      std::vector<p::ControlPointRecord> points;
      (void)p::loadControlPoints(path, &points);
      break;
    }
  }
  return 0;
}
