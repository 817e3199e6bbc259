#include "slam_mapper.hpp"

#include <algorithm>
#include <cmath>

#include "localizer.hpp"

namespace signloc::firmware {

SlamMapper::SlamMapper() = default;
SlamMapper::~SlamMapper() = default;

std::string SlamMapper::configure(const SlamMapperFiles& files, const SlamMapperOptions& o,
                                  PerfRegistry* perf) {
  configured_ = false;
  counters_ = {};
  options_ = o;
  std::string err = platform::loadRobotDescription(files.robot, &robot_);
  if (!err.empty()) return err;
  if (!robot_.has_initial_pose)
    return files.robot + ": slam needs initial_pose (the start pose defines the map frame)";
  detector_ = makeDetector(files.calib, files.spec, files.weights, perf, &err, &camera_);
  if (!detector_) return err;
  found_ = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
  if (!(o.noise_scale > 0.0) || !std::isfinite(o.noise_scale))
    return "slam: noise_scale must be a finite number > 0";
  if (!(o.max_tilt_rad > 0.0) || !(o.max_tilt_rad < 1.5707963267948966))
    return "slam: max_tilt_rad must be in (0, pi/2)";
  if (!(o.smoother_max_range_m > 0.0) || !std::isfinite(o.smoother_max_range_m))
    return "slam: smoother_max_range_m must be a finite number > 0";
  FastSlamConfig fc = o.slam;
  if (o.particles < 1 || static_cast<std::size_t>(o.particles) > FastSlam::kCapacity)
    return "slam: particles must be in 1.." + std::to_string(FastSlam::kCapacity);
  fc.num_particles = static_cast<std::size_t>(o.particles);
  fc.seed = o.seed;
  fc.wheel_noise = {std::max(0.01, o.noise_scale * robot_.odometry_v_sigma_mps),
                    std::max(0.01, o.noise_scale * robot_.odometry_omega_sigma_radps)};
  fc.visual_noise = {std::max(0.01, o.noise_scale * robot_.visual_odometry_v_sigma_mps),
                     std::max(0.01, o.noise_scale * robot_.visual_odometry_omega_sigma_radps)};
  slam_ = std::make_unique<FastSlam>();
  if (const Status s = slam_->configure(fc); !s) return std::string(s.message());
  if (const Status s = slam_->initAtPose(robot_.initial_pose); !s)
    return files.robot + ": bad initial pose";
  smooth_perf_ = perf != nullptr ? perf->add("slam.smooth", PerfKind::kElapsed) : nullptr;
  smoother_ = std::make_unique<SlamSmoother>();
  SlamSmootherConfig sc = o.smoother;
  sc.camera_x_m = robot_.camera_x_m;
  sc.camera_y_m = robot_.camera_y_m;
  if (const Status s = smoother_->configure(sc); !s) return std::string(s.message());
  if (const Status s = smoother_->reset(robot_.initial_pose); !s)
    return files.robot + ": bad initial pose";
  last_smooth_error_.clear();
  wheel_ = WheelOdometry{};
  selector_ = OdometrySelector{};
  calibrator_ = OdometryCalibrator{};
  if (!wheel_.configure(diffDriveParamsOf(robot_)) ||
      !selector_.configure(localizerSlipConfig(o.slip_acceleration_allowance), 200000000) ||
      !calibrator_.configure(OdometryCalibrationConfig{}))
    return files.robot + ": invalid wheel geometry";
  extrinsics_ = CameraExtrinsics::fromMounting(robot_.camera_x_m, robot_.camera_y_m,
                                               robot_.camera_z_m, robot_.camera_yaw_rad,
                                               robot_.camera_pitch_rad, robot_.camera_roll_rad);
  configured_ = true;
  return "";
}

bool SlamMapper::onWheelTicks(std::int64_t stamp_ns, std::int64_t left_ticks,
                              std::int64_t right_ticks) {
  if (!configured_) return false;
  ++counters_.wheel_readings;
  const auto v = wheel_.update(left_ticks, right_ticks, stamp_ns);
  if (!v.isOk()) return false;
  calibrator_.onWheel(v.value());
  const OdometryChoice c =
      selector_.select(options_.calibrate_odometry ? calibrator_.apply(v.value()) : v.value());
  // Over the wheel interval itself, as the localizer integrates (localizer.cpp).
  if (!slam_->predictDt(c.velocity.v_mps, c.velocity.omega_radps, wheel_.lastIntervalS(),
                        c.source)
           .isOk())
    return false;
  ++counters_.predictions;
  const double dt_s = wheel_.lastIntervalS();
  if (c.source == OdometrySource::kVisual)
    smoother_->addVisualMotion(c.velocity.v_mps * dt_s, c.velocity.omega_radps * dt_s, dt_s);
  else
    smoother_->addWheelMotion(v.value().v_mps * dt_s, v.value().omega_radps * dt_s);
  if (smoother_->wantsKeyframe()) (void)smoother_->addKeyframe(stamp_ns, slam_->meanPose());
  return true;
}

void SlamMapper::onVisualOdometry(std::int64_t stamp_ns, double v_mps, double omega_radps) {
  if (!configured_) return;
  const VelocitySample vo{v_mps, omega_radps, stamp_ns};
  calibrator_.onVisual(vo, selector_.detector().slipping());
  selector_.onVisual(vo);
}

std::size_t SlamMapper::onFrame(std::int64_t stamp_ns, GrayView image) {
  if (!configured_) return 0;
  ++counters_.frames;
  if (image.width != camera_.width || image.height != camera_.height) {
    ++counters_.size_mismatch_frames;
    return 0;
  }
  if (!detector_->detect(image, *found_)) return 0;
  // The keyframe's guess: the filter's pose at the frame, before its detections move it.
  const Pose2 guess = slam_->meanPose();
  bool keyframe = false;
  std::size_t used = 0;
  for (const Detection& d : *found_) {
    SlamObservation ob;
    counters_.rejected_solutions +=
        slamObservationOf(d.pose, extrinsics_, options_.max_tilt_rad, &ob);
    if (ob.count == 0) continue;
    if (!slam_->observe(ob, stamp_ns).isOk()) continue;
    ++counters_.detections;
    ++used;
    if (ob.range_m > options_.smoother_max_range_m) continue;
    if (!keyframe) keyframe = smoother_->addKeyframe(stamp_ns, guess).isOk();
    if (keyframe) (void)smoother_->addObservation(ob);  // overflow: counted by the smoother
  }
  return used;
}

std::size_t SlamMapper::filterSignCount() const {
  if (!configured_) return 0;
  FixedVector<SlamSign, limits::kMaxSlamSigns> signs;
  slam_->exportMap(&signs);
  return signs.size();
}

platform::SignMap SlamMapper::map() {
  platform::SignMap out;
  if (!configured_) return out;
  FixedVector<SlamSign, limits::kMaxSlamSigns> signs;
  slam_->exportMap(&signs);
  if (options_.smooth && !signs.empty()) {
    OdometryCalibration cal =
        options_.calibrate_odometry ? calibrator_.calibration() : OdometryCalibration{};
    if (!options_.smooth_calibrated_distance) {
      cal.b0 = 1.0;
      cal.b1 = 0.0;
    }
    Status s = Status::ok();
    {
      PerfScope scope(smooth_perf_);
      s = smoother_->smooth(cal, &signs);
    }
    if (s) {
      last_smooth_error_.clear();
    } else {
      ++counters_.smooth_failures;
      last_smooth_error_ = std::string(s.message());
    }
  }
  for (std::size_t i = 0; i < signs.size(); ++i) {
    const SlamSign& s = signs[i];
    platform::MapSign m;
    m.id = static_cast<int>(i);
    m.x_m = s.mean(0);
    m.y_m = s.mean(1);
    m.z_m = s.z_m;
    m.yaw_rad = s.mean(2);
    m.observations = static_cast<std::int64_t>(s.observations);
    m.has_covariance = true;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m.covariance[static_cast<std::size_t>(3 * r + c)] = s.covariance(r, c);
    out.signs.push_back(m);
  }
  return out;
}

}  // namespace signloc::firmware
