#include "signloc/slam/fastslam.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>

#include "signloc/filter/particle_weights.hpp"
#include "signloc/math/deterministic_math.hpp"
#include "signloc/math/finite.hpp"

namespace signloc {

namespace {

bool finite(double v) noexcept {
  return std::isfinite(v);
}

/// A solution z (the sign in {R}) in {M} through the robot pose (x, y, yaw = atan2(sn, cs)).
Eigen::Vector3d solutionInMap(const SignInRobotPose& z, double x_m, double y_m, double yaw_rad,
                              double sn, double cs) noexcept {
  return {x_m + cs * z.x_m - sn * z.y_m, y_m + sn * z.x_m + cs * z.y_m,
          det::wrapAngle(yaw_rad + z.yaw_rad)};
}

/// d m / d (x, y, yaw) of a sign solution m = pose (+) z, m in {M}, at the robot's (x, y).
Eigen::Matrix3d poseJacobian(const Eigen::Vector3d& m, double x_m, double y_m) noexcept {
  Eigen::Matrix3d H = Eigen::Matrix3d::Identity();
  H(0, 2) = -(m(1) - y_m);
  H(1, 2) = m(0) - x_m;
  return H;
}

}  // namespace

std::size_t slamObservationOf(const PoseSolutions& p3p, const CameraExtrinsics& extrinsics,
                              double max_tilt_rad, SlamObservation* out) noexcept {
  out->count = 0;
  out->range_m = 0.0;
  std::size_t not_upright = 0;
  const int count = p3p.count < 0 ? 0 : p3p.count;
  for (int k = 0; k < count && static_cast<std::size_t>(k) < limits::kMaxP3PSolutions; ++k) {
    const PoseSolution& p = p3p.solutions[static_cast<std::size_t>(k)];
    RigidTransform T_CE;
    T_CE.R = p.R;
    T_CE.t = p.t;
    const RigidTransform T_RE = extrinsics.robot_from_camera * T_CE;
    // y_E (the sign's up axis) against z_R: cos(tilt) = R(2, 1).
    const double cos_tilt = T_RE.R(2, 1);
    if (!finite(cos_tilt) || !(cos_tilt >= std::cos(max_tilt_rad)) || !finite(T_RE.t.x()) ||
        !finite(T_RE.t.y()) || !finite(T_RE.t.z())) {
      ++not_upright;
      continue;
    }
    SignInRobotPose& s = out->solutions[out->count++];
    s.x_m = T_RE.t.x();
    s.y_m = T_RE.t.y();
    s.z_m = T_RE.t.z();
    s.yaw_rad = det::detAtan2(T_RE.R(1, 2), T_RE.R(0, 2));  // z_E projected on the ground
    out->range_m = p.t.norm();
  }
  return not_upright;
}

FastSlam::FastSlam() noexcept
    : x_(x_a_.data()),
      y_(y_a_.data()),
      yaw_(yaw_a_.data()),
      x_alt_(x_b_.data()),
      y_alt_(y_b_.data()),
      yaw_alt_(yaw_b_.data()),
      bias_(bias_a_.data()),
      bias_alt_(bias_b_.data()),
      turn_(turn_a_.data()),
      turn_alt_(turn_b_.data()),
      maps_(maps_a_.data()),
      maps_alt_(maps_b_.data()) {}

std::size_t FastSlam::stateBytes(std::size_t n, std::size_t m) noexcept {
  // Per particle and buffer: the pose, its heading bias and turn-scale error, its map's signs and
  // the map's bookkeeping; plus the weights, the prediction's scratch and the proposal's motion
  // covariance once.
  const std::size_t map_overhead = sizeof(SignMap) - kMaxSigns * sizeof(SlamSign);
  const std::size_t per_particle = 5 * sizeof(double) + m * sizeof(SlamSign) + map_overhead;
  return 2 * n * per_particle + 4 * n * sizeof(double) + sizeof(Eigen::Matrix3d);
}

Status FastSlam::configure(const FastSlamConfig& c) noexcept {
  if (c.num_particles < 1 || c.num_particles > kCapacity)
    return {StatusCode::kOutOfRange, "fastslam: num_particles must be in 1..kMaxSlamParticles"};
  if (!c.wheel_noise.valid() || !c.visual_noise.valid())
    return {StatusCode::kInvalidArgument, "fastslam: motion noise sigmas must be >= 0"};
  if (!positiveFinite(c.max_dt_s))
    return {StatusCode::kInvalidArgument, "fastslam: max_dt_s must be > 0"};
  if (!nonNegativeFinite(c.sigma_xy_per_sqrt_m) || !nonNegativeFinite(c.sigma_yaw_per_sqrt_rad))
    return {StatusCode::kInvalidArgument,
            "fastslam: sigma_xy_per_sqrt_m and sigma_yaw_per_sqrt_rad must be >= 0"};
  if (!nonNegativeFinite(c.sigma_heading_bias_rad_per_m) || !nonNegativeFinite(c.sigma_turn_scale))
    return {StatusCode::kInvalidArgument,
            "fastslam: sigma_heading_bias_rad_per_m and sigma_turn_scale must be >= 0"};
  if (!positiveFinite(c.sigma_xy_m) || !nonNegativeFinite(c.sigma_xy_per_m) ||
      !positiveFinite(c.sigma_yaw_min_rad) || !nonNegativeFinite(c.sigma_yaw_per_m))
    return {StatusCode::kInvalidArgument,
            "fastslam: observation sigmas: sigma_xy_m and sigma_yaw_min_rad must be > 0, the "
            "per-metre terms >= 0"};
  if (!positiveFinite(c.max_range_m))
    return {StatusCode::kInvalidArgument, "fastslam: max_range_m must be > 0"};
  if (!positiveFinite(c.gate_mahalanobis_sq))
    return {StatusCode::kInvalidArgument, "fastslam: gate_mahalanobis_sq must be > 0"};
  if (!finite(c.new_sign_log_likelihood) || c.new_sign_log_likelihood > 0.0)
    return {StatusCode::kInvalidArgument, "fastslam: new_sign_log_likelihood must be <= 0"};
  if (!positiveFinite(c.candidate_radius_m))
    return {StatusCode::kInvalidArgument, "fastslam: candidate_radius_m must be > 0"};
  if (!nonNegativeFinite(c.tentative_window_s))
    return {StatusCode::kInvalidArgument, "fastslam: tentative_window_s must be >= 0"};
  if (!nonNegativeFinite(c.resample_ess_fraction) || c.resample_ess_fraction > 1.0)
    return {StatusCode::kInvalidArgument, "fastslam: resample_ess_fraction must be in [0, 1]"};
  if (c.min_export_observations < 1)
    return {StatusCode::kInvalidArgument, "fastslam: min_export_observations must be >= 1"};
  config_ = c;
  configured_ = true;
  n_ = 0;
  rng_.reseed(c.seed);
  counters_ = FastSlamCounters{};
  ess_ = 0.0;
  return Status::ok();
}

Status FastSlam::initAtPose(const Pose2& start) noexcept {
  if (!configured_) return {StatusCode::kInvalidArgument, "fastslam: not configured"};
  if (!finite(start.x_m) || !finite(start.y_m) || !finite(start.yaw_rad)) {
    ++counters_.rejected_nonfinite;
    return {StatusCode::kInvalidArgument, "fastslam: start pose must be finite"};
  }
  n_ = config_.num_particles;
  const double w = 1.0 / static_cast<double>(n_);
  const double lw = -det::detLog(static_cast<double>(n_));
  for (std::size_t i = 0; i < n_; ++i) {
    x_[i] = start.x_m;
    y_[i] = start.y_m;
    yaw_[i] = det::wrapAngle(start.yaw_rad);
    const double sb = config_.sigma_heading_bias_rad_per_m;
    const double st = config_.sigma_turn_scale;
    bias_[i] = sb > 0.0 ? rng_.normal(0.0, sb) : 0.0;
    turn_[i] = st > 0.0 ? rng_.normal(0.0, st) : 0.0;
    maps_[i].clear();
    w_[i] = w;
    log_w_[i] = lw;
  }
  motion_cov_.setZero();
  ess_ = static_cast<double>(n_);
  return Status::ok();
}

Status FastSlam::predictDt(double v_mps, double omega_radps, double dt_s,
                           OdometrySource source) noexcept {
  if (!configured_ || n_ == 0) return {StatusCode::kInvalidArgument, "fastslam: not initialised"};
  if (!finite(v_mps) || !finite(omega_radps) || !finite(dt_s)) {
    ++counters_.rejected_nonfinite;
    return {StatusCode::kInvalidArgument, "fastslam: non-finite velocity or dt"};
  }
  if (dt_s < 0.0 || dt_s > config_.max_dt_s) {
    ++counters_.rejected_dt;
    return {StatusCode::kOutOfRange, "fastslam: dt outside [0, max_dt_s]"};
  }
  const MotionNoise& input =
      source == OdometrySource::kVisual ? config_.visual_noise : config_.wheel_noise;
  MotionNoise noise = input;
  if (dt_s > 0.0) {
    const double a = config_.sigma_xy_per_sqrt_m;
    const double b = config_.sigma_yaw_per_sqrt_rad;
    noise.sigma_v_mps =
        std::sqrt(input.sigma_v_mps * input.sigma_v_mps + a * a * std::fabs(v_mps) / dt_s);
    noise.sigma_omega_radps = std::sqrt(input.sigma_omega_radps * input.sigma_omega_radps +
                                        b * b * std::fabs(omega_radps) / dt_s);
  }
  // Sigma_x <- F Sigma_x F' + G diag(sv^2, sw^2) G', linearised about particle 0's heading (the
  // particles' headings differ by far less than the linearisation needs).
  double s;
  double c;
  det::detSinCos(yaw_[0], &s, &c);
  const double d = v_mps * dt_s;
  Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
  F(0, 2) = -d * s;
  F(1, 2) = d * c;
  Eigen::Matrix<double, 3, 2> G = Eigen::Matrix<double, 3, 2>::Zero();
  G(0, 0) = dt_s * c;
  G(1, 0) = dt_s * s;
  G(2, 1) = dt_s;
  const Eigen::Vector2d input_var(noise.sigma_v_mps * noise.sigma_v_mps,
                                  noise.sigma_omega_radps * noise.sigma_omega_radps);
  motion_cov_ = F * motion_cov_ * F.transpose() + G * input_var.asDiagonal() * G.transpose();
  predictUnicycle(x_, y_, yaw_, n_, v_mps, omega_radps, dt_s, noise, &rng_, noise_v_.data(),
                  noise_w_.data());
  if (config_.sigma_heading_bias_rad_per_m > 0.0 || config_.sigma_turn_scale > 0.0) {
    const double turn = omega_radps * dt_s;
    for (std::size_t i = 0; i < n_; ++i)
      yaw_[i] = det::wrapAngle(yaw_[i] + bias_[i] * d + turn_[i] * turn);
  }
  ++counters_.predictions;
  return Status::ok();
}

Expected<SlamObservationResult> FastSlam::observe(const SlamObservation& ob,
                                                  std::int64_t stamp_ns) noexcept {
  if (!configured_ || n_ == 0)
    return Status(StatusCode::kInvalidArgument, "fastslam: not initialised");
  if (ob.count == 0 || ob.count > limits::kMaxP3PSolutions)
    return Status(StatusCode::kInvalidArgument, "fastslam: observation has no solution");
  for (std::size_t k = 0; k < ob.count; ++k) {
    const SignInRobotPose& z = ob.solutions[k];
    if (!finite(z.x_m) || !finite(z.y_m) || !finite(z.z_m) || !finite(z.yaw_rad)) {
      ++counters_.rejected_nonfinite;
      return Status(StatusCode::kInvalidArgument, "fastslam: non-finite observation");
    }
  }
  if (!nonNegativeFinite(ob.range_m)) {
    ++counters_.rejected_nonfinite;
    return Status(StatusCode::kInvalidArgument, "fastslam: observation range must be >= 0");
  }
  SlamObservationResult result;
  if (ob.range_m > config_.max_range_m) {
    ++counters_.far_detections;
    result.ess = ess_;
    return result;
  }
  const double sp = config_.sigma_xy_m + config_.sigma_xy_per_m * ob.range_m;
  const double sy_range = config_.sigma_yaw_per_m * ob.range_m;
  const double sy = sy_range > config_.sigma_yaw_min_rad ? sy_range : config_.sigma_yaw_min_rad;
  const Eigen::Vector3d q(sp * sp, sp * sp, sy * sy);  // Q's diagonal
  const double log_det_q = det::detLog(q(0) * q(1) * q(2));
  const double gate = config_.gate_mahalanobis_sq;
  const double r2_max = config_.candidate_radius_m * config_.candidate_radius_m;
  // The proposal needs Sigma_x^-1: a floor of (0.1 mm)^2 and (0.1 mrad)^2 keeps it invertible
  // when the robot stood still (no lateral motion noise); non-finite: FastSLAM 1.0 this time.
  Eigen::Matrix3d motion_cov = motion_cov_;
  motion_cov.diagonal().array() += 1e-8;
  const double det_x = motion_cov.determinant();
  const bool use_proposal = config_.proposal && std::isfinite(det_x) && det_x > 0.0;
  const Eigen::Matrix3d motion_info =
      use_proposal ? Eigen::Matrix3d(motion_cov.inverse()) : Eigen::Matrix3d::Zero();
  Eigen::Matrix3d posterior_cov_sum = Eigen::Matrix3d::Zero();
  std::size_t proposals = 0;
  for (std::size_t i = 0; i < n_; ++i) {
    double s;
    double c;
    det::detSinCos(yaw_[i], &s, &c);
    // The solutions in {M} through this particle's pose.
    Eigen::Vector3d m[limits::kMaxP3PSolutions];
    // With the proposal, the pose uncertainty seen through each solution: H_k Sigma_x H_k'
    // (H_k = d m_k / d pose), added to S for gating, scoring and the weight.
    Eigen::Matrix3d pose_cov_in_m[limits::kMaxP3PSolutions];
    double pose_trace_xy = 0.0;
    for (std::size_t k = 0; k < ob.count; ++k) {
      m[k] = solutionInMap(ob.solutions[k], x_[i], y_[i], yaw_[i], s, c);
      if (use_proposal) {
        const Eigen::Matrix3d H = poseJacobian(m[k], x_[i], y_[i]);
        pose_cov_in_m[k] = H * motion_cov * H.transpose();
        const double t = pose_cov_in_m[k](0, 0) + pose_cov_in_m[k](1, 1);
        pose_trace_xy = t > pose_trace_xy ? t : pose_trace_xy;
      }
    }
    SignMap& map = maps_[i];
    double best_score = 1e300;
    double best_d2 = 0.0;
    std::size_t best_j = map.size();
    std::size_t best_k = 0;
    bool best_proposal = false;
    Eigen::Matrix3d best_c_inv = Eigen::Matrix3d::Zero();
    double best_log_det = 0.0;
    for (std::size_t j = 0; j < map.size(); ++j) {
      const SlamSign& sign = map[j];
      const double dx = sign.mean(0) - x_[i];
      const double dy = sign.mean(1) - y_[i];
      if (dx * dx + dy * dy > r2_max) continue;
      const bool proposal_j =
          use_proposal && sign.observations >= config_.proposal_min_observations;
      // Exact cheap pre-gate: nu' S^-1 nu >= |nu_xy|^2 / trace(S_xy), so a solution whose
      // squared distance exceeds gate x trace(S_xy) cannot pass the gate.
      const double bound = gate * (sign.covariance(0, 0) + sign.covariance(1, 1) + 2.0 * q(0) +
                                   (proposal_j ? pose_trace_xy : 0.0));
      unsigned near = 0;
      for (std::size_t k = 0; k < ob.count; ++k) {
        const double ex = m[k](0) - sign.mean(0);
        const double ey = m[k](1) - sign.mean(1);
        near |= (ex * ex + ey * ey <= bound ? 1u : 0u) << k;
      }
      if (near == 0) continue;
      Eigen::Matrix3d S = sign.covariance;
      S.diagonal() += q;
      // Without the proposal C = S for every solution: inverted once per sign.
      const double det_s = proposal_j ? 1.0 : S.determinant();
      if (!(det_s > 0.0)) continue;
      const Eigen::Matrix3d s_inv =
          proposal_j ? Eigen::Matrix3d::Zero() : Eigen::Matrix3d(S.inverse());
      const double log_det_s = proposal_j ? 0.0 : det::detLog(det_s);
      for (std::size_t k = 0; k < ob.count; ++k) {
        if ((near & (1u << k)) == 0) continue;
        Eigen::Matrix3d c_inv = s_inv;
        double log_det = log_det_s;
        if (proposal_j) {
          const Eigen::Matrix3d C = S + pose_cov_in_m[k];
          const double det_c = C.determinant();
          if (!(det_c > 0.0)) continue;
          c_inv = C.inverse();
          log_det = det::detLog(det_c);
        }
        Eigen::Vector3d nu = m[k] - sign.mean;
        nu(2) = det::angleDiff(m[k](2), sign.mean(2));
        const double d2 = nu.dot(c_inv * nu);
        const double score = d2 + log_det;
        if (d2 <= gate && score < best_score) {
          best_score = score;
          best_d2 = d2;
          best_j = j;
          best_k = k;
          best_proposal = proposal_j;
          best_c_inv = c_inv;
          best_log_det = log_det;
        }
      }
    }
    double log_f;
    if (best_j < map.size()) {
      SlamSign& sign = map[best_j];
      Eigen::Vector3d nu = m[best_k] - sign.mean;
      nu(2) = det::angleDiff(m[best_k](2), sign.mean(2));
      log_f = -0.5 * (best_d2 + best_log_det - log_det_q);
      Eigen::Matrix3d S = sign.covariance;
      S.diagonal() += q;
      const Eigen::Matrix3d s_inv = best_proposal ? Eigen::Matrix3d(S.inverse()) : best_c_inv;
      if (best_proposal) {
        const Eigen::Matrix3d H = poseJacobian(m[best_k], x_[i], y_[i]);
        const Eigen::Matrix3d Ht_s_inv = H.transpose() * s_inv;
        const Eigen::Matrix3d post_cov = (Ht_s_inv * H + motion_info).inverse();
        const Eigen::Vector3d mu =
            Eigen::Vector3d(x_[i], y_[i], yaw_[i]) - post_cov * (Ht_s_inv * nu);
        const Eigen::LLT<Eigen::Matrix3d> llt(0.5 * (post_cov + post_cov.transpose()));
        if (llt.info() == Eigen::Success) {
          const Eigen::Vector3d e(rng_.normal(), rng_.normal(), rng_.normal());
          // A dense copy of L: Eigen's triangular product keeps a heap fallback for large sizes.
          const Eigen::Matrix3d lower = llt.matrixL();
          const Eigen::Vector3d pose = mu + lower * e;
          x_[i] = pose(0);
          y_[i] = pose(1);
          yaw_[i] = det::wrapAngle(pose(2));
          // The solution in {M} through the drawn pose.
          det::detSinCos(yaw_[i], &s, &c);
          const Eigen::Vector3d mk =
              solutionInMap(ob.solutions[best_k], x_[i], y_[i], yaw_[i], s, c);
          nu = mk - sign.mean;
          nu(2) = det::angleDiff(mk(2), sign.mean(2));
          posterior_cov_sum += post_cov;
          ++proposals;
        }
      }
      const Eigen::Matrix3d K = sign.covariance * s_inv;
      sign.mean += K * nu;
      sign.mean(2) = det::wrapAngle(sign.mean(2));
      Eigen::Matrix3d P = (Eigen::Matrix3d::Identity() - K) * sign.covariance;
      sign.covariance = 0.5 * (P + P.transpose());
      const double n_obs = static_cast<double>(sign.observations);
      sign.z_m = (sign.z_m * n_obs + ob.solutions[best_k].z_m) / (n_obs + 1.0);
      ++sign.observations;
      sign.last_seen_ns = stamp_ns;
      ++result.associated;
      ++counters_.associations;
    } else {
      const std::size_t k = ob.count == 1 ? 0 : rng_.below(static_cast<std::uint32_t>(ob.count));
      SlamSign* sign = map.emplace_back();
      if (sign == nullptr) {
        ++counters_.sign_overflow;
      } else {
        sign->mean = m[k];
        sign->covariance = q.asDiagonal();
        sign->z_m = ob.solutions[k].z_m;
        sign->observations = 1;
        sign->first_seen_ns = stamp_ns;
        sign->last_seen_ns = stamp_ns;
        ++counters_.new_signs;
      }
      log_f = config_.new_sign_log_likelihood;
      ++result.started;
    }
    log_w_[i] += log_f;
  }
  if (proposals > 0) {
    // The particles' poses now carry the detection: the next proposal starts from their
    // posterior spread (the mean of the proposals' covariances), not from the motion since the
    // last prediction.
    motion_cov_ = posterior_cov_sum / static_cast<double>(proposals);
    counters_.proposals += proposals;
  }
  normalise(log_w_.data());
  ++counters_.observations;
  result.ess = ess_;
  if (ess_ < config_.resample_ess_fraction * static_cast<double>(n_)) {
    resample();
    result.resampled = true;
  }
  (void)dropTentative(stamp_ns);
  return result;
}

void FastSlam::normalise(const double* log_w) noexcept {
  double mx = -1e308;
  for (std::size_t i = 0; i < n_; ++i) mx = log_w[i] > mx ? log_w[i] : mx;
  ess_ = normaliseLogWeights(log_w, n_, mx, w_.data(), log_w_.data(), -1e300);
}

void FastSlam::resample() noexcept {
  // Systematic (low variance): one uniform, N evenly spaced pointers over the cumulative weights.
  const double step = 1.0 / static_cast<double>(n_);
  const double u0 = rng_.uniform01() * step;
  std::size_t j = 0;
  double cum = w_[0];
  for (std::size_t i = 0; i < n_; ++i) {
    const double target = u0 + static_cast<double>(i) * step;
    while (target > cum && j + 1 < n_) cum += w_[++j];
    x_alt_[i] = x_[j];
    y_alt_[i] = y_[j];
    yaw_alt_[i] = yaw_[j];
    bias_alt_[i] = bias_[j];
    turn_alt_[i] = turn_[j];
    maps_alt_[i] = maps_[j];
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
  t = bias_;
  bias_ = bias_alt_;
  bias_alt_ = t;
  t = turn_;
  turn_ = turn_alt_;
  turn_alt_ = t;
  SignMap* mt = maps_;
  maps_ = maps_alt_;
  maps_alt_ = mt;
  const double w = 1.0 / static_cast<double>(n_);
  const double lw = -det::detLog(static_cast<double>(n_));
  for (std::size_t i = 0; i < n_; ++i) {
    w_[i] = w;
    log_w_[i] = lw;
  }
  ess_ = static_cast<double>(n_);
  ++counters_.resamples;
}

std::size_t FastSlam::dropTentative(std::int64_t stamp_ns) noexcept {
  const double window_ns = config_.tentative_window_s * 1e9;
  std::size_t dropped = 0;
  for (std::size_t i = 0; i < n_; ++i) {
    SignMap& map = maps_[i];
    // Compacting in place keeps the map's order (the export's sign numbering).
    std::size_t kept = 0;
    for (std::size_t j = 0; j < map.size(); ++j) {
      const SlamSign& sign = map[j];
      const bool expired =
          sign.observations <= 1 && static_cast<double>(stamp_ns - sign.first_seen_ns) > window_ns;
      if (expired) {
        ++dropped;
        continue;
      }
      if (kept != j) map[kept] = sign;
      ++kept;
    }
    while (map.size() > kept) map.pop_back();
  }
  counters_.dropped_tentative += dropped;
  return dropped;
}

std::size_t FastSlam::bestParticle() const noexcept {
  std::size_t best = 0;
  for (std::size_t i = 1; i < n_; ++i)
    if (w_[i] > w_[best]) best = i;
  return best;
}

void FastSlam::exportMap(IVector<SlamSign>* out) const noexcept {
  out->clear();
  if (n_ == 0) return;
  for (const SlamSign& sign : maps_[bestParticle()])
    if (sign.observations >= config_.min_export_observations) (void)out->push_back(sign);
}

Pose2 FastSlam::meanPose() const noexcept {
  double sx = 0.0, sy = 0.0, ss = 0.0, sc = 0.0;
  for (std::size_t i = 0; i < n_; ++i) {
    double s;
    double c;
    det::detSinCos(yaw_[i], &s, &c);
    sx += w_[i] * x_[i];
    sy += w_[i] * y_[i];
    ss += w_[i] * s;
    sc += w_[i] * c;
  }
  return {sx, sy, det::detAtan2(ss, sc)};
}

}  // namespace signloc
