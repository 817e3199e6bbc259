// Weight bookkeeping shared by the particle sets of core (ParticleFilter, FastSlam).
#pragma once

#include <cstddef>

namespace signloc {

/// Normalises n log-weights (any offset; `max_log_w` = their maximum, finite):
/// w[i] = exp(log_w_in[i] - max) / sum and log_w_out[i] = its logarithm, or `zero_log_weight`
/// where w[i] underflowed to 0. Uses deterministic_math.hpp (the same bits on every target).
/// log_w_in may be log_w_out. Returns the effective sample size 1 / sum w[i]^2.
double normaliseLogWeights(const double* log_w_in, std::size_t n, double max_log_w, double* w,
                           double* log_w_out, double zero_log_weight) noexcept;

}  // namespace signloc
