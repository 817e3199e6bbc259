#include "signloc/math/rng.hpp"

#include <cmath>
#include <limits>

#include "signloc/math/deterministic_math.hpp"

namespace signloc {

namespace detail {

namespace {
constexpr double kZigR = 3.442619855899;       // start of the tail (128 layers)
constexpr double kZigV = 9.91256303526217e-3;  // area of each layer
double gauss(double x) noexcept {
  return det::detExp(-0.5 * x * x);
}
}  // namespace

ZigguratTables::ZigguratTables() noexcept : x{}, f{} {
  x[0] = kZigV / gauss(kZigR);  // pseudo-width of the base layer (rectangle + tail)
  x[1] = kZigR;
  for (int i = 2; i < 128; ++i)
    x[i] = std::sqrt(-2.0 * det::detLog(kZigV / x[i - 1] + gauss(x[i - 1])));
  x[128] = 0.0;
  for (int i = 0; i <= 128; ++i) f[i] = gauss(x[i]);
}

const ZigguratTables kZiggurat;

}  // namespace detail

double Rng::normalSlowPath(unsigned layer, double u, double x) noexcept {
  if (layer == 0) {
    // Tail beyond R (Marsaglia 1964): x = R + e1 / R with acceptance 2 e2 > (e1/R)^2.
    double xx;
    double yy;
    do {
      xx = -det::detLog(uniformOpen0()) / detail::kZiggurat.x[1];
      yy = -det::detLog(uniformOpen0());
    } while (yy + yy < xx * xx);
    return u < 0.0 ? -(detail::kZiggurat.x[1] + xx) : detail::kZiggurat.x[1] + xx;
  }
  // Wedge between layers: accept under the curve.
  const double f0 = detail::kZiggurat.f[layer];
  const double f1 = detail::kZiggurat.f[layer + 1];
  if (f1 + uniform01() * (f0 - f1) < det::detExp(-0.5 * x * x)) return x;
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace signloc
