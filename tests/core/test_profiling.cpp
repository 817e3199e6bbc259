#include "signloc/profiling.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <string>

#include "alloc_counter.hpp"

namespace signloc {
namespace {

// A clock the test steps by hand.
std::int64_t g_fake_now_ns = 0;
std::int64_t fakeClock() noexcept {
  return g_fake_now_ns;
}

class ProfilingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    g_fake_now_ns = 1000;
    perf = std::make_unique<PerfRegistry>(&fakeClock);
  }
  std::unique_ptr<PerfRegistry> perf;
};

TEST_F(ProfilingTest, ElapsedMeasuresSpans) {
  PerfCounter* c = perf->add("stage", PerfKind::kElapsed);
  ASSERT_NE(c, nullptr);
  for (int i = 1; i <= 100; ++i) {
    PerfScope scope(c);
    g_fake_now_ns += i * 10;
  }
  std::array<std::int64_t, PerfCounter::kWindow> scratch{};
  const PerfStats s = c->stats(scratch);
  EXPECT_EQ(s.count, 100u);
  EXPECT_EQ(s.min_ns, 10);
  EXPECT_EQ(s.max_ns, 1000);
  EXPECT_DOUBLE_EQ(s.mean_ns, 505.0);
  EXPECT_EQ(s.median_ns, 500);  // nearest rank, lower median of 1..100 x 10
  EXPECT_EQ(s.p99_ns, 990);
}

TEST_F(ProfilingTest, IntervalMeasuresGapsBetweenTicks) {
  PerfCounter* c = perf->add("frame.period", PerfKind::kInterval);
  c->tick();
  g_fake_now_ns += 33'000'000;
  c->tick();
  g_fake_now_ns += 34'000'000;
  c->tick();
  std::array<std::int64_t, PerfCounter::kWindow> scratch{};
  const PerfStats s = c->stats(scratch);
  EXPECT_EQ(s.count, 2u);
  EXPECT_EQ(s.min_ns, 33'000'000);
  EXPECT_EQ(s.max_ns, 34'000'000);
}

TEST_F(ProfilingTest, CountCountsAndEndWithoutBeginIsIgnored) {
  PerfCounter* c = perf->add("drops", PerfKind::kCount);
  c->increment();
  c->increment(4);
  EXPECT_EQ(c->count(), 5u);
  PerfCounter* e = perf->add("unopened", PerfKind::kElapsed);
  e->end();
  EXPECT_EQ(e->count(), 0u);
}

TEST_F(ProfilingTest, PercentilesUseTheRecentWindow) {
  PerfCounter* c = perf->add("window", PerfKind::kElapsed);
  for (std::size_t i = 0; i < PerfCounter::kWindow; ++i) c->record(1'000'000);  // old, slow
  for (std::size_t i = 0; i < PerfCounter::kWindow; ++i) c->record(10);         // recent, fast
  std::array<std::int64_t, PerfCounter::kWindow> scratch{};
  const PerfStats s = c->stats(scratch);
  EXPECT_EQ(s.median_ns, 10);
  EXPECT_EQ(s.max_ns, 1'000'000);  // max covers every sample
}

TEST_F(ProfilingTest, SameNameReturnsSameCounterOtherKindIsRefused) {
  PerfCounter* a = perf->add("x", PerfKind::kElapsed);
  EXPECT_EQ(perf->add("x", PerfKind::kElapsed), a);
  EXPECT_EQ(perf->add("x", PerfKind::kCount), nullptr);
  EXPECT_EQ(perf->size(), 1u);
}

TEST_F(ProfilingTest, FullTableCountsOverflowAndNullCounterIsSafe) {
  static char names[limits::kMaxPerfCounters + 3][16];
  for (std::size_t i = 0; i < limits::kMaxPerfCounters + 3; ++i) {
    std::snprintf(names[i], sizeof names[i], "c%zu", i);
    PerfCounter* c = perf->add(names[i], PerfKind::kCount);
    EXPECT_EQ(c == nullptr, i >= limits::kMaxPerfCounters);
    PerfScope scope(c);  // null-safe
  }
  EXPECT_EQ(perf->overflowCount(), 3u);
  char report[8192];
  perf->writeReport(report, sizeof report);
  EXPECT_NE(std::strstr(report, "did not fit"), nullptr);
}

TEST_F(ProfilingTest, ReportListsEveryCounterAndReportsTruncation) {
  PerfCounter* c = perf->add("sift.pyramid", PerfKind::kElapsed);
  c->record(2500);
  (void)perf->add("frames", PerfKind::kCount);
  char report[4096];
  const std::size_t needed = perf->writeReport(report, sizeof report);
  EXPECT_LT(needed, sizeof report);
  const std::string text(report);
  EXPECT_NE(text.find("sift.pyramid"), std::string::npos);
  EXPECT_NE(text.find("2.5"), std::string::npos);
  EXPECT_NE(text.find("frames"), std::string::npos);
  char tiny[16];
  const std::size_t needed_tiny = perf->writeReport(tiny, sizeof tiny);
  EXPECT_EQ(needed_tiny, needed);
  EXPECT_EQ(std::strlen(tiny), sizeof tiny - 1);
}

TEST_F(ProfilingTest, TimingAndReportingDoNotAllocate) {
  PerfCounter* c = perf->add("hot", PerfKind::kElapsed);
  char report[4096];
  SIGNLOC_EXPECT_NO_ALLOCATIONS({
    for (int i = 0; i < 5000; ++i) {
      PerfScope scope(c);
      g_fake_now_ns += 7;
    }
    perf->writeReport(report, sizeof report);
  });
}

}  // namespace
}  // namespace signloc
