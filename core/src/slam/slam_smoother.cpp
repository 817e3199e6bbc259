#include "signloc/slam/slam_smoother.hpp"

#include <Eigen/LU>
#include <cmath>

#include "signloc/math/deterministic_math.hpp"

namespace signloc {

namespace {

bool finite(double v) noexcept {
  return std::isfinite(v);
}

bool nonNegative(double v) noexcept {
  return std::isfinite(v) && v >= 0.0;
}

bool positive(double v) noexcept {
  return std::isfinite(v) && v > 0.0;
}

/// 3x3 inverse when the matrix is finite and well away from singular.
bool invert3(const Eigen::Matrix3d& a, Eigen::Matrix3d* out) noexcept {
  const double det = a.determinant();
  if (!std::isfinite(det) || !(std::fabs(det) > 1e-300)) return false;
  *out = a.inverse();
  return out->allFinite();
}

/// The keyframe step (d, dtheta) as the relative pose of an arc of constant curvature.
Eigen::Vector3d arcStep(double d, double t) noexcept {
  if (std::fabs(t) < 1e-9) return {d, 0.5 * d * t, t};
  double s;
  double c;
  det::detSinCos(t, &s, &c);
  return {d * s / t, d * (1.0 - c) / t, t};
}

/// Huber: the robust cost of a whitened squared residual and its IRLS weight.
void huber(double e2, double k, double* cost, double* weight) noexcept {
  const double e = std::sqrt(e2);
  if (e <= k) {
    *cost = e2;
    *weight = 1.0;
  } else {
    *cost = 2.0 * k * e - k * k;
    *weight = k / e;
  }
}

}  // namespace

SlamSmoother::SlamSmoother() noexcept = default;

Status SlamSmoother::configure(const SlamSmootherConfig& c) noexcept {
  if (!nonNegative(c.odom_sigma_xy_per_sqrt_m) || !nonNegative(c.odom_sigma_yaw_per_sqrt_m) ||
      !nonNegative(c.odom_sigma_yaw_per_sqrt_rad) ||
      !nonNegative(c.odom_visual_sigma_xy_per_sqrt_s) ||
      !nonNegative(c.odom_visual_sigma_yaw_per_sqrt_s))
    return {StatusCode::kInvalidArgument, "slam smoother: odometry sigmas must be >= 0"};
  if (!positive(c.odom_floor_sigma_xy_m) || !positive(c.odom_floor_sigma_yaw_rad))
    return {StatusCode::kInvalidArgument, "slam smoother: odometry floor sigmas must be > 0"};
  if (!positive(c.obs_sigma_range_m) || !nonNegative(c.obs_sigma_range_per_m2) ||
      !positive(c.obs_sigma_bearing_m) || !nonNegative(c.obs_sigma_bearing_per_m) ||
      !positive(c.obs_sigma_yaw_rad) || !nonNegative(c.obs_sigma_yaw_rad_per_m2))
    return {StatusCode::kInvalidArgument,
            "slam smoother: observation sigmas: the constant terms must be > 0, the range terms "
            ">= 0"};
  if (!finite(c.obs_range_bias_per_m) || std::fabs(c.obs_range_bias_per_m) > 0.01)
    return {StatusCode::kInvalidArgument,
            "slam smoother: obs_range_bias_per_m must be within +-0.01 per m"};
  if (!positive(c.huber_k)) return {StatusCode::kInvalidArgument, "slam smoother: huber_k must be > 0"};
  if (!positive(c.assoc_sigma_xy_m) || !nonNegative(c.assoc_sigma_xy_per_m) ||
      !positive(c.assoc_sigma_yaw_rad) || !positive(c.assoc_gate_sq))
    return {StatusCode::kInvalidArgument,
            "slam smoother: association sigmas and gate must be > 0 (the per-metre term >= 0)"};
  if (!nonNegative(c.odom_heading_per_m_prior_sigma))
    return {StatusCode::kInvalidArgument,
            "slam smoother: odom_heading_per_m_prior_sigma must be >= 0"};
  if (!nonNegative(c.merge_radius_m) || c.max_merges < 0 || c.max_merges > 32)
    return {StatusCode::kInvalidArgument,
            "slam smoother: merge_radius_m must be >= 0 and max_merges in 0..32"};
  if (!positive(c.keyframe_distance_m) || !positive(c.keyframe_turn_rad))
    return {StatusCode::kInvalidArgument,
            "slam smoother: keyframe_distance_m and keyframe_turn_rad must be > 0"};
  if (c.iterations < 1 || c.iterations > 100)
    return {StatusCode::kOutOfRange, "slam smoother: iterations must be in 1..100"};
  if (!finite(c.camera_x_m) || !finite(c.camera_y_m))
    return {StatusCode::kInvalidArgument, "slam smoother: camera position must be finite"};
  config_ = c;
  configured_ = true;
  n_ = 0;
  n_obs_ = 0;
  counters_ = SlamSmootherCounters{};
  return Status::ok();
}

Status SlamSmoother::reset(const Pose2& start) noexcept {
  if (!configured_) return {StatusCode::kInvalidArgument, "slam smoother: not configured"};
  if (!finite(start.x_m) || !finite(start.y_m) || !finite(start.yaw_rad)) {
    ++counters_.rejected_nonfinite;
    return {StatusCode::kInvalidArgument, "slam smoother: start pose must be finite"};
  }
  n_ = 1;
  n_obs_ = 0;
  overflowed_ = false;
  kx_[0] = gx_[0] = start.x_m;
  ky_[0] = gy_[0] = start.y_m;
  kyaw_[0] = gyaw_[0] = det::wrapAngle(start.yaw_rad);
  wheel_d_[0] = wheel_turn_[0] = visual_d_[0] = visual_turn_[0] = visual_s_[0] = 0.0;
  stamp_ns_[0] = 0;
  acc_wheel_d_ = acc_wheel_turn_ = acc_visual_d_ = acc_visual_turn_ = acc_visual_s_ = 0.0;
  return Status::ok();
}

void SlamSmoother::addWheelMotion(double distance_m, double turn_rad) noexcept {
  if (!finite(distance_m) || !finite(turn_rad)) {
    ++counters_.rejected_nonfinite;
    return;
  }
  acc_wheel_d_ += distance_m;
  acc_wheel_turn_ += turn_rad;
}

void SlamSmoother::addVisualMotion(double distance_m, double turn_rad, double dt_s) noexcept {
  if (!finite(distance_m) || !finite(turn_rad) || !nonNegative(dt_s)) {
    ++counters_.rejected_nonfinite;
    return;
  }
  acc_visual_d_ += distance_m;
  acc_visual_turn_ += turn_rad;
  acc_visual_s_ += dt_s;
}

bool SlamSmoother::wantsKeyframe() const noexcept {
  return std::fabs(acc_wheel_d_ + acc_visual_d_) > config_.keyframe_distance_m ||
         std::fabs(acc_wheel_turn_ + acc_visual_turn_) > config_.keyframe_turn_rad;
}

Status SlamSmoother::addKeyframe(std::int64_t stamp_ns, const Pose2& guess) noexcept {
  if (!configured_ || n_ == 0) return {StatusCode::kInvalidArgument, "slam smoother: not reset"};
  if (!finite(guess.x_m) || !finite(guess.y_m) || !finite(guess.yaw_rad)) {
    ++counters_.rejected_nonfinite;
    return {StatusCode::kInvalidArgument, "slam smoother: keyframe guess must be finite"};
  }
  if (n_ >= kMaxKeyframes) {
    ++counters_.keyframe_overflow;
    overflowed_ = true;
    return {StatusCode::kOutOfRange, "slam smoother: keyframe capacity (kMaxSlamKeyframes) full"};
  }
  const std::size_t i = n_++;
  kx_[i] = gx_[i] = guess.x_m;
  ky_[i] = gy_[i] = guess.y_m;
  kyaw_[i] = gyaw_[i] = det::wrapAngle(guess.yaw_rad);
  wheel_d_[i] = acc_wheel_d_;
  wheel_turn_[i] = acc_wheel_turn_;
  visual_d_[i] = acc_visual_d_;
  visual_turn_[i] = acc_visual_turn_;
  visual_s_[i] = acc_visual_s_;
  stamp_ns_[i] = stamp_ns;
  acc_wheel_d_ = acc_wheel_turn_ = acc_visual_d_ = acc_visual_turn_ = acc_visual_s_ = 0.0;
  ++counters_.keyframes;
  return Status::ok();
}

Status SlamSmoother::addObservation(const SlamObservation& ob) noexcept {
  if (!configured_ || n_ < 2)
    return {StatusCode::kInvalidArgument, "slam smoother: no keyframe for the observation"};
  if (ob.count == 0 || ob.count > limits::kMaxP3PSolutions)
    return {StatusCode::kInvalidArgument, "slam smoother: observation has no solution"};
  for (std::size_t k = 0; k < ob.count; ++k) {
    const SignInRobotPose& z = ob.solutions[k];
    if (!finite(z.x_m) || !finite(z.y_m) || !finite(z.z_m) || !finite(z.yaw_rad)) {
      ++counters_.rejected_nonfinite;
      return {StatusCode::kInvalidArgument, "slam smoother: non-finite observation"};
    }
  }
  if (!nonNegative(ob.range_m)) {
    ++counters_.rejected_nonfinite;
    return {StatusCode::kInvalidArgument, "slam smoother: observation range must be >= 0"};
  }
  if (n_obs_ >= kMaxObservations) {
    ++counters_.observation_overflow;
    overflowed_ = true;
    return {StatusCode::kOutOfRange,
            "slam smoother: observation capacity (kMaxSlamGraphObservations) full"};
  }
  Observation& o = obs_[n_obs_++];
  o.keyframe = static_cast<std::uint32_t>(n_ - 1);
  o.count = static_cast<std::uint32_t>(ob.count);
  o.solutions = ob.solutions;
  o.range_m = ob.range_m;
  o.sign = -1;
  o.chosen = 0;
  ++counters_.observations;
  return Status::ok();
}

void SlamSmoother::associate(const IVector<SlamSign>& signs) noexcept {
  counters_.associated = 0;
  counters_.unassociated = 0;
  for (std::size_t o = 0; o < n_obs_; ++o) {
    Observation& ob = obs_[o];
    const std::size_t i = ob.keyframe;
    double s;
    double c;
    det::detSinCos(gyaw_[i], &s, &c);
    const double sp = config_.assoc_sigma_xy_m + config_.assoc_sigma_xy_per_m * ob.range_m;
    const double sy = config_.assoc_sigma_yaw_rad;
    double best = config_.assoc_gate_sq;
    ob.sign = -1;
    for (std::size_t k = 0; k < ob.count; ++k) {
      const SignInRobotPose& z = ob.solutions[k];
      const Eigen::Vector3d m(gx_[i] + c * z.x_m - s * z.y_m, gy_[i] + s * z.x_m + c * z.y_m,
                              det::wrapAngle(gyaw_[i] + z.yaw_rad));
      for (std::size_t j = 0; j < signs.size(); ++j) {
        Eigen::Matrix3d S = signs[j].covariance;
        S(0, 0) += sp * sp;
        S(1, 1) += sp * sp;
        S(2, 2) += sy * sy;
        Eigen::Matrix3d S_inv;
        if (!invert3(S, &S_inv)) continue;
        Eigen::Vector3d nu = m - signs[j].mean;
        nu(2) = det::angleDiff(m(2), signs[j].mean(2));
        const double d2 = nu.dot(S_inv * nu);
        if (d2 < best) {
          best = d2;
          ob.sign = static_cast<std::int32_t>(j);
          ob.chosen = static_cast<std::uint32_t>(k);
        }
      }
    }
    if (ob.sign >= 0)
      ++counters_.associated;
    else
      ++counters_.unassociated;
  }
}

bool SlamSmoother::factorSchur(std::size_t dim) noexcept {
  chol_dim_ = 0;
  double* L = chol_.data();
  for (std::size_t r = 0; r < dim; ++r) {
    for (std::size_t c = 0; c <= r; ++c) {
      double sum = schur_(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c));
      for (std::size_t k = 0; k < c; ++k) sum -= L[r * dim + k] * L[c * dim + k];
      if (r == c) {
        if (!(sum > 0.0) || !std::isfinite(sum)) return false;
        L[r * dim + r] = std::sqrt(sum);
      } else {
        L[r * dim + c] = sum / L[c * dim + c];
      }
    }
  }
  chol_dim_ = dim;
  return true;
}

void SlamSmoother::solveSchur() noexcept {
  const std::size_t dim = chol_dim_;
  const double* L = chol_.data();
  schur_step_.setZero();
  for (std::size_t r = 0; r < dim; ++r) {  // L y = b
    double sum = schur_rhs_(static_cast<Eigen::Index>(r));
    for (std::size_t k = 0; k < r; ++k) sum -= L[r * dim + k] * schur_step_(static_cast<Eigen::Index>(k));
    schur_step_(static_cast<Eigen::Index>(r)) = sum / L[r * dim + r];
  }
  for (std::size_t r = dim; r-- > 0;) {  // L' x = y
    double sum = schur_step_(static_cast<Eigen::Index>(r));
    for (std::size_t k = r + 1; k < dim; ++k) sum -= L[k * dim + r] * schur_step_(static_cast<Eigen::Index>(k));
    schur_step_(static_cast<Eigen::Index>(r)) = sum / L[r * dim + r];
  }
}

void SlamSmoother::solveChain(const Vector3* v, Vector3* y) noexcept {
  const std::size_t K = n_ - 1;
  fwd_[0] = v[0];
  for (std::size_t a = 1; a < K; ++a)
    fwd_[a] = v[a] - upper_[a - 1].transpose() * (uinv_[a - 1] * fwd_[a - 1]);
  y[K - 1] = uinv_[K - 1] * fwd_[K - 1];
  for (std::size_t a = K - 1; a-- > 0;) y[a] = uinv_[a] * (fwd_[a] - upper_[a] * y[a + 1]);
}

bool SlamSmoother::step(const OdometryCalibration& cal, std::size_t m, double* cost_out,
                        double* max_step) noexcept {
  const std::size_t K = n_ - 1;  // unknown keyframes 1..n-1 at index 0..K-1
  const bool est_k = config_.odom_heading_per_m_prior_sigma > 0.0;
  for (std::size_t a = 0; a < K; ++a) {
    diag_[a].setZero();
    upper_[a].setZero();
    rhs_x_[a].setZero();
    bk_[a].setZero();
  }
  ck_ = 0.0;
  rhs_k_ = 0.0;
  if (est_k) {
    const double ik = 1.0 / (config_.odom_heading_per_m_prior_sigma * config_.odom_heading_per_m_prior_sigma);
    ck_ = ik;
    rhs_k_ = -ik * heading_bias_;
  }
  for (std::size_t j = 0; j < m; ++j) {
    sign_diag_[j].setZero();
    rhs_s_[j].setZero();
    sign_cost_[j] = 0.0;
    sign_count_[j] = 0;
  }
  double cost = 0.0;
  const SlamSmootherConfig& g = config_;
  // Odometry factors: keyframe i-1 -> i.
  for (std::size_t i = 1; i < n_; ++i) {
    const double d = cal.b0 * wheel_d_[i] + cal.b1 * wheel_turn_[i] + visual_d_[i];
    const double t0 = cal.a0 * wheel_d_[i] + cal.a1 * wheel_turn_[i] + visual_turn_[i];
    const double t = t0 + heading_bias_ * d;
    const Eigen::Vector3d delta = arcStep(d, t);
    const double ad = std::fabs(d);
    const double vs = visual_s_[i];
    const double var_xy = g.odom_sigma_xy_per_sqrt_m * g.odom_sigma_xy_per_sqrt_m * ad +
                          g.odom_visual_sigma_xy_per_sqrt_s * g.odom_visual_sigma_xy_per_sqrt_s * vs +
                          g.odom_floor_sigma_xy_m * g.odom_floor_sigma_xy_m;
    const double var_yaw =
        g.odom_sigma_yaw_per_sqrt_m * g.odom_sigma_yaw_per_sqrt_m * ad +
        g.odom_sigma_yaw_per_sqrt_rad * g.odom_sigma_yaw_per_sqrt_rad * std::fabs(t) +
        g.odom_visual_sigma_yaw_per_sqrt_s * g.odom_visual_sigma_yaw_per_sqrt_s * vs +
        g.odom_floor_sigma_yaw_rad * g.odom_floor_sigma_yaw_rad;
    const Eigen::Vector3d w(1.0 / var_xy, 1.0 / var_xy, 1.0 / var_yaw);
    const std::size_t p = i - 1;
    double s;
    double c;
    det::detSinCos(kyaw_[p], &s, &c);
    const double dx = kx_[i] - kx_[p];
    const double dy = ky_[i] - ky_[p];
    Eigen::Vector3d e(c * dx + s * dy - delta(0), -s * dx + c * dy - delta(1),
                      det::angleDiff(kyaw_[i], kyaw_[p]) - delta(2));
    e(2) = det::wrapAngle(e(2));
    Matrix3 Jp;
    Jp << -c, -s, -s * dx + c * dy, s, -c, -c * dx - s * dy, 0.0, 0.0, -1.0;
    Matrix3 Jn;
    Jn << c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0;
    cost += e.dot(w.asDiagonal() * e);
    const Matrix3 JpW = Jp.transpose() * w.asDiagonal();
    const Matrix3 JnW = Jn.transpose() * w.asDiagonal();
    const std::size_t b = i - 1;  // keyframe i's unknown index
    diag_[b] += JnW * Jn;
    rhs_x_[b] -= JnW * e;
    if (est_k) {  // d e / d k = (0, 0, -d)
      const Eigen::Vector3d Jk(0.0, 0.0, -d);
      ck_ += w(2) * d * d;
      rhs_k_ += w(2) * d * e(2);
      bk_[b] += JnW * Jk;
      if (p >= 1) bk_[p - 1] += JpW * Jk;
    }
    if (p >= 1) {
      const std::size_t a = p - 1;
      diag_[a] += JpW * Jp;
      upper_[a] += JpW * Jn;
      rhs_x_[a] -= JpW * e;
    }
  }
  // Observation factors.
  const double q = g.obs_range_bias_per_m;
  for (std::size_t o = 0; o < n_obs_; ++o) {
    Observation& ob = obs_[o];
    if (ob.sign < 0) continue;
    const std::size_t j = static_cast<std::size_t>(ob.sign);
    const std::size_t i = ob.keyframe;
    double s;
    double c;
    det::detSinCos(kyaw_[i], &s, &c);
    const double r = ob.range_m;
    const double sr = g.obs_sigma_range_m + g.obs_sigma_range_per_m2 * r * r;
    const double sb = g.obs_sigma_bearing_m + g.obs_sigma_bearing_per_m * r;
    const double sy = g.obs_sigma_yaw_rad + g.obs_sigma_yaw_rad_per_m2 * r * r;
    // The residual in {R}: the sign's estimate seen from the keyframe minus the solution, so
    // that its weight (the line of sight's, a property of the measurement) is constant.
    const double ex_s = sign_est_[j](0) - kx_[i];
    const double ey_s = sign_est_[j](1) - ky_[i];
    const Eigen::Vector3d predicted(c * ex_s + s * ey_s, -s * ex_s + c * ey_s,
                                    det::angleDiff(sign_est_[j](2), kyaw_[i]));
    double best_e2 = 1e300;
    Eigen::Vector3d best_e = Eigen::Vector3d::Zero();
    Matrix3 best_W = Matrix3::Zero();
    for (std::size_t k = 0; k < ob.count; ++k) {
      const SignInRobotPose& z = ob.solutions[k];
      double lx = z.x_m - g.camera_x_m;
      double ly = z.y_m - g.camera_y_m;
      const double scale = 1.0 / (1.0 + q * r);
      const double zx = g.camera_x_m + lx * scale;
      const double zy = g.camera_y_m + ly * scale;
      const double ln = std::sqrt(lx * lx + ly * ly);
      if (ln > 1e-9) {
        lx /= ln;
        ly /= ln;
      } else {
        lx = 1.0;
        ly = 0.0;
      }
      const double ir = 1.0 / (sr * sr);
      const double ib = 1.0 / (sb * sb);
      Matrix3 W = Matrix3::Zero();
      W(0, 0) = ir * lx * lx + ib * ly * ly;
      W(1, 1) = ir * ly * ly + ib * lx * lx;
      W(0, 1) = W(1, 0) = (ir - ib) * lx * ly;
      W(2, 2) = 1.0 / (sy * sy);
      const Eigen::Vector3d e(predicted(0) - zx, predicted(1) - zy,
                              det::angleDiff(predicted(2), det::wrapAngle(z.yaw_rad)));
      const double e2 = e.dot(W * e);
      if (e2 < best_e2) {
        best_e2 = e2;
        best_e = e;
        best_W = W;
        ob.chosen = static_cast<std::uint32_t>(k);
      }
    }
    double robust;
    double h;
    huber(best_e2, g.huber_k, &robust, &h);
    cost += robust;
    sign_cost_[j] += robust;
    ++sign_count_[j];
    const Matrix3 W = h * best_W;
    // r = [R' (s - p) - z; s_yaw - yaw - z_yaw]: J_X = [-R', dR'/dyaw (s - p); 0 0 -1],
    // J_S = [R' 0; 0 1].
    Matrix3 Jx;
    Jx << -c, -s, -s * ex_s + c * ey_s, s, -c, -c * ex_s - s * ey_s, 0.0, 0.0, -1.0;
    Matrix3 Js;
    Js << c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0;
    const Matrix3 JsW = Js.transpose() * W;
    sign_diag_[j] += JsW * Js;
    rhs_s_[j] -= JsW * best_e;
    if (i >= 1) {
      const std::size_t a = i - 1;
      const Matrix3 JxW = Jx.transpose() * W;
      diag_[a] += JxW * Jx;
      rhs_x_[a] -= JxW * best_e;
      ob.b_block = JxW * Js;
    } else {
      ob.b_block.setZero();
    }
  }
  *cost_out = cost;
  // Block-Thomas factorisation of A.
  for (std::size_t a = 0; a < K; ++a) {
    Matrix3 U = diag_[a];
    if (a > 0) U -= upper_[a - 1].transpose() * uinv_[a - 1] * upper_[a - 1];
    if (!invert3(U, &uinv_[a])) return false;
  }
  // Schur complement onto the signs: C - B' A^-1 B, rhs_s - B' A^-1 rhs_x.
  schur_.setIdentity();
  schur_rhs_.setZero();
  for (std::size_t j = 0; j < m; ++j) {
    if (sign_diag_[j].isZero(0.0)) continue;  // not observed: held (identity, zero step)
    schur_.block<3, 3>(static_cast<Eigen::Index>(3 * j), static_cast<Eigen::Index>(3 * j)) =
        sign_diag_[j];
    schur_rhs_.segment<3>(static_cast<Eigen::Index>(3 * j)) = rhs_s_[j];
  }
  const Eigen::Index ki = static_cast<Eigen::Index>(3 * m);  // the heading bias's index
  solveChain(rhs_x_.data(), sol_.data());  // A^-1 rhs_x, for every reduced right-hand side
  for (std::size_t o = 0; o < n_obs_; ++o) {
    const Observation& ob = obs_[o];
    if (ob.sign < 0 || ob.keyframe == 0) continue;
    schur_rhs_.segment<3>(3 * ob.sign) -= ob.b_block.transpose() * sol_[ob.keyframe - 1];
  }
  if (est_k) {
    schur_rhs_(ki) = rhs_k_;
    for (std::size_t a = 0; a < K; ++a) schur_rhs_(ki) -= bk_[a].dot(sol_[a]);
  }
  for (std::size_t j = 0; j < m; ++j) {
    if (sign_diag_[j].isZero(0.0)) continue;
    for (int col = 0; col < 3; ++col) {
      for (std::size_t a = 0; a < K; ++a) col_[a].setZero();
      bool any = false;
      for (std::size_t o = 0; o < n_obs_; ++o) {
        const Observation& ob = obs_[o];
        if (ob.sign != static_cast<std::int32_t>(j) || ob.keyframe == 0) continue;
        col_[ob.keyframe - 1] += ob.b_block.col(col);
        any = true;
      }
      if (!any) continue;
      solveChain(col_.data(), sol_.data());
      const Eigen::Index cc = static_cast<Eigen::Index>(3 * j) + col;
      for (std::size_t o = 0; o < n_obs_; ++o) {
        const Observation& ob = obs_[o];
        if (ob.sign < 0 || ob.keyframe == 0) continue;
        schur_.block<3, 1>(3 * ob.sign, cc) -= ob.b_block.transpose() * sol_[ob.keyframe - 1];
      }
    }
  }
  if (est_k) {
    schur_(ki, ki) = ck_;
    solveChain(bk_.data(), sol_.data());  // A^-1 B_k
    for (std::size_t a = 0; a < K; ++a) schur_(ki, ki) -= bk_[a].dot(sol_[a]);
    for (std::size_t o = 0; o < n_obs_; ++o) {
      const Observation& ob = obs_[o];
      if (ob.sign < 0 || ob.keyframe == 0) continue;
      const Eigen::Vector3d v = ob.b_block.transpose() * sol_[ob.keyframe - 1];
      schur_.block<3, 1>(3 * ob.sign, ki) -= v;
      schur_.block<1, 3>(ki, 3 * ob.sign) -= v.transpose();
    }
  }
  for (Eigen::Index r = 0; r < kMaxDim; ++r)
    for (Eigen::Index c = r + 1; c < kMaxDim; ++c)
      schur_(r, c) = schur_(c, r) = 0.5 * (schur_(r, c) + schur_(c, r));
  if (!factorSchur(3 * m + (est_k ? 1 : 0))) return false;
  solveSchur();
  if (!schur_step_.allFinite()) return false;
  // Keyframe step: A^-1 (rhs_x - B dS).
  for (std::size_t a = 0; a < K; ++a) col_[a] = rhs_x_[a];
  for (std::size_t o = 0; o < n_obs_; ++o) {
    const Observation& ob = obs_[o];
    if (ob.sign < 0 || ob.keyframe == 0) continue;
    col_[ob.keyframe - 1] -= ob.b_block * schur_step_.segment<3>(3 * ob.sign);
  }
  if (est_k)
    for (std::size_t a = 0; a < K; ++a) col_[a] -= bk_[a] * schur_step_(ki);
  solveChain(col_.data(), sol_.data());
  double biggest = 0.0;
  for (std::size_t a = 0; a < K; ++a) {
    if (!sol_[a].allFinite()) return false;
    const double mag = sol_[a].cwiseAbs().maxCoeff();
    biggest = mag > biggest ? mag : biggest;
  }
  for (std::size_t a = 0; a < K; ++a) {
    kx_[a + 1] += sol_[a](0);
    ky_[a + 1] += sol_[a](1);
    kyaw_[a + 1] = det::wrapAngle(kyaw_[a + 1] + sol_[a](2));
  }
  for (std::size_t j = 0; j < m; ++j) {
    const Eigen::Vector3d dj = schur_step_.segment<3>(static_cast<Eigen::Index>(3 * j));
    const double mag = dj.cwiseAbs().maxCoeff();
    biggest = mag > biggest ? mag : biggest;
    sign_est_[j] += dj;
    sign_est_[j](2) = det::wrapAngle(sign_est_[j](2));
  }
  if (est_k) heading_bias_ += schur_step_(ki);
  *max_step = biggest;
  return true;
}

bool SlamSmoother::solveOnce(const OdometryCalibration& calibration,
                             const IVector<SlamSign>& signs) noexcept {
  const std::size_t m = signs.size();
  associate(signs);
  for (std::size_t i = 0; i < n_; ++i) {
    kx_[i] = gx_[i];
    ky_[i] = gy_[i];
    kyaw_[i] = gyaw_[i];
  }
  for (std::size_t j = 0; j < m; ++j) sign_est_[j] = signs[j].mean;
  heading_bias_ = 0.0;
  int it = 0;
  double cost = 0.0;
  for (; it < config_.iterations; ++it) {
    double max_step = 0.0;
    if (!step(calibration, m, &cost, &max_step)) {
      for (std::size_t i = 0; i < n_; ++i) {
        kx_[i] = gx_[i];
        ky_[i] = gy_[i];
        kyaw_[i] = gyaw_[i];
      }
      return false;
    }
    if (max_step < 1e-4) {
      ++it;
      break;
    }
  }
  counters_.last_iterations = it;
  counters_.last_cost = cost;
  return true;
}

Status SlamSmoother::smooth(const OdometryCalibration& calibration,
                            IVector<SlamSign>* signs) noexcept {
  if (!configured_ || n_ == 0 || signs == nullptr)
    return {StatusCode::kInvalidArgument, "slam smoother: not reset"};
  if (overflowed_)
    return {StatusCode::kOutOfRange,
            "slam smoother: the graph overflowed its capacity; the filter's map stands"};
  if (n_ < 2 || n_obs_ == 0)
    return {StatusCode::kInvalidArgument, "slam smoother: no keyframe with a detection yet"};
  const std::size_t m = signs->size();
  if (m == 0 || m > kMaxSigns)
    return {StatusCode::kInvalidArgument, "slam smoother: no sign to smooth"};
  if (!finite(calibration.a0) || !finite(calibration.a1) || !finite(calibration.b0) ||
      !finite(calibration.b1))
    return {StatusCode::kInvalidArgument, "slam smoother: non-finite odometry calibration"};
  ++counters_.smooths;
  counters_.merged = 0;
  // On a copy: a failed solve after a merge leaves the caller's map as it was.
  work_.clear();
  for (std::size_t j = 0; j < m; ++j) (void)work_.push_back((*signs)[j]);
  for (int pass = 0;; ++pass) {
    if (!solveOnce(calibration, work_))
      return {StatusCode::kInvalidArgument, "slam smoother: singular or non-finite solve"};
    if (pass >= config_.max_merges || !(config_.merge_radius_m > 0.0)) break;
    // The closest pair of observed signs within the merge radius.
    const std::size_t mm = work_.size();
    double best = config_.merge_radius_m * config_.merge_radius_m;
    std::size_t pa = mm;
    std::size_t pb = mm;
    for (std::size_t a = 0; a < mm; ++a) {
      if (sign_count_[a] == 0) continue;
      for (std::size_t b = a + 1; b < mm; ++b) {
        if (sign_count_[b] == 0) continue;
        const double dx = sign_est_[a](0) - sign_est_[b](0);
        const double dy = sign_est_[a](1) - sign_est_[b](1);
        if (dx * dx + dy * dy < best) {
          best = dx * dx + dy * dy;
          pa = a;
          pb = b;
        }
      }
    }
    if (pa == mm) break;
    const double mean_a = sign_cost_[pa] / static_cast<double>(sign_count_[pa]);
    const double mean_b = sign_cost_[pb] / static_cast<double>(sign_count_[pb]);
    const std::size_t keep = mean_a <= mean_b ? pa : pb;
    const std::size_t drop = keep == pa ? pb : pa;
    work_[keep].observations += work_[drop].observations;
    for (std::size_t j = drop; j + 1 < mm; ++j) work_[j] = work_[j + 1];
    work_.pop_back();
    ++counters_.merged;
  }
  const std::size_t m_out = work_.size();
  for (std::size_t j = 0; j < m_out; ++j) {
    if (sign_diag_[j].isZero(0.0)) continue;
    SlamSign& out = work_[j];
    out.mean = sign_est_[j];
    // The sign's marginal: its block of the Schur complement's inverse.
    for (int col = 0; col < 3; ++col) {
      schur_rhs_.setZero();
      schur_rhs_(static_cast<Eigen::Index>(3 * j) + col) = 1.0;
      solveSchur();
      out.covariance.col(col) = schur_step_.segment<3>(static_cast<Eigen::Index>(3 * j));
    }
    out.covariance = 0.5 * (out.covariance + out.covariance.transpose()).eval();
  }
  signs->clear();
  for (std::size_t j = 0; j < m_out; ++j) (void)signs->push_back(work_[j]);
  return Status::ok();
}

}  // namespace signloc
