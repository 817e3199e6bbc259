#include "localizer.hpp"

#include <algorithm>
#include <cmath>

#include "signloc/geometry/pose.hpp"
#include "signloc/platform/detector_calibration.hpp"
#include "signloc/platform/perceptron_file.hpp"
#include "signloc/platform/sign_spec_file.hpp"

namespace signloc::firmware {

Localizer::Localizer() = default;
Localizer::~Localizer() = default;

std::string Localizer::configure(const LocalizerFiles& files, const LocalizerOptions& o,
                                 PerfRegistry* perf) {
  configured_ = false;
  counters_ = {};
  std::string err = platform::loadRobotDescription(files.robot, &robot_);
  if (err.empty()) err = platform::loadSignMap(files.map, &map_);
  if (err.empty() && map_.signs.empty()) err = files.map + ": the map has no signs";
  if (!err.empty()) return err;
  const auto cal = platform::readDetectorCalibration(files.calib);
  if (!cal.ok) return cal.error;
  const auto spec = platform::readSignSpecFile(files.spec);
  if (!spec.ok) return spec.error;
  const auto weights = platform::readPerceptronFile(files.weights);
  if (!weights.ok) return weights.error;

  detector_ = std::make_unique<Detector>();
  if (const Status s =
          detector_->configure(spec.spec, cal.camera, DetectorConfig{}, weights.perceptron, perf);
      !s)
    return "detector: " + std::string(s.message()) + " (" + files.calib + ", " + files.spec + ")";
  found_ = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();

  pf_ = std::make_unique<ParticleFilter>();
  ParticleFilterConfig fc;
  fc.num_particles = static_cast<std::size_t>(std::max(1, o.particles));
  fc.seed = o.seed;
  // robot.yaml's sigmas are per-sample sensor noise; see LocalizerOptions::noise_scale and
  // docs/localize.md (paper-5 seed 1: scale 2 -> 2.64 m mean error, 20 -> 0.36 m, 30 -> 0.71 m).
  fc.wheel_noise = {std::max(0.01, o.noise_scale * robot_.odometry_v_sigma_mps),
                    std::max(0.01, o.noise_scale * robot_.odometry_omega_sigma_radps)};
  fc.visual_noise = {std::max(0.01, o.noise_scale * robot_.visual_odometry_v_sigma_mps),
                     std::max(0.01, o.noise_scale * robot_.visual_odometry_omega_sigma_radps)};
  fc.sigma_range_m = o.sigma_range_m;
  fc.sigma_bearing_rad = o.sigma_bearing_rad;
  fc.sigma_heading_rad = o.sigma_heading_rad;
  fc.likelihood_floor = 0.01;  // an outlier detection never wipes out the right particles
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
  SlipConfig slip;
  slip.enter_v_mps = 0.08;
  slip.enter_omega_radps = 0.10;
  slip.exit_v_mps = 0.04;
  slip.exit_omega_radps = 0.05;
  slip.enter_samples = 2;
  slip.exit_samples = 10;
  wheel_ = WheelOdometry{};
  selector_ = OdometrySelector{};
  if (!wheel_.configure(dd) || !selector_.configure(slip, 200000000))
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
  const OdometryChoice c = selector_.select(v.value());
  if (c.source == OdometrySource::kVisual) ++counters_.visual_steps;
  (void)pf_->predict(c.velocity, c.source);  // rejected steps are counted by the filter
  ++counters_.predictions;
  return true;
}

void Localizer::onVisualOdometry(std::int64_t stamp_ns, double v_mps, double omega_radps) {
  if (configured_) selector_.onVisual({v_mps, omega_radps, stamp_ns});
}

std::size_t Localizer::onFrame(std::int64_t /*stamp_ns*/, GrayView image) {
  if (!configured_) return 0;
  PerfScope scope(c_frame_);
  ++counters_.frames;
  if (!detector_->detect(image, *found_)) return 0;
  std::size_t used = 0;
  for (const Detection& d : *found_) {
    FixedVector<PolarPose, limits::kMaxP3PSolutions> sols;
    for (int k = 0; k < d.pose.count; ++k) {
      const PoseSolution& p = d.pose.solutions[static_cast<std::size_t>(k)];
      const RobotInBeacon rb = robotInBeacon(CameraPose{p.R, p.t}, sign_height_m_, extrinsics_);
      // A solution that puts the robot off the ground or tilted is geometrically wrong.
      if (!std::isfinite(rb.pose.x_m) || std::fabs(rb.height_m) > 0.25 || rb.tilt_rad > 0.25) {
        ++counters_.rejected_solutions;
        continue;
      }
      (void)sols.push_back(toPolar(rb.pose));
    }
    if (sols.empty()) continue;
    ++counters_.detections;
    ++used;
    const auto r = pf_->correct(Span<const Pose2>(beacons_.data(), beacons_.size()),
                                Span<const PolarPose>(sols.data(), sols.size()));
    if (r.isOk() && r.value().applied) {
      ++counters_.corrections;
      counters_.solutions_used += r.value().solutions_used;
    }
    if (pf_->resampleIfNeeded()) ++counters_.resamples;
  }
  return used;
}

bool Localizer::estimate(FilterEstimate* out) {
  return configured_ && pf_->estimate(out).isOk();
}

const FilterCounters& Localizer::filterCounters() const {
  static const FilterCounters kNone{};
  return pf_ ? pf_->counters() : kNone;
}

}  // namespace signloc::firmware
