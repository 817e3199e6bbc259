#include "signloc/recent_cache.hpp"

#include <gtest/gtest.h>

namespace signloc {
namespace {

struct Entry {
  int key = -1;
  int value = 0;
};

const Entry* findKey(const RecentCache<Entry, 3>& c, int key) {
  return c.find([key](const Entry& e) { return e.key == key; });
}

void put(RecentCache<Entry, 3>& c, int key, int value) {
  Entry& e = c.slot();
  e.key = key;
  e.value = value;
  c.commit();
}

TEST(RecentCache, FindsOnlyCommittedEntries) {
  RecentCache<Entry, 3> c;
  EXPECT_EQ(findKey(c, -1), nullptr);  // default-constructed storage is not held
  Entry& e = c.slot();
  e.key = 7;
  EXPECT_EQ(findKey(c, 7), nullptr);  // filled, not committed
  c.commit();
  ASSERT_NE(findKey(c, 7), nullptr);
  EXPECT_EQ(c.size(), 1);
}

TEST(RecentCache, ReplacesTheOldestWhenFull) {
  RecentCache<Entry, 3> c;
  for (int k = 0; k < 4; ++k) put(c, k, 10 * k);
  EXPECT_EQ(c.size(), 3);
  EXPECT_EQ(findKey(c, 0), nullptr);
  for (int k = 1; k < 4; ++k) {
    const Entry* e = findKey(c, k);
    ASSERT_NE(e, nullptr) << k;
    EXPECT_EQ(e->value, 10 * k);
  }
  put(c, 4, 40);  // replaces key 1, the oldest
  EXPECT_EQ(findKey(c, 1), nullptr);
  EXPECT_NE(findKey(c, 2), nullptr);
}

TEST(RecentCache, AnUncommittedSlotIsReusedAndClearForgetsAll) {
  RecentCache<Entry, 3> c;
  put(c, 1, 1);
  c.slot().key = 2;  // not committed: the next slot() is the same entry
  Entry& again = c.slot();
  EXPECT_EQ(again.key, 2);
  again.key = 3;
  c.commit();
  EXPECT_EQ(findKey(c, 2), nullptr);
  EXPECT_NE(findKey(c, 3), nullptr);
  c.clear();
  EXPECT_EQ(c.size(), 0);
  EXPECT_EQ(findKey(c, 1), nullptr);
  EXPECT_EQ(findKey(c, 3), nullptr);
}

}  // namespace
}  // namespace signloc
