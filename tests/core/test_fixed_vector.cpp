#include "signloc/fixed_vector.hpp"

#include <gtest/gtest.h>

#include <numeric>

#include "alloc_counter.hpp"

namespace signloc {
namespace {

// Fills through the capacity-agnostic interface, as core functions do.
std::size_t fillSquares(IVector<int>& out, int n) {
  for (int i = 0; i < n; ++i) (void)out.push_back(i * i);
  return out.size();
}

TEST(FixedVector, StartsEmptyWithItsCapacity) {
  FixedVector<int, 8> v;
  EXPECT_TRUE(v.empty());
  EXPECT_EQ(v.capacity(), 8u);
  EXPECT_EQ(v.overflowCount(), 0u);
}

TEST(FixedVector, OverflowIsCountedAndNothingIsWritten) {
  FixedVector<int, 4> v;
  EXPECT_EQ(fillSquares(v, 10), 4u);
  EXPECT_EQ(v.overflowCount(), 6u);
  EXPECT_TRUE(v.full());
  EXPECT_EQ(v[3], 9);
  EXPECT_EQ(v.emplace_back(), nullptr);
  EXPECT_EQ(v.overflowCount(), 7u);
  v.resetOverflowCount();
  EXPECT_EQ(v.overflowCount(), 0u);
}

TEST(FixedVector, ResizeBeyondCapacityClampsAndCounts) {
  FixedVector<double, 3> v;
  EXPECT_TRUE(v.resize(2));
  EXPECT_EQ(v[1], 0.0);
  EXPECT_FALSE(v.resize(5));
  EXPECT_EQ(v.size(), 3u);
  EXPECT_EQ(v.overflowCount(), 1u);
}

TEST(FixedVector, CopyOwnsItsStorage) {
  FixedVector<int, 4> a;
  (void)a.push_back(1);
  (void)a.push_back(2);
  FixedVector<int, 4> b = a;
  b[0] = 42;
  EXPECT_EQ(a[0], 1);
  EXPECT_EQ(b[0], 42);
  EXPECT_NE(a.data(), b.data());
  a = b;
  EXPECT_EQ(a[0], 42);
  EXPECT_NE(a.data(), b.data());
}

TEST(FixedVector, EraseUnorderedMovesLastIntoPlace) {
  FixedVector<int, 4> v;
  for (int i = 0; i < 4; ++i) (void)v.push_back(i);
  v.eraseUnordered(1);
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[1], 3);
}

TEST(FixedVector, NeverAllocates) {
  SIGNLOC_EXPECT_NO_ALLOCATIONS({
    FixedVector<int, 256> v;
    fillSquares(v, 1000);
    FixedVector<int, 256> copy = v;
    EXPECT_EQ(std::accumulate(copy.begin(), copy.end(), 0LL) > 0, true);
  });
}

TEST(Span, SubspanClipsToTheSpan) {
  int values[5] = {0, 1, 2, 3, 4};
  Span<int> s(values);
  EXPECT_EQ(s.size(), 5u);
  Span<int> tail = s.subspan(3, 10);
  ASSERT_EQ(tail.size(), 2u);
  EXPECT_EQ(tail[0], 3);
  EXPECT_TRUE(s.subspan(9, 1).empty());
  Span<const int> as_const = s;
  EXPECT_EQ(as_const.back(), 4);
}

}  // namespace
}  // namespace signloc
