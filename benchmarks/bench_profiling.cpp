// Cost of the profiling counters themselves (what bracketing a stage adds to a cycle).
#include <benchmark/benchmark.h>

#include <memory>

#include "signloc/platform/clock.hpp"
#include "signloc/profiling.hpp"

static void BM_MonotonicClock(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(signloc::platform::monotonicNowNs());
}
BENCHMARK(BM_MonotonicClock);

static void BM_PerfScope(benchmark::State& state) {
  auto perf = std::make_unique<signloc::PerfRegistry>(&signloc::platform::monotonicNowNs);
  signloc::PerfCounter* c = perf->add("bench.scope", signloc::PerfKind::kElapsed);
  for (auto _ : state) {
    signloc::PerfScope scope(c);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_PerfScope);

BENCHMARK_MAIN();
