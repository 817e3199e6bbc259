#pragma once
// Range checks shared by the core's config validators: a value read from a config file or a
// caller must be a finite number on the right side of zero before it is used as a noise level,
// a rate or a gate.

#include <cmath>

namespace signloc {

/// True when `v` is finite and > 0 (a standard deviation, a rate, a length).
[[nodiscard]] inline bool positiveFinite(double v) noexcept { return std::isfinite(v) && v > 0.0; }

/// True when `v` is finite and >= 0 (a threshold or a noise level that may be switched off).
[[nodiscard]] inline bool nonNegativeFinite(double v) noexcept {
  return std::isfinite(v) && v >= 0.0;
}

/// Single-precision forms: a float field is checked without promotion (-Wdouble-promotion).
[[nodiscard]] inline bool positiveFinite(float v) noexcept { return std::isfinite(v) && v > 0.0f; }
[[nodiscard]] inline bool nonNegativeFinite(float v) noexcept {
  return std::isfinite(v) && v >= 0.0f;
}

}  // namespace signloc
