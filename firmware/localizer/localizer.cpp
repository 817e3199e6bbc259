#include "localizer.hpp"

#include <algorithm>
#include <cmath>

#include "signloc/platform/detector_calibration.hpp"
#include "signloc/platform/perceptron_file.hpp"
#include "signloc/platform/sign_spec_file.hpp"

namespace signloc::firmware {

Pose2 refinedMode(const ParticleFilter& pf, const Pose2& mode, double radius_m, double yaw_rad,
                  int iterations) {
  Pose2 at = mode;
  for (int it = 0; it < iterations; ++it) {
    double sw = 0.0, sx = 0.0, sy = 0.0, ss = 0.0, sc = 0.0;
    for (std::size_t i = 0; i < pf.size(); ++i) {
      const Pose2 p = pf.particle(i);
      if (std::hypot(p.x_m - at.x_m, p.y_m - at.y_m) > radius_m ||
          std::fabs(wrapAngle(p.yaw_rad - at.yaw_rad)) > yaw_rad)
        continue;
      const double w = pf.weight(i);
      sw += w;
      sx += w * p.x_m;
      sy += w * p.y_m;
      ss += w * std::sin(p.yaw_rad);
      sc += w * std::cos(p.yaw_rad);
    }
    if (!(sw > 0.0)) break;
    at = Pose2{sx / sw, sy / sw, std::atan2(ss, sc)};
  }
  return at;
}

SlipConfig pipelineSlipConfig() {
  SlipConfig slip;
  slip.enter_v_mps = 0.08;
  slip.enter_omega_radps = 0.10;
  slip.exit_v_mps = 0.04;
  slip.exit_omega_radps = 0.05;
  slip.enter_samples = 2;
  slip.exit_samples = 10;
  return slip;
}

std::unique_ptr<Detector> makeDetector(const std::string& calib_path, const std::string& spec_path,
                                       const std::string& weights_path, PerfRegistry* perf,
                                       std::string* error) {
  const auto cal = platform::readDetectorCalibration(calib_path);
  if (!cal.ok) {
    *error = cal.error;
    return nullptr;
  }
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
  auto detector = std::make_unique<Detector>();
  const Status s =
      detector->configure(spec.spec, cal.camera, DetectorConfig{}, weights.perceptron, perf);
  if (!s) {
    *error = std::string("detector: ") + s.message() + " (" + calib_path + ", " + spec_path + ")";
    return nullptr;
  }
  return detector;
}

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
  detector_ = makeDetector(files.calib, files.spec, files.weights, perf, &err);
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
  fc.unseen_likelihood = o.unseen_likelihood;
  fc.unseen_max_range_m = o.unseen_range_m;
  // Augmented MCL (kidnapping): new particles inside the area the signs surround.
  if (!std::isfinite(o.kidnap_sigma_m) || o.kidnap_sigma_m < 0.0 ||
      !std::isfinite(o.kidnap_floor) || o.kidnap_floor < 0.0)
    return "localizer: kidnap_sigma_m and kidnap_floor must be >= 0";
  if (o.inject_after_collapses < 1 || !(o.collapse_fraction > 0.0 && o.collapse_fraction <= 1.0))
    return "localizer: inject_after_collapses must be >= 1 and collapse_fraction in (0, 1]";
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
  if (const Status s = pf_->configure(fc); !s) return "filter: " + std::string(s.message());
  if (perf != nullptr) pf_->attachProfiling(perf);
  if (!pf_->initAtPose(robot_.initial_pose, 0.05, 0.02)) return files.robot + ": bad initial pose";

  DiffDriveParams dd;
  dd.ticks_per_rev = static_cast<double>(robot_.ticks_per_revolution);
  dd.left_wheel_radius_m = robot_.wheel_radius_left_m;
  dd.right_wheel_radius_m = robot_.wheel_radius_right_m;
  dd.track_width_m = robot_.track_width_m;
  // Slip switch thresholds: below the defaults so that a one-sided slip of 30 % at 0.3 m/s
  // (omega residual ~0.18 rad/s) is caught; the residual noise at 50 Hz ticks + 10 Hz visual
  // odometry is ~0.03 m/s and ~0.04 rad/s (1 tick quantisation), and a false switch only costs
  // the visual odometry's (similar) noise.
  const SlipConfig slip = pipelineSlipConfig();
  wheel_ = WheelOdometry{};
  selector_ = OdometrySelector{};
  // The wheel odometry's systematic error (nominal radii / track) is fitted online against the
  // visual odometry (filter/odometry_calibration.hpp); the filter predicts with the calibrated
  // wheel velocities unless options.calibrate_odometry is off (the fit still runs: reported).
  calibrator_ = OdometryCalibrator{};
  if (!wheel_.configure(dd) || !selector_.configure(slip, 200000000) ||
      !calibrator_.configure(OdometryCalibrationConfig{}))
    return files.robot + ": invalid wheel geometry";
  extrinsics_ = CameraExtrinsics::fromMounting(robot_.camera_x_m, robot_.camera_y_m,
                                               robot_.camera_z_m, robot_.camera_yaw_rad,
                                               robot_.camera_pitch_rad, robot_.camera_roll_rad);
  // The signs are identical and unlabelled: a detection cannot say which one it is, so one
  // height is used for the conversion (the map's mean; the simulator's signs share it).
  beacons_.clear();
  sign_height_m_ = 0.0;
  for (const platform::MapSign& s : map_.signs) {
    beacons_.push_back(SignPose{s.x_m, s.y_m, s.z_m, s.yaw_rad}.mapFromBeacon());
    sign_height_m_ += s.z_m / static_cast<double>(map_.signs.size());
  }
  injection_poses_.clear();
  injection_poses_.reserve(beacons_.size() * limits::kMaxP3PSolutions);
  injection_weights_.clear();
  injection_weights_.reserve(beacons_.size() * limits::kMaxP3PSolutions);
  anchor_ = robot_.initial_pose;
  confident_ = true;
  collapses_ = 0;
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
  if (!pf_->predictDt(c.velocity.v_mps, c.velocity.omega_radps, wheel_.lastIntervalS(), c.source)
           .isOk())
    return false;  // rejected (non-finite, or longer than the filter's max_dt_s): counted there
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

void Localizer::setInjectionPoses(const FixedVector<Pose2, limits::kMaxP3PSolutions>& in_beacon) {
  // Augmented MCL injects from the poses this detection allows (every sign x every solution,
  // inside the area), not uniformly (particle_filter.hpp).
  injection_poses_.clear();
  const Region2& a = injection_region_;
  for (const Pose2& b : beacons_)
    for (const Pose2& p : in_beacon) {
      const Pose2 m = compose(b, p);
      if (m.x_m >= a.min_x_m && m.x_m <= a.max_x_m && m.y_m >= a.min_y_m && m.y_m <= a.max_y_m)
        injection_poses_.push_back(m);
    }
  const Span<const Pose2> poses(injection_poses_.data(), injection_poses_.size());
  if (!(options_.kidnap_sigma_m > 0.0)) {
    (void)pf_->setInjectionPoses(poses, 0.2, 0.05);
    return;
  }
  // The kidnap prior, centred on the belief while it was last unimodal (LocalizerOptions).
  FilterEstimate est;
  if (confident_ && estimate(&est)) anchor_ = est.mode.pose;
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

std::size_t Localizer::onFrame(std::int64_t stamp_ns, GrayView image) {
  if (!configured_) return 0;
  PerfScope scope(c_frame_);
  ++counters_.frames;
  if (!detector_->detect(image, *found_)) return 0;
  std::size_t used = 0;
  for (const Detection& d : *found_) {
    FixedVector<PolarPose, limits::kMaxP3PSolutions> sols;
    FixedVector<Pose2, limits::kMaxP3PSolutions> in_beacon;  // the same, as poses in {B}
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
    }
    if (sols.empty()) continue;
    ++counters_.detections;
    ++used;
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
    bool allow_injection = false;
    if (options_.alpha_slow > 0.0) {
      const bool collapsed = r.isOk() && std::exp(r.value().log_mean_likelihood) <
                                             options_.collapse_fraction * pf_->wSlow();
      collapses_ = collapsed ? collapses_ + 1 : 0;
      allow_injection = collapses_ >= options_.inject_after_collapses;
      if (allow_injection) setInjectionPoses(in_beacon);
    }
    if (pf_->resampleIfNeeded(allow_injection)) ++counters_.resamples;
    if (options_.alpha_slow > 0.0 && options_.kidnap_sigma_m > 0.0) confident_ = unimodal();
    if (observer_) {
      FilterEstimate after{};
      (void)pf_->estimate(&after);
      report.after = refinedMode(*pf_, after.mode.pose);
      report.stamp_ns = stamp_ns;
      report.solutions = Span<const PolarPose>(sols.data(), sols.size());
      observer_(report);
    }
  }
  // Negative information: the signs each particle should have seen in this frame beyond the
  // detector's findings (every detection counts as a seen sign, even one whose P3P solutions
  // were all rejected).
  const auto u =
      pf_->correctUnseen(Span<const Pose2>(beacons_.data(), beacons_.size()), found_->size());
  if (u.isOk() && u.value().applied && pf_->resampleIfNeeded(false)) ++counters_.resamples;
  return used;
}

bool Localizer::estimate(FilterEstimate* out) {
  if (!configured_ || !pf_->estimate(out).isOk()) return false;
  out->mode.pose = refinedMode(*pf_, out->mode.pose);
  return true;
}

const FilterCounters& Localizer::filterCounters() const {
  static const FilterCounters kNone{};
  return pf_ ? pf_->counters() : kNone;
}

}  // namespace signloc::firmware
