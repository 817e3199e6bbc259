// Fixed-memory smoothing of the online sign map: the pose graph of `signloc slam` (docs/slam.md)
// over the keyframes and signs an online run has seen, solved exactly by Gauss-Newton at export.
//
// Why: FastSLAM (fastslam.hpp) decides which identical sign a detection shows, per particle,
// but each particle's map follows its own sampled path: the wheel-to-visual calibration's
// heading error (its a0, ~0.001-0.002 rad/m from the visual odometry's noise) turns the path
// before the first loop closure, and a filter of a few hundred particles keeps that turn
// (paper-5 and campus-12: -2.7 ... +1.2 deg, 0.2-1.0 m at the far signs). The smoother keeps
// what a filter forgets: every keyframe's raw odometry and every detection, so the whole
// drive's evidence (loop closures, the calibration fitted up to now) fixes the path and the
// map together, as the offline graph does.
//
// State: keyframes X_1..X_{n-1} (x_m, y_m, yaw_rad of {R} in {M}; X_0 = the start pose, the
// gauge) and the signs S_j (x_m, y_m, yaw_rad of {B} in {M}) of the map handed to smooth().
// Factors:
//   - odometry between consecutive keyframes: r = (X_i (-) X_{i+1}) - arc(d, dtheta), the
//     keyframe step's raw wheel distance and turn through the calibration given to smooth()
//     (v = b0 v_w + b1 w_w, w = a0 v_w + a1 w_w, filter/odometry_calibration.hpp) plus the
//     visual odometry's part (while slipping); sigma_xy^2 = a^2 d + c_v^2 t_v + floor^2,
//     sigma_yaw^2 = b^2 d + c^2 |dtheta| + e_v^2 t_v + floor^2 (t_v: seconds on the visual
//     odometry);
//   - observation X_i -> S_j, in {R}: r = (R_i' (s_j - p_i) - z_k, yaw_j - yaw_i - yaw_k), z_k
//     the P3P solution (the sign in {R}) whose whitened residual is smallest at the current
//     estimate (max-mixture, Olson & Agarwal, IJRR 2013), its line of sight from the camera
//     divided by (1 + q r) (the range bias of the apparent size); Sigma = R(beta) diag(sigma_r^2,
//     sigma_b^2) R(beta)' (+) sigma_yaw^2 with beta the measured line of sight in {R} (a constant
//     of the measurement, so Gauss-Newton's fixed point is the cost's minimum), sigma_r = a +
//     b r^2, sigma_b = c + d r, sigma_yaw = e + f r^2; Huber kernel on the whitened norm.
// Association: each detection to the sign of the handed map that its keyframe's guess (the
// filter's mean pose when it was taken) explains best within a gate; the rest stay out.
// Solve: the normal equations [A B; B' C] with A block-tridiagonal (the keyframe chain) are
// reduced onto the signs (Schur complement C - B' A^-1 B, 3m x 3m, dense), A^-1 applied by a
// block-Thomas factorisation: O(n m) per iteration, exact, no fill stored.
//
// Memory: fixed arrays (limits::kMaxSlamKeyframes, kMaxSlamGraphObservations, kMaxSlamSigns);
// a keyframe or observation that does not fit is counted and left out (then smooth() reports
// it and the caller keeps the filter's map). No call allocates.
// Units: metres, radians, seconds; stamps in ns.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>

#include "signloc/filter/odometry_calibration.hpp"
#include "signloc/fixed_vector.hpp"
#include "signloc/geometry/pose.hpp"
#include "signloc/limits.hpp"
#include "signloc/slam/fastslam.hpp"
#include "signloc/status.hpp"

namespace signloc {

struct SlamSmootherConfig {
  /// Odometry factor noise (the offline graph's, sim/sign_slam.hpp): position per sqrt(m)
  /// driven, heading per sqrt(m) driven and per sqrt(rad) turned; the visual odometry's part per
  /// sqrt(s); floors keep a standstill step invertible.
  double odom_sigma_xy_per_sqrt_m = 0.015;
  double odom_sigma_yaw_per_sqrt_m = 0.005;
  double odom_sigma_yaw_per_sqrt_rad = 0.025;
  double odom_visual_sigma_xy_per_sqrt_s = 0.014;
  double odom_visual_sigma_yaw_per_sqrt_s = 0.014;
  double odom_floor_sigma_xy_m = 0.001;
  double odom_floor_sigma_yaw_rad = 0.0005;
  /// > 0: a heading error per metre driven k (rad/m) is estimated with the map, prior N(0, this^2):
  /// each step turns by t + k d (the calibration's a0 error, white to the odometry noise model).
  /// 0: held at zero.
  double odom_heading_per_m_prior_sigma = 0.0;
  /// Observation noise of one P3P solution, r the range (the offline graph's): along the line of
  /// sight a + b r^2, across it c + d r, the facing e + f r^2.
  double obs_sigma_range_m = 0.01;
  double obs_sigma_range_per_m2 = 0.004;
  double obs_sigma_bearing_m = 0.002;
  double obs_sigma_bearing_per_m = 0.001;
  double obs_sigma_yaw_rad = 0.01;
  double obs_sigma_yaw_rad_per_m2 = 0.0006;
  /// The apparent-size range reads (1 + q r) too far (docs/slam.md): q in 1/m.
  double obs_range_bias_per_m = 0.00025;
  /// Huber threshold on an observation's whitened residual norm.
  double huber_k = 1.5;
  /// Association of a detection to a sign of the handed map through its keyframe's guess:
  /// position sigma a + b r, facing sigma c (+ the sign's covariance), gate on the squared
  /// Mahalanobis distance. Wide: the guess is the filter's mean pose, not its best particle's.
  double assoc_sigma_xy_m = 0.10;
  double assoc_sigma_xy_per_m = 0.05;
  double assoc_sigma_yaw_rad = 0.15;
  double assoc_gate_sq = 25.0;
  /// A keyframe is due (wantsKeyframe()) once the motion since the last one exceeds either:
  /// the odometry factor models a step as one arc, which a longer path with turns is not.
  double keyframe_distance_m = 0.3;
  double keyframe_turn_rad = 0.15;
  /// Two smoothed signs closer than this are one sign the filter mapped twice (a mirror P3P
  /// solution kept as a second sign: paper-5 s7): the one whose detections fit worse (mean
  /// robust cost) is removed, its detections re-associated and the graph solved again (at most
  /// max_merges times). The offline graph's merge radius; 0 = never merge.
  double merge_radius_m = 0.75;
  int max_merges = 4;
  /// Gauss-Newton iterations (at most; stops when no step exceeds 0.1 mm / 0.01 mrad).
  int iterations = 10;
  /// The camera's position in {R} (the lines of sight start there), m.
  double camera_x_m = 0.0;
  double camera_y_m = 0.0;
};

struct SlamSmootherCounters {
  std::uint64_t keyframes = 0;
  std::uint64_t observations = 0;
  std::uint64_t keyframe_overflow = 0;     ///< keyframes that did not fit (not smoothed)
  std::uint64_t observation_overflow = 0;  ///< observations that did not fit
  std::uint64_t rejected_nonfinite = 0;
  std::uint64_t smooths = 0;
  std::uint64_t associated = 0;    ///< in the last smooth()
  std::uint64_t unassociated = 0;  ///< in the last smooth(): outside every sign's gate
  std::uint64_t merged = 0;        ///< in the last smooth(): signs merged into another
  int last_iterations = 0;
  double last_cost = 0.0;  ///< sum of the whitened squared residuals after the last smooth()
};

class SlamSmoother {
 public:
  static constexpr std::size_t kMaxKeyframes = limits::kMaxSlamKeyframes;
  static constexpr std::size_t kMaxObservations = limits::kMaxSlamGraphObservations;
  static constexpr std::size_t kMaxSigns = limits::kMaxSlamSigns;

  SlamSmoother() noexcept;
  SlamSmoother(const SlamSmoother&) = delete;
  SlamSmoother& operator=(const SlamSmoother&) = delete;

  /// Validates (each bad field named) and clears the graph.
  [[nodiscard]] Status configure(const SlamSmootherConfig& config) noexcept;
  /// Clears the graph; keyframe 0 = `start` (the map frame's gauge).
  [[nodiscard]] Status reset(const Pose2& start) noexcept;
  /// Raw wheel motion (uncalibrated distance, turn) since the last call, to the next keyframe.
  void addWheelMotion(double distance_m, double turn_rad) noexcept;
  /// Motion dead-reckoned on the visual odometry (while slipping) over dt_s.
  void addVisualMotion(double distance_m, double turn_rad, double dt_s) noexcept;
  /// Closes the motion since the last keyframe into a new keyframe whose initial guess is
  /// `guess` (the filter's pose now). Overflow: counted, kOutOfRange (the motion keeps
  /// accumulating, so the graph stays a chain up to its last keyframe).
  [[nodiscard]] Status addKeyframe(std::int64_t stamp_ns, const Pose2& guess) noexcept;
  /// True when the motion since the last keyframe exceeds keyframe_distance_m or
  /// keyframe_turn_rad (the caller then adds one with its current pose as the guess).
  bool wantsKeyframe() const noexcept;
  /// A detection at the last keyframe (its upright P3P solutions).
  [[nodiscard]] Status addObservation(const SlamObservation& observation) noexcept;

  /// Associates the observations with `signs` (the filter's map, order kept), optimises the
  /// keyframes (from their guesses, on every call) and those signs with the odometry through
  /// `calibration`, and writes the
  /// smoothed means and marginal covariances back into `signs` (observation counts unchanged).
  /// Signs no observation was associated with are left as they were; a merged sign is removed
  /// (the others keep their order) and its observation count added to the kept one. Errors
  /// (signs untouched):
  /// no keyframe after the start, an overflowed graph, a non-finite or singular solve.
  [[nodiscard]] Status smooth(const OdometryCalibration& calibration,
                              IVector<SlamSign>* signs) noexcept;

  std::size_t keyframes() const noexcept { return n_; }
  std::size_t observations() const noexcept { return n_obs_; }
  /// Keyframe i's pose after the last smooth() (its guess before one).
  Pose2 keyframe(std::size_t i) const noexcept { return {kx_[i], ky_[i], kyaw_[i]}; }
  /// The heading error per metre estimated by the last smooth() (odom_heading_per_m_prior_sigma
  /// > 0; else 0), rad/m: each step was taken to turn by t + k d.
  double headingBiasPerM() const noexcept { return heading_bias_; }
  const SlamSmootherCounters& counters() const noexcept { return counters_; }
  const SlamSmootherConfig& config() const noexcept { return config_; }
  /// Bytes of this object (fixed; what the graph can hold).
  static constexpr std::size_t bytes() noexcept { return sizeof(SlamSmoother); }

 private:
  struct Observation {
    std::uint32_t keyframe = 0;
    std::uint32_t count = 0;
    std::array<SignInRobotPose, limits::kMaxP3PSolutions> solutions{};
    double range_m = 0.0;
    std::int32_t sign = -1;     ///< associated sign (index into the handed map), -1: none
    std::uint32_t chosen = 0;   ///< max-mixture's solution at the current estimate
    Eigen::Matrix3d b_block = Eigen::Matrix3d::Zero();  ///< J_X' W J_S (normal equations' B)
  };
  using Matrix3 = Eigen::Matrix3d;
  using Vector3 = Eigen::Vector3d;
  static constexpr int kMaxDim = 3 * static_cast<int>(kMaxSigns) + 1;  ///< + the heading bias
  using SchurMatrix = Eigen::Matrix<double, kMaxDim, kMaxDim>;
  using SchurVector = Eigen::Matrix<double, kMaxDim, 1>;

  /// One Gauss-Newton step; false when the solve failed. *cost: the robust cost before it.
  bool step(const OdometryCalibration& calibration, std::size_t m, double* cost,
            double* max_step) noexcept;
  void associate(const IVector<SlamSign>& signs) noexcept;
  /// Associates with `signs` and runs Gauss-Newton from the guesses; false: the solve failed.
  bool solveOnce(const OdometryCalibration& calibration, const IVector<SlamSign>& signs) noexcept;
  /// A y = v with the block-Thomas factors (keyframes 1..n-1; index 0 of v is keyframe 1).
  void solveChain(const Vector3* v, Vector3* y) noexcept;
  /// chol_ = L with L L' = schur_'s leading dim x dim block; false when not positive definite.
  bool factorSchur(std::size_t dim) noexcept;
  /// schur_step_ = (L L')^-1 schur_rhs_ over the leading chol_dim_ entries.
  void solveSchur() noexcept;

  SlamSmootherConfig config_{};
  bool configured_ = false;
  bool overflowed_ = false;
  std::size_t n_ = 0;  ///< keyframes, the start included
  std::size_t n_obs_ = 0;
  // Keyframes: estimate, the step from the previous keyframe (raw wheel d, turn; visual d, turn,
  // seconds), stamp.
  std::array<double, kMaxKeyframes> kx_{}, ky_{}, kyaw_{};
  std::array<double, kMaxKeyframes> gx_{}, gy_{}, gyaw_{};  ///< the guesses (filter's mean pose)
  std::array<double, kMaxKeyframes> wheel_d_{}, wheel_turn_{}, visual_d_{}, visual_turn_{},
      visual_s_{};
  std::array<std::int64_t, kMaxKeyframes> stamp_ns_{};
  double acc_wheel_d_ = 0.0, acc_wheel_turn_ = 0.0;
  double acc_visual_d_ = 0.0, acc_visual_turn_ = 0.0, acc_visual_s_ = 0.0;
  std::array<Observation, kMaxObservations> obs_{};
  // Normal equations (keyframe blocks for keyframes 1..n-1 at index i-1) and their factors.
  std::array<Matrix3, kMaxKeyframes> diag_{};   ///< A_ii
  std::array<Matrix3, kMaxKeyframes> upper_{};  ///< A_{i,i+1}
  std::array<Matrix3, kMaxKeyframes> uinv_{};   ///< block-Thomas pivots' inverses
  std::array<Vector3, kMaxKeyframes> rhs_x_{};  ///< -J' W r, keyframes
  std::array<Vector3, kMaxKeyframes> col_{};    ///< scratch: a column of B / its solve
  std::array<Vector3, kMaxKeyframes> sol_{};    ///< scratch: A^-1 (...)
  std::array<Vector3, kMaxKeyframes> fwd_{};    ///< scratch: forward substitution
  std::array<Vector3, kMaxKeyframes> bk_{};     ///< the heading bias's column of B
  double heading_bias_ = 0.0;                   ///< k, rad per metre (estimated when enabled)
  double ck_ = 0.0, rhs_k_ = 0.0;               ///< its diagonal and right-hand side
  std::array<Matrix3, kMaxSigns> sign_diag_{};  ///< C_jj
  std::array<Vector3, kMaxSigns> rhs_s_{};
  std::array<Vector3, kMaxSigns> sign_est_{};   ///< the signs' current estimate
  FixedVector<SlamSign, kMaxSigns> work_;       ///< smooth()'s copy of the handed map
  std::array<double, kMaxSigns> sign_cost_{};   ///< robust cost of each sign's detections
  std::array<std::size_t, kMaxSigns> sign_count_{};  ///< and their number (last step)
  SchurMatrix schur_ = SchurMatrix::Zero();
  SchurVector schur_rhs_ = SchurVector::Zero();
  SchurVector schur_step_ = SchurVector::Zero();
  /// Cholesky factor of the Schur complement (lower, row-major over its 3m x 3m corner):
  /// written out because Eigen's LLT at this size keeps a heap fallback.
  std::array<double, static_cast<std::size_t>(kMaxDim) * kMaxDim> chol_{};
  std::size_t chol_dim_ = 0;
  SlamSmootherCounters counters_{};
};

}  // namespace signloc
