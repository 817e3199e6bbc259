#include "signloc/filter/motion_model.hpp"

#include "signloc/math/deterministic_math.hpp"

namespace signloc {

namespace {

// On x86-64 the kernel is also compiled for AVX2 and picked at run time; both versions perform
// the same IEEE operations element by element (no FMA: -ffp-contract=off), so they give the same
// bits. Not under sanitizers (ifunc resolvers run before the sanitizer runtime is up).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define SIGNLOC_MOTION_KERNEL_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define SIGNLOC_MOTION_KERNEL_CLONES
#endif

/// Eq. 1 for every particle with per-particle input noise (nv, nw ~ N(0, 1)); the yaw is wrapped
/// with one conditional step each way (exact while |turn| < 2 pi, which the caller checks).
/// Branch-free so it vectorises (AVX2 clone on x86-64, same bits).
SIGNLOC_MOTION_KERNEL_CLONES
void integrateKernel(double* __restrict px, double* __restrict py, double* __restrict pyaw,
                     const double* __restrict nv, const double* __restrict nw, std::size_t n,
                     double v_mps, double omega_radps, double sv, double sw, double dt_s) noexcept {
  for (std::size_t i = 0; i < n; ++i) {
    // Noise on the inputs, as in the paper: one N(0, sigma^2) draw each for v and omega.
    const double v = v_mps + sv * nv[i];
    const double w = omega_radps + sw * nw[i];
    double s;
    double c;
    det::detSinCos(pyaw[i], &s, &c);
    const double step = v * dt_s;
    px[i] += step * c;
    py[i] += step * s;
    double a = pyaw[i] + w * dt_s;
    a = a > det::kPi ? a - det::kTwoPi : a;
    a = a <= -det::kPi ? a + det::kTwoPi : a;
    pyaw[i] = a;
  }
}

}  // namespace

void predictUnicycle(double* x_m, double* y_m, double* yaw_rad, std::size_t n, double v_mps,
                     double omega_radps, double dt_s, const MotionNoise& noise, Rng* rng,
                     double* noise_v, double* noise_w) noexcept {
  // Draws first (the RNG is sequential), then a branch-free loop the compiler vectorises.
  double max_abs_nw = 0.0;
  Rng local = *rng;  // a local copy the compiler can keep in registers
  for (std::size_t i = 0; i < n; ++i) {
    noise_v[i] = local.normal();
    const double b = local.normal();
    noise_w[i] = b;
    const double a = b < 0.0 ? -b : b;
    max_abs_nw = a > max_abs_nw ? a : max_abs_nw;
  }
  *rng = local;
  const double sv = noise.sigma_v_mps;
  const double sw = noise.sigma_omega_radps;
  // The single-step wrap below is exact while every |turn| < 2 pi; bound it (with a margin).
  const double max_turn =
      ((omega_radps < 0.0 ? -omega_radps : omega_radps) + sw * max_abs_nw) * dt_s;
  integrateKernel(x_m, y_m, yaw_rad, noise_v, noise_w, n, v_mps, omega_radps, sv, sw, dt_s);
  if (!(max_turn < 3.0)) {
    for (std::size_t i = 0; i < n; ++i) yaw_rad[i] = det::wrapAngle(yaw_rad[i]);
  }
}

}  // namespace signloc
