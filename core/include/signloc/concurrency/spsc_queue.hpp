// Lock-free single-producer / single-consumer ring queue of fixed capacity (no heap).
//
// Contract: exactly one thread calls tryPush() and exactly one (other) thread calls tryPop() /
// peek(). A push into a full queue writes nothing, returns false and increments overflowCount()
// (readable from any thread). Capacity is N - 1 elements (one slot tells full from empty).
// T must be trivially copyable so a sample can be copied in and out without locks.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace signloc::concurrency {

template <typename T, std::size_t N>
class SpscQueue {
  static_assert(N >= 2, "SpscQueue needs at least two slots");
  static_assert(std::is_trivially_copyable_v<T>, "SpscQueue elements must be trivially copyable");

 public:
  static constexpr std::size_t kCapacity = N - 1;

  /// Producer side. False (and overflow counted) when full.
  bool tryPush(const T& value) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    const std::size_t next = increment(head);
    if (next == tail_.load(std::memory_order_acquire)) {
      overflow_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    slots_[head] = value;
    head_.store(next, std::memory_order_release);
    return true;
  }

  /// Consumer side. False when empty.
  bool tryPop(T& out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    out = slots_[tail];
    tail_.store(increment(tail), std::memory_order_release);
    return true;
  }

  /// Consumer side: the oldest element without removing it, or nullptr when empty. Valid until
  /// the consumer's next tryPop().
  const T* peek() const noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return nullptr;
    return &slots_[tail];
  }

  /// Approximate number of queued elements (exact when called from either endpoint's thread
  /// while the other is idle).
  std::size_t size() const noexcept {
    const std::size_t head = head_.load(std::memory_order_acquire);
    const std::size_t tail = tail_.load(std::memory_order_acquire);
    return head >= tail ? head - tail : head + N - tail;
  }
  std::uint64_t overflowCount() const noexcept { return overflow_.load(std::memory_order_relaxed); }

 private:
  static constexpr std::size_t increment(std::size_t i) noexcept { return i + 1 == N ? 0 : i + 1; }

  std::array<T, N> slots_{};
  alignas(64) std::atomic<std::size_t> head_{0};  // written by the producer only
  alignas(64) std::atomic<std::size_t> tail_{0};  // written by the consumer only
  alignas(64) std::atomic<std::uint64_t> overflow_{0};
};

}  // namespace signloc::concurrency
