// Per-frame cost of the ground-camera visual odometry (odometry/ground_visual_odometry.hpp) at
// the 160x120 frame of limits.hpp, on frames of the simulator's asphalt (sim/ground_camera.hpp):
// the ground moves 10 mm (6 px) and turns 0.01 rad per frame, alternating direction.
// Target: <= 0.5 ms per frame on one host core (docs/visual-odometry.md). Quote the CPU column.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "signloc/odometry/ground_visual_odometry.hpp"
#include "signloc/sim/ground_camera.hpp"

namespace {

using signloc::GrayView;
using signloc::odometry::GroundVisualOdometry;
using signloc::odometry::GroundVoConfig;

void BM_GroundVoFrame(benchmark::State& state) {
  signloc::sim::GroundCameraSpec spec;  // the defaults = GroundCameraModel's defaults
  signloc::sim::GroundTexture texture;
  std::string why;
  if (!texture.build("asphalt", 1, &why)) {
    state.SkipWithError(why.c_str());
    return;
  }
  std::vector<std::uint8_t> frames[2];
  for (int k = 0; k < 2; ++k) {
    signloc::sim::GroundFrameSample s;
    s.exposure_poses = {signloc::Pose2{0.01 * k, 0.0, 0.01 * k}};
    s.height_m = spec.height_m;
    frames[k].resize(static_cast<std::size_t>(spec.width) * spec.height);
    signloc::sim::renderGroundFrame(
        spec, texture, s, 1 + k, signloc::MutableGrayView(frames[k].data(), spec.width, spec.height));
  }
  auto vo = std::make_unique<GroundVisualOdometry>();
  GroundVoConfig c;
  c.camera.x_m = spec.x_m;
  if (!vo->configure(c).isOk()) {
    state.SkipWithError("configure failed");
    return;
  }
  std::int64_t t = 0;
  std::uint64_t ok = 0, k = 0;
  for (auto _ : state) {
    t += 33333333;
    const auto e = vo->update(GrayView(frames[++k & 1].data(), spec.width, spec.height), t);
    ok += e.ok() ? 1 : 0;
    benchmark::DoNotOptimize(e);
  }
  state.counters["accepted"] = static_cast<double>(ok) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_GroundVoFrame)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
