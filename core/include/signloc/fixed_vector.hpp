// Fixed-capacity containers in the spirit of ETL: a capacity-agnostic interface, IVector<T>,
// over storage whose capacity is a compile-time constant, FixedVector<T, N>; and Span<T>, a
// non-owning view (C++17 has no std::span).
//
// Contract: no heap allocation, ever. Adding to a full vector does not write anything, returns
// false / nullptr and increments overflowCount(), so every capacity overflow is counted and can
// be reported by the caller. Indexing out of range is a bug and asserts.
#pragma once

#include <array>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <new>
#include <type_traits>
#include <utility>

namespace signloc {

template <typename T>
class Span {
 public:
  constexpr Span() noexcept = default;
  constexpr Span(T* data, std::size_t size) noexcept : data_(data), size_(size) {}
  template <std::size_t N>
  constexpr Span(T (&array)[N]) noexcept : data_(array), size_(N) {}  // NOLINT: implicit
  template <typename U, std::size_t N>
  constexpr Span(std::array<U, N>& array) noexcept  // NOLINT: implicit
      : data_(array.data()), size_(N) {}
  template <typename U, std::size_t N>
  constexpr Span(const std::array<U, N>& array) noexcept  // NOLINT: implicit
      : data_(array.data()), size_(N) {}
  /// Span<const T> from Span<T>.
  template <typename U>
  constexpr Span(Span<U> other) noexcept  // NOLINT: implicit
      : data_(other.data()), size_(other.size()) {}

  constexpr T* data() const noexcept { return data_; }
  constexpr std::size_t size() const noexcept { return size_; }
  constexpr bool empty() const noexcept { return size_ == 0; }
  constexpr T* begin() const noexcept { return data_; }
  constexpr T* end() const noexcept { return data_ + size_; }
  constexpr T& operator[](std::size_t i) const noexcept {
    assert(i < size_);
    return data_[i];
  }
  constexpr T& front() const noexcept { return (*this)[0]; }
  constexpr T& back() const noexcept { return (*this)[size_ - 1]; }
  /// Elements [offset, offset + count), clipped to the span.
  constexpr Span subspan(std::size_t offset, std::size_t count) const noexcept {
    if (offset > size_) offset = size_;
    if (count > size_ - offset) count = size_ - offset;
    return Span(data_ + offset, count);
  }

 private:
  T* data_ = nullptr;
  std::size_t size_ = 0;
};

/// Capacity-agnostic interface over a FixedVector's storage. Pass `IVector<T>&` to functions
/// that fill a vector of any capacity.
template <typename T>
class IVector {
 public:
  using value_type = T;
  using iterator = T*;
  using const_iterator = const T*;
  /// Element types whose storage is raw bytes (FixedStorage): no constructor runs for unused
  /// slots, so they are never written and never made resident.
  static constexpr bool kRawStorage =
      std::is_trivially_copyable<T>::value && std::is_trivially_destructible<T>::value;

  std::size_t size() const noexcept { return size_; }
  std::size_t capacity() const noexcept { return capacity_; }
  bool empty() const noexcept { return size_ == 0; }
  bool full() const noexcept { return size_ == capacity_; }

  T* data() noexcept { return data_; }
  const T* data() const noexcept { return data_; }
  T* begin() noexcept { return data_; }
  T* end() noexcept { return data_ + size_; }
  const T* begin() const noexcept { return data_; }
  const T* end() const noexcept { return data_ + size_; }
  T& operator[](std::size_t i) noexcept {
    assert(i < size_);
    return data_[i];
  }
  const T& operator[](std::size_t i) const noexcept {
    assert(i < size_);
    return data_[i];
  }
  T& back() noexcept { return (*this)[size_ - 1]; }
  const T& back() const noexcept { return (*this)[size_ - 1]; }

  /// Appends a copy; when full, counts an overflow and returns false.
  bool push_back(const T& value) noexcept {
    if (size_ == capacity_) {
      ++overflow_count_;
      return false;
    }
    construct(size_++, value);
    return true;
  }
  /// Appends a value-initialised element and returns it; nullptr (and a counted overflow) when
  /// full.
  T* emplace_back() noexcept {
    if (size_ == capacity_) {
      ++overflow_count_;
      return nullptr;
    }
    construct(size_, T{});
    return &data_[size_++];
  }
  void pop_back() noexcept {
    assert(size_ > 0);
    --size_;
  }
  void clear() noexcept { size_ = 0; }
  /// Sets the size; growing beyond capacity clamps to capacity, counts an overflow and returns
  /// false. New elements are value-initialised.
  bool resize(std::size_t n) noexcept {
    bool fits = true;
    if (n > capacity_) {
      ++overflow_count_;
      n = capacity_;
      fits = false;
    }
    for (std::size_t i = size_; i < n; ++i) construct(i, T{});
    size_ = n;
    return fits;
  }
  /// Removes element i by moving the last one into its place (O(1), order not kept).
  void eraseUnordered(std::size_t i) noexcept {
    assert(i < size_);
    data_[i] = std::move(data_[size_ - 1]);
    --size_;
  }

  /// Number of elements that did not fit since construction or resetOverflowCount().
  std::uint64_t overflowCount() const noexcept { return overflow_count_; }
  void resetOverflowCount() noexcept { overflow_count_ = 0; }

  Span<T> span() noexcept { return Span<T>(data_, size_); }
  Span<const T> span() const noexcept { return Span<const T>(data_, size_); }

 protected:
  IVector(T* storage, std::size_t capacity) noexcept : data_(storage), capacity_(capacity) {}
  // Non-virtual and protected: never deleted through the interface (and no deleting destructor,
  // which would pull operator delete into core).
  ~IVector() = default;
  IVector(const IVector&) = delete;
  IVector& operator=(const IVector&) = delete;

  /// Puts a copy of `value` into slot i (i >= size_): placement-new into raw storage, where
  /// that slot holds no object yet; assignment into constructed storage otherwise.
  void construct(std::size_t i, const T& value) noexcept {
    if constexpr (kRawStorage)
      ::new (static_cast<void*>(data_ + i)) T(value);
    else
      data_[i] = value;
  }

  void copyFrom(const IVector& other) noexcept {
    const std::size_t n = other.size_ < capacity_ ? other.size_ : capacity_;
    if (other.size_ > capacity_) ++overflow_count_;
    for (std::size_t i = 0; i < n; ++i) construct(i, other.data_[i]);
    size_ = n;
    overflow_count_ += other.overflow_count_;
  }

 private:
  T* data_;
  std::size_t size_ = 0;
  std::size_t capacity_;
  std::uint64_t overflow_count_ = 0;
};

namespace detail {
/// Storage base: constructed before IVector, so IVector can point at it.
///
/// Trivially copyable and destructible element types (IVector::kRawStorage: keypoints,
/// detections, poses, numbers) get raw, suitably aligned bytes; IVector constructs each element
/// in place when it is added. So a large FixedVector (e.g. 4096 keypoints, 622 KB) writes, and
/// makes resident, only the slots it uses: default-constructing a std::array of them would run
/// every element's default member initialisers (Keypoint's zeroed descriptor) and touch every
/// page. Other types keep a default-constructed std::array and are assigned into.
template <typename T, std::size_t N, bool kRaw = IVector<T>::kRawStorage>
struct FixedStorage {
  FixedStorage() noexcept {}  // NOLINT(modernize-use-equals-default): must not zero storage_
  T* storageData() noexcept { return storage_.data(); }
  std::array<T, N> storage_;
};
template <typename T, std::size_t N>
struct FixedStorage<T, N, true> {
  FixedStorage() noexcept {}  // NOLINT(modernize-use-equals-default): must not touch bytes_
  T* storageData() noexcept { return reinterpret_cast<T*>(bytes_); }
  alignas(T) unsigned char bytes_[N * sizeof(T)];
};
}  // namespace detail

template <typename T, std::size_t N>
class FixedVector final : private detail::FixedStorage<T, N>, public IVector<T> {
  static_assert(N > 0, "FixedVector needs a capacity");
  using Storage = detail::FixedStorage<T, N>;

 public:
  static constexpr std::size_t kCapacity = N;

  FixedVector() noexcept : Storage(), IVector<T>(Storage::storageData(), N) {}
  FixedVector(const FixedVector& other) noexcept
      : Storage(), IVector<T>(Storage::storageData(), N) {
    this->copyFrom(other);
  }
  FixedVector& operator=(const FixedVector& other) noexcept {
    if (this != &other) {
      this->clear();
      this->resetOverflowCount();
      this->copyFrom(other);
    }
    return *this;
  }
  ~FixedVector() = default;
};

}  // namespace signloc
