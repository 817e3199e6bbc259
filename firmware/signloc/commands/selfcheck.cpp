// `signloc selfcheck` — verifies the build on this machine (capacities, clock, counters) and
// prints what it measured. A quick "does this board run signloc" check.
#include <cstdint>
#include <cstdio>
#include <memory>

#include "signloc/build_config.hpp"
#include "signloc/fixed_vector.hpp"
#include "signloc/limits.hpp"
#include "signloc/platform/clock.hpp"
#include "tool.hpp"

namespace signloc::tool {

namespace {

int runSelfcheck(ToolContext& ctx, int iterations) {
  std::printf("signloc %s selfcheck\n", SIGNLOC_VERSION_STRING);
  std::printf("  max image       %d x %d px\n", limits::kMaxImageWidth, limits::kMaxImageHeight);
  std::printf("  max keypoints   %zu\n", limits::kMaxKeypoints);
  std::printf("  max particles   %zu\n", limits::kMaxParticles);
  std::printf("  max beacons     %zu\n", limits::kMaxBeacons);
  int failures = 0;

  // The monotonic clock must advance.
  const std::int64_t t0 = platform::monotonicNowNs();
  PerfCounter* loop = ctx.perf->add("selfcheck.fill", PerfKind::kElapsed);
  auto values = std::make_unique<FixedVector<std::uint32_t, 4096>>();
  for (int i = 0; i < iterations; ++i) {
    PerfScope scope(loop);
    values->clear();
    while (values->push_back(static_cast<std::uint32_t>(values->size()))) {
    }
  }
  const std::int64_t t1 = platform::monotonicNowNs();
  if (t1 <= t0) {
    std::printf("  FAIL: CLOCK_MONOTONIC did not advance\n");
    ++failures;
  }
  // Overflow must be counted, never silent.
  if (values->overflowCount() != static_cast<std::uint64_t>(iterations)) {
    std::printf("  FAIL: fixed vector overflow count %llu, expected %d\n",
                static_cast<unsigned long long>(values->overflowCount()), iterations);
    ++failures;
  }
  std::printf("  fill loop       %d x 4096 pushes in %.3f ms\n", iterations,
              static_cast<double>(t1 - t0) * 1e-6);
  std::printf("%s\n", failures == 0 ? "selfcheck: PASS" : "selfcheck: FAIL");
  return failures == 0 ? kExitOk : kExitFailure;
}

}  // namespace

void registerSelfcheckCommand(CLI::App& app, ToolContext& ctx) {
  auto* cmd = app.add_subcommand("selfcheck", "Check this build on this machine and print figures");
  static int iterations = 100;
  cmd->add_option("--iterations", iterations, "Timed iterations")->check(CLI::PositiveNumber);
  cmd->callback([&ctx] { ctx.exit_code = runSelfcheck(ctx, iterations); });
}

}  // namespace signloc::tool
