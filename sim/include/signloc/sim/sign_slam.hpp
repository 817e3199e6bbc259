// Offline mapping of identical, unlabelled signs from one drive (`signloc slam`, docs/slam.md):
// a planar pose graph of odometry factors between keyframes and sign-observation factors from
// keyframes to signs, solved by Gauss-Newton on Eigen's sparse Cholesky. The two ambiguities are
// decided with the evidence of the whole graph:
//   - the up-to-four P3P solutions of a detection: a max-mixture factor (Olson & Agarwal 2013):
//     at every iteration each observation uses the solution its current estimate explains best;
//   - which of the identical signs a run of detections ("track") shows: each track is tried
//     against every compatible sign already mapped and as a new sign; each hypothesis is
//     optimised over the graph so far and the one with the lowest total cost wins, a known sign
//     only when its cost exceeds the new-sign hypothesis by less than a chi-square gate
//     (joint compatibility over the whole trajectory: a loop closure moves the trajectory).
// Frames: map = the start pose's frame (robot.yaml's initial_pose), robot x forward, y left.
// Units: metres, radians, seconds. Host-side: allocates freely.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "signloc/types.hpp"

namespace signloc::sim {

/// One P3P solution of a detection: the sign's {E} pose in the robot frame.
struct SignInRobot {
  double x_m = 0.0, y_m = 0.0, z_m = 0.0;
  double yaw_rad = 0.0;  ///< direction the sign's face looks, in the robot frame
};

/// One sign detection at a keyframe: its upright P3P solutions.
struct SignObservation {
  std::size_t keyframe = 0;
  double range_m = 0.0;  ///< camera to sign
  double camera_x_m = 0.0, camera_y_m = 0.0;  ///< the camera in the robot frame (range_m's origin)
  std::vector<SignInRobot> solutions;
};

struct SignSlamConfig {
  /// Odometry factor noise per keyframe step: sigma^2 = a^2 * distance + b^2 * |turn| + floor.
  /// For odometry dead-reckoned with the slip switch's acceleration allowance (no visual odometry
  /// at starts, stops, turn ends): twice these sigmas, paper-5 s2 ratio 1.21 but campus-12 s1
  /// worst sign 0.110 m (docs/slam.md).
  double odom_sigma_xy_per_sqrt_m = 0.015;     ///< position, m per sqrt(m) driven
  double odom_sigma_yaw_per_sqrt_m = 0.005;    ///< heading, rad per sqrt(m) driven
  double odom_sigma_yaw_per_sqrt_rad = 0.025;  ///< heading, rad per sqrt(rad) turned (slips)
  /// The part of a step the slip switch dead-reckoned on the visual odometry (runSignSlam's
  /// visual_s) adds sigma^2 = c^2 t (position) and e^2 t (heading), t its seconds: the visual
  /// odometry's noise, correlated over its errors' time constant (robot.yaml's 0.02 m/s and
  /// 0.02 rad/s over the simulator's 0.5 s bump time constant: 0.014 m/sqrt(s), 0.014
  /// rad/sqrt(s)); the wheels' noise model above does not cover it (paper-5 s2: 3.7 cm of
  /// distance and 0.5 deg lost in 3 s of slip).
  double odom_visual_sigma_xy_per_sqrt_s = 0.014;
  double odom_visual_sigma_yaw_per_sqrt_s = 0.014;
  /// Systematic odometry error, estimated with the map as three extra graph parameters with
  /// zero-mean priors of these sigmas (0: held at zero; estimateOdometryBias() sets all three):
  /// each keyframe step's motion (dx, dy, dtheta) in the robot frame is taken as
  /// ((1 + s) dx, (1 + s) dy, (1 + w) dtheta + k dx). s: distance scale (mean wheel radius),
  /// w: turn scale (track width), k: heading per metre driven (left/right radius ratio), what
  /// the wheel-to-visual calibration leaves. Off by default: campus-12 maps worse (docs/slam.md).
  double odom_scale_prior_sigma = 0.0;          ///< s, dimensionless
  double odom_turn_scale_prior_sigma = 0.0;     ///< w, dimensionless
  double odom_heading_per_m_prior_sigma = 0.0;  ///< k, rad per m
  /// Observation noise of one P3P solution (the sign's pose in the robot frame), r the range:
  /// along the line of sight sigma = a + b r^2 (the range comes from the sign's apparent size),
  /// across it sigma = c + d r (the bearing from the E's pixel position), the sign's facing
  /// sigma = e + f r^2 (P3P's weakest output).
  double obs_sigma_range_m = 0.01;
  double obs_sigma_range_per_m2 = 0.004;
  double obs_sigma_bearing_m = 0.002;
  double obs_sigma_bearing_per_m = 0.001;
  double obs_sigma_yaw_rad = 0.01;
  double obs_sigma_yaw_rad_per_m2 = 0.0006;
  /// Range bias of the apparent-size range: a sign that looks smaller than it is by a constant
  /// fraction of a pixel reads (1 + q r) times too far, q r^2 (paper-5 s1, s2, s4 against the
  /// truth: +0.06 % at 5 m, +0.13 % at 7 m, +0.33 % at 15 m). Each solution's line of sight from
  /// the camera is divided by (1 + q r), so the odometry's distance, not the biased ranges, sets
  /// the map's scale (docs/slam.md). q in 1/m.
  double obs_range_bias_per_m = 0.00025;
  /// > 0: q is also a graph parameter, with a prior N(obs_range_bias_per_m, this sigma^2); 0:
  /// held at obs_range_bias_per_m. One drive determines it to +-0.0003 / m only (paper-5).
  double obs_range_bias_prior_sigma_per_m = 0.0;
  /// Huber threshold on an observation's whitened residual norm (robust kernel).
  double huber_k = 1.5;
  /// Track building (odometry frame, consecutive detections of one sign): a detection joins a
  /// track whose last member is within these and at most max_gap_s older.
  double track_radius_m = 0.6;
  double track_yaw_rad = 0.35;
  double track_max_gap_s = 3.0;
  /// A track's P3P solutions are chosen by the candidate sign pose (each solution of its this
  /// many closest detections) that the most members agree with (docs/slam.md).
  std::size_t track_solution_candidates = 12;
  /// Tracks with fewer detections are dropped (outliers, false detections).
  std::size_t min_track_detections = 2;
  /// A known sign is a candidate for a track when the track's sign estimate (the graph so far
  /// plus odometry) is within candidate_radius_m and candidate_yaw_rad of it; the track's new
  /// keyframes are first moved rigidly onto the sign.
  double candidate_yaw_rad = 0.6;
  double candidate_radius_m = 10.0;
  /// Two mapped signs closer than this are one sign (seen through two P3P solutions): merged.
  double merge_radius_m = 0.75;
  /// After association, an observation whose best solution's whitened squared residual
  /// exceeds this is an outlier and leaves the graph.
  double outlier_whitened_sq = 25.0;
  /// Accept the best known sign when cost(known) - cost(new) < this (3 dof chi-square with
  /// margin for the robust kernel and correlated errors along a track).
  double association_gate = 60.0;
  /// Signs with fewer observations after association are dropped (phantoms).
  std::size_t min_sign_observations = 5;
  /// Gauss-Newton iterations per hypothesis and at the end.
  int iterations = 12;
  int final_iterations = 30;

  /// Multiplies the odometry sigmas by `odometry` and the observation sigmas by `observation`.
  void scaleSigmas(double odometry, double observation);
  /// Estimates (s, w, k) with priors of `scale` x (0.02, 0.03, 0.02 rad/m): a 2 % radius, 3 %
  /// track and 1 % left/right radius error are one sigma.
  void estimateOdometryBias(double scale = 1.0);
};

struct SlamSign {
  double x_m = 0.0, y_m = 0.0, z_m = 0.0, yaw_rad = 0.0;
  double covariance[9] = {};  ///< x, y, yaw; row-major (m^2, m rad, rad^2)
  std::size_t observations = 0;
  std::size_t tracks = 0;
};

/// How one track was associated (for --verbose and the design document's figures).
struct TrackDecision {
  double t_s = 0.0;             ///< time of its last detection
  std::size_t detections = 0;
  int best_known = -1;          ///< best known sign tried (-1: none within candidate_radius_m)
  double cost_increase = 0.0;   ///< cost(best known) - cost(new sign)
  int sign = -1;                ///< sign index it joined (before dropping and renumbering)
  bool ambiguous = false;       ///< two known signs within the gate: left out
};

struct SignSlamResult {
  std::vector<TrackDecision> decisions;
  std::vector<Pose2> keyframes;  ///< optimised, map frame
  std::vector<SlamSign> signs;
  std::size_t tracks = 0;          ///< tracks kept (>= min_track_detections)
  std::size_t tracks_dropped = 0;  ///< shorter ones
  std::size_t loop_closures = 0;   ///< tracks associated to a sign mapped by an earlier track
  std::size_t tracks_ambiguous = 0;  ///< two known signs within the gate: left out
  std::size_t signs_dropped = 0;   ///< fewer than min_sign_observations
  std::size_t signs_merged = 0;    ///< closer than merge_radius_m to a larger one
  std::size_t outliers = 0;        ///< observations rejected after association
  std::size_t optimisations = 0;   ///< Gauss-Newton solves run (hypotheses + final)
  double final_cost = 0.0;
  /// The estimated systematic odometry error (SignSlamConfig::odom_*_prior_sigma) and its sigma.
  double odom_scale = 0.0, odom_turn_scale = 0.0, odom_heading_per_m = 0.0;
  double odom_scale_sigma = 0.0, odom_turn_scale_sigma = 0.0, odom_heading_per_m_sigma = 0.0;
  /// The range bias q, 1/m, held or estimated (SignSlamConfig::obs_range_bias_*), and its sigma
  /// (0 when held).
  double range_bias_per_m = 0.0, range_bias_per_m_sigma = 0.0;
};

/// Information matrix of one observation's (x, y, yaw) in the robot frame: diag(1 / sigma_range^2,
/// 1 / sigma_bearing^2) rotated onto the line of sight to its first solution, 1 / sigma_yaw^2.
Eigen::Matrix3d signObservationInformation(const SignSlamConfig& config, const SignObservation& o);

/// The P3P solution index of each detection of one track (consecutive detections of one sign;
/// `robot_poses[m]` the odometry pose of detection m). Each solution of the track's
/// `track_solution_candidates` closest detections is a candidate sign pose; every detection
/// scores it by its best-fitting solution's whitened squared residual (capped at
/// `outlier_whitened_sq`); the candidate with the lowest sum fixes each detection's solution. The
/// true solutions of one sign agree from every viewpoint while a mirror solution turns with the
/// bearing, so a track that moves decides it, whichever solution the detector lists first.
std::vector<int> chooseTrackSolutions(const SignSlamConfig& config,
                                      const std::vector<Pose2>& robot_poses,
                                      const std::vector<SignObservation>& detections);

/// Maps the signs. `odometry[i]` is keyframe i's dead-reckoned pose (any frame; only relative
/// motions are used), `keyframe_t_s[i]` its time; `start` anchors keyframe 0 in the map.
/// `visual_s[i]` (empty: none) is the seconds of step i -> i + 1 dead-reckoned on the visual
/// odometry (SignSlamConfig::odom_visual_sigma_*). Returns "" or a sentence naming the problem
/// (e.g. no keyframes, non-finite input).
std::string runSignSlam(const std::vector<Pose2>& odometry, const std::vector<double>& keyframe_t_s,
                        const Pose2& start, const std::vector<SignObservation>& observations,
                        const SignSlamConfig& config, SignSlamResult* result,
                        const std::vector<double>& visual_s = {});

}  // namespace signloc::sim
