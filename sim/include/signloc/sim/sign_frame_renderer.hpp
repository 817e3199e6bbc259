// A FrameRenderer that draws the scenario's signs (the sign renderer of sim/renderer.hpp) into
// each simulated frame, so that `signloc simulate --renderer sign` produces frames the real
// detector can work on. Background: uniform gray `background_level` plus Gaussian noise
// (`noise_sigma` gray levels, seeded per frame from FrameRequest::noise_seed: deterministic).
#pragma once

#include <cstdint>
#include <string>

#include "signloc/detector/sign_spec.hpp"
#include "signloc/sim/frame_renderer.hpp"

namespace signloc::sim {

class SignFrameRenderer final : public FrameRenderer {
 public:
  SignFrameRenderer(const SignSpec& spec, std::uint8_t background_level, double noise_sigma)
      : spec_(spec), level_(background_level), noise_sigma_(noise_sigma) {}
  /// Draws the signs far to near (nearer ones occlude farther ones).
  bool render(const FrameRequest& request, MutableGrayView out, std::string* error) override;
  const char* name() const override { return "sign renderer (sim/renderer.hpp)"; }

 private:
  SignSpec spec_;
  std::uint8_t level_;
  double noise_sigma_;
};

}  // namespace signloc::sim
