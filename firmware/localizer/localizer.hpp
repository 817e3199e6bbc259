// The localization pipeline of the paper, wired once for both users: `signloc localize` (a
// recording, offline) and `signlocd` (live sensor threads, or a replayed recording):
//   wheel ticks -> WheelOdometry -> OdometryCalibrator (online fit against visual odometry)
//   -> OdometrySelector (slip switch, fed by visual odometry) -> ParticleFilter::predict;
//   each camera frame -> Detector (SIFT -> perceptron -> blob/corners -> NCC -> P3P) -> each P3P
//   solution -> robot pose in the sign's frame {B} (camera extrinsics from robot.yaml; solutions
//   off the ground / tilted rejected) -> PolarPose -> ParticleFilter::correct against every
//   beacon of the map -> (augmented MCL: injection poses from the detection) -> ESS resampling.
// The estimate is the mode cluster refined by mean shift (refinedMode).
// Inputs must arrive in non-decreasing sensor time (nanoseconds; the recording's stamps, or
// CLOCK_MONOTONIC live). The large objects (detector, filter) are allocated once in
// configure(); the per-sample calls do not allocate.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "belief_modes.hpp"
#include "residual_monitor.hpp"
#include "sign_offsets.hpp"
#include "signloc/detector/detector.hpp"
#include "signloc/filter/odometry.hpp"
#include "signloc/filter/odometry_calibration.hpp"
#include "signloc/filter/particle_filter.hpp"
#include "signloc/geometry/pose.hpp"
#include "signloc/image.hpp"
#include "signloc/odometry/ground_visual_odometry.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/profiling.hpp"
#include "signloc/types.hpp"

namespace signloc::firmware {

/// The files the pipeline is configured from (every error names one of them).
struct LocalizerFiles {
  std::string map;      ///< map.yaml: the signs' poses
  std::string calib;    ///< calib.yaml: camera intrinsics (ROS camera_info)
  std::string robot;    ///< robot.yaml: wheels, odometry noise, camera extrinsics, start pose
  std::string spec;     ///< the sign spec YAML (data/signs/parking-e.yaml)
  std::string weights;  ///< the perceptron weights (data/detector/perceptron.txt)
};

/// Filter tuning (defaults = `signloc localize`'s; see docs/localize.md for the measurements).
struct LocalizerOptions {
  std::uint64_t seed = 1;
  int particles = 1000;
  /// Detector frame budget, ms (DetectorConfig::frame_budget_ms; 0 = unbounded).
  double frame_budget_ms = 0.0;
  /// Under a budget, the time a verification step leaves before it, ms
  /// (DetectorConfig::budget_reserve_ms; < frame_budget_ms).
  double frame_budget_reserve_ms = 0.1;
  /// The detector's blur fit of smeared candidates (BlurRefineConfig::enabled).
  bool blur_refine = true;
  /// Prediction noise = robot.yaml's odometry sigmas x noise_scale. The filter predicts at the
  /// ticks' rate (~50 Hz) with the CALIBRATED wheel odometry; without the calibration a scale
  /// of 20 is needed to cover the nominal geometry's systematic drift, which makes the cloud
  /// (and its mode) wander metres between detections. paper-5 seed 1 with calibration:
  /// scale 1 / 2 / 3 / 5 / 20 -> mean 0.14 / 0.10 / 0.11 / 0.14 / 0.36 m (docs/localize.md).
  double noise_scale = 2.0;
  /// The slip switch's acceleration allowance (localizerSlipConfig): off, since with it the
  /// reported covariance is too wide for the smaller error (NEES, docs/global-localization.md).
  bool slip_acceleration_allowance = false;
  double sigma_range_m = ParticleFilterConfig{}.sigma_range_m;
  double sigma_bearing_rad = ParticleFilterConfig{}.sigma_bearing_rad;
  double sigma_heading_rad = ParticleFilterConfig{}.sigma_heading_rad;
  /// Predict with the wheel odometry calibrated online against the visual odometry
  /// (filter/odometry_calibration.hpp); false = the nominal geometry (the paper's plain policy).
  bool calibrate_odometry = true;
  /// Augmented MCL (kidnapping; alpha_slow = 0: off): see ParticleFilterConfig. Injected
  /// particles are drawn around the poses the latest detection allows
  /// (ParticleFilter::setInjectionPoses), weighted by the kidnap prior below. On by default: the
  /// 20 paper-5 seeds give the same errors with it as without (docs/localize.md), and without it
  /// a kidnapped robot stays lost.
  double alpha_slow = 0.05;
  double alpha_fast = 0.5;
  /// Negative information (ParticleFilterConfig::unseen_likelihood; 1 = off): the weight factor
  /// per frame for a particle that should see a sign (within unseen_range_m, the detector's
  /// sure range) and the frame shows none.
  double unseen_likelihood = 1.0;
  /// Kidnap prior for the injection (augmented MCL only; 0 = every pose the detection allows is
  /// equally likely): a pose at distance d from the belief just before the likelihood collapsed
  /// gets prior weight exp(-d^2 / 2 sigma^2) + kidnap_floor, i.e. a robot carried away is
  /// assumed more likely to be put down near where it was (the floor keeps every pose possible).
  /// An assumption, not a measurement: docs/localize.md, "Kidnapping".
  double kidnap_sigma_m = 5.0;
  double kidnap_floor = 0.02;
  /// Augmented MCL injects only after this many consecutive collapsed detections (mean
  /// likelihood below collapse_fraction x the filter's w_slow): one outlier detection (a false
  /// or badly solved sign) collapses the likelihood too, and injecting then replaces half of a
  /// correct cloud; a kidnap keeps collapsing until the injection. 1 = Thrun's augmented MCL.
  /// 3, not 2: paper-5-kidnapped seed 2 has two consecutive P3P outliers at 247 s (0.5 rad off)
  /// and with 2 its estimate jumped 2 m for 0.2 s (docs/localize.md, "Kidnapping").
  int inject_after_collapses = 3;
  double collapse_fraction = 0.1;
  /// A detection whose nearest P3P solution is farther than collapse_max_range_m (m) and whose
  /// innovation against the estimate is only a rotation about the sign (|range innovation| <=
  /// collapse_range_fraction x range, |bearing - heading innovation| <= collapse_azimuth_rad)
  /// and collapses neither counts towards a collapse nor resets the count (an agreeing detection
  /// resets it): the camera's bearing and the range of a sign are sharp, its P3P orientation is
  /// not. A near-frontal E under ~25 px scatters
  /// by 0.2 rad (paper-5-real seed 15 at 7.3 m, a 19 px E beside a post: three detections
  /// 0.17-0.21 rad off declared a right belief lost, and the injected mode held the estimate
  /// 7 m off for 19 s; seed 1 at 13-15 m: 0.2-0.5 rad). A kidnap moves the range or the
  /// azimuth too. The correction still applies (the likelihood's floor bounds the damage).
  /// 1 m: within it an E spans over 100 px and its orientation is good to a few 0.01 rad.
  /// collapse_max_range_m 0 = every detection counts.
  double collapse_max_range_m = 1.0;
  double collapse_range_fraction = 0.05;
  double collapse_azimuth_rad = 0.1;
  double unseen_range_m = ParticleFilterConfig{}.unseen_max_range_m;

  // Global localization (docs/global-localization.md). Also chosen when robot.yaml has no
  // initial_pose.
  /// Start spread uniformly over `region` (has_region) or over the region the signs can be seen
  /// from (every point within visible_range_m of a sign and within visible_incidence_rad of its
  /// normal; bounding box), all headings, instead of around robot.yaml's initial_pose. The first
  /// detection then re-draws every particle around the poses it allows (every sign x every
  /// plausible P3P solution inside the region; sigma reset_sigma_xy_m + reset_sigma_per_m x
  /// range, reset_sigma_yaw_rad): a uniform cloud has ~1 particle in one detection's basin.
  bool global_init = false;
  bool has_region = false;
  Region2 region{};
  double visible_range_m = 9.0;  ///< the detector finds signs up to ~8 m (docs/localize.md)
  double visible_incidence_rad = 1.2;
  double reset_sigma_xy_m = 0.1;
  double reset_sigma_per_m = 0.02;
  double reset_sigma_yaw_rad = 0.05;
  /// A mode of the belief (ModeFinder: mean-shift window mode_radius_m / mode_yaw_rad) counts
  /// when it holds at least mode_weight; two or more such modes = `ambiguous`.
  double mode_weight = 0.05;
  double mode_radius_m = 2.5;
  double mode_yaw_rad = 0.8;
  /// The tracking covariance reported: the mode window's particle covariance times
  /// covariance_inflation (>= 1), plus an azimuth term about the sign seen last, (g r σ)² across
  /// its line of sight, with r the range to it, σ = 1.4826 x the median |bearing innovation|
  /// (the residual monitor's window: one look's azimuth spread) and g =
  /// covariance_azimuth_gain (0 = off). The cloud holds the modelled, independent noise only; a
  /// sign's P3P errors are correlated over the frames of one pass, so the cloud follows them and
  /// ends surer than one look: its error across the line of sight is 1.5-2.5 x the cloud's on
  /// the worst paper-5 seeds, along it ~1 x. Measured: docs/global-localization.md.
  double covariance_inflation = 1.0;
  double covariance_azimuth_gain = 1.0;
  /// Negative information while the belief is ambiguous or initializing (1 = off). Only then:
  /// with one mode it moved paper-5 seed 5's worst point (docs/localize.md); with several it is
  /// what tells identical signs apart while one sign is in view.
  double ambiguous_unseen_likelihood = 0.5;
  /// Outlier gate: a detection whose best particle explains it worse than this log-likelihood
  /// (-q, q = sum of squared residuals / 2 sigma^2; -12.5 = 5 sigma in one coordinate) is not
  /// applied to the weights and counts as collapsed (ParticleFilter's log_max_likelihood).
  double gate_log_likelihood = -12.5;
  /// Adaptive correction sigmas (covariance matching): each sigma = max(configured, adapt_gain
  /// x the innovations' robust standard deviation), at most adapt_max_factor x configured;
  /// 0 = off. See Localizer::adaptSigmas.
  double adapt_gain = 2.0;
  double adapt_max_factor = 4.0;
  /// What clean inputs produce, for the residual warning (residual_monitor.hpp).
  ResidualExpectations expected{};
  /// Per-sign yaw corrections of map.yaml from the heading innovations (sign_offsets.hpp).
  SignOffsetConfig sign_offsets{};
};

/// Counts of what the pipeline did (for the summary and signlocd's status line).
struct LocalizerCounters {
  std::size_t frames = 0;
  std::size_t detections = 0;          ///< detections with at least one plausible P3P solution
  std::size_t solutions_used = 0;      ///< P3P solutions the applied corrections used
  std::size_t rejected_solutions = 0;  ///< solutions putting the robot off the ground / tilted
  std::size_t corrections = 0;
  std::size_t resamples = 0;
  std::size_t visual_steps = 0;    ///< predictions from visual odometry (slip detected)
  std::size_t wheel_readings = 0;  ///< wheel tick readings fed
  std::size_t predictions = 0;     ///< readings that moved the filter (first one: none)
  std::size_t ground_frames = 0;   ///< ground-camera frames fed (onGroundFrame)
  std::size_t ground_vo_used = 0;  ///< ... that gave visual odometry (the rest were rejected)
  std::size_t gated = 0;           ///< detections no particle explains (outlier gate)
  std::size_t resets = 0;          ///< global starts re-drawn from a detection's poses
  /// Frames whose size differs from calib.yaml's image size: not detected (the intrinsics
  /// would be wrong for them).
  std::size_t size_mismatch_frames = 0;
};

/// The exposure a camera reported for a frame (CameraFrame::exposure_us / analogue_gain, or a
/// recording's /camera/exposure channel), handed to the localizer with the frame: the input of
/// exposure-dependent handling such as motion blur. 0 = the camera did not report it.
struct FrameExposure {
  std::int64_t stamp_ns = 0;     ///< the frame's sensor timestamp
  std::int32_t exposure_us = 0;  ///< exposure time, microseconds
  float analogue_gain = 0.0f;
  /// Exposure time in seconds (0 = not reported), the unit of motion-blur models.
  double exposure_s() const noexcept { return exposure_us * 1e-6; }
};

/// The estimate as the localizer reports it, with its uncertainty and the belief's state.
struct LocalizerEstimate {
  Pose2 pose{};
  /// Covariance of (x_m, y_m, yaw_rad) of the particles in the estimate's mode window
  /// (LocalizerOptions::mode_radius_m / mode_yaw_rad), yaw deviations wrapped.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  LocalizerState state = LocalizerState::kTracking;
  std::size_t modes = 1;  ///< modes holding >= mode_weight (as of the last frame)
};

/// One detection as the filter used it (Localizer::setDetectionObserver; diagnostics only).
struct DetectionReport {
  std::int64_t stamp_ns = 0;
  Span<const PolarPose> solutions;  ///< the plausible P3P solutions: robot in {B}, polar
  Pose2 before{};                   ///< the estimate (refinedMode) just before the correction
  Pose2 after{};                    ///< ... and after the correction and resampling
  /// The detector's finding behind it (centre, corners, every P3P solution); valid during the
  /// observer call only.
  const Detection* detection = nullptr;
};

/// The filter's estimate as the localizer reports it: the mode cluster's mean (the heaviest
/// 0.5 m grid cell with its neighbours, robust to the multimodal belief of identical signs)
/// refined by mean shift: `iterations` times the weighted mean of the particles within radius_m
/// and yaw_rad of it. Why: between detections the cloud grows wider than the grid cells, and the
/// heaviest cell then jumps around inside it (paper-5 seed 5: 1.1 m at I, 0.1 m 3 s later with
/// the robot standing still); the mean over the whole mode is stable.
/// `trig` (may be null): windowMean's scratch.
inline constexpr double kRefineRadiusM = 2.0, kRefineYawRad = 0.6;
inline constexpr int kRefineIterations = 3;
Pose2 refinedMode(const ParticleFilter& pf, const Pose2& mode, double radius_m = kRefineRadiusM,
                  double yaw_rad = kRefineYawRad, int iterations = kRefineIterations,
                  YawTrigCache* trig = nullptr);

/// A configured detector from calib.yaml, the sign spec and the perceptron weights; nullptr and
/// *error (naming the file) on failure. `camera`, when given, receives the calibration.
std::unique_ptr<Detector> makeDetector(const std::string& calib_path, const std::string& spec_path,
                                       const std::string& weights_path, PerfRegistry* perf,
                                       std::string* error, DetectorCamera* camera = nullptr,
                                       double frame_budget_ms = 0.0,
                                       double budget_reserve_ms = 0.1, bool blur_refine = true);

/// The slip switch's thresholds the pipeline uses (tuned for 50 Hz ticks; localizer.cpp);
/// `signloc visual-odometry` dead-reckons with the same. acceleration_allowance: the part of
/// the wheel - visual difference the robot's acceleration explains over the visual sample's lag
/// is no slip (SlipConfig::max_accel_mps2; `signloc slam` maps with it).
SlipConfig localizerSlipConfig(bool acceleration_allowance = false);
/// The ground visual odometry's configuration from robot.yaml's `ground_camera` block.
odometry::GroundVoConfig groundVoConfigOf(const platform::RobotDescription& robot);
/// The wheel odometry's geometry from robot.yaml's `wheels` block (radii, track, ticks per
/// revolution, tick counter width).
DiffDriveParams diffDriveParamsOf(const platform::RobotDescription& robot);

class Localizer {
 public:
  Localizer();
  ~Localizer();
  Localizer(const Localizer&) = delete;
  Localizer& operator=(const Localizer&) = delete;

  /// Loads the files and configures detector, odometry and filter (particles at robot.yaml's
  /// start pose). Returns "" or one sentence naming the file and the problem. `perf` (may be
  /// null) receives the detector's and filter's stage counters plus "localize.frame".
  std::string configure(const LocalizerFiles& files, const LocalizerOptions& options,
                        PerfRegistry* perf);

  /// Cumulative encoder counts of both wheels at stamp_ns. Returns true when the filter was
  /// predicted (false for the first reading, or when the interval was rejected).
  bool onWheelTicks(std::int64_t stamp_ns, std::int64_t left_ticks, std::int64_t right_ticks);
  /// Visual odometry (robot v, omega over its last interval): the slip switch's reference and
  /// the wheel calibration's.
  void onVisualOdometry(std::int64_t stamp_ns, double v_mps, double omega_radps);
  /// One ground-camera frame: the core's ground visual odometry (robot.yaml `ground_camera`)
  /// against the previous frame; an accepted estimate goes to onVisualOdometry, a rejected
  /// one (textureless, too fast, a gap...) does not, so the slip switch falls back to the
  /// wheels once the last visual sample is older than its maximum age. Returns the estimate
  /// (verdict kBadFrame when robot.yaml has no ground camera).
  odometry::GroundVoEstimate onGroundFrame(std::int64_t stamp_ns, GrayView image);
  /// Whether robot.yaml describes a ground camera (onGroundFrame can compute odometry).
  bool hasGroundCamera() const { return ground_vo_ != nullptr; }
  const odometry::GroundVisualOdometry* groundVisualOdometry() const { return ground_vo_.get(); }
  /// One gray camera frame: detections -> corrections. Returns the number of detections used.
  /// `exposure` (its stamp_ns is set to stamp_ns) is kept as lastFrameExposure(), also when
  /// the localizer is not configured.
  std::size_t onFrame(std::int64_t stamp_ns, GrayView image, FrameExposure exposure = {});
  /// The exposure that came with the latest onFrame().
  const FrameExposure& lastFrameExposure() const { return last_exposure_; }

  /// Called once per detection used by onFrame (after its resampling). Costs two estimates
  /// per detection; set only for diagnostics (`signloc localize`'s checks vs ground truth).
  /// The observer does not change the estimate. Empty = none.
  void setDetectionObserver(std::function<void(const DetectionReport&)> observer) {
    observer_ = std::move(observer);
  }

  /// The filter's current belief: mode = heaviest cluster with its pose refined by mean shift
  /// (refinedMode; the covariance and weight are the cluster's); mean = all particles.
  bool estimate(FilterEstimate* out);
  /// The refined mode with its covariance, the state and the mode count (as of the last frame).
  bool estimateWithCovariance(LocalizerEstimate* out);
  LocalizerState state() const { return state_; }
  std::size_t modeCount() const { return mode_count_; }
  /// The belief's modes (heaviest first) as of the last frame with a detection.
  const std::vector<BeliefMode>& modes() const { return modes_.modes(); }
  const ResidualMonitor& residuals() const { return monitor_; }
  /// The per-sign yaw corrections applied to map.yaml's signs.
  const SignOffsets& signOffsets() const { return offsets_; }
  /// The residual warning, once: "" until a statistic looks wrong, then one sentence naming the
  /// input, then "" again (see ResidualMonitor::warningOnce).
  std::string takeWarning() {
    std::string w;
    w.swap(warning_);
    return w;
  }
  /// The region a global start spreads over (the map-derived one unless options.region).
  const Region2& startRegion() const { return start_region_; }
  bool globalStart() const { return global_; }
  const LocalizerCounters& counters() const { return counters_; }
  const FilterCounters& filterCounters() const;
  const OdometryCalibrator& odometryCalibrator() const { return calibrator_; }
  const LocalizerOptions& options() const { return options_; }
  const platform::RobotDescription& robot() const { return robot_; }
  const platform::SignMap& map() const { return map_; }
  /// calib.yaml's image size, pixels (frames of another size are counted, not detected).
  int calibrationWidth() const { return camera_.width; }
  int calibrationHeight() const { return camera_.height; }
  /// The map's signs as beacon poses in {M} (the correction's landmarks, yaw-corrected by
  /// signOffsets()), in map order.
  const std::vector<Pose2>& beacons() const { return beacons_; }
  /// The camera's mounting (robot.yaml), T_RC with {C} the optical frame.
  const CameraExtrinsics& extrinsics() const { return extrinsics_; }
  /// What the detector found in the latest onFrame (display; every finding, also those whose
  /// P3P solutions were all rejected); empty before the first frame.
  Span<const Detection> frameDetections() const {
    return found_ ? Span<const Detection>(found_->data(), found_->size()) : Span<const Detection>();
  }
  /// The particle filter (its particles, for display); configure() must have succeeded.
  const ParticleFilter& filter() const { return *pf_; }
  /// The detector's work in the latest onFrame; configure() must have succeeded.
  const DetectorStats& detectorStats() const { return detector_->stats(); }

 private:
  void setInjectionPoses(const FixedVector<Pose2, limits::kMaxP3PSolutions>& in_beacon);
  /// The poses (in {M}, inside `region`) that one detection allows: every sign x every
  /// solution, into injection_poses_.
  void detectionPoses(const FixedVector<Pose2, limits::kMaxP3PSolutions>& in_beacon,
                      const Region2& region);
  /// Each of injection_poses_ averaged with the nearest pose (within 1 m / 0.3 rad) of every
  /// earlier detection of the current collapse run, carried to now by the odometry: the run's
  /// detections are independent looks at the same pose, so their mean is nearer the truth than
  /// the latest one alone (a far sign's single P3P pose is ~0.4 m off at 13 m).
  void averageWithCollapseRun();
  /// Keeps injection_poses_ as the latest collapsed detection of the run (at most
  /// kCollapseRunDetections, the oldest dropped).
  void recordCollapsedDetection();
  /// Whether >= 80 % of the weight lies within 2 m / 0.6 rad of the estimate.
  bool unimodal();
  /// Global start: re-draws every particle around the poses this detection allows.
  void resetFromDetection(const FixedVector<Pose2, limits::kMaxP3PSolutions>& in_beacon);
  /// Innovation of the detection against the estimate (nearest sign x solution), into monitor_.
  /// A detection against the estimate: the (sign, solution) pair nearest it, measured -
  /// expected in the sign's frame {B} (valid = false: no estimate or no sign in front of it).
  struct Innovation {
    bool valid = false;
    double d_range_m = 0.0, d_bearing_rad = 0.0, d_heading_rad = 0.0, range_m = 0.0;
    std::size_t sign = 0;
  };
  Innovation nearestInnovation(const FixedVector<PolarPose, limits::kMaxP3PSolutions>& sols);
  /// Feeds the residual monitor, the yaw corrections and the adaptive sigmas. image_x: x/z of
  /// the sign centre's ray (the calibration's undistortion; NaN when unknown).
  void recordInnovation(const Innovation& innovation, double image_x);
  /// Modes and state after a frame.
  void updateState();
  /// pf_->estimate, or updateState's while the filter is unchanged since (frame_estimate_fresh_).
  bool filterEstimate(FilterEstimate* out);
  /// The correction's sigmas from the innovations (LocalizerOptions::adapt_gain).
  void adaptSigmas(const ResidualStats& st);

  LocalizerOptions options_{};
  platform::RobotDescription robot_;
  platform::SignMap map_;
  std::unique_ptr<Detector> detector_;
  DetectorCamera camera_{};
  std::unique_ptr<FixedVector<Detection, limits::kMaxDetectionsPerFrame>> found_;
  std::unique_ptr<ParticleFilter> pf_;
  Region2 injection_region_{};
  WheelOdometry wheel_;
  OdometrySelector selector_;
  OdometryCalibrator calibrator_;
  std::unique_ptr<odometry::GroundVisualOdometry> ground_vo_;  ///< null: no ground camera
  CameraExtrinsics extrinsics_{};
  std::vector<Pose2> beacons_;      ///< the map's signs with their yaw corrections (offsets_)
  std::vector<Pose2> map_beacons_;  ///< the map's signs as map.yaml gives them
  SignOffsets offsets_;
  std::vector<Pose2> injection_poses_;     ///< capacity reserved in configure (no per-frame alloc)
  std::vector<double> injection_weights_;  ///< the kidnap prior per pose (same capacity)
  /// The belief's pose when it was last unimodal (>= 80 % of the weight within 2 m / 0.6 rad of
  /// the estimate), taken at each detection while it is: the kidnap prior's centre.
  Pose2 anchor_{};
  bool confident_ = true;
  bool anchor_valid_ = true;  ///< false until the belief was first unimodal (global start)
  bool global_ = false;
  Region2 start_region_{};
  LocalizerState state_ = LocalizerState::kTracking;
  std::size_t mode_count_ = 1;
  ModeFinder modes_;
  /// pf_->estimate at the end of the latest frame with a detection (updateState); fresh until
  /// the filter next changes (configure, a prediction, the next frame): estimate() reuses it.
  FilterEstimate frame_estimate_{};
  bool frame_estimate_fresh_ = false;
  YawTrigCache trig_;  ///< refinedMode's scratch for estimate() (sized in configure)
  ResidualMonitor monitor_;
  std::string warning_;
  bool warning_given_ = false;
  int collapses_ = 0;  ///< consecutive collapsed detections
  /// The covariance's azimuth term (LocalizerOptions::covariance_azimuth_gain): the sign of the
  /// latest tracking innovation, the range to it (m) and g x 1.4826 x median |bearing
  /// innovation| (rad); azimuth_sigma_rad_ 0 until the first.
  std::size_t azimuth_sign_ = 0;
  double azimuth_range_m_ = 0.0;
  double azimuth_sigma_rad_ = 0.0;
  /// The collapse run's earlier detections: their poses in {M} (collapse_poses_[k]) and the
  /// odometry pose when each was seen (collapse_odometry_[k]); capacity reserved in configure.
  static constexpr std::size_t kCollapseRunDetections = 4;
  std::vector<std::vector<Pose2>> collapse_poses_;
  std::vector<Pose2> collapse_odometry_;
  std::size_t collapse_count_ = 0;  ///< how many of collapse_poses_ hold the run (ring)
  std::size_t collapse_next_ = 0;   ///< the ring slot the next collapsed detection goes to
  /// The wheel (or visual) odometry integrated in its own frame: the relative motion between
  /// detections of a collapse run.
  Pose2 odometry_pose_{};
  double sign_height_m_ = 0.0;
  PerfCounter* c_frame_ = nullptr;
  LocalizerCounters counters_;
  FrameExposure last_exposure_;
  std::function<void(const DetectionReport&)> observer_;
  bool configured_ = false;
};

}  // namespace signloc::firmware
