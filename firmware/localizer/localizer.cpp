#include "localizer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "signloc/platform/detector_calibration.hpp"
#include "signloc/platform/perceptron_file.hpp"
#include "signloc/platform/sign_spec_file.hpp"

namespace signloc::firmware {

Pose2 refinedMode(const ParticleFilter& pf, const Pose2& mode, double radius_m, double yaw_rad,
                  int iterations, YawTrigCache* trig) {
  return windowMean(pf, mode, radius_m, yaw_rad, iterations, nullptr, trig);
}

std::unique_ptr<Detector> makeDetector(const std::string& calib_path, const std::string& spec_path,
                                       const std::string& weights_path, PerfRegistry* perf,
                                       std::string* error, DetectorCamera* camera,
                                       double frame_budget_ms, double budget_reserve_ms,
                                       bool blur_refine) {
  const auto cal = platform::readDetectorCalibration(calib_path);
  if (!cal.ok) {
    *error = cal.error;
    return nullptr;
  }
  if (camera != nullptr) *camera = cal.camera;
  const auto spec = platform::readSignSpecFile(spec_path);
  if (!spec.ok) {
    *error = spec.error;
    return nullptr;
  }
  const auto weights = platform::readPerceptronFile(weights_path);
  if (!weights.ok) {
    *error = weights.error;
    return nullptr;
  }
  // Default-initialised (not make_unique's value-initialisation, which zero-fills all of it):
  // buffers sized for the build's largest image stay untouched, hence not resident, until used.
  std::unique_ptr<Detector> detector(new Detector);
  DetectorConfig config;
  config.frame_budget_ms = static_cast<float>(frame_budget_ms);
  config.budget_reserve_ms = static_cast<float>(budget_reserve_ms);
  config.verifier.blur_refine.enabled = blur_refine;
  Status s = detector->configure(spec.spec, cal.camera, config, weights.perceptron, nullptr);
  if (s) {
    // Start-up warm-up, unprofiled: one blank frame of the camera's size faults in the pages
    // every frame uses (SIFT's Gaussian levels), so the first real frame does not pay for them.
    const std::vector<std::uint8_t> blank(
        static_cast<std::size_t>(cal.camera.width) * static_cast<std::size_t>(cal.camera.height), 128);
    FixedVector<Detection, limits::kMaxDetectionsPerFrame> none;
    (void)detector->detect(GrayView(blank.data(), cal.camera.width, cal.camera.height,
                                    cal.camera.width),
                           none);
    s = detector->configure(spec.spec, cal.camera, config, weights.perceptron, perf);
  }
  if (!s) {
    *error = std::string("detector: ") + s.message() + " (" + calib_path + ", " + spec_path + ")";
    return nullptr;
  }
  return detector;
}

SlipConfig localizerSlipConfig(bool acceleration_allowance) {
  // Slip switch thresholds: below the defaults so that a one-sided slip of 30 % at 0.3 m/s
  // (omega residual ~0.18 rad/s) is caught; the residual noise at 50 Hz ticks + 10 Hz visual
  // odometry is ~0.04 rad/s (1 tick quantisation) and 0.03-0.04 m/s (its 0.02 m/s plus 5 % of the
  // speed from bumps), and a false switch only costs the visual odometry's (similar) noise.
  SlipConfig slip;
  slip.enter_v_mps = 0.08;
  slip.enter_omega_radps = 0.10;
  slip.exit_v_mps = 0.04;
  slip.exit_omega_radps = 0.05;
  slip.enter_samples = 2;
  slip.exit_samples = 10;
  // A slower slip (a heading error of a few 0.01 rad/s, below the per-sample noise) shows in
  // the residuals integrated over ~0.5 s: there the ticks' quantisation stays at one tick
  // (~0.4 mrad) and the visual odometry's noise integrates to ~5 mrad / 5 mm (computed at 30 Hz
  // or recorded at 10 Hz with 0.02 sigmas), so 15 mrad / 30 mm are ~3 sigma.
  slip.window_s = 0.5;
  slip.enter_distance_m = 0.03;
  slip.enter_heading_rad = 0.015;
  if (!acceleration_allowance) return slip;
  // The per-sample comparison pits the latest wheel interval against an older visual one: what
  // the robot's acceleration (0.3 m/s^2, 1 rad/s^2) explains over that lag is no slip, so
  // starts, stops and turn starts and ends do not switch to visual odometry (31-64 false
  // switches per paper-5 run without it, 0-4 with it, every simulated slip still caught:
  // `signloc visual-odometry`); 0.12 m/s is the speed residual's noise that remains. Off in the
  // localizer: its covariance is wider than the error that remains (NEES below [1.5, 6] on
  // paper-5 seeds 2, 3 at any wheel sigma that keeps seed 1's max <= 0.15 m;
  // docs/global-localization.md).
  slip.enter_v_mps = 0.12;
  slip.max_accel_mps2 = 0.3;
  slip.max_turn_accel_radps2 = 1.0;
  return slip;
}

DiffDriveParams diffDriveParamsOf(const platform::RobotDescription& robot) {
  DiffDriveParams dd;
  dd.ticks_per_rev = static_cast<double>(robot.ticks_per_revolution);
  dd.left_wheel_radius_m = robot.wheel_radius_left_m;
  dd.right_wheel_radius_m = robot.wheel_radius_right_m;
  dd.track_width_m = robot.track_width_m;
  dd.counter_bits = robot.tick_counter_bits;
  return dd;
}

odometry::GroundVoConfig groundVoConfigOf(const platform::RobotDescription& robot) {
  odometry::GroundVoConfig g;
  g.camera.width = robot.ground_width;
  g.camera.height = robot.ground_height;
  g.camera.fx_px = robot.ground_fx;
  g.camera.fy_px = robot.ground_fy;
  g.camera.cx_px = robot.ground_cx;
  g.camera.cy_px = robot.ground_cy;
  g.camera.x_m = robot.ground_x_m;
  g.camera.y_m = robot.ground_y_m;
  g.camera.height_m = robot.ground_height_m;
  g.camera.yaw_rad = robot.ground_yaw_rad;
  g.height_sigma_m = robot.ground_height_sigma_m;
  return g;
}

namespace {

/// Yaw-correction updates after which, no sign being found rotated, the residual monitor's
/// general warning is given.
constexpr std::size_t kOffsetVerdictUpdates = 100;

/// The bounding box of the points a sign can be seen from: within range_m of a sign and within
/// incidence_rad of its normal (the fan is sampled every 0.1 rad; its corners are on the arc or
/// at the sign).
Region2 visibleRegion(const std::vector<Pose2>& beacons, double range_m, double incidence_rad) {
  Region2 r{beacons[0].x_m, beacons[0].y_m, beacons[0].x_m, beacons[0].y_m};
  const auto add = [&r](double x, double y) {
    r.min_x_m = std::min(r.min_x_m, x);
    r.min_y_m = std::min(r.min_y_m, y);
    r.max_x_m = std::max(r.max_x_m, x);
    r.max_y_m = std::max(r.max_y_m, y);
  };
  for (const Pose2& b : beacons) {
    add(b.x_m, b.y_m);
    const int steps = static_cast<int>(std::ceil(2.0 * incidence_rad / 0.1));
    for (int k = 0; k <= steps; ++k) {
      const double a = b.yaw_rad - incidence_rad + 2.0 * incidence_rad * k / steps;
      add(b.x_m + range_m * std::cos(a), b.y_m + range_m * std::sin(a));
    }
  }
  return r;
}

bool validRegion(const Region2& r) {
  return std::isfinite(r.min_x_m) && std::isfinite(r.min_y_m) && std::isfinite(r.max_x_m) &&
         std::isfinite(r.max_y_m) && r.max_x_m > r.min_x_m && r.max_y_m > r.min_y_m;
}

}  // namespace

Localizer::Localizer() = default;
Localizer::~Localizer() = default;

std::string Localizer::configure(const LocalizerFiles& files, const LocalizerOptions& o,
                                 PerfRegistry* perf) {
  configured_ = false;
  counters_ = {};
  options_ = o;
  std::string err = platform::loadRobotDescription(files.robot, &robot_);
  if (err.empty()) err = platform::loadSignMap(files.map, &map_);
  if (err.empty() && map_.signs.empty()) err = files.map + ": the map has no signs";
  if (!err.empty()) return err;
  detector_ = makeDetector(files.calib, files.spec, files.weights, perf, &err, &camera_,
                           o.frame_budget_ms, o.frame_budget_reserve_ms, o.blur_refine);
  if (!detector_) return err;
  found_ = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();

  pf_ = std::make_unique<ParticleFilter>();
  ParticleFilterConfig fc;
  fc.num_particles = static_cast<std::size_t>(std::max(1, o.particles));
  fc.seed = o.seed;
  // robot.yaml's sigmas are per-sample sensor noise; see LocalizerOptions::noise_scale.
  fc.wheel_noise = {std::max(0.01, o.noise_scale * robot_.odometry_v_sigma_mps),
                    std::max(0.01, o.noise_scale * robot_.odometry_omega_sigma_radps)};
  fc.visual_noise = {std::max(0.01, o.noise_scale * robot_.visual_odometry_v_sigma_mps),
                     std::max(0.01, o.noise_scale * robot_.visual_odometry_omega_sigma_radps)};
  fc.sigma_range_m = o.sigma_range_m;
  fc.sigma_bearing_rad = o.sigma_bearing_rad;
  fc.sigma_heading_rad = o.sigma_heading_rad;
  fc.likelihood_floor = 0.01;  // an outlier detection never wipes out the right particles
  // Negative information: always when configured, else only while the belief is ambiguous.
  fc.unseen_likelihood = o.unseen_likelihood < 1.0 ? o.unseen_likelihood
                                                   : o.ambiguous_unseen_likelihood;
  fc.unseen_max_range_m = o.unseen_range_m;
  // Augmented MCL (kidnapping): new particles inside the area the signs surround.
  if (!std::isfinite(o.kidnap_sigma_m) || o.kidnap_sigma_m < 0.0 ||
      !std::isfinite(o.kidnap_floor) || o.kidnap_floor < 0.0)
    return "localizer: kidnap_sigma_m and kidnap_floor must be >= 0";
  if (o.inject_after_collapses < 1 || !(o.collapse_fraction > 0.0 && o.collapse_fraction <= 1.0))
    return "localizer: inject_after_collapses must be >= 1 and collapse_fraction in (0, 1]";
  if (!(o.collapse_max_range_m >= 0.0) || !(o.collapse_range_fraction >= 0.0) ||
      !(o.collapse_azimuth_rad >= 0.0))
    return "localizer: collapse_max_range_m, collapse_range_fraction and collapse_azimuth_rad "
           "must be >= 0 (collapse_max_range_m 0 = every detection counts)";
  fc.alpha_slow = o.alpha_slow;
  fc.alpha_fast = o.alpha_fast;
  fc.injection_region = {map_.signs[0].x_m, map_.signs[0].y_m, map_.signs[0].x_m,
                         map_.signs[0].y_m};
  for (const platform::MapSign& s : map_.signs) {
    fc.injection_region.min_x_m = std::min(fc.injection_region.min_x_m, s.x_m);
    fc.injection_region.min_y_m = std::min(fc.injection_region.min_y_m, s.y_m);
    fc.injection_region.max_x_m = std::max(fc.injection_region.max_x_m, s.x_m);
    fc.injection_region.max_y_m = std::max(fc.injection_region.max_y_m, s.y_m);
  }
  injection_region_ = fc.injection_region;
  frame_estimate_fresh_ = false;
  if (const Status s = pf_->configure(fc); !s) return "filter: " + std::string(s.message());
  if (perf != nullptr) pf_->attachProfiling(perf);
  // The signs are identical and unlabelled: a detection cannot say which one it is, so one
  // height is used for the conversion (the map's mean; the simulator's signs share it).
  beacons_.clear();
  sign_height_m_ = 0.0;
  for (const platform::MapSign& s : map_.signs) {
    beacons_.push_back(SignPose{s.x_m, s.y_m, s.z_m, s.yaw_rad}.mapFromBeacon());
    sign_height_m_ += s.z_m / static_cast<double>(map_.signs.size());
  }
  map_beacons_ = beacons_;
  offsets_.reset(map_beacons_, o.sign_offsets);
  global_ = o.global_init || !robot_.has_initial_pose;
  if (o.has_region && !validRegion(o.region))
    return "localizer: the start region must be finite with x1 > x0 and y1 > y0";
  if (!(o.visible_range_m > 0.0) || !(o.visible_incidence_rad > 0.0) ||
      !(o.visible_incidence_rad < 1.5707963267948966) || !(o.reset_sigma_xy_m >= 0.0) ||
      !(o.reset_sigma_per_m >= 0.0) || !(o.reset_sigma_yaw_rad >= 0.0) ||
      !(o.mode_weight > 0.0 && o.mode_weight < 1.0) || !(o.mode_radius_m > 0.0) ||
      !(o.mode_yaw_rad > 0.0) || !(o.covariance_inflation >= 1.0) ||
      !(o.covariance_inflation < 1e6) || !(o.covariance_azimuth_gain >= 0.0) ||
      !(o.covariance_azimuth_gain < 1e6) || !(o.ambiguous_unseen_likelihood > 0.0) ||
      !(o.ambiguous_unseen_likelihood <= 1.0) || !(o.gate_log_likelihood < 0.0))
    return "localizer: global-start options out of range (visible range > 0, incidence in "
           "(0, pi/2), sigmas >= 0, mode weight in (0, 1), covariance inflation >= 1, covariance "
           "azimuth gain >= 0, unseen "
           "likelihood in (0, 1], gate < 0)";
  start_region_ = o.has_region ? o.region
                               : visibleRegion(beacons_, o.visible_range_m, o.visible_incidence_rad);
  if (global_) {
    if (!pf_->initUniform(start_region_)) return "localizer: bad start region";
  } else if (!pf_->initAtPose(robot_.initial_pose, 0.05, 0.02)) {
    return files.robot + ": bad initial pose";
  }

  const DiffDriveParams dd = diffDriveParamsOf(robot_);
  const SlipConfig slip = localizerSlipConfig(o.slip_acceleration_allowance);
  wheel_ = WheelOdometry{};
  selector_ = OdometrySelector{};
  // The wheel odometry's systematic error (nominal radii / track) is fitted online against the
  // visual odometry (filter/odometry_calibration.hpp); the filter predicts with the calibrated
  // wheel velocities unless options.calibrate_odometry is off (the fit still runs: reported).
  calibrator_ = OdometryCalibrator{};
  if (!wheel_.configure(dd) || !selector_.configure(slip, 200000000) ||
      !calibrator_.configure(OdometryCalibrationConfig{}))
    return files.robot + ": invalid wheel geometry";
  ground_vo_.reset();
  if (robot_.has_ground_camera) {
    const odometry::GroundVoConfig g = groundVoConfigOf(robot_);
    ground_vo_ = std::make_unique<odometry::GroundVisualOdometry>();
    if (const Status s = ground_vo_->configure(g); !s)
      return files.robot + ": ground_camera: " + s.message();
  }
  extrinsics_ = CameraExtrinsics::fromMounting(robot_.camera_x_m, robot_.camera_y_m,
                                               robot_.camera_z_m, robot_.camera_yaw_rad,
                                               robot_.camera_pitch_rad, robot_.camera_roll_rad);
  injection_poses_.clear();
  injection_poses_.reserve(beacons_.size() * limits::kMaxP3PSolutions);
  injection_weights_.clear();
  injection_weights_.reserve(beacons_.size() * limits::kMaxP3PSolutions);
  collapse_poses_.resize(kCollapseRunDetections);
  for (std::vector<Pose2>& run : collapse_poses_) {
    run.clear();
    run.reserve(beacons_.size() * limits::kMaxP3PSolutions);
  }
  collapse_odometry_.assign(kCollapseRunDetections, Pose2{});
  collapse_count_ = 0;
  collapse_next_ = 0;
  odometry_pose_ = Pose2{};
  anchor_ = robot_.initial_pose;
  confident_ = !global_;
  anchor_valid_ = !global_;
  state_ = global_ ? LocalizerState::kInitializing : LocalizerState::kTracking;
  mode_count_ = global_ ? 0 : 1;
  modes_.reserve(fc.num_particles);
  trig_.reserve(fc.num_particles);
  monitor_.reset(o.expected);
  warning_.clear();
  collapses_ = 0;
  azimuth_sign_ = 0;
  azimuth_range_m_ = 0.0;
  azimuth_sigma_rad_ = 0.0;
  c_frame_ = perf != nullptr ? perf->add("localize.frame", PerfKind::kElapsed) : nullptr;
  configured_ = true;
  return "";
}

bool Localizer::onWheelTicks(std::int64_t stamp_ns, std::int64_t left_ticks,
                             std::int64_t right_ticks) {
  if (!configured_) return false;
  ++counters_.wheel_readings;
  const auto v = wheel_.update(left_ticks, right_ticks, stamp_ns);
  if (!v.isOk()) return false;
  calibrator_.onWheel(v.value());
  const OdometryChoice c =
      selector_.select(options_.calibrate_odometry ? calibrator_.apply(v.value()) : v.value());
  // Integrated over the wheel interval itself (not the time since the filter's previous
  // step): the filter's own clock would start at the first sample and lose the first interval,
  // and after a wheel gap it would see the whole gap and reject the next one.
  frame_estimate_fresh_ = false;
  if (!pf_->predictDt(c.velocity.v_mps, c.velocity.omega_radps, wheel_.lastIntervalS(), c.source)
           .isOk())
    return false;  // rejected (non-finite, or longer than the filter's max_dt_s): counted there
  const double dt_s = wheel_.lastIntervalS();
  odometry_pose_ = compose(odometry_pose_, Pose2{c.velocity.v_mps * dt_s, 0.0,
                                                 c.velocity.omega_radps * dt_s});
  if (c.source == OdometrySource::kVisual) ++counters_.visual_steps;
  ++counters_.predictions;
  return true;
}

void Localizer::onVisualOdometry(std::int64_t stamp_ns, double v_mps, double omega_radps) {
  if (!configured_) return;
  const VelocitySample vo{v_mps, omega_radps, stamp_ns};
  calibrator_.onVisual(vo, selector_.detector().slipping());
  selector_.onVisual(vo);
}

odometry::GroundVoEstimate Localizer::onGroundFrame(std::int64_t stamp_ns, GrayView image) {
  odometry::GroundVoEstimate e;
  e.verdict = odometry::GroundVoVerdict::kBadFrame;
  if (!configured_ || !ground_vo_) return e;
  ++counters_.ground_frames;
  e = ground_vo_->update(image, stamp_ns);
  if (e.ok()) {
    ++counters_.ground_vo_used;
    onVisualOdometry(stamp_ns, e.velocity.v_mps, e.velocity.omega_radps);
  }
  return e;
}

void Localizer::detectionPoses(const FixedVector<Pose2, limits::kMaxP3PSolutions>& in_beacon,
                               const Region2& a) {
  injection_poses_.clear();
  for (const Pose2& b : beacons_)
    for (const Pose2& p : in_beacon) {
      const Pose2 m = compose(b, p);
      if (m.x_m >= a.min_x_m && m.x_m <= a.max_x_m && m.y_m >= a.min_y_m && m.y_m <= a.max_y_m)
        injection_poses_.push_back(m);
    }
}

void Localizer::recordCollapsedDetection() {
  std::vector<Pose2>& slot = collapse_poses_[collapse_next_];
  slot.clear();
  for (const Pose2& m : injection_poses_) slot.push_back(m);  // capacity reserved in configure
  collapse_odometry_[collapse_next_] = odometry_pose_;
  collapse_next_ = (collapse_next_ + 1) % kCollapseRunDetections;
  collapse_count_ = std::min(collapse_count_ + 1, kCollapseRunDetections);
}

void Localizer::averageWithCollapseRun() {
  constexpr double kGateM = 1.0, kGateRad = 0.3;
  for (Pose2& m : injection_poses_) {
    double sx = m.x_m, sy = m.y_m, sc = std::cos(m.yaw_rad), ss = std::sin(m.yaw_rad);
    int n = 1;
    for (std::size_t k = 0; k < collapse_count_; ++k) {
      // That detection's poses carried to now: T_map_now = T_map_then * (T_odo_then^-1 T_odo_now).
      const Pose2 moved = compose(inverse(collapse_odometry_[k]), odometry_pose_);
      double best_m = kGateM;
      Pose2 nearest{};
      bool found = false;
      for (const Pose2& q : collapse_poses_[k]) {
        const Pose2 c = compose(q, moved);
        const double d_m = std::hypot(c.x_m - m.x_m, c.y_m - m.y_m);
        if (d_m <= best_m && std::fabs(wrapAngle(c.yaw_rad - m.yaw_rad)) <= kGateRad) {
          best_m = d_m;
          nearest = c;
          found = true;
        }
      }
      if (!found) continue;
      sx += nearest.x_m;
      sy += nearest.y_m;
      sc += std::cos(nearest.yaw_rad);
      ss += std::sin(nearest.yaw_rad);
      ++n;
    }
    m = Pose2{sx / n, sy / n, std::atan2(ss, sc)};
  }
}

void Localizer::setInjectionPoses(const FixedVector<Pose2, limits::kMaxP3PSolutions>& in_beacon) {
  // Augmented MCL injects from the poses this detection allows (every sign x every solution,
  // inside the area), not uniformly (particle_filter.hpp), each averaged over the collapse run.
  detectionPoses(in_beacon, injection_region_);
  averageWithCollapseRun();
  const Span<const Pose2> poses(injection_poses_.data(), injection_poses_.size());
  if (!(options_.kidnap_sigma_m > 0.0) || !anchor_valid_) {
    // No prior: kidnap_sigma 0, or a global start that has not been unimodal yet.
    (void)pf_->setInjectionPoses(poses, 0.2, 0.05);
    return;
  }
  // The kidnap prior, centred on the belief while it was last unimodal (LocalizerOptions).
  FilterEstimate est;
  if (confident_ && estimate(&est)) {
    anchor_ = est.mode.pose;
  }
  injection_weights_.clear();
  const double k = 0.5 / (options_.kidnap_sigma_m * options_.kidnap_sigma_m);
  for (const Pose2& m : injection_poses_) {
    const double d2 = (m.x_m - anchor_.x_m) * (m.x_m - anchor_.x_m) +
                      (m.y_m - anchor_.y_m) * (m.y_m - anchor_.y_m);
    injection_weights_.push_back(std::exp(-k * d2) + options_.kidnap_floor);
  }
  (void)pf_->setInjectionPoses(
      poses, Span<const double>(injection_weights_.data(), injection_weights_.size()), 0.2, 0.05);
}

bool Localizer::unimodal() {
  FilterEstimate est;
  if (!estimate(&est)) return false;
  double near = 0.0;
  for (std::size_t i = 0; i < pf_->size(); ++i) {
    const Pose2 p = pf_->particle(i);
    if (std::hypot(p.x_m - est.mode.pose.x_m, p.y_m - est.mode.pose.y_m) <= 2.0 &&
        std::fabs(wrapAngle(p.yaw_rad - est.mode.pose.yaw_rad)) <= 0.6)
      near += pf_->weight(i);
  }
  return near >= 0.8;
}

std::size_t Localizer::onFrame(std::int64_t stamp_ns, GrayView image, FrameExposure exposure) {
  exposure.stamp_ns = stamp_ns;
  last_exposure_ = exposure;
  if (!configured_) return 0;
  PerfScope scope(c_frame_);
  ++counters_.frames;
  frame_estimate_fresh_ = false;
  found_->clear();
  if (image.width != camera_.width || image.height != camera_.height) {
    ++counters_.size_mismatch_frames;
    return 0;
  }
  if (!detector_->detect(image, *found_)) return 0;
  std::size_t used = 0;
  for (const Detection& d : *found_) {
    FixedVector<PolarPose, limits::kMaxP3PSolutions> sols;
    FixedVector<Pose2, limits::kMaxP3PSolutions> in_beacon;  // the same, as poses in {B}
    double best_p3_px = std::numeric_limits<double>::infinity();
    for (int k = 0; k < d.pose.count; ++k) {
      const PoseSolution& p = d.pose.solutions[static_cast<std::size_t>(k)];
      const RobotInBeacon rb = robotInBeacon(CameraPose{p.R, p.t}, sign_height_m_, extrinsics_);
      // A solution that puts the robot off the ground or tilted is geometrically wrong.
      if (!std::isfinite(rb.pose.x_m) || std::fabs(rb.height_m) > 0.25 || rb.tilt_rad > 0.25) {
        ++counters_.rejected_solutions;
        continue;
      }
      (void)sols.push_back(toPolar(rb.pose));
      (void)in_beacon.push_back(rb.pose);
      best_p3_px = std::min(best_p3_px, p.p3_reprojection_px);
    }
    if (sols.empty()) continue;
    ++counters_.detections;
    ++used;
    monitor_.addCheckPoint(best_p3_px, std::hypot(double(d.centre.x()) - camera_.cx,
                                                  double(d.centre.y()) - camera_.cy));
    if (state_ == LocalizerState::kInitializing) resetFromDetection(in_beacon);
    // The innovation against the estimate before this detection's correction: for the residual
    // monitor while tracking, and for telling a far sign's orientation error from a collapse.
    Innovation inn;
    if (state_ == LocalizerState::kTracking || options_.alpha_slow > 0.0)
      inn = nearestInnovation(sols);
    if (state_ == LocalizerState::kTracking) {
      const Eigen::Vector3d ray =
          camera_.bearing(Eigen::Vector2d(double(d.centre.x()), double(d.centre.y())));
      recordInnovation(inn, ray.x() / ray.z());
    }
    DetectionReport report;
    if (observer_) {
      FilterEstimate before{};
      (void)pf_->estimate(&before);
      report.before = refinedMode(*pf_, before.mode.pose);
    }
    const auto r = pf_->correct(Span<const Pose2>(beacons_.data(), beacons_.size()),
                                Span<const PolarPose>(sols.data(), sols.size()));
    if (r.isOk() && r.value().applied) {
      ++counters_.corrections;
      counters_.solutions_used += r.value().solutions_used;
    }
    const bool gated = r.isOk() && r.value().log_max_likelihood < options_.gate_log_likelihood;
    if (gated) ++counters_.gated;
    bool allow_injection = false;
    double nearest_m = std::numeric_limits<double>::infinity();
    for (const PolarPose& p : sols) nearest_m = std::min(nearest_m, p.range_m);
    // Beyond collapse_max_range_m a sign's P3P orientation scatters: a disagreement that is only
    // a rotation about the sign (range and azimuth agree) is no evidence of a lost belief.
    const bool orientation_only =
        inn.valid && std::fabs(inn.d_range_m) <= options_.collapse_range_fraction * inn.range_m &&
        std::fabs(wrapAngle(inn.d_bearing_rad - inn.d_heading_rad)) <=
            options_.collapse_azimuth_rad;
    const bool collapsed = r.isOk() && std::exp(r.value().log_mean_likelihood) <
                                           options_.collapse_fraction * pf_->wSlow();
    // A detection that agrees resets the count at any range; only a collapse that is a rotation
    // about the sign (beyond collapse_max_range_m) is set aside.
    const bool counts = !collapsed || !(options_.collapse_max_range_m > 0.0) ||
                        nearest_m <= options_.collapse_max_range_m || !orientation_only;
    if (options_.alpha_slow > 0.0 && counts) {
      collapses_ = collapsed ? collapses_ + 1 : 0;
      allow_injection = collapses_ >= options_.inject_after_collapses;
      if (allow_injection) setInjectionPoses(in_beacon);
      if (collapsed) {
        detectionPoses(in_beacon, injection_region_);
        recordCollapsedDetection();
      } else {
        collapse_count_ = 0;
      }
    }
    if (pf_->resampleIfNeeded(allow_injection)) ++counters_.resamples;
    if (options_.alpha_slow > 0.0 && options_.kidnap_sigma_m > 0.0) {
      confident_ = unimodal();
      anchor_valid_ = anchor_valid_ || confident_;
    }
    if (observer_) {
      FilterEstimate after{};
      (void)pf_->estimate(&after);
      report.after = refinedMode(*pf_, after.mode.pose);
      report.stamp_ns = stamp_ns;
      report.solutions = Span<const PolarPose>(sols.data(), sols.size());
      report.detection = &d;
      observer_(report);
    }
  }
  // Negative information: the signs each particle should have seen in this frame beyond the
  // detector's findings (every detection counts as a seen sign, even one whose P3P solutions
  // were all rejected).
  if (options_.unseen_likelihood < 1.0 || state_ == LocalizerState::kAmbiguous) {
    const auto u =
        pf_->correctUnseen(Span<const Pose2>(beacons_.data(), beacons_.size()), found_->size());
    if (u.isOk() && u.value().applied && pf_->resampleIfNeeded(false)) ++counters_.resamples;
  }
  if (used > 0) updateState();
  if (!warning_given_) {
    // Once the yaw corrections run, a sign they find rotated is the specific verdict; the
    // monitor's general one follows if none is found.
    if (offsets_.enabled()) warning_ = offsets_.warningOnce(map_beacons_);
    if (warning_.empty() &&
        (!offsets_.enabled() || offsets_.totalUpdates() >= kOffsetVerdictUpdates))
      warning_ = monitor_.warningOnce();
    warning_given_ = !warning_.empty();
  }
  return used;
}

void Localizer::resetFromDetection(const FixedVector<Pose2, limits::kMaxP3PSolutions>& in_beacon) {
  detectionPoses(in_beacon, start_region_);
  double range_m = 0.0;
  for (const Pose2& p : in_beacon) range_m = std::max(range_m, std::hypot(p.x_m, p.y_m));
  if (injection_poses_.empty()) return;  // every pose outside the region: keep the spread
  const double sigma_xy = options_.reset_sigma_xy_m + options_.reset_sigma_per_m * range_m;
  if (pf_->initAroundPoses(Span<const Pose2>(injection_poses_.data(), injection_poses_.size()),
                           sigma_xy, options_.reset_sigma_yaw_rad)
          .isOk()) {
    ++counters_.resets;
    state_ = LocalizerState::kAmbiguous;
  }
}

Localizer::Innovation Localizer::nearestInnovation(
    const FixedVector<PolarPose, limits::kMaxP3PSolutions>& sols) {
  Innovation out;
  FilterEstimate est;
  if (!estimate(&est)) return out;
  const Pose2 at = est.mode.pose;
  const double sr = options_.sigma_range_m, sb = options_.sigma_bearing_rad,
               sh = options_.sigma_heading_rad;
  double best_q = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < beacons_.size(); ++i) {
    const PolarPose e = detPolarOf(at, beacons_[i]);  // the estimate in {B}
    if (!(std::fabs(e.bearing_rad) < 1.5707963267948966)) continue;
    for (const PolarPose& m : sols) {
      const double r = m.range_m - e.range_m;
      const double br = wrapAngle(m.bearing_rad - e.bearing_rad);
      const double h = wrapAngle(m.heading_rad - e.heading_rad);
      const double q = r * r / (sr * sr) + br * br / (sb * sb) + h * h / (sh * sh);
      if (q < best_q) {
        best_q = q;
        out = Innovation{true, r, br, h, e.range_m, i};
      }
    }
  }
  return out;
}

void Localizer::recordInnovation(const Innovation& inn, double image_x) {
  if (!inn.valid) return;
  monitor_.addInnovation(inn.range_m, inn.d_range_m, inn.d_bearing_rad, inn.d_heading_rad);
  monitor_.addRadialResidual(image_x, inn.d_bearing_rad - inn.d_heading_rad);
  if (monitor_.headingDisagrees()) offsets_.enable();
  offsets_.addHeadingInnovation(inn.sign, inn.d_heading_rad, &beacons_);
  const ResidualStats st = monitor_.stats();
  azimuth_sign_ = inn.sign;
  azimuth_range_m_ = inn.range_m;
  azimuth_sigma_rad_ = options_.covariance_azimuth_gain * 1.4826 * st.bearing_median_abs_rad;
  adaptSigmas(st);
}

void Localizer::adaptSigmas(const ResidualStats& st) {
  // Covariance matching (Mehra 1972): the correction's sigmas follow the innovations' robust
  // spread (1.4826 x median |innovation|) times adapt_gain, never below the configured sigmas
  // and at most adapt_max_factor times them. With right inputs the spread is far below the
  // configured sigmas (paper-5: 0.036 m / 0.009 / 0.010 rad vs 0.2 / 0.1 / 0.1), so nothing
  // changes; a wrong map or calibration widens the likelihood instead of collapsing it.
  if (!(options_.adapt_gain > 0.0)) return;
  if (st.innovation_samples < options_.expected.min_samples) return;
  const auto adapted = [this](double configured, double median_abs) {
    const double s = options_.adapt_gain * 1.4826 * median_abs;
    return std::min(std::max(configured, s), options_.adapt_max_factor * configured);
  };
  const double sr = adapted(options_.sigma_range_m, st.range_median_abs_m);
  const double sb = adapted(options_.sigma_bearing_rad, st.bearing_median_abs_rad);
  const double sh = adapted(options_.sigma_heading_rad, st.heading_median_abs_rad);
  (void)pf_->setCorrectionSigmas(sr, sb, sh);
}

void Localizer::updateState() {
  FilterEstimate& est = frame_estimate_;
  if (!pf_->estimate(&est).isOk()) return;
  frame_estimate_fresh_ = true;  // the frame's last change to the filter precedes it
  mode_count_ = modes_.find(*pf_, est.mode.pose, options_.mode_radius_m, options_.mode_yaw_rad,
                            options_.mode_weight);
  if (collapses_ >= 2)
    state_ = LocalizerState::kLost;
  else if (mode_count_ >= 2)
    state_ = LocalizerState::kAmbiguous;
  else
    state_ = LocalizerState::kTracking;
}

bool Localizer::filterEstimate(FilterEstimate* out) {
  if (frame_estimate_fresh_) {
    *out = frame_estimate_;
    return true;
  }
  return pf_->estimate(out).isOk();
}

bool Localizer::estimateWithCovariance(LocalizerEstimate* out) {
  FilterEstimate est;
  if (!configured_ || !filterEstimate(&est)) return false;
  out->pose = refinedMode(*pf_, est.mode.pose, kRefineRadiusM, kRefineYawRad, kRefineIterations,
                          &trig_);
  if (state_ == LocalizerState::kTracking) {
    out->covariance = windowEstimate(*pf_, est.mode.pose, options_.mode_radius_m,
                                     options_.mode_yaw_rad, 3)
                          .covariance *
                      options_.covariance_inflation;
    if (azimuth_sigma_rad_ > 0.0 && azimuth_sign_ < beacons_.size()) {
      // Across the line of sight from the sign seen last: (g r sigma)^2 u u^T, u its normal.
      const Pose2& b = beacons_[azimuth_sign_];
      const double los_rad = std::atan2(out->pose.y_m - b.y_m, out->pose.x_m - b.x_m);
      const Eigen::Vector3d u(-std::sin(los_rad), std::cos(los_rad), 0.0);
      const double s_m = azimuth_range_m_ * azimuth_sigma_rad_;
      out->covariance += s_m * s_m * u * u.transpose();
    }
  } else {
    // Several modes (or none yet): the second moment of every particle about the reported
    // pose, so the covariance says how far the truth may be.
    Eigen::Matrix3d m2 = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < pf_->size(); ++i) {
      const Pose2 p = pf_->particle(i);
      const Eigen::Vector3d d(p.x_m - out->pose.x_m, p.y_m - out->pose.y_m,
                              wrapAngle(p.yaw_rad - out->pose.yaw_rad));
      m2 += pf_->weight(i) * d * d.transpose();
    }
    out->covariance = m2;
  }
  out->state = state_;
  out->modes = mode_count_;
  return true;
}

bool Localizer::estimate(FilterEstimate* out) {
  if (!configured_ || !filterEstimate(out)) return false;
  out->mode.pose = refinedMode(*pf_, out->mode.pose, kRefineRadiusM, kRefineYawRad,
                               kRefineIterations, &trig_);
  return true;
}

const FilterCounters& Localizer::filterCounters() const {
  static const FilterCounters kNone{};
  return pf_ ? pf_->counters() : kNone;
}

}  // namespace signloc::firmware
