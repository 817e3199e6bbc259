#include "signloc/concurrency/spsc_queue.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <thread>

namespace signloc::concurrency {
namespace {

TEST(SpscQueue, FifoAndOverflowCounted) {
  SpscQueue<int, 4> q;  // capacity 3
  EXPECT_EQ(q.kCapacity, 3u);
  EXPECT_TRUE(q.tryPush(1));
  EXPECT_TRUE(q.tryPush(2));
  EXPECT_TRUE(q.tryPush(3));
  EXPECT_FALSE(q.tryPush(4));
  EXPECT_EQ(q.overflowCount(), 1u);
  EXPECT_EQ(q.size(), 3u);
  ASSERT_NE(q.peek(), nullptr);
  EXPECT_EQ(*q.peek(), 1);
  int v = 0;
  EXPECT_TRUE(q.tryPop(v));
  EXPECT_EQ(v, 1);
  EXPECT_TRUE(q.tryPush(5));  // wraps around
  for (int want : {2, 3, 5}) {
    ASSERT_TRUE(q.tryPop(v));
    EXPECT_EQ(v, want);
  }
  EXPECT_FALSE(q.tryPop(v));
  EXPECT_EQ(q.peek(), nullptr);
}

TEST(SpscQueue, TwoThreadsTransferEverySampleInOrder) {
  auto q = std::make_unique<SpscQueue<std::uint64_t, 64>>();
  constexpr std::uint64_t kCount = 20000;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kCount;) {
      if (q->tryPush(i)) ++i;
    }
  });
  std::uint64_t expected = 0;
  while (expected < kCount) {
    std::uint64_t v = 0;
    if (q->tryPop(v)) {
      ASSERT_EQ(v, expected);
      ++expected;
    }
  }
  producer.join();
  EXPECT_EQ(expected, kCount);
}

}  // namespace
}  // namespace signloc::concurrency
