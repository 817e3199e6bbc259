#include "signloc/filter/particle_weights.hpp"

#include "signloc/math/deterministic_math.hpp"

namespace signloc {

double normaliseLogWeights(const double* log_w_in, std::size_t n, double max_log_w, double* w,
                           double* log_w_out, double zero_log_weight) noexcept {
  double sum = 0.0;
  double sum_sq = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double e = det::detExp(log_w_in[i] - max_log_w);
    w[i] = e;
    sum += e;
    sum_sq += e * e;
  }
  // The largest term is exp(0) = 1, so sum >= 1.
  const double log_sum = det::detLog(sum);
  for (std::size_t i = 0; i < n; ++i) {
    w[i] /= sum;
    log_w_out[i] = w[i] > 0.0 ? (log_w_in[i] - max_log_w) - log_sum : zero_log_weight;
  }
  return (sum * sum) / sum_sq;
}

}  // namespace signloc
