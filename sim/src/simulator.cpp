// Scenario simulator (see simulator.hpp).
#include "signloc/sim/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "signloc/sim/camera_defects.hpp"

namespace signloc::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

double wrapPi(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0.0) a += 2.0 * kPi;
  return a - kPi;
}

std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// Portable random numbers: std::mt19937_64's sequence is fixed by the standard; the
/// distributions below are our own so results do not depend on the standard library.
class Rng {
 public:
  Rng(std::uint64_t seed, std::uint64_t stream) : engine_(splitmix(seed ^ splitmix(stream))) {}
  double uniform() {  // [0, 1)
    return static_cast<double>(engine_() >> 11) * (1.0 / 9007199254740992.0);
  }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double gaussian() {  // Box-Muller
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }
  double exponential(double rate) {
    double u = uniform();
    while (u <= 0.0) u = uniform();
    return -std::log(u) / rate;
  }

 private:
  std::mt19937_64 engine_;
};

enum Stream : std::uint64_t { kMotion = 1, kSlip = 2, kVo = 3, kFrames = 4, kGround = 5 };

std::uint64_t toNs(double t_s) {
  return static_cast<std::uint64_t>(std::llround(t_s * 1e9));
}

/// Builds the kinematic ground truth: turns in place, straight drives, stops.
class TrajectoryBuilder {
 public:
  TrajectoryBuilder(const Scenario& sc, std::uint64_t seed)
      : sc_(sc), m_(sc.motion), dt_(1.0 / sc.motion.sample_rate_hz), rng_(seed, kMotion) {}

  void run(SimulationResult* out) {
    out_ = out;
    const ControlPoint& first = point(0);
    const ControlPoint& second = point(1);
    x_ = first.x_m;
    y_ = first.y_m;
    theta_ = std::atan2(second.y_m - first.y_m, second.x_m - first.x_m);
    emit(0.0, 0.0);  // t = 0
    dwell(m_.start_dwell_s, first);
    for (std::size_t i = 1; i < sc_.path.size(); ++i) {
      const ControlPoint& target = point(i);
      const double heading = std::atan2(target.y_m - y_, target.x_m - x_);
      turn(wrapPi(heading - wrapPi(theta_)));
      drive(target);
      dwell(m_.dwell_s, target);
      const KidnapSpec& k = sc_.kidnap;
      if (k.enabled && static_cast<std::size_t>(k.after_path_index) == i) carry(k);
    }
  }

 private:
  const ControlPoint& point(std::size_t path_index) const {
    return sc_
        .control_points[static_cast<std::size_t>(sc_.controlPointIndex(sc_.path[path_index]))];
  }

  void emit(double v, double omega) {
    TruthSample s;
    s.t_s = static_cast<double>(step_) * dt_;
    s.pose = Pose2{x_, y_, wrapPi(theta_)};
    s.v_mps = v;
    s.omega_radps = omega;
    s.s_m = s_;
    s.theta_rad = theta_;
    s.carried_rad = carried_;
    out_->truth.push_back(s);
  }

  /// The kidnapping: the pose jumps between two samples (no wheel or visual motion), then the
  /// robot stands still for put_down_s.
  void carry(const KidnapSpec& k) {
    const double turn = wrapPi(k.yaw_rad - wrapPi(theta_));
    theta_ += turn;
    carried_ += turn;
    x_ = k.x_m;
    y_ = k.y_m;
    out_->kidnap_t_s = static_cast<double>(step_ + 1) * dt_;
    const auto steps = std::max<std::int64_t>(1, std::llround(k.put_down_s / dt_));
    for (std::int64_t j = 0; j < steps; ++j) {
      ++step_;
      emit(0.0, 0.0);
    }
  }

  void dwell(double duration_s, const ControlPoint& at) {
    const auto steps = static_cast<std::int64_t>(std::llround(duration_s / dt_));
    const double press_t = static_cast<double>(step_) * dt_ + 0.5 * duration_s;
    out_->control_points.push_back(ControlPointHit{at.name, toNs(press_t), at.x_m, at.y_m});
    for (std::int64_t k = 0; k < std::max<std::int64_t>(steps, 1); ++k) {
      ++step_;
      emit(0.0, 0.0);
    }
  }

  /// 1-D motion over `length` with speed cap `cap(t)` and acceleration `accel`; calls
  /// advance(step) for each integration step. Ends exactly at `length`, at rest.
  template <typename Cap, typename Advance>
  void profile(double length, double accel, Cap cap, Advance advance) {
    double pos = 0.0, v = 0.0;
    while (length - pos > 1e-9) {
      const double rem = length - pos;
      const double t = static_cast<double>(step_) * dt_;
      const double target = std::min(cap(t), std::sqrt(2.0 * accel * rem));
      v = v < target ? std::min(target, v + accel * dt_) : std::max(target, v - accel * dt_);
      v = std::max(v, accel * dt_);  // always progress
      double step = v * dt_;
      if (step >= rem) step = rem;
      pos += step;
      ++step_;
      advance(step);
    }
  }

  void turn(double delta_rad) {
    if (std::fabs(delta_rad) < 1e-9) return;
    const double sign = delta_rad > 0.0 ? 1.0 : -1.0;
    profile(
        std::fabs(delta_rad), m_.turn_accel_radps2, [&](double) { return m_.turn_rate_radps; },
        [&](double step) {
          theta_ += sign * step;
          emit(0.0, sign * step / dt_);
        });
  }

  void drive(const ControlPoint& target) {
    const double x0 = x_, y0 = y_;
    const double dx = target.x_m - x0, dy = target.y_m - y0;
    const double length = std::hypot(dx, dy);
    if (length < 1e-9) return;
    const double cruise = rng_.uniform(m_.min_cruise_speed_mps, m_.max_speed_mps);
    const double phase = rng_.uniform(0.0, 2.0 * kPi);
    double pos = 0.0;
    profile(
        length, m_.accel_mps2,
        [&](double t) {
          const double c = cruise + m_.speed_wobble_mps *
                                        std::sin(2.0 * kPi * t / m_.speed_wobble_period_s + phase);
          return std::clamp(c, 0.05, m_.max_speed_mps);
        },
        [&](double step) {
          pos += step;
          const double f = std::min(1.0, pos / length);
          x_ = x0 + f * dx;
          y_ = y0 + f * dy;
          s_ += step;
          emit(step / dt_, 0.0);
        });
    x_ = target.x_m;
    y_ = target.y_m;
    out_->truth.back().pose.x_m = x_;
    out_->truth.back().pose.y_m = y_;
  }

  const Scenario& sc_;
  const MotionSpec& m_;
  double dt_;
  Rng rng_;
  SimulationResult* out_ = nullptr;
  std::int64_t step_ = 0;
  double x_ = 0.0, y_ = 0.0, theta_ = 0.0, s_ = 0.0, carried_ = 0.0;
};

/// Linear interpolation of the truth at time t (samples are on a uniform grid of dt).
TruthSample truthAt(const std::vector<TruthSample>& truth, double dt, double t) {
  if (t <= 0.0) return truth.front();
  const double k = t / dt;
  const auto i = static_cast<std::size_t>(k);
  if (i + 1 >= truth.size()) return truth.back();
  const double f = k - static_cast<double>(i);
  const TruthSample& a = truth[i];
  const TruthSample& b = truth[i + 1];
  TruthSample s = a;
  s.t_s = t;
  s.pose.x_m = a.pose.x_m + f * (b.pose.x_m - a.pose.x_m);
  s.pose.y_m = a.pose.y_m + f * (b.pose.y_m - a.pose.y_m);
  s.theta_rad = a.theta_rad + f * (b.theta_rad - a.theta_rad);
  s.carried_rad = a.carried_rad + f * (b.carried_rad - a.carried_rad);
  s.pose.yaw_rad = wrapPi(s.theta_rad);
  s.s_m = a.s_m + f * (b.s_m - a.s_m);
  s.wheel_left_rad = a.wheel_left_rad + f * (b.wheel_left_rad - a.wheel_left_rad);
  s.wheel_right_rad = a.wheel_right_rad + f * (b.wheel_right_rad - a.wheel_right_rad);
  s.v_mps = b.v_mps;
  s.omega_radps = b.omega_radps;
  return s;
}

Eigen::Isometry3d robotPose3(const Pose2& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(p.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.x_m, p.y_m, 0.0);
  return T;
}

}  // namespace

CameraIntrinsics intrinsicsOf(const CameraSpec& c) {
  CameraIntrinsics k;
  k.width = c.width;
  k.height = c.height;
  k.fx = c.fx;
  k.fy = c.fy;
  k.cx = c.cx;
  k.cy = c.cy;
  k.distortion = c.distortion;
  return k;
}

RunDescription runDescriptionOf(const Scenario& sc, const Pose2& initial_pose) {
  RunDescription run;
  platform::SignMap& map = run.map;
  for (std::size_t i = 0; i < sc.signs.size(); ++i)
    map.signs.push_back({static_cast<int>(i), sc.signs[i].x_m, sc.signs[i].y_m, sc.signs[i].z_m,
                         sc.signs[i].yaw_rad});
  platform::CameraCalibration& calib = run.calib;
  calib.camera_name = "signloc_sim";
  calib.width = sc.camera.width;
  calib.height = sc.camera.height;
  calib.fx = sc.camera.fx;
  calib.fy = sc.camera.fy;
  calib.cx = sc.camera.cx;
  calib.cy = sc.camera.cy;
  calib.distortion = sc.camera.distortion;
  platform::RobotDescription& robot = run.robot;
  robot.wheel_radius_left_m = sc.robot.nominal_wheel_radius_m;
  robot.wheel_radius_right_m = sc.robot.nominal_wheel_radius_m;
  robot.track_width_m = sc.robot.nominal_track_width_m;
  robot.ticks_per_revolution = sc.robot.ticks_per_revolution;
  robot.odometry_v_sigma_mps = sc.robot.odometry_v_sigma_mps;
  robot.odometry_omega_sigma_radps = sc.robot.odometry_omega_sigma_radps;
  robot.visual_odometry_v_sigma_mps = sc.visual_odometry.v_sigma_mps;
  robot.visual_odometry_omega_sigma_radps = sc.visual_odometry.omega_sigma_radps;
  robot.camera_x_m = sc.camera.x_m;
  robot.camera_y_m = sc.camera.y_m;
  robot.camera_z_m = sc.camera.z_m;
  robot.camera_roll_rad = sc.camera.roll_rad;
  robot.camera_pitch_rad = sc.camera.pitch_rad;
  robot.camera_yaw_rad = sc.camera.yaw_rad;
  robot.initial_pose = initial_pose;
  const GroundCameraSpec& g = sc.ground_camera;
  if (g.enabled) {
    robot.has_ground_camera = true;
    robot.ground_width = g.width;
    robot.ground_height = g.height;
    robot.ground_fx = g.fx;
    robot.ground_fy = g.fy;
    robot.ground_cx = g.cx;
    robot.ground_cy = g.cy;
    robot.ground_x_m = g.x_m;
    robot.ground_y_m = g.y_m;
    robot.ground_height_m = g.height_m;
    robot.ground_yaw_rad = g.yaw_rad;
    robot.ground_height_sigma_m = g.bump_sigma_m;
  }
  return run;
}

Eigen::Isometry3d robotToCamera(const CameraSpec& c) {
  const Eigen::Matrix3d body = (Eigen::AngleAxisd(c.yaw_rad, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(c.pitch_rad, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(c.roll_rad, Eigen::Vector3d::UnitX()))
                                   .toRotationMatrix();
  Eigen::Matrix3d body_to_optical;  // columns: optical x (right), y (down), z (forward) in body
  body_to_optical << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = body * body_to_optical;
  T.translation() = Eigen::Vector3d(c.x_m, c.y_m, c.z_m);
  return T;
}

Eigen::Isometry3d signToMap(const SignPlacement& s) {
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(-std::sin(s.yaw_rad), std::cos(s.yaw_rad), 0.0);
  R.col(1) = Eigen::Vector3d::UnitZ();
  R.col(2) = Eigen::Vector3d(std::cos(s.yaw_rad), std::sin(s.yaw_rad), 0.0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(s.x_m, s.y_m, s.z_m);
  return T;
}

std::vector<SignInCamera> signsInView(const Scenario& sc, const Eigen::Isometry3d& T_map_cam) {
  std::vector<SignInCamera> out;
  const Eigen::Isometry3d T_cam_map = T_map_cam.inverse();
  const double half_fov_x =
      1.2 * std::max(sc.camera.cx, sc.camera.width - sc.camera.cx) / sc.camera.fx;
  const double half_fov_y =
      1.2 * std::max(sc.camera.cy, sc.camera.height - sc.camera.cy) / sc.camera.fy;
  for (std::size_t i = 0; i < sc.signs.size(); ++i) {
    const Eigen::Isometry3d T = T_cam_map * signToMap(sc.signs[i]);
    const Eigen::Vector3d t = T.translation();
    const double dist = t.norm();
    if (t.z() < 0.2 || dist > sc.camera.max_range_m) continue;
    if (std::fabs(t.x() / t.z()) > half_fov_x || std::fabs(t.y() / t.z()) > half_fov_y) continue;
    const Eigen::Vector3d cam_in_sign = -T.linear().transpose() * t;
    if (cam_in_sign.z() <= 0.0) continue;  // behind the sign
    SignInCamera s;
    s.sign_index = static_cast<int>(i);
    s.R_cam_sign = T.linear();
    s.t_cam_sign_m = t;
    s.distance_m = dist;
    s.view_angle_rad = std::acos(std::clamp(cam_in_sign.z() / cam_in_sign.norm(), -1.0, 1.0));
    if (s.view_angle_rad > 80.0 * kPi / 180.0) continue;  // seen edge-on
    out.push_back(s);
  }
  return out;
}

SimulationResult simulate(const Scenario& sc, std::uint64_t seed) {
  SimulationResult out;
  const double dt = 1.0 / sc.motion.sample_rate_hz;
  TrajectoryBuilder(sc, seed).run(&out);
  out.duration_s = out.truth.back().t_s;
  out.distance_m = out.truth.back().s_m;

  // Slip episodes: the fixed ones plus a Poisson process drawn from the seed.
  out.slip_episodes = sc.slip.episodes;
  if (sc.slip.random_rate_per_min > 0.0) {
    Rng rng(seed, kSlip);
    double t = 0.0;
    while (true) {
      t += rng.exponential(sc.slip.random_rate_per_min / 60.0);
      if (t >= out.duration_s) break;
      SlipEpisode e;
      e.start_s = t;
      e.duration_s = rng.uniform(sc.slip.random_min_duration_s, sc.slip.random_max_duration_s);
      const double main = rng.uniform(0.3, 1.0) * sc.slip.random_max_slip;
      const double other = rng.uniform(0.0, 0.2) * sc.slip.random_max_slip;
      const bool left = rng.uniform() < 0.5;
      e.left = left ? main : other;
      e.right = left ? other : main;
      out.slip_episodes.push_back(e);
    }
  }

  // Wheel angles: ground motion of each wheel / true radius, times (1 + slip).
  const RobotSpec& r = sc.robot;
  double phi_l = 0.0, phi_r = 0.0;
  for (std::size_t i = 1; i < out.truth.size(); ++i) {
    TruthSample& s = out.truth[i];
    const double t_mid = s.t_s - 0.5 * dt;
    double slip_l = 0.0, slip_r = 0.0;
    for (const SlipEpisode& e : out.slip_episodes) {
      if (t_mid >= e.start_s && t_mid < e.start_s + e.duration_s) {
        slip_l = std::max(slip_l, e.left);
        slip_r = std::max(slip_r, e.right);
      }
    }
    const double ds = out.truth[i].s_m - out.truth[i - 1].s_m;
    const double dtheta = (out.truth[i].theta_rad - out.truth[i].carried_rad) -
                          (out.truth[i - 1].theta_rad - out.truth[i - 1].carried_rad);
    phi_l += (ds - 0.5 * r.track_width_m * dtheta) / r.wheel_radius_left_m * (1.0 + slip_l);
    phi_r += (ds + 0.5 * r.track_width_m * dtheta) / r.wheel_radius_right_m * (1.0 + slip_r);
    s.wheel_left_rad = phi_l;
    s.wheel_right_rad = phi_r;
  }

  // Ground truth at its own rate.
  for (std::int64_t k = 0;; ++k) {
    const double t = static_cast<double>(k) / sc.groundtruth_rate_hz;
    if (t > out.duration_s + 1e-9) break;
    const TruthSample s = truthAt(out.truth, dt, t);
    out.groundtruth.push_back(
        platform::GroundTruthPose{toNs(t), s.pose.x_m, s.pose.y_m, 0.0, s.pose.yaw_rad});
  }

  // Wheel ticks: cumulative counts (floor toward -inf of the wheel angle in ticks).
  const double ticks_per_rad = static_cast<double>(r.ticks_per_revolution) / (2.0 * kPi);
  for (std::int64_t k = 0;; ++k) {
    const double t = static_cast<double>(k) / r.ticks_rate_hz;
    if (t > out.duration_s + 1e-9) break;
    const TruthSample s = truthAt(out.truth, dt, t);
    out.ticks.push_back(platform::WheelTicks{
        toNs(t), static_cast<std::int64_t>(std::floor(s.wheel_left_rad * ticks_per_rad)),
        static_cast<std::int64_t>(std::floor(s.wheel_right_rad * ticks_per_rad))});
  }

  // Visual odometry: true mean velocities over each interval, with noise; no slip.
  {
    const VisualOdometrySpec& vo = sc.visual_odometry;
    Rng rng(seed, kVo);
    const double period = 1.0 / vo.rate_hz;
    const double a = std::exp(-period / vo.bump_tau_s);
    double bump = vo.bump_fraction * rng.gaussian();
    TruthSample prev = truthAt(out.truth, dt, 0.0);
    for (std::int64_t k = 1;; ++k) {
      const double t = static_cast<double>(k) * period;
      if (t > out.duration_s + 1e-9) break;
      const TruthSample s = truthAt(out.truth, dt, t);
      bump = a * bump + vo.bump_fraction * std::sqrt(1.0 - a * a) * rng.gaussian();
      const double v = (s.s_m - prev.s_m) / period;
      const double w =
          ((s.theta_rad - s.carried_rad) - (prev.theta_rad - prev.carried_rad)) / period;
      platform::VisualOdometry m;
      m.stamp_ns = toNs(t);
      m.v_mps = v * (1.0 + bump) + vo.v_sigma_mps * rng.gaussian();
      m.omega_radps = w + vo.omega_sigma_radps * rng.gaussian();
      out.visual_odometry.push_back(m);
      prev = s;
    }
  }

  // Camera frames: camera pose and the signs it sees.
  const Eigen::Isometry3d T_robot_cam = robotToCamera(sc.camera);
  for (std::int64_t k = 0;; ++k) {
    const double t = static_cast<double>(k) / sc.camera.rate_hz;
    if (t > out.duration_s + 1e-9) break;
    const TruthSample s = truthAt(out.truth, dt, t);
    FrameSample f;
    f.stamp_ns = toNs(t);
    f.exposure_start_s = t;
    f.robot = s.pose;
    f.T_map_cam = robotPose3(s.pose) * T_robot_cam;
    f.signs = signsInView(sc, f.T_map_cam);
    out.frames.push_back(std::move(f));
  }
  if (sc.camera_defects.enabled)
    applyFrameTiming(sc.camera_defects, 1.0 / sc.camera.rate_hz, seed, &out.frames);

  // Ground camera frames: the true poses over each exposure, the bumping height, the lighting.
  const GroundCameraSpec& gc = sc.ground_camera;
  if (gc.enabled) {
    Rng rng(seed, kGround);
    const double period = 1.0 / gc.rate_hz;
    const double ab = std::exp(-period / gc.bump_tau_s), ag = std::exp(-period / gc.gain_tau_s);
    double bump = gc.bump_sigma_m * rng.gaussian(), gain = gc.gain_sigma * rng.gaussian();
    for (std::int64_t k = 0;; ++k) {
      const double t = static_cast<double>(k) * period;
      if (t > out.duration_s + 1e-9) break;
      bump = ab * bump + gc.bump_sigma_m * std::sqrt(1.0 - ab * ab) * rng.gaussian();
      gain = ag * gain + gc.gain_sigma * std::sqrt(1.0 - ag * ag) * rng.gaussian();
      GroundFrameSample g;
      g.stamp_ns = toNs(t);
      constexpr int kExposureSamples = 3;
      for (int j = 0; j < kExposureSamples; ++j)
        g.exposure_poses.push_back(
            truthAt(out.truth, dt, std::max(0.0, t - gc.exposure_s * j / (kExposureSamples - 1)))
                .pose);
      g.height_m = gc.height_m + bump;
      g.gain = std::max(0.2, 1.0 + gain);
      out.ground_frames.push_back(std::move(g));
    }
  }
  return out;
}

TruthSample truthAtTime(const Scenario& scenario, const SimulationResult& run, double t_s) {
  return truthAt(run.truth, 1.0 / scenario.motion.sample_rate_hz, t_s);
}

Eigen::Isometry3d cameraPoseAt(const Scenario& scenario, const SimulationResult& run, double t_s) {
  return robotPose3(truthAtTime(scenario, run, t_s).pose) * robotToCamera(scenario.camera);
}

Eigen::Vector2d projectPoint(const CameraIntrinsics& c, const Eigen::Vector3d& X) {
  const double x = X.x() / X.z(), y = X.y() / X.z();
  const double k1 = c.distortion[0], k2 = c.distortion[1], p1 = c.distortion[2],
               p2 = c.distortion[3], k3 = c.distortion[4];
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  return Eigen::Vector2d(c.fx * xd + c.cx, c.fy * yd + c.cy);
}

bool FlatGrayRenderer::render(const FrameRequest& request, MutableGrayView out,
                              std::string* error) {
  if (out.width != request.camera.width || out.height != request.camera.height) {
    *error = "frame buffer size differs from the camera's";
    return false;
  }
  for (int v = 0; v < out.height; ++v) std::fill(out.row(v), out.row(v) + out.width, level_);
  return true;
}

}  // namespace signloc::sim
