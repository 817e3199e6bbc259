// Named performance counters, PX4-style: a fixed table allocated at start-up, fed by a clock the
// platform layer provides (CLOCK_MONOTONIC on Linux), bracketing each stage of each cycle.
//
//   PerfRegistry perf(&platform::monotonicNowNs);          // at initialisation
//   PerfCounter* sift = perf.add("sift.detect", PerfKind::kElapsed);
//   ...
//   { PerfScope scope(sift); detect(...); }                // per frame: no allocation
//   perf.writeReport(buffer, sizeof buffer);               // e.g. for `signloc --profile`
//
// Kinds: kCount counts events; kElapsed times begin()..end() spans; kInterval times the gaps
// between successive tick()s (e.g. frame period). Min, max, mean and count cover every sample;
// median and p99 cover the most recent limits::kPerfSamplesPerCounter samples (a ring buffer).
// A null PerfCounter* is accepted everywhere and does nothing, so a stage can run unprofiled.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "signloc/limits.hpp"

namespace signloc {

/// Monotonic time in nanoseconds. Supplied by the platform layer; must be callable from any
/// thread and never allocate.
using MonotonicClockFn = std::int64_t (*)() noexcept;

enum class PerfKind : std::uint8_t { kCount, kElapsed, kInterval };
const char* toString(PerfKind kind) noexcept;

/// Summary of one counter, in nanoseconds.
struct PerfStats {
  std::uint64_t count = 0;
  std::int64_t min_ns = 0;
  std::int64_t max_ns = 0;
  double mean_ns = 0.0;
  std::int64_t median_ns = 0;  ///< over the recent window
  std::int64_t p99_ns = 0;     ///< over the recent window
};

class PerfCounter {
 public:
  static constexpr std::size_t kWindow = limits::kPerfSamplesPerCounter;

  // User-provided so that a value-initialised registry does not zero every ring (520 KB of
  // pages touched at start-up for nothing): only the first min(count, kWindow) entries of the
  // ring are ever read, and each is written before it is.
  PerfCounter() noexcept {}  // NOLINT(modernize-use-equals-default): must not zero ring_

  const char* name() const noexcept { return name_; }
  PerfKind kind() const noexcept { return kind_; }
  std::uint64_t count() const noexcept { return count_; }

  /// kCount: one more event.
  void increment(std::uint64_t n = 1) noexcept { count_ += n; }
  /// kElapsed: start of a timed span.
  void begin() noexcept;
  /// kElapsed: end of the span opened by begin(); ignored if none is open.
  void end() noexcept;
  /// kInterval: records the time since the previous tick (the first tick only starts the clock).
  void tick() noexcept;
  /// Records one duration directly (e.g. measured elsewhere).
  void record(std::int64_t duration_ns) noexcept;

  /// Min/max/mean/count over all samples; median/p99 over the last kWindow. `scratch` must hold
  /// kWindow values (sorting needs room and core may not allocate).
  PerfStats stats(std::array<std::int64_t, kWindow>& scratch) const noexcept;
  void reset() noexcept;

 private:
  friend class PerfRegistry;
  const char* name_ = "";
  PerfKind kind_ = PerfKind::kCount;
  MonotonicClockFn clock_ = nullptr;
  std::uint64_t count_ = 0;
  std::int64_t started_ns_ = -1;  ///< begin() or previous tick(); -1 when none
  std::int64_t min_ns_ = 0;
  std::int64_t max_ns_ = 0;
  double sum_ns_ = 0.0;
  std::size_t ring_next_ = 0;
  std::array<std::int64_t, kWindow> ring_;  // not zeroed: see the constructor
};

class PerfRegistry {
 public:
  explicit PerfRegistry(MonotonicClockFn clock_fn) noexcept : clock_(clock_fn) {}
  PerfRegistry(const PerfRegistry&) = delete;
  PerfRegistry& operator=(const PerfRegistry&) = delete;

  /// Adds a counter (call at start-up), or returns the existing one of the same name and kind.
  /// `name` must outlive the registry (a string literal). Returns nullptr when the table is full
  /// (counted in overflowCount()) or when the name exists with another kind.
  PerfCounter* add(const char* name, PerfKind kind) noexcept;
  PerfCounter* find(const char* name) noexcept;
  std::size_t size() const noexcept { return size_; }
  const PerfCounter& operator[](std::size_t i) const noexcept { return counters_[i]; }
  std::uint64_t overflowCount() const noexcept { return overflow_count_; }
  MonotonicClockFn clock() const noexcept { return clock_; }
  void resetAll() noexcept;

  /// Writes a fixed-width text table, one line per counter (times in microseconds), always
  /// NUL-terminated; returns the length the full report needs (like snprintf), so a caller can
  /// detect truncation.
  std::size_t writeReport(char* buffer, std::size_t capacity) const noexcept;

 private:
  MonotonicClockFn clock_;
  std::size_t size_ = 0;
  std::uint64_t overflow_count_ = 0;
  std::array<PerfCounter, limits::kMaxPerfCounters> counters_{};
  mutable std::array<std::int64_t, PerfCounter::kWindow> scratch_;  // sort scratch, not zeroed
};

/// Times a scope on a kElapsed counter (null-safe).
class PerfScope {
 public:
  explicit PerfScope(PerfCounter* counter) noexcept : counter_(counter) {
    if (counter_ != nullptr) counter_->begin();
  }
  ~PerfScope() {
    if (counter_ != nullptr) counter_->end();
  }
  PerfScope(const PerfScope&) = delete;
  PerfScope& operator=(const PerfScope&) = delete;

 private:
  PerfCounter* counter_;
};

}  // namespace signloc
