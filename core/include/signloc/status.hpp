// Status values: how core reports errors (no exceptions in core).
//
// A Status carries a code and a static message (a string literal: no allocation, safe to copy
// anywhere). Functions that can fail return [[nodiscard]] Status or Expected<T>; `assert` is
// reserved for programming bugs. The platform and firmware layers add context (file names,
// device paths) when they turn a Status into a message for a person.
#pragma once

#include <cstdint>
#include <utility>

namespace signloc {

enum class StatusCode : std::uint8_t {
  kOk = 0,
  kInvalidArgument,   ///< caller passed something outside the documented domain
  kOutOfRange,        ///< a value (size, index, time step) outside what is accepted
  kCapacityExceeded,  ///< a fixed capacity (limits.hpp) was too small; the overflow was counted
  kNotFound,          ///< nothing matched (no sign, no solution)
  kCorruptData,       ///< input data failed a check (checksum, format)
  kIoError,           ///< the OS reported an I/O failure (platform layer)
  kUnavailable,       ///< device or resource not present right now
  kTimeout,
  kInternal,  ///< a condition that should not happen
};

/// Human-readable name of a code ("ok", "invalid argument", ...).
const char* toString(StatusCode code) noexcept;

class [[nodiscard]] Status {
 public:
  constexpr Status() noexcept = default;
  constexpr Status(StatusCode code, const char* static_message) noexcept
      : code_(code), message_(static_message) {}

  static constexpr Status ok() noexcept { return Status(); }

  constexpr bool isOk() const noexcept { return code_ == StatusCode::kOk; }
  constexpr explicit operator bool() const noexcept { return isOk(); }
  constexpr StatusCode code() const noexcept { return code_; }
  /// Static description of the problem; "" when ok.
  constexpr const char* message() const noexcept { return message_; }

 private:
  StatusCode code_ = StatusCode::kOk;
  const char* message_ = "";
};

/// A value or an error status. T must be default-constructible (no heap, no optional dance).
template <typename T>
class [[nodiscard]] Expected {
 public:
  constexpr Expected(T value) noexcept : value_(std::move(value)) {}  // NOLINT: implicit by design
  constexpr Expected(Status status) noexcept : status_(status) {}     // NOLINT: implicit by design

  constexpr bool isOk() const noexcept { return status_.isOk(); }
  constexpr explicit operator bool() const noexcept { return isOk(); }
  constexpr const Status& status() const noexcept { return status_; }
  constexpr const T& value() const& noexcept { return value_; }
  constexpr T& value() & noexcept { return value_; }

 private:
  T value_{};
  Status status_{};
};

}  // namespace signloc

/// Propagates a non-ok Status to the caller.
#define SIGNLOC_RETURN_IF_ERROR(expr)            \
  do {                                           \
    const ::signloc::Status signloc_s_ = (expr); \
    if (!signloc_s_.isOk()) return signloc_s_;   \
  } while (false)
