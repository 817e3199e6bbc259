// The paper's "centre of the E" classifier (§3.1): a single-layer perceptron on the 128-D SIFT
// descriptor. score = sum_i w_i * d_i + bias with d_i the descriptor's uint8 entries divided by
// 255; the keypoint is a candidate when score > 0 (the decision threshold is folded into the
// bias). Weights come from `signloc train` (file format: platform/perceptron_file.hpp).
#pragma once

#include <array>
#include <cstdint>

#include "signloc/limits.hpp"

namespace signloc {

struct Perceptron {
  static constexpr std::size_t kDim = limits::kDescriptorLength;
  std::array<float, kDim> weights{};
  float bias = 0.0f;

  float score(const std::array<std::uint8_t, kDim>& descriptor) const noexcept {
    float acc = bias;
    constexpr float kInv255 = 1.0f / 255.0f;
    for (std::size_t i = 0; i < kDim; ++i)
      acc += weights[i] * (static_cast<float>(descriptor[i]) * kInv255);
    return acc;
  }
};

}  // namespace signloc
