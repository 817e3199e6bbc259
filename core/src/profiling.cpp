#include "signloc/profiling.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>

namespace signloc {

const char* toString(PerfKind kind) noexcept {
  switch (kind) {
    case PerfKind::kCount:
      return "count";
    case PerfKind::kElapsed:
      return "elapsed";
    case PerfKind::kInterval:
      return "interval";
  }
  return "?";
}

void PerfCounter::begin() noexcept {
  if (clock_ != nullptr) started_ns_ = clock_();
}

void PerfCounter::end() noexcept {
  if (clock_ == nullptr || started_ns_ < 0) return;
  record(clock_() - started_ns_);
  started_ns_ = -1;
}

void PerfCounter::tick() noexcept {
  if (clock_ == nullptr) return;
  const std::int64_t now = clock_();
  if (started_ns_ >= 0) record(now - started_ns_);
  started_ns_ = now;
}

void PerfCounter::record(std::int64_t duration_ns) noexcept {
  if (count_ == 0 || duration_ns < min_ns_) min_ns_ = duration_ns;
  if (count_ == 0 || duration_ns > max_ns_) max_ns_ = duration_ns;
  ++count_;
  sum_ns_ += static_cast<double>(duration_ns);
  ring_[ring_next_] = duration_ns;
  ring_next_ = (ring_next_ + 1) % kWindow;
}

PerfStats PerfCounter::stats(std::array<std::int64_t, kWindow>& scratch) const noexcept {
  PerfStats s;
  s.count = count_;
  if (kind_ == PerfKind::kCount || count_ == 0) return s;
  s.min_ns = min_ns_;
  s.max_ns = max_ns_;
  s.mean_ns = sum_ns_ / static_cast<double>(count_);
  const std::size_t n = count_ < kWindow ? static_cast<std::size_t>(count_) : kWindow;
  std::copy(ring_.begin(), ring_.begin() + static_cast<std::ptrdiff_t>(n), scratch.begin());
  auto* first = scratch.data();
  // Nearest-rank percentiles over the window.
  const std::size_t median_rank = (n - 1) / 2;
  std::size_t p99_rank = (n * 99 + 99) / 100;  // ceil(0.99 n), 1-based
  p99_rank = p99_rank == 0 ? 0 : p99_rank - 1;
  std::nth_element(first, first + median_rank, first + n);
  s.median_ns = first[median_rank];
  std::nth_element(first, first + p99_rank, first + n);
  s.p99_ns = first[p99_rank];
  return s;
}

void PerfCounter::reset() noexcept {
  count_ = 0;
  started_ns_ = -1;
  min_ns_ = max_ns_ = 0;
  sum_ns_ = 0.0;
  ring_next_ = 0;
}

PerfCounter* PerfRegistry::add(const char* name, PerfKind kind) noexcept {
  if (PerfCounter* existing = find(name)) return existing->kind_ == kind ? existing : nullptr;
  if (size_ == counters_.size()) {
    ++overflow_count_;
    return nullptr;
  }
  PerfCounter& c = counters_[size_++];
  c.name_ = name;
  c.kind_ = kind;
  c.clock_ = clock_;
  c.reset();
  return &c;
}

PerfCounter* PerfRegistry::find(const char* name) noexcept {
  for (std::size_t i = 0; i < size_; ++i)
    if (std::strcmp(counters_[i].name_, name) == 0) return &counters_[i];
  return nullptr;
}

void PerfRegistry::resetAll() noexcept {
  for (std::size_t i = 0; i < size_; ++i) counters_[i].reset();
}

std::size_t PerfRegistry::writeReport(char* buffer, std::size_t capacity) const noexcept {
  std::size_t needed = 0;
  auto append = [&](const char* fmt, auto... args) {
    const std::size_t room = needed < capacity ? capacity - needed : 0;
    const int n = std::snprintf(room > 0 ? buffer + needed : nullptr, room, fmt, args...);
    if (n > 0) needed += static_cast<std::size_t>(n);
  };
  if (capacity > 0) buffer[0] = '\0';
  append("%-28s %-8s %10s %10s %10s %10s %10s %10s\n", "counter", "kind", "count", "mean_us",
         "min_us", "median_us", "p99_us", "max_us");
  for (std::size_t i = 0; i < size_; ++i) {
    const PerfCounter& c = counters_[i];
    const PerfStats s = c.stats(scratch_);
    if (c.kind() == PerfKind::kCount) {
      append("%-28s %-8s %10llu %10s %10s %10s %10s %10s\n", c.name(), toString(c.kind()),
             static_cast<unsigned long long>(s.count), "-", "-", "-", "-", "-");
    } else {
      append("%-28s %-8s %10llu %10.1f %10.1f %10.1f %10.1f %10.1f\n", c.name(), toString(c.kind()),
             static_cast<unsigned long long>(s.count), s.mean_ns * 1e-3,
             static_cast<double>(s.min_ns) * 1e-3, static_cast<double>(s.median_ns) * 1e-3,
             static_cast<double>(s.p99_ns) * 1e-3, static_cast<double>(s.max_ns) * 1e-3);
    }
  }
  if (overflow_count_ > 0)
    append("(%llu counters did not fit: raise limits::kMaxPerfCounters)\n",
           static_cast<unsigned long long>(overflow_count_));
  if (capacity > 0 && needed >= capacity) buffer[capacity - 1] = '\0';
  return needed;
}

}  // namespace signloc
