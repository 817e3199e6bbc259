// The prediction step of the paper's filter (§4.1, eq. 1), shared by every particle set of core
// (ParticleFilter, FastSlam): each particle's pose (x_m, y_m, yaw_rad) of {R} in {M} is moved by
// the unicycle model with the measured (v, omega), each input perturbed by its own N(0, sigma^2)
// draw per particle.
//
// Determinism: the draws come from the caller's Rng in a fixed order (v then omega, particle by
// particle) and the trigonometry from deterministic_math.hpp, so a seed gives the same bits on
// x86-64, aarch64 and armhf.
#pragma once

#include <cmath>
#include <cstddef>

#include "signloc/math/rng.hpp"

namespace signloc {

/// Standard deviations of the zero-mean noise added to each particle's (v, omega) input.
struct MotionNoise {
  double sigma_v_mps = 0.05;
  double sigma_omega_radps = 0.05;

  /// Both sigmas finite and >= 0 (0 = that input is taken as exact).
  [[nodiscard]] bool valid() const noexcept {
    return std::isfinite(sigma_v_mps) && sigma_v_mps >= 0.0 && std::isfinite(sigma_omega_radps) &&
           sigma_omega_radps >= 0.0;
  }
};

/// Eq. 1 for n particles stored as three arrays: x += (v + sv e_v) dt cos(yaw), y += ... sin,
/// yaw += (omega + sw e_w) dt, wrapped to (-pi, pi]. `noise_v` / `noise_w` are n doubles of
/// scratch for the draws (the caller's fixed buffers: nothing is allocated).
void predictUnicycle(double* x_m, double* y_m, double* yaw_rad, std::size_t n, double v_mps,
                     double omega_radps, double dt_s, const MotionNoise& noise, Rng* rng,
                     double* noise_v, double* noise_w) noexcept;

}  // namespace signloc
