// Online mapping of identical, unlabelled signs with fixed memory: FastSLAM 1.0 (Montemerlo et
// al., "FastSLAM: A factored solution to the simultaneous localization and mapping problem",
// AAAI 2002) over planar sign poses.
//
// Each particle is a robot pose (x_m, y_m, yaw_rad) of {R} in the map {M} plus its own small map:
// up to limits::kMaxSlamSigns signs, each a Gaussian over the sign's planar pose
// s = (x_m, y_m, yaw_rad) ({B} in {M}: position and the direction the sign faces) with a 3x3
// covariance, its height and its number of observations.
//   - prediction: the paper's unicycle model with input noise (filter/motion_model.hpp, the
//     ParticleFilter's eq. 1);
//   - observation: one detection = up to four P3P solutions z_k (the sign's pose in {R}). Per
//     particle each is put in {M} through the particle's pose, m_k = pose (+) z_k, and compared
//     with every sign j of its map: innovation nu = m_k - s_j (yaw wrapped), S = P_j + Q, with
//     Q = diag(sp^2, sp^2, sy^2), sp = a + b range, sy = max(c, d range). Q is isotropic in
//     position, so it is the same in {R} and {M} and the measurement Jacobian (a rotation)
//     drops out. The pair (j, k) with the smallest nu' S^-1 nu + log det S (maximum likelihood)
//     is associated when nu' S^-1 nu <= gate (Mahalanobis). With `proposal` on (FastSLAM 2.0,
//     Montemerlo et al., IJCAI 2003), for signs seen >= proposal_min_observations times, S is
//     replaced by C = S + H Sigma_x H' in the gate, the score and the weight (Sigma_x the motion
//     noise accumulated since the last detection, shared by all particles; H = d m_k / d pose),
//     and the particle's pose is drawn from the proposal that conditions it on the matched sign:
//     Sigma = (H' S^-1 H + Sigma_x^-1)^-1, mu = pose - Sigma H' S^-1 nu, pose ~ N(mu, Sigma).
//     The weight is N(nu; 0, C) relative to N(0; 0, Q). The sign then gets the EKF update with
//     nu at the particle's (drawn) pose: K = P S^-1, s += K nu, P = (I - K) P. When nothing is
//     within the gate the detection starts a new sign at m_k, k drawn uniformly among the
//     solutions (the particles sample the P3P ambiguity; the wrong ones stop explaining later
//     detections and are resampled away), P = Q, with the weight exp(new_sign_log_likelihood);
//   - resampling: systematic, when the ESS falls below resample_ess_fraction x N; each new
//     particle copies its ancestor's map (only its signs, not the capacity);
//   - tentative signs: a sign still seen only once tentative_window_s after it was started is
//     dropped (a false detection or a wrong P3P solution), so its slot is reused;
//   - the map: the heaviest particle's signs with at least min_export_observations.
//
// Memory: every buffer is a fixed array sized by limits::kMaxSlamParticles and kMaxSlamSigns
// (the object is a few MB: create it once at initialisation, never on the stack); no step
// allocates. Determinism: the filter draws from its own seeded Rng and uses
// deterministic_math.hpp, so a seed gives the same map on every target.
// Units: metres, radians, nanoseconds for stamps.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>

#include "signloc/detector/sign_pose.hpp"
#include "signloc/filter/motion_model.hpp"
#include "signloc/filter/odometry.hpp"
#include "signloc/fixed_vector.hpp"
#include "signloc/geometry/pose.hpp"
#include "signloc/limits.hpp"
#include "signloc/math/rng.hpp"
#include "signloc/status.hpp"
#include "signloc/types.hpp"

namespace signloc {

/// One P3P solution of a detection as the sign's pose in the robot frame {R}.
struct SignInRobotPose {
  double x_m = 0.0, y_m = 0.0, z_m = 0.0;  ///< position of the sign's {E} origin in {R}
  double yaw_rad = 0.0;                    ///< the direction the sign faces (z_E), in {R}
};

/// One sign detection for the SLAM: its upright P3P solutions.
struct SlamObservation {
  std::array<SignInRobotPose, limits::kMaxP3PSolutions> solutions{};
  std::size_t count = 0;
  double range_m = 0.0;  ///< camera to sign (the observation noise grows with it)
};

/// The detection's P3P solutions (T_CE) through the camera's mounting (T_RE = T_RC T_CE) whose
/// sign stands upright (y_E within max_tilt_rad of z_R), into `out`; returns how many were not
/// upright. 0.25 rad is localize's off-ground gate.
std::size_t slamObservationOf(const PoseSolutions& p3p, const CameraExtrinsics& extrinsics,
                              double max_tilt_rad, SlamObservation* out) noexcept;

/// A mapped sign: a Gaussian over its planar pose in {M}.
struct SlamSign {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();  ///< x_m, y_m, yaw_rad (facing, wrapped)
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  ///< m^2, m rad, rad^2
  double z_m = 0.0;                ///< height of the sign's centre: mean of its observations
  std::uint32_t observations = 0;  ///< detections associated with it (1 = tentative)
  std::int64_t first_seen_ns = 0;
  std::int64_t last_seen_ns = 0;
};

struct FastSlamConfig {
  std::size_t num_particles = 200;  ///< runtime N, 1..limits::kMaxSlamParticles
  std::uint64_t seed = 1;
  // Prediction (the ParticleFilter's eq. 1 with these input sigmas).
  MotionNoise wheel_noise{0.05, 0.05};
  MotionNoise visual_noise{0.08, 0.10};
  double max_dt_s = 1.0;  ///< a longer step is rejected (counted), never integrated
  /// Odometry error that grows with the motion, added to the input sigmas of each step as
  /// sigma_v^2 += a^2 |v| / dt, sigma_omega^2 += b^2 |omega| / dt (a step's variance a^2 d over
  /// a distance d driven, b^2 |dtheta| over a turn): white input noise alone spreads a 90 deg
  /// turn by ~0.4 deg while wheel odometry errs by ~3 deg there (docs/slam.md's noise model);
  /// a cloud narrower than the drift cannot hold the true path. 0 = input noise only.
  double sigma_xy_per_sqrt_m = 0.0;
  double sigma_yaw_per_sqrt_rad = 0.0;
  /// Each particle drives with its own constant heading bias b_i ~ N(0, sigma^2), rad per metre
  /// (yaw += b_i v dt each step), drawn at initAtPose and kept through resampling: the wheel
  /// odometry's calibration against the visual odometry is fitted to ~0.002 rad/m (its a0,
  /// filter/odometry_calibration.hpp), a drift the same for every particle that white noise
  /// does not undo; the signs re-observed select the particles whose bias cancels it. 0 = off:
  /// with 0.002 rad/m (and sigma_turn_scale 0.01) the maps of paper-5 and campus-12 stayed within
  /// the spread that the filter's seed alone gives (docs/slam.md).
  double sigma_heading_bias_rad_per_m = 0.0;
  /// Likewise a constant turn-scale error k_i ~ N(0, sigma^2) per particle (yaw += k_i omega
  /// dt): the calibration's turn factor (a1) is fitted only after the first turns. 0 = off.
  double sigma_turn_scale = 0.0;
  // Observation noise of one P3P solution in {R}: position sigma = a + b * range, yaw sigma =
  // max(c, d * range). Twice the offline `signloc slam`'s model (docs/slam.md): each particle's
  // pose error since its last re-observation adds to it (paper-5 seeds 1-3: every sign once with
  // x2, duplicates and phantoms with x1).
  double sigma_xy_m = 0.04;
  double sigma_xy_per_m = 0.024;
  double sigma_yaw_min_rad = 0.04;
  double sigma_yaw_per_m = 0.020;
  /// Detections farther than this (camera to sign) are not used (counted in far_detections):
  /// P3P's yaw at long range swings by tenths of a radian between frames, and a new sign started
  /// from one collapses the particle weights on the next.
  double max_range_m = 8.0;
  /// Association gate on nu' S^-1 nu (3 dof chi-square: 16.3 = 99.9 %; 36 leaves room for
  /// the drift of a revisit, paper-5 seed 2 duplicated a sign with 16.3).
  double gate_mahalanobis_sq = 36.0;
  /// Log-weight of a particle that starts a new sign for the detection (relative to a perfect
  /// match with a certain sign, 0): -gate / 2, a match at the gate.
  double new_sign_log_likelihood = -18.0;
  /// Signs farther than this from a particle are not compared (no sign is detected beyond the
  /// detector's range, ~8 m; a cheap test before the Mahalanobis distance).
  double candidate_radius_m = 15.0;
  /// A sign still observed once this long after it was started is dropped.
  double tentative_window_s = 3.0;
  /// Resample when ESS < fraction * N, in [0, 1].
  double resample_ess_fraction = 0.5;
  /// exportMap() keeps the signs observed at least this often (>= 1).
  std::uint32_t min_export_observations = 3;
  /// FastSLAM 2.0 proposal (see above): a detection of a mapped sign corrects each particle's
  /// pose before the sign's update. Off: on paper-5 it made the maps worse with this motion
  /// model (docs/slam.md, "tried").
  bool proposal = false;
  /// The proposal only for signs observed at least this often: a sign started from a wrong P3P
  /// solution would otherwise pull the particle's path along with it.
  std::uint32_t proposal_min_observations = 10;
};

/// Event counters (monotonic since configure()).
struct FastSlamCounters {
  std::uint64_t predictions = 0;
  std::uint64_t rejected_dt = 0;         ///< negative or too large dt (not integrated)
  std::uint64_t rejected_nonfinite = 0;  ///< NaN/inf velocities or observations
  std::uint64_t observations = 0;        ///< detections applied
  std::uint64_t associations = 0;        ///< particle x detection pairs that updated a sign
  std::uint64_t new_signs = 0;           ///< particle x detection pairs that started a sign
  std::uint64_t dropped_tentative = 0;   ///< signs removed for one observation in the window
  std::uint64_t sign_overflow = 0;       ///< new signs that did not fit (kMaxSlamSigns)
  std::uint64_t resamples = 0;
  std::uint64_t far_detections = 0;  ///< farther than max_range_m (not used)
  std::uint64_t proposals = 0;       ///< particle x detection pairs whose pose the proposal drew
};

struct SlamObservationResult {
  std::size_t associated = 0;  ///< particles that explained it with a mapped sign
  std::size_t started = 0;     ///< particles that started a new sign
  double ess = 0.0;            ///< after the update, before resampling
  bool resampled = false;
};

class FastSlam {
 public:
  static constexpr std::size_t kCapacity = limits::kMaxSlamParticles;
  static constexpr std::size_t kMaxSigns = limits::kMaxSlamSigns;
  using SignMap = FixedVector<SlamSign, kMaxSigns>;

  FastSlam() noexcept;
  FastSlam(const FastSlam&) = delete;
  FastSlam& operator=(const FastSlam&) = delete;

  /// Validates and stores the configuration (each bad field named in the message), reseeds the
  /// RNG and resets the counters. No particles until initAtPose().
  [[nodiscard]] Status configure(const FastSlamConfig& config) noexcept;
  /// N particles exactly at `start` (the start pose defines the map frame: no spread), empty
  /// maps, equal weights.
  [[nodiscard]] Status initAtPose(const Pose2& start) noexcept;
  /// Eq. 1 over dt_s in [0, max_dt_s] with the noise of `source`.
  [[nodiscard]] Status predictDt(double v_mps, double omega_radps, double dt_s,
                                 OdometrySource source) noexcept;
  /// One detection at stamp_ns (non-decreasing): association, update or new sign, weights,
  /// resampling on a low ESS, then the tentative signs older than the window are dropped.
  /// A detection beyond max_range_m is counted and ignored (ok, nothing changes). Errors: not
  /// initialised, no solution, non-finite values.
  Expected<SlamObservationResult> observe(const SlamObservation& observation,
                                          std::int64_t stamp_ns) noexcept;
  /// Drops every particle's tentative signs older than the window at stamp_ns (observe() does
  /// this too); returns how many were dropped.
  std::size_t dropTentative(std::int64_t stamp_ns) noexcept;

  /// Index of the heaviest particle (0 when there are none).
  std::size_t bestParticle() const noexcept;
  /// The heaviest particle's signs with >= min_export_observations, in its map order. The
  /// signs that do not fit `out` are counted in its overflowCount().
  void exportMap(IVector<SlamSign>* out) const noexcept;
  /// Weighted mean pose of the particles (circular mean of yaw).
  Pose2 meanPose() const noexcept;

  std::size_t size() const noexcept { return n_; }
  Pose2 particle(std::size_t i) const noexcept { return {x_[i], y_[i], yaw_[i]}; }
  /// Particle i's heading bias, rad per metre, and turn-scale error (sigma_heading_bias_rad_per_m,
  /// sigma_turn_scale).
  double headingBias(std::size_t i) const noexcept { return bias_[i]; }
  double turnScaleError(std::size_t i) const noexcept { return turn_[i]; }
  double weight(std::size_t i) const noexcept { return w_[i]; }
  const SignMap& signs(std::size_t i) const noexcept { return maps_[i]; }
  double ess() const noexcept { return ess_; }
  const FastSlamCounters& counters() const noexcept { return counters_; }
  const FastSlamConfig& config() const noexcept { return config_; }

  /// Bytes of the state for n particles of m signs each as laid out here (both resampling
  /// buffers; the object itself is sized for the capacities).
  static std::size_t stateBytes(std::size_t n, std::size_t m) noexcept;

 private:
  void normalise(const double* log_w) noexcept;
  void resample() noexcept;

  FastSlamConfig config_{};
  bool configured_ = false;
  std::size_t n_ = 0;
  Rng rng_{1};
  std::array<double, kCapacity> x_a_{}, y_a_{}, yaw_a_{};
  std::array<double, kCapacity> x_b_{}, y_b_{}, yaw_b_{};
  double* x_ = nullptr;
  double* y_ = nullptr;
  double* yaw_ = nullptr;
  double* x_alt_ = nullptr;
  double* y_alt_ = nullptr;
  double* yaw_alt_ = nullptr;
  std::array<double, kCapacity> bias_a_{}, bias_b_{};  ///< heading bias, rad per metre
  std::array<double, kCapacity> turn_a_{}, turn_b_{};  ///< turn-scale error
  double* bias_ = nullptr;
  double* bias_alt_ = nullptr;
  double* turn_ = nullptr;
  double* turn_alt_ = nullptr;
  std::array<SignMap, kCapacity> maps_a_{};
  std::array<SignMap, kCapacity> maps_b_{};
  SignMap* maps_ = nullptr;
  SignMap* maps_alt_ = nullptr;
  std::array<double, kCapacity> w_{};
  std::array<double, kCapacity> log_w_{};  ///< scratch: log w_i + log f_i
  std::array<double, kCapacity> noise_v_{};
  std::array<double, kCapacity> noise_w_{};
  /// Motion noise accumulated since the last detection, (x_m, y_m, yaw_rad) in {M} about the
  /// weighted mean pose: the proposal's Sigma_x.
  Eigen::Matrix3d motion_cov_ = Eigen::Matrix3d::Zero();
  double ess_ = 0.0;
  FastSlamCounters counters_{};
};

}  // namespace signloc
