// The allocation counter itself must catch allocations, or every "zero allocations" test
// elsewhere would pass vacuously.
#include "alloc_counter.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <vector>

#include <Eigen/Dense>

namespace {

TEST(AllocationCounter, IsActiveInThisBinary) {
  EXPECT_TRUE(signloc::test::allocationCountingActive());
}

TEST(AllocationCounter, CountsOperatorNew) {
  signloc::test::AllocationScope scope;
  auto p = std::make_unique<int>(7);
  volatile int sink = *p;
  (void)sink;
  EXPECT_GE(scope.allocations(), 1u);
}

TEST(AllocationCounter, CountsVectorGrowth) {
  signloc::test::AllocationScope scope;
  std::vector<int> v(100, 1);
  EXPECT_EQ(v.size(), 100u);
  EXPECT_GE(scope.allocations(), 1u);
}

TEST(AllocationCounter, CountsMalloc) {
  signloc::test::AllocationScope scope;
  void* volatile p = std::malloc(64);
  std::free(p);
  EXPECT_GE(scope.allocations(), 1u);
}

TEST(AllocationCounter, ZeroWhenNothingAllocates) {
  signloc::test::AllocationScope scope;
  volatile int x = 0;
  for (int i = 0; i < 100; ++i) x = x + i;
  EXPECT_EQ(scope.allocations(), 0u);
}

TEST(AllocationCounter, EigenFixedSizeDoesNotAllocate) {
  signloc::test::AllocationScope scope;
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity() * 2.0;
  Eigen::Vector3d v = m.inverse() * Eigen::Vector3d::Ones();
  EXPECT_DOUBLE_EQ(v.sum(), 1.5);
  EXPECT_EQ(scope.allocations(), 0u);
}

TEST(AllocationCounter, ScopeForbidsEigenHeapAndRestoresIt) {
  EXPECT_TRUE(Eigen::internal::is_malloc_allowed());
  {
    signloc::test::AllocationScope scope;
    EXPECT_FALSE(Eigen::internal::is_malloc_allowed());
  }
  EXPECT_TRUE(Eigen::internal::is_malloc_allowed());
}

}  // namespace
