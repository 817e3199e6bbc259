#include "signloc/fixed_vector.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <new>
#include <numeric>
#include <vector>

#include <sys/mman.h>
#include <unistd.h>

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

// An element type like Keypoint: trivially copyable, with default member initialisers (so
// default-constructing it writes every byte) and a large payload.
struct Record {
  float value = 0.0f;
  std::array<std::uint8_t, 124> payload{};
};

// Slots a FixedVector does not use are never written, so a large one (4096 keypoints, 622 KB)
// makes resident only the pages of the elements it holds; a default-constructed std::array of
// Record would zero, and so fault in, all of them. Checked with mincore() on fresh anonymous
// pages (a pattern written before construction would be a dead store the compiler may drop).
TEST(FixedVector, UnusedSlotsOfTriviallyCopyableElementsAreNeverTouched) {
  using Vec = FixedVector<Record, 4096>;  // 512 KB of slots
  static_assert(IVector<Record>::kRawStorage, "Record takes the raw-storage path");
  const std::size_t page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  const std::size_t bytes = (sizeof(Vec) + page - 1) / page * page;
  void* mem = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(mem, MAP_FAILED);
  Vec* v = ::new (mem) Vec();
  Record r;
  r.value = 2.5f;
  r.payload[0] = 7;
  ASSERT_TRUE(v->push_back(r));
  ASSERT_NE(v->emplace_back(), nullptr);
  ASSERT_TRUE(v->resize(3));
  EXPECT_EQ((*v)[0].value, 2.5f);
  EXPECT_EQ((*v)[0].payload[0], 7);
  EXPECT_EQ((*v)[1].payload[123], 0);  // emplace_back and resize value-initialise
  EXPECT_EQ((*v)[2].value, 0.0f);
  std::vector<unsigned char> resident(bytes / page);
  ASSERT_EQ(mincore(mem, bytes, resident.data()), 0);
  std::size_t n_resident = 0;
  for (unsigned char r_page : resident) n_resident += (r_page & 1u) ? 1u : 0u;
  // The first page (three elements) and the last (the IVector's size and capacity).
  EXPECT_LE(n_resident, 3u) << "of " << resident.size() << " pages";
  v->~Vec();
  ASSERT_EQ(munmap(mem, bytes), 0);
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
