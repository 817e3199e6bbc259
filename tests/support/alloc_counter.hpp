// Heap-allocation accounting for tests: counts every operator new / malloc in the process so a
// test can assert that a block (a frame, a filter step, a P3P solve) allocates nothing.
//
//   signloc::test::AllocationScope scope;   // also forbids Eigen heap use
//   (EIGEN_RUNTIME_NO_MALLOC) run_one_frame(); EXPECT_EQ(scope.allocations(), 0u);
//
// How: in normal builds the test binary replaces global operator new/delete (all forms) and
// malloc/calloc/realloc/free (forwarding to glibc's __libc_* functions); under AddressSanitizer,
// which owns malloc, it installs the sanitizer's malloc hook instead. Counts are process-wide.
#pragma once

#include <cstdint>

namespace signloc::test {

/// Allocations (operator new, malloc, calloc, realloc) since the process started.
std::uint64_t allocationCount() noexcept;

/// True when the counting hooks are active in this binary (they always should be).
bool allocationCountingActive() noexcept;

class AllocationScope {
 public:
  AllocationScope() noexcept;
  ~AllocationScope();
  AllocationScope(const AllocationScope&) = delete;
  AllocationScope& operator=(const AllocationScope&) = delete;

  /// Allocations made since this scope began.
  std::uint64_t allocations() const noexcept { return allocationCount() - start_; }

 private:
  std::uint64_t start_;
  bool eigen_was_allowed_;
};

}  // namespace signloc::test

/// Runs the statement (commas allowed) and fails the test if it allocated on the heap.
#define SIGNLOC_EXPECT_NO_ALLOCATIONS(...)                                                     \
  do {                                                                                         \
    ::signloc::test::AllocationScope signloc_alloc_scope_;                                     \
    __VA_ARGS__;                                                                               \
    EXPECT_EQ(signloc_alloc_scope_.allocations(), 0u) << "heap allocations in: " #__VA_ARGS__; \
  } while (false)
