// RecentCache<Entry, N>: the latest N entries of a computation, in fixed storage, for looking a
// result up by its key instead of computing it again (the verifier's per-image memos).
//
// Contract: no heap allocation. find() scans the held entries; slot() is the entry the next
// commit() keeps (the oldest once full: replaced round robin), so a caller fills the slot in place
// and commits only when the result should be remembered. clear() forgets every entry.
#pragma once

#include <array>
#include <cstddef>

namespace signloc {

template <typename Entry, int N>
class RecentCache {
  static_assert(N > 0, "a cache holds at least one entry");

 public:
  static constexpr int kCapacity = N;

  /// The first held entry for which `matches(entry)` is true, or nullptr.
  template <typename Predicate>
  const Entry* find(Predicate matches) const noexcept {
    for (int i = 0; i < size_; ++i)
      if (matches(entries_[static_cast<std::size_t>(i)])) return &entries_[static_cast<std::size_t>(i)];
    return nullptr;
  }
  /// The entry commit() keeps next; its old contents are those of the entry it replaces.
  Entry& slot() noexcept { return entries_[static_cast<std::size_t>(next_)]; }
  /// Keeps slot(): it is found from now on, and the next slot is the next oldest.
  void commit() noexcept {
    next_ = (next_ + 1) % N;
    if (size_ < N) ++size_;
  }
  void clear() noexcept { size_ = next_ = 0; }
  int size() const noexcept { return size_; }

 private:
  std::array<Entry, static_cast<std::size_t>(N)> entries_{};
  int size_ = 0, next_ = 0;
};

}  // namespace signloc
