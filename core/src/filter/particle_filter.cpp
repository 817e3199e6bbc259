#include "signloc/filter/particle_filter.hpp"

#include <cmath>
#include <cstring>
#include <limits>

#include "signloc/filter/motion_model.hpp"
#include "signloc/filter/particle_weights.hpp"
#include "signloc/math/deterministic_math.hpp"
#include "signloc/math/finite.hpp"

namespace signloc {

namespace {

constexpr double kNoLikelihood = -1e300;  // log-likelihood of "no (beacon, solution) fits"

bool finite(double v) noexcept {
  return std::isfinite(v);
}

bool validRegion(const Region2& r) noexcept {
  return finite(r.min_x_m) && finite(r.min_y_m) && finite(r.max_x_m) && finite(r.max_y_m) &&
         r.max_x_m >= r.min_x_m && r.max_y_m >= r.min_y_m;
}

std::uint64_t fnv1a(std::uint64_t h, std::uint64_t word) noexcept {
  for (int b = 0; b < 8; ++b) {
    h ^= (word >> (8 * b)) & 0xffu;
    h *= 0x100000001b3ULL;
  }
  return h;
}

std::uint64_t bitsOf(double d) noexcept {
  std::uint64_t u;
  std::memcpy(&u, &d, sizeof u);
  return u;
}

/// Per-beacon constants of the correction kernel, single precision. Positions are relative to
/// a reference point near the particle cloud (so floats keep ~1e-6 m resolution); the solution
/// values are pre-scaled by 1/(sqrt(2) sigma) so a residual's square is its -log f term.
struct BeaconKernel {
  float bx = 0.0f;  ///< beacon position minus the reference point, m
  float by = 0.0f;
  float byaw = 0.0f;  ///< yaw of x_B, wrapped
  float bc = 1.0f;    ///< cos / sin of byaw
  float bs = 0.0f;
  float k_r = 0.0f;  ///< 1 / (sqrt(2) sigma_r), and likewise for bearing and heading
  float k_b = 0.0f;
  float k_h = 0.0f;
  float sr[4] = {};  ///< k_r * range_j
  float sb[4] = {};  ///< k_b * bearing_j
  float sh[4] = {};  ///< k_h * heading_j
  float r_min = 0.0f;
  float r_max = 0.0f;
  float max_inc = 0.0f;
  float half_fov = 0.0f;
};

// On x86-64 the kernel is also compiled for AVX2 and picked at run time (8 floats per vector
// instead of 4). Both versions perform the same IEEE operations element by element (no FMA:
// -ffp-contract=off), so they give the same bits. Not under sanitizers (ifunc resolvers run
// before the sanitizer runtime is up).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define SIGNLOC_PF_KERNEL_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define SIGNLOC_PF_KERNEL_CLONES
#endif

/// q[i] <- min(q[i], min_j q_ij) for the particles that can see the beacon (gates: range,
/// incidence, field of view), where q_ij = -log f_ij = dr^2/2sr^2 + db^2/2sb^2 + dh^2/2sh^2.
/// Branch-free single precision so it vectorises; errors ~1e-6 m / rad, far below the sigmas.
SIGNLOC_PF_KERNEL_CLONES
void beaconKernel(const float* __restrict px, const float* __restrict py,
                  const float* __restrict pyaw, float* __restrict q, std::size_t n,
                  const BeaconKernel& k) noexcept {
  const float pi_f = 3.14159265358979323846f;
  const float two_pi_f = 6.28318530717958647692f;
  const BeaconKernel kp = k;
  const float period_h = two_pi_f * kp.k_h;  // a full turn, scaled
  for (std::size_t i = 0; i < n; ++i) {
    const float dx = px[i] - kp.bx;
    const float dy = py[i] - kp.by;
    // The particle's position in {B}.
    const float xb = kp.bc * dx + kp.bs * dy;
    const float yb = kp.bc * dy - kp.bs * dx;
    const float r = std::sqrt(xb * xb + yb * yb);
    const float bearing = det::detAtan2f(yb, xb);
    float heading = pyaw[i] - kp.byaw;
    heading = heading > pi_f ? heading - two_pi_f : heading;
    heading = heading <= -pi_f ? heading + two_pi_f : heading;
    // Direction of the beacon seen from the particle, in {R}: (bearing + pi) - heading.
    float view = bearing + pi_f - heading;
    view = view > pi_f ? view - two_pi_f : view;
    view = view > pi_f ? view - two_pi_f : view;
    view = view <= -pi_f ? view + two_pi_f : view;
    const float abs_bearing = bearing < 0.0f ? -bearing : bearing;
    const float abs_view = view < 0.0f ? -view : view;
    // Non-short-circuit '&' keeps the body free of branches.
    const bool visible =
        (r >= kp.r_min) & (r <= kp.r_max) & (abs_bearing <= kp.max_inc) & (abs_view <= kp.half_fov);
    const float rs = r * kp.k_r;
    const float bs = bearing * kp.k_b;
    const float hs = heading * kp.k_h;
    float best = 3.0e38f;
    for (int j = 0; j < 4; ++j) {
      const float d_r = rs - kp.sr[j];
      // |bearing| <= max_incidence < pi/2 when visible and |bearing_j| < pi/2: no wrap needed.
      const float d_b = bs - kp.sb[j];
      // Both headings in (-pi, pi]: the wrapped difference is min(|d|, 2 pi - |d|).
      float d_h = hs - kp.sh[j];
      d_h = d_h < 0.0f ? -d_h : d_h;
      const float d_h2 = period_h - d_h;
      const float h2 = d_h * d_h < d_h2 * d_h2 ? d_h * d_h : d_h2 * d_h2;
      const float qj = (d_r * d_r + d_b * d_b) + h2;
      best = qj < best ? qj : best;
    }
    q[i] = (visible & (best < q[i])) ? best : q[i];
  }
}
/// Walker alias draw: u uniform in [0, n) picks column floor(u), kept with probability prob[col]
/// (the fractional part decides), else its alias.
inline std::size_t aliasPick(double u, std::size_t n, const double* prob,
                             const std::uint32_t* alias) noexcept {
  std::size_t col = static_cast<std::size_t>(u);
  if (col >= n) col = n - 1;
  const double frac = u - static_cast<double>(col);
  return frac < prob[col] ? col : alias[col];
}

/// e[i] = exp(lw[i] - m) for lw[i] <= m (detExpNonPositive: the same bits in every clone; the
/// AVX2 clone has the packed 64-bit integer shifts and conversions its 2^k scaling needs, which
/// plain SSE2 emulates at several instructions each).
SIGNLOC_PF_KERNEL_CLONES
void expShiftedKernel(const double* __restrict lw, double m, double* __restrict e,
                      std::size_t n) noexcept {
  for (std::size_t i = 0; i < n; ++i) e[i] = det::detExpNonPositive(lw[i] - m);
}

}  // namespace

const char* toString(ResampleMethod method) noexcept {
  switch (method) {
    case ResampleMethod::kMultinomial:
      return "multinomial";
    case ResampleMethod::kSystematic:
      return "systematic";
  }
  return "unknown";
}

// The particle arrays are left uninitialised (their pages untouched): the pointers are taken
// in the body, where GCC does not take data() of such a member for a read of it.
ParticleFilter::ParticleFilter() noexcept {
  x_ = x_a_.data();
  y_ = y_a_.data();
  yaw_ = yaw_a_.data();
  x_alt_ = x_b_.data();
  y_alt_ = y_b_.data();
  yaw_alt_ = yaw_b_.data();
}

Status ParticleFilter::configure(const ParticleFilterConfig& c) noexcept {
  if (c.num_particles < 1 || c.num_particles > kCapacity)
    return {StatusCode::kOutOfRange, "particle filter: num_particles must be in 1..kMaxParticles"};
  if (!c.wheel_noise.valid() || !c.visual_noise.valid())
    return {StatusCode::kInvalidArgument, "particle filter: motion noise sigmas must be >= 0"};
  if (!positiveFinite(c.max_dt_s))
    return {StatusCode::kInvalidArgument, "particle filter: max_dt_s must be > 0"};
  if (!positiveFinite(c.sigma_range_m) || !positiveFinite(c.sigma_bearing_rad) ||
      !positiveFinite(c.sigma_heading_rad))
    return {StatusCode::kInvalidArgument, "particle filter: correction sigmas must be > 0"};
  if (!nonNegativeFinite(c.min_range_m) || !positiveFinite(c.max_range_m) ||
      c.min_range_m >= c.max_range_m)
    return {StatusCode::kInvalidArgument,
            "particle filter: need 0 <= min_range_m < max_range_m (finite)"};
  if (!positiveFinite(c.max_incidence_rad) || !(c.max_incidence_rad < det::kHalfPi) ||
      !positiveFinite(c.half_fov_rad) || c.half_fov_rad > det::kPi)
    return {StatusCode::kInvalidArgument,
            "particle filter: need 0 < max_incidence_rad < pi/2 and 0 < half_fov_rad <= pi"};
  if (!nonNegativeFinite(c.likelihood_floor) || c.likelihood_floor >= 1.0)
    return {StatusCode::kInvalidArgument, "particle filter: likelihood_floor must be in [0, 1)"};
  if (!finite(c.underflow_log_threshold) || c.underflow_log_threshold >= 0.0)
    return {StatusCode::kInvalidArgument,
            "particle filter: underflow_log_threshold must be finite and < 0"};
  if (!nonNegativeFinite(c.resample_ess_fraction) || c.resample_ess_fraction > 1.0)
    return {StatusCode::kInvalidArgument,
            "particle filter: resample_ess_fraction must be in [0, 1]"};
  if (c.resample_method != ResampleMethod::kMultinomial &&
      c.resample_method != ResampleMethod::kSystematic)
    return {StatusCode::kInvalidArgument, "particle filter: unknown resample_method"};
  if (!nonNegativeFinite(c.alpha_slow) || !nonNegativeFinite(c.alpha_fast) || c.alpha_fast > 1.0 ||
      (c.alpha_slow > 0.0 && c.alpha_slow >= c.alpha_fast))
    return {StatusCode::kInvalidArgument,
            "particle filter: need 0 <= alpha_slow < alpha_fast <= 1 (alpha_slow = 0 disables)"};
  if (!nonNegativeFinite(c.injection_trigger) || c.injection_trigger > 1.0)
    return {StatusCode::kInvalidArgument, "particle filter: injection_trigger must be in [0, 1]"};
  if (c.alpha_slow > 0.0 && !validRegion(c.injection_region))
    return {StatusCode::kInvalidArgument,
            "particle filter: injection_region must be finite with max >= min"};
  if (!positiveFinite(c.unseen_likelihood) || c.unseen_likelihood > 1.0 ||
      !nonNegativeFinite(c.unseen_min_range_m) || !positiveFinite(c.unseen_max_range_m) ||
      c.unseen_min_range_m >= c.unseen_max_range_m || !positiveFinite(c.unseen_half_fov_rad) ||
      !(c.unseen_half_fov_rad < det::kHalfPi) || !positiveFinite(c.unseen_max_incidence_rad) ||
      !(c.unseen_max_incidence_rad < det::kHalfPi))
    return {StatusCode::kInvalidArgument,
            "particle filter: need 0 < unseen_likelihood <= 1, 0 <= unseen_min_range_m < "
            "unseen_max_range_m and unseen angles in (0, pi/2)"};
  if (!positiveFinite(c.cluster_cell_m) || c.cluster_heading_bins < 1 ||
      c.cluster_heading_bins > 3600)
    return {StatusCode::kInvalidArgument,
            "particle filter: cluster_cell_m must be > 0 and cluster_heading_bins in 1..3600"};
  config_ = c;
  configured_ = true;
  n_ = 0;
  rng_.reseed(c.seed);
  counters_ = FilterCounters{};
  inject_count_ = 0;
  w_slow_ = 0.0;
  w_fast_ = 0.0;
  has_stamp_ = false;
  ess_ = 0.0;
  return Status::ok();
}

void ParticleFilter::attachProfiling(PerfRegistry* registry) noexcept {
  if (registry == nullptr) return;
  perf_predict_ = registry->add("pf.predict", PerfKind::kElapsed);
  perf_correct_ = registry->add("pf.correct", PerfKind::kElapsed);
  perf_resample_ = registry->add("pf.resample", PerfKind::kElapsed);
  perf_estimate_ = registry->add("pf.estimate", PerfKind::kElapsed);
}

void ParticleFilter::setUniformWeights() noexcept {
  log_n_ = det::detLog(static_cast<double>(n_));
  const double lw = -log_n_;
  const double w = 1.0 / static_cast<double>(n_);
  for (std::size_t i = 0; i < n_; ++i) {
    log_w_[i] = lw;
    w_[i] = w;
  }
  ess_ = static_cast<double>(n_);
}

Status ParticleFilter::initAtPose(const Pose2& pose, double sigma_xy_m,
                                  double sigma_yaw_rad) noexcept {
  if (!configured_) return {StatusCode::kInvalidArgument, "particle filter: not configured"};
  if (!finite(pose.x_m) || !finite(pose.y_m) || !finite(pose.yaw_rad) ||
      !nonNegativeFinite(sigma_xy_m) || !nonNegativeFinite(sigma_yaw_rad)) {
    ++counters_.rejected_nonfinite;
    return {StatusCode::kInvalidArgument,
            "particle filter: initial pose must be finite and spreads >= 0"};
  }
  n_ = config_.num_particles;
  for (std::size_t i = 0; i < n_; ++i) {
    x_[i] = rng_.normal(pose.x_m, sigma_xy_m);
    y_[i] = rng_.normal(pose.y_m, sigma_xy_m);
    yaw_[i] = det::wrapAngle(rng_.normal(pose.yaw_rad, sigma_yaw_rad));
  }
  setUniformWeights();
  return Status::ok();
}

Status ParticleFilter::initUniform(const Region2& region) noexcept {
  if (!configured_) return {StatusCode::kInvalidArgument, "particle filter: not configured"};
  if (!validRegion(region)) {
    ++counters_.rejected_nonfinite;
    return {StatusCode::kInvalidArgument,
            "particle filter: init region must be finite with max >= min"};
  }
  n_ = config_.num_particles;
  for (std::size_t i = 0; i < n_; ++i) {
    x_[i] = rng_.uniform(region.min_x_m, region.max_x_m);
    y_[i] = rng_.uniform(region.min_y_m, region.max_y_m);
    yaw_[i] = det::wrapAngle(rng_.uniform(-det::kPi, det::kPi));
  }
  setUniformWeights();
  return Status::ok();
}

Status ParticleFilter::initAroundPoses(Span<const Pose2> poses, double sigma_xy_m,
                                       double sigma_yaw_rad) noexcept {
  if (!configured_) return {StatusCode::kInvalidArgument, "particle filter: not configured"};
  if (poses.empty())
    return {StatusCode::kInvalidArgument, "particle filter: no poses to initialise around"};
  if (const Status st = setInjectionPoses(poses, sigma_xy_m, sigma_yaw_rad); !st) return st;
  n_ = config_.num_particles;
  for (std::size_t i = 0; i < n_; ++i) randomPose(i, x_, y_, yaw_);
  inject_count_ = 0;
  setUniformWeights();
  return Status::ok();
}

Status ParticleFilter::setCorrectionSigmas(double sigma_range_m, double sigma_bearing_rad,
                                           double sigma_heading_rad) noexcept {
  if (!positiveFinite(sigma_range_m) || !positiveFinite(sigma_bearing_rad) ||
      !positiveFinite(sigma_heading_rad))
    return {StatusCode::kInvalidArgument, "particle filter: correction sigmas must be > 0"};
  config_.sigma_range_m = sigma_range_m;
  config_.sigma_bearing_rad = sigma_bearing_rad;
  config_.sigma_heading_rad = sigma_heading_rad;
  return Status::ok();
}

Status ParticleFilter::initFromSet(Span<const Pose2> poses) noexcept {
  if (!configured_) return {StatusCode::kInvalidArgument, "particle filter: not configured"};
  if (poses.empty() || poses.size() > kCapacity)
    return {StatusCode::kOutOfRange, "particle filter: initial set must hold 1..kMaxParticles"};
  for (const Pose2& p : poses) {
    if (!finite(p.x_m) || !finite(p.y_m) || !finite(p.yaw_rad)) {
      ++counters_.rejected_nonfinite;
      return {StatusCode::kInvalidArgument, "particle filter: initial set has a non-finite pose"};
    }
  }
  n_ = poses.size();
  for (std::size_t i = 0; i < n_; ++i) {
    x_[i] = poses[i].x_m;
    y_[i] = poses[i].y_m;
    yaw_[i] = det::wrapAngle(poses[i].yaw_rad);
  }
  setUniformWeights();
  return Status::ok();
}

// ---------------------------------------------------------------------------------------------
// Prediction (eq. 1)

void ParticleFilter::integrate(double v_mps, double omega_radps, double dt_s,
                               const MotionNoise& noise) noexcept {
  predictUnicycle(x_, y_, yaw_, n_, v_mps, omega_radps, dt_s, noise, &rng_, noise_v_.data(),
                  noise_w_.data());
}

Status ParticleFilter::predictDt(double v_mps, double omega_radps, double dt_s,
                                 OdometrySource source) noexcept {
  if (!configured_ || n_ == 0)
    return {StatusCode::kInvalidArgument, "particle filter: not initialised"};
  if (!finite(v_mps) || !finite(omega_radps) || !finite(dt_s)) {
    ++counters_.rejected_nonfinite;
    return {StatusCode::kInvalidArgument, "particle filter: non-finite velocity or dt"};
  }
  if (dt_s < 0.0 || dt_s > config_.max_dt_s) {
    ++counters_.rejected_dt;
    return {StatusCode::kOutOfRange, "particle filter: dt outside [0, max_dt_s]"};
  }
  PerfScope scope(perf_predict_);
  const MotionNoise& noise =
      source == OdometrySource::kVisual ? config_.visual_noise : config_.wheel_noise;
  integrate(v_mps, omega_radps, dt_s, noise);
  ++counters_.predictions;
  return Status::ok();
}

Status ParticleFilter::predict(const VelocitySample& velocity, OdometrySource source) noexcept {
  if (!configured_ || n_ == 0)
    return {StatusCode::kInvalidArgument, "particle filter: not initialised"};
  if (!finite(velocity.v_mps) || !finite(velocity.omega_radps)) {
    ++counters_.rejected_nonfinite;
    return {StatusCode::kInvalidArgument, "particle filter: non-finite velocity"};
  }
  if (!has_stamp_) {
    has_stamp_ = true;
    last_stamp_ns_ = velocity.stamp_ns;
    return Status::ok();  // first sample: starts the clock, nothing to integrate yet
  }
  const std::int64_t dt_ns = velocity.stamp_ns - last_stamp_ns_;
  if (dt_ns < 0) {
    ++counters_.rejected_dt;  // out of order: ignore the sample, keep the clock
    return {StatusCode::kOutOfRange, "particle filter: timestamp went backwards"};
  }
  const double dt_s = static_cast<double>(dt_ns) * 1e-9;
  last_stamp_ns_ = velocity.stamp_ns;
  if (dt_s > config_.max_dt_s) {
    ++counters_.rejected_dt;  // a gap: resynchronise the clock, integrate nothing
    return {StatusCode::kOutOfRange, "particle filter: dt exceeds max_dt_s"};
  }
  return predictDt(velocity.v_mps, velocity.omega_radps, dt_s, source);
}

// ---------------------------------------------------------------------------------------------
// Correction (eq. 2)

Expected<CorrectionResult> ParticleFilter::correct(Span<const Pose2> beacons,
                                                   Span<const PolarPose> solutions) noexcept {
  if (!configured_ || n_ == 0)
    return Status(StatusCode::kInvalidArgument, "particle filter: not initialised");
  PerfScope scope(perf_correct_);

  // Solutions: finite ones, at most kMaxP3PSolutions, padded to exactly 4 by repeating the last
  // (the max over duplicates is unchanged) so the inner loop has a fixed trip count.
  constexpr std::size_t kSol = limits::kMaxP3PSolutions;
  static_assert(kSol == 4, "the correction kernel is unrolled for 4 solutions");
  double sr[kSol];
  double sb[kSol];
  double sh[kSol];
  std::size_t k = 0;
  for (std::size_t j = 0; j < solutions.size(); ++j) {
    const PolarPose& s = solutions[j];
    // A P3P solution has the camera in front of the sign: |bearing| < pi/2. Others cannot be
    // real (and excluding them makes the bearing difference need no wrapping in the kernel).
    if (k == kSol || !finite(s.range_m) || !finite(s.bearing_rad) || !finite(s.heading_rad) ||
        s.range_m < 0.0 || !(std::fabs(s.bearing_rad) < det::kHalfPi)) {
      ++counters_.ignored_solutions;
      continue;
    }
    sr[k] = s.range_m;
    sb[k] = det::wrapAngle(s.bearing_rad);
    sh[k] = det::wrapAngle(s.heading_rad);
    ++k;
  }
  if (k == 0) return Status(StatusCode::kInvalidArgument, "particle filter: no finite solution");
  if (beacons.empty())
    return Status(StatusCode::kInvalidArgument, "particle filter: the map has no beacons");
  for (std::size_t j = k; j < kSol; ++j) {
    sr[j] = sr[k - 1];
    sb[j] = sb[k - 1];
    sh[j] = sh[k - 1];
  }

  // Beacon candidates: those within max_range of the particle cloud's bounding box. Beacons
  // farther away cannot pass the per-particle range gate, so the per-particle cost depends on
  // the beacons near the belief, not on the size of the map.
  const Region2 box = cloudBox();
  const double min_x = box.min_x_m, max_x = box.max_x_m, min_y = box.min_y_m, max_y = box.max_y_m;
  const double reach = config_.max_range_m;
  if (beacons.size() > limits::kMaxBeacons)
    counters_.ignored_beacons += beacons.size() - limits::kMaxBeacons;
  const std::size_t nb =
      beacons.size() < limits::kMaxBeacons ? beacons.size() : limits::kMaxBeacons;

  const double a_r = 0.5 / (config_.sigma_range_m * config_.sigma_range_m);
  const double a_b = 0.5 / (config_.sigma_bearing_rad * config_.sigma_bearing_rad);
  const double a_h = 0.5 / (config_.sigma_heading_rad * config_.sigma_heading_rad);
  const double r_min = config_.min_range_m;
  const double r_max = config_.max_range_m;
  const double max_inc = config_.max_incidence_rad;
  const double half_fov = config_.half_fov_rad;

  // Single-precision copies relative to the cloud's centre, shared by all beacons.
  const double ref_x = 0.5 * (min_x + max_x);
  const double ref_y = 0.5 * (min_y + max_y);
  float* fx = fx_.data();
  float* fy = fy_.data();
  float* fyaw = fyaw_.data();
  float* q = fq_.data();
  constexpr float kNoFit = 3.0e38f;
  for (std::size_t i = 0; i < n_; ++i) {
    fx[i] = static_cast<float>(x_[i] - ref_x);
    fy[i] = static_cast<float>(y_[i] - ref_y);
    fyaw[i] = static_cast<float>(yaw_[i]);
    q[i] = kNoFit;
  }
  BeaconKernel kp;
  kp.k_r = static_cast<float>(std::sqrt(a_r));
  kp.k_b = static_cast<float>(std::sqrt(a_b));
  kp.k_h = static_cast<float>(std::sqrt(a_h));
  for (std::size_t j = 0; j < kSol; ++j) {
    kp.sr[j] = static_cast<float>(sr[j]) * kp.k_r;
    kp.sb[j] = static_cast<float>(sb[j]) * kp.k_b;
    kp.sh[j] = static_cast<float>(sh[j]) * kp.k_h;
  }
  kp.r_min = static_cast<float>(r_min);
  kp.r_max = static_cast<float>(r_max);
  kp.max_inc = static_cast<float>(max_inc);
  kp.half_fov = static_cast<float>(half_fov);

  CorrectionResult result;
  result.solutions_used = k;
  for (std::size_t b = 0; b < nb; ++b) {
    const Pose2& beacon = beacons[b];
    if (!finite(beacon.x_m) || !finite(beacon.y_m) || !finite(beacon.yaw_rad)) {
      ++counters_.ignored_beacons;
      continue;
    }
    if (beacon.x_m < min_x - reach || beacon.x_m > max_x + reach || beacon.y_m < min_y - reach ||
        beacon.y_m > max_y + reach)
      continue;
    ++result.candidate_beacons;
    const double byaw = det::wrapAngle(beacon.yaw_rad);
    double bs;
    double bc;
    det::detSinCos(byaw, &bs, &bc);
    kp.bx = static_cast<float>(beacon.x_m - ref_x);
    kp.by = static_cast<float>(beacon.y_m - ref_y);
    kp.byaw = static_cast<float>(byaw);
    kp.bc = static_cast<float>(bc);
    kp.bs = static_cast<float>(bs);
    beaconKernel(fx, fy, fyaw, q, n_, kp);
  }

  // Combine with the prior in the log domain: one exponential per particle.
  const double log_floor =
      config_.likelihood_floor > 0.0 ? det::detLog(config_.likelihood_floor) : kNoLikelihood;
  double* best = best_ll_.data();
  {
    const float* __restrict qq = q;
    const double* __restrict prior = log_w_.data();
    double* __restrict post = best;
    for (std::size_t i = 0; i < n_; ++i) {
      const double fit = qq[i] < kNoFit ? -static_cast<double>(qq[i]) : kNoLikelihood;
      const double ll = fit > log_floor ? fit : log_floor;
      post[i] = prior[i] + ll;  // reuse: posterior log-weight, unnormalised
    }
  }
  // The maximum in four independent lanes (a max is exact, so the lane order cannot change
  // the result; the values are never NaN: q is finite or kNoFit and log_w_ finite), which the
  // compiler vectorises; one sequential chain of compares would be the loop's bottleneck.
  {
    // The best particle's fit (four lanes, as below): the caller's outlier gate.
    float q4[4] = {kNoFit, kNoFit, kNoFit, kNoFit};
    std::size_t i = 0;
    for (; i + 4 <= n_; i += 4)
      for (std::size_t l = 0; l < 4; ++l) q4[l] = q[i + l] < q4[l] ? q[i + l] : q4[l];
    for (; i < n_; ++i) q4[0] = q[i] < q4[0] ? q[i] : q4[0];
    float qmin = kNoFit;
    for (std::size_t l = 0; l < 4; ++l) qmin = q4[l] < qmin ? q4[l] : qmin;
    result.log_max_likelihood = qmin < kNoFit ? -static_cast<double>(qmin) : kNoLikelihood;
  }
  double m = kNoLikelihood;
  {
    double m4[4] = {kNoLikelihood, kNoLikelihood, kNoLikelihood, kNoLikelihood};
    std::size_t i = 0;
    for (; i + 4 <= n_; i += 4)
      for (std::size_t l = 0; l < 4; ++l) m4[l] = best[i + l] > m4[l] ? best[i + l] : m4[l];
    for (; i < n_; ++i) m4[0] = best[i] > m4[0] ? best[i] : m4[0];
    for (std::size_t l = 0; l < 4; ++l) m = m4[l] > m ? m4[l] : m;
  }
  double sum = 0.0;
  double sum_sq = 0.0;
  double* alt_w = alias_prob_.data();  // scratch for the new linear weights
  if (m > kNoLikelihood * 0.5) {
    // Exponentials element-wise (vectorised), then the sums in a fixed sequential order (the
    // order of a floating-point sum changes its bits).
    expShiftedKernel(best, m, alt_w, n_);
    const double* e = alt_w;
    for (std::size_t i = 0; i < n_; ++i) {
      sum += e[i];
      sum_sq += e[i] * e[i];
    }
  }
  // log(sum_i w_i f_i) with normalised prior weights.
  const double log_mean = sum > 0.0 ? m + det::detLog(sum) : kNoLikelihood;
  result.log_mean_likelihood = log_mean;

  if (config_.alpha_slow > 0.0) {
    const double w_avg = det::detExp(log_mean);
    w_slow_ += config_.alpha_slow * (w_avg - w_slow_);
    w_fast_ += config_.alpha_fast * (w_avg - w_fast_);
  }

  if (!(log_mean >= config_.underflow_log_threshold)) {
    // Every weight would underflow: the detection fits no particle. Keep the prior.
    ++counters_.underflow_events;
    result.applied = false;
    result.ess = ess_;
    return result;
  }
  const double log_sum = det::detLog(sum);
  const double inv_sum = 1.0 / sum;
  for (std::size_t i = 0; i < n_; ++i) {
    log_w_[i] = (best[i] - m) - log_sum;
    w_[i] = alt_w[i] * inv_sum;
  }
  ess_ = (sum * sum) / sum_sq;
  ++counters_.corrections;
  result.applied = true;
  result.ess = ess_;
  return result;
}

Region2 ParticleFilter::cloudBox() const noexcept {
  Region2 r{x_[0], y_[0], x_[0], y_[0]};
  for (std::size_t i = 1; i < n_; ++i) {
    r.min_x_m = x_[i] < r.min_x_m ? x_[i] : r.min_x_m;
    r.max_x_m = x_[i] > r.max_x_m ? x_[i] : r.max_x_m;
    r.min_y_m = y_[i] < r.min_y_m ? y_[i] : r.min_y_m;
    r.max_y_m = y_[i] > r.max_y_m ? y_[i] : r.max_y_m;
  }
  return r;
}

Expected<CorrectionResult> ParticleFilter::correctUnseen(Span<const Pose2> beacons,
                                                         std::size_t detections) noexcept {
  if (!configured_ || n_ == 0)
    return Status(StatusCode::kInvalidArgument, "particle filter: not initialised");
  CorrectionResult result;
  result.ess = ess_;
  if (!(config_.unseen_likelihood < 1.0) || beacons.empty()) return result;
  PerfScope scope(perf_correct_);
  // Candidates: beacons within reach of the cloud's bounding box (as in correct()).
  const Region2 box = cloudBox();
  const double min_x = box.min_x_m, max_x = box.max_x_m, min_y = box.min_y_m, max_y = box.max_y_m;
  const double reach = config_.unseen_max_range_m;
  struct Near {
    double x, y, c, s;
  };
  // Candidates go through in chunks of 32, so every beacon counts (no capacity to overflow).
  std::array<Near, 32> near{};
  const std::size_t nb = beacons.size();
  const double r2_min = config_.unseen_min_range_m * config_.unseen_min_range_m;
  const double r2_max = config_.unseen_max_range_m * config_.unseen_max_range_m;
  // Angle gates without trigonometry: |atan2(b, a)| <= g  <=>  a > 0 and |b| <= tan(g) a.
  double sf;
  double cf;
  double si;
  double ci;
  det::detSinCos(config_.unseen_half_fov_rad, &sf, &cf);
  det::detSinCos(config_.unseen_max_incidence_rad, &si, &ci);
  const double tan_fov = sf / cf;
  const double tan_inc = si / ci;
  float* expected = fq_.data();  // signs expected per particle
  for (std::size_t i = 0; i < n_; ++i) expected[i] = 0.0f;
  std::size_t b = 0;
  while (b < nb) {
    std::size_t m = 0;
    for (; b < nb && m < near.size(); ++b) {
      const Pose2& p = beacons[b];
      if (!finite(p.x_m) || !finite(p.y_m) || !finite(p.yaw_rad)) continue;
      if (p.x_m < min_x - reach || p.x_m > max_x + reach || p.y_m < min_y - reach ||
          p.y_m > max_y + reach)
        continue;
      double bs;
      double bc;
      det::detSinCos(p.yaw_rad, &bs, &bc);
      near[m++] = Near{p.x_m, p.y_m, bc, bs};
    }
    result.candidate_beacons += m;
    for (std::size_t i = 0; i < n_ && m > 0; ++i) {
      double s;
      double c;
      det::detSinCos(yaw_[i], &s, &c);
      float v = 0.0f;
      for (std::size_t j = 0; j < m; ++j) {
        const double dx = near[j].x - x_[i];
        const double dy = near[j].y - y_[i];
        const double r2 = dx * dx + dy * dy;
        const double fwd = c * dx + s * dy;  // the sign in {R}
        const double side = c * dy - s * dx;
        const double xb = -(near[j].c * dx + near[j].s * dy);  // the particle in {B}
        const double yb = -(near[j].c * dy - near[j].s * dx);
        const bool in_zone = (r2 >= r2_min) & (r2 <= r2_max) & (fwd > 0.0) &
                             (std::fabs(side) <= tan_fov * fwd) & (xb > 0.0) &
                             (std::fabs(yb) <= tan_inc * xb);
        v += in_zone ? 1.0f : 0.0f;
      }
      expected[i] += v;
    }
  }
  const float seen = static_cast<float>(detections);
  bool differs = false;
  for (std::size_t i = 0; i < n_; ++i) {
    expected[i] = expected[i] > seen ? expected[i] - seen : 0.0f;  // unseen signs
    differs = differs || expected[i] != expected[0];
  }
  if (!differs) return result;  // the same factor for every particle: no information
  const double log_l = det::detLog(config_.unseen_likelihood);
  double* lw = best_ll_.data();
  for (std::size_t i = 0; i < n_; ++i) lw[i] = log_w_[i] + static_cast<double>(expected[i]) * log_l;
  if (const Status st = setLogWeights(Span<const double>(lw, n_)); !st) return st;
  ++counters_.unseen_corrections;
  result.applied = true;
  result.ess = ess_;
  return result;
}

Status ParticleFilter::setLogWeights(Span<const double> log_weights) noexcept {
  if (n_ == 0 || log_weights.size() != n_)
    return {StatusCode::kInvalidArgument, "particle filter: need one log-weight per particle"};
  double m = -std::numeric_limits<double>::infinity();
  for (double lw : log_weights) {
    if (std::isnan(lw) || lw == std::numeric_limits<double>::infinity()) {
      ++counters_.rejected_nonfinite;
      return {StatusCode::kInvalidArgument, "particle filter: log-weight is NaN or +inf"};
    }
    m = lw > m ? lw : m;
  }
  if (!std::isfinite(m))
    return {StatusCode::kInvalidArgument, "particle filter: every log-weight is -inf"};
  ess_ = normaliseLogWeights(log_weights.data(), n_, m, w_.data(), log_w_.data(), kNoLikelihood);
  return Status::ok();
}

// ---------------------------------------------------------------------------------------------
// Resampling

double ParticleFilter::injectionProbability() const noexcept {
  if (config_.alpha_slow <= 0.0 || !(w_slow_ > 0.0)) return 0.0;
  const double p = 1.0 - w_fast_ / w_slow_;
  return p > 0.0 ? p : 0.0;
}

bool ParticleFilter::resampleIfNeeded(bool allow_injection) noexcept {
  if (n_ == 0) return false;
  const bool low_ess = ess_ < config_.resample_ess_fraction * static_cast<double>(n_);
  const double p_inject = injectionProbability();
  const bool inject = allow_injection && config_.alpha_slow > 0.0 && p_inject > 0.0 &&
                      p_inject >= config_.injection_trigger;
  if (!low_ess && !inject) return false;
  resample(allow_injection);
  return true;
}

Status ParticleFilter::setInjectionPoses(Span<const Pose2> poses, double sigma_xy_m,
                                         double sigma_yaw_rad) noexcept {
  return setInjectionPoses(poses, Span<const double>(), sigma_xy_m, sigma_yaw_rad);
}

Status ParticleFilter::setInjectionPoses(Span<const Pose2> poses, Span<const double> weights,
                                         double sigma_xy_m, double sigma_yaw_rad) noexcept {
  if (!weights.empty()) {
    if (weights.size() != poses.size())
      return {StatusCode::kInvalidArgument, "particle filter: one weight per injection pose"};
    double total = 0.0;
    for (double w : weights) {
      if (!std::isfinite(w) || w < 0.0)
        return {StatusCode::kInvalidArgument, "particle filter: injection weights must be >= 0"};
      total += w;
    }
    if (!(total > 0.0))
      return {StatusCode::kInvalidArgument, "particle filter: injection weights are all 0"};
  }
  if (poses.size() > inject_poses_.size())
    return {StatusCode::kInvalidArgument, "particle filter: too many injection poses"};
  if (!std::isfinite(sigma_xy_m) || sigma_xy_m < 0.0 || !std::isfinite(sigma_yaw_rad) ||
      sigma_yaw_rad < 0.0)
    return {StatusCode::kInvalidArgument, "particle filter: injection sigmas must be >= 0"};
  for (const Pose2& p : poses)
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.yaw_rad))
      return {StatusCode::kInvalidArgument, "particle filter: non-finite injection pose"};
  double cum = 0.0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    inject_poses_[i] = poses[i];
    cum += weights.empty() ? 1.0 : weights[i];
    inject_cum_[i] = cum;
  }
  inject_count_ = poses.size();
  inject_weighted_ = !weights.empty();
  inject_sigma_xy_m_ = sigma_xy_m;
  inject_sigma_yaw_rad_ = sigma_yaw_rad;
  return Status::ok();
}

void ParticleFilter::randomPose(std::size_t i, double* x, double* y, double* yaw) noexcept {
  if (inject_count_ > 0) {
    std::size_t k = 0;
    if (inject_weighted_) {
      const double u = rng_.uniform01() * inject_cum_[inject_count_ - 1];
      while (k + 1 < inject_count_ && !(u < inject_cum_[k])) ++k;
    } else {
      k = rng_.below(static_cast<std::uint32_t>(inject_count_));
    }
    const Pose2& p = inject_poses_[k];
    x[i] = p.x_m + inject_sigma_xy_m_ * rng_.normal();
    y[i] = p.y_m + inject_sigma_xy_m_ * rng_.normal();
    yaw[i] = det::wrapAngle(p.yaw_rad + inject_sigma_yaw_rad_ * rng_.normal());
    return;
  }
  const Region2& r = config_.injection_region;
  x[i] = rng_.uniform(r.min_x_m, r.max_x_m);
  y[i] = rng_.uniform(r.min_y_m, r.max_y_m);
  yaw[i] = det::wrapAngle(rng_.uniform(-det::kPi, det::kPi));
}

// Walker's alias table, built by Vose's O(N) method from the normalised weights w_.
void ParticleFilter::buildAlias() noexcept {
  const double n = static_cast<double>(n_);
  double* prob = alias_prob_.data();
  std::uint32_t* alias = alias_idx_.data();
  std::size_t ns = 0;
  std::size_t nl = 0;
  // Branch-free stack pushes: the small/large decision is data dependent and unpredictable.
  for (std::size_t i = 0; i < n_; ++i) {
    prob[i] = w_[i] * n;
    alias[i] = static_cast<std::uint32_t>(i);
    const std::size_t is_small = prob[i] < 1.0 ? 1 : 0;
    small_[ns] = static_cast<std::uint32_t>(i);
    large_[nl] = static_cast<std::uint32_t>(i);
    ns += is_small;
    nl += 1 - is_small;
  }
  while (ns > 0 && nl > 0) {
    const std::uint32_t s = small_[--ns];
    const std::uint32_t l = large_[nl - 1];
    alias[s] = l;
    prob[l] = (prob[l] + prob[s]) - 1.0;
    // If l became small, it moves from the top of `large` to the top of `small` (writing the
    // freed slot unconditionally keeps this branch-free).
    const std::size_t moved = prob[l] < 1.0 ? 1 : 0;
    small_[ns] = l;
    ns += moved;
    nl -= moved;
  }
  // Leftovers (rounding): probability 1.
  while (nl > 0) prob[large_[--nl]] = 1.0;
  while (ns > 0) prob[small_[--ns]] = 1.0;
}

void ParticleFilter::resample(bool allow_injection) noexcept {
  if (n_ == 0) return;
  PerfScope scope(perf_resample_);
  const double p_inject = injectionProbability();
  const bool injecting = allow_injection && config_.alpha_slow > 0.0 && p_inject > 0.0;
  const double n = static_cast<double>(n_);
  if (config_.resample_method == ResampleMethod::kMultinomial) {
    buildAlias();
    const double* prob = alias_prob_.data();
    const std::uint32_t* alias = alias_idx_.data();
    if (!injecting) {
      // The usual case, with the RNG in a local copy the compiler keeps in registers (the
      // member's state would be reloaded and stored around every store to the particle arrays);
      // the same draws in the same order as the general loop below.
      Rng rng = rng_;
      const double* __restrict sx = x_;
      const double* __restrict sy = y_;
      const double* __restrict syaw = yaw_;
      double* __restrict dx = x_alt_;
      double* __restrict dy = y_alt_;
      double* __restrict dyaw = yaw_alt_;
      for (std::size_t i = 0; i < n_; ++i) {
        const std::size_t pick = aliasPick(rng.uniform01() * n, n_, prob, alias);
        dx[i] = sx[pick];
        dy[i] = sy[pick];
        dyaw[i] = syaw[pick];
      }
      rng_ = rng;
    }
    for (std::size_t i = 0; i < n_ && injecting; ++i) {
      if (rng_.uniform01() < p_inject) {
        randomPose(i, x_alt_, y_alt_, yaw_alt_);
        ++counters_.injected_particles;
        continue;
      }
      const std::size_t pick = aliasPick(rng_.uniform01() * n, n_, prob, alias);
      x_alt_[i] = x_[pick];
      y_alt_[i] = y_[pick];
      yaw_alt_[i] = yaw_[pick];
    }
  } else {
    // Systematic: pointers u0 + i/N walk the cumulative weights once.
    const double step = 1.0 / n;
    const double u0 = rng_.uniform01() * step;
    std::size_t j = 0;
    double cum = w_[0];
    for (std::size_t i = 0; i < n_; ++i) {
      const double target = u0 + static_cast<double>(i) * step;
      while (target > cum && j + 1 < n_) cum += w_[++j];
      x_alt_[i] = x_[j];
      y_alt_[i] = y_[j];
      yaw_alt_[i] = yaw_[j];
    }
    if (injecting) {
      for (std::size_t i = 0; i < n_; ++i) {
        if (rng_.uniform01() < p_inject) {
          randomPose(i, x_alt_, y_alt_, yaw_alt_);
          ++counters_.injected_particles;
        }
      }
    }
  }
  double* t = x_;
  x_ = x_alt_;
  x_alt_ = t;
  t = y_;
  y_ = y_alt_;
  y_alt_ = t;
  t = yaw_;
  yaw_ = yaw_alt_;
  yaw_alt_ = t;
  setUniformWeights();
  if (injecting) {
    // Thrun's Table 8.3 keeps the averages; resetting them after an injection avoids injecting
    // again on every following step before the new particles had a chance to be weighed.
    w_fast_ = w_slow_;
  }
  inject_count_ = 0;  // the poses belonged to the detection this resampling followed
  ++counters_.resamples;
}

// ---------------------------------------------------------------------------------------------
// Estimates

void ParticleFilter::cellOf(double x, double y, double yaw, std::int32_t* ix, std::int32_t* iy,
                            std::int32_t* ih) const noexcept {
  const double inv_cell = 1.0 / config_.cluster_cell_m;
  double fx = std::floor(x * inv_cell);
  double fy = std::floor(y * inv_cell);
  fx = fx < -1e9 ? -1e9 : (fx > 1e9 ? 1e9 : fx);
  fy = fy < -1e9 ? -1e9 : (fy > 1e9 ? 1e9 : fy);
  *ix = static_cast<std::int32_t>(fx);
  *iy = static_cast<std::int32_t>(fy);
  const int bins = config_.cluster_heading_bins;
  int h =
      static_cast<int>(std::floor((yaw + det::kPi) * (static_cast<double>(bins) / det::kTwoPi)));
  h = h < 0 ? 0 : (h >= bins ? bins - 1 : h);
  *ih = h;
}

void ParticleFilter::summarize(const std::int32_t* key, PoseEstimate* out) const noexcept {
  const int bins = config_.cluster_heading_bins;
  auto selected = [&](std::size_t i) {
    if (key == nullptr) return true;
    std::int32_t ix;
    std::int32_t iy;
    std::int32_t ih;
    cellOf(x_[i], y_[i], yaw_[i], &ix, &iy, &ih);
    if (ix < key[0] - 1 || ix > key[0] + 1 || iy < key[1] - 1 || iy > key[1] + 1) return false;
    int dh = ih - key[2];
    dh = dh < 0 ? -dh : dh;
    dh = dh > bins - dh ? bins - dh : dh;  // circular bin distance
    return dh <= 1;
  };
  double sw = 0.0, sx = 0.0, sy = 0.0, ss = 0.0, sc = 0.0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < n_; ++i) {
    if (!selected(i)) continue;
    const double w = w_[i];
    double s;
    double c;
    det::detSinCos(yaw_[i], &s, &c);
    sw += w;
    sx += w * x_[i];
    sy += w * y_[i];
    ss += w * s;
    sc += w * c;
    ++count;
  }
  *out = PoseEstimate{};
  out->count = count;
  out->weight = sw;
  if (count == 0 || !(sw > 0.0)) return;
  const double mx = sx / sw;
  const double my = sy / sw;
  const double myaw = det::detAtan2(ss, sc);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n_; ++i) {
    if (!selected(i)) continue;
    const double w = w_[i] / sw;
    const double d[3] = {x_[i] - mx, y_[i] - my, det::angleDiff(yaw_[i], myaw)};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) cov(r, c) += w * d[r] * d[c];
  }
  out->pose = Pose2{mx, my, myaw};
  out->covariance = cov;
}

Status ParticleFilter::estimate(FilterEstimate* out) noexcept {
  if (out == nullptr) return {StatusCode::kInvalidArgument, "particle filter: null estimate"};
  if (n_ == 0) return {StatusCode::kNotFound, "particle filter: no particles"};
  PerfScope scope(perf_estimate_);
  summarize(nullptr, &out->mean);

  // Mode: bin the weights on the grid (open addressing, linear probing), take the heaviest
  // cell, then summarise it with its neighbours.
  ++generation_;
  if (generation_ == 0) {  // wrapped: clear once
    for (ClusterCell& c : cells_) c.generation = 0;
    generation_ = 1;
  }
  constexpr std::size_t kMask = kClusterCapacity - 1;
  static_assert((kClusterCapacity & kMask) == 0, "cluster capacity must be a power of two");
  std::size_t best_cell = kClusterCapacity;
  double best_weight = -1.0;
  for (std::size_t i = 0; i < n_; ++i) {
    std::int32_t ix;
    std::int32_t iy;
    std::int32_t ih;
    cellOf(x_[i], y_[i], yaw_[i], &ix, &iy, &ih);
    std::uint64_t h = static_cast<std::uint32_t>(ix) * 0x9e3779b97f4a7c15ULL;
    h ^= static_cast<std::uint32_t>(iy) * 0xc2b2ae3d27d4eb4fULL;
    h ^= static_cast<std::uint32_t>(ih) * 0x165667b19e3779f9ULL;
    h ^= h >> 29;
    std::size_t slot = static_cast<std::size_t>(h) & kMask;
    bool placed = false;
    for (std::size_t probe = 0; probe < kClusterCapacity; ++probe) {
      ClusterCell& c = cells_[slot];
      if (c.generation != generation_) {
        c = ClusterCell{ix, iy, ih, generation_, 0.0};
      }
      if (c.ix == ix && c.iy == iy && c.ih == ih) {
        c.weight += w_[i];
        if (c.weight > best_weight) {
          best_weight = c.weight;
          best_cell = slot;
        }
        placed = true;
        break;
      }
      slot = (slot + 1) & kMask;
    }
    if (!placed) ++counters_.cluster_overflow;
  }
  if (best_cell == kClusterCapacity) {
    out->mode = out->mean;
    return Status::ok();
  }
  const std::int32_t key[3] = {cells_[best_cell].ix, cells_[best_cell].iy, cells_[best_cell].ih};
  summarize(key, &out->mode);
  return Status::ok();
}

std::uint64_t ParticleFilter::stateHash() const noexcept {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  h = fnv1a(h, static_cast<std::uint64_t>(n_));
  for (std::size_t i = 0; i < n_; ++i) {
    h = fnv1a(h, bitsOf(x_[i]));
    h = fnv1a(h, bitsOf(y_[i]));
    h = fnv1a(h, bitsOf(yaw_[i]));
    h = fnv1a(h, bitsOf(log_w_[i]));
  }
  return h;
}

PolarPose detPolarOf(const Pose2& robot_in_map, const Pose2& beacon_in_map) noexcept {
  double s;
  double c;
  det::detSinCos(beacon_in_map.yaw_rad, &s, &c);
  const double dx = robot_in_map.x_m - beacon_in_map.x_m;
  const double dy = robot_in_map.y_m - beacon_in_map.y_m;
  const double xb = c * dx + s * dy;
  const double yb = c * dy - s * dx;
  PolarPose p;
  p.range_m = std::sqrt(xb * xb + yb * yb);
  p.bearing_rad = det::detAtan2(yb, xb);
  p.heading_rad = det::wrapAngle(robot_in_map.yaw_rad - beacon_in_map.yaw_rad);
  return p;
}

}  // namespace signloc
