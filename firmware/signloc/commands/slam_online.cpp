#include "slam_online.hpp"

#include <cmath>
#include <cstdio>
#include <vector>

#include "replay_common.hpp"
#include "signloc/platform/recording.hpp"
#include "signloc/sim/replay.hpp"

namespace signloc::tool {

namespace {

struct OnlineOptions {
  bool online = false;
  int particles = firmware::SlamMapperOptions{}.particles;
  std::uint64_t seed = 1;
  double noise_scale = firmware::SlamMapperOptions{}.noise_scale;
  double max_range_m = FastSlamConfig{}.max_range_m;
  bool proposal = FastSlamConfig{}.proposal;
  int proposal_min_observations = static_cast<int>(FastSlamConfig{}.proposal_min_observations);
  double turn_sigma = FastSlamConfig{}.sigma_yaw_per_sqrt_rad;
  double distance_sigma = FastSlamConfig{}.sigma_xy_per_sqrt_m;
  bool slip_allowance = firmware::SlamMapperOptions{}.slip_acceleration_allowance;
  double heading_bias_sigma = FastSlamConfig{}.sigma_heading_bias_rad_per_m;
  double turn_scale_sigma = FastSlamConfig{}.sigma_turn_scale;
  bool calibrate_odometry = firmware::SlamMapperOptions{}.calibrate_odometry;
  bool smooth = firmware::SlamMapperOptions{}.smooth;
  double smooth_max_range_m = firmware::SlamMapperOptions{}.smoother_max_range_m;
  double smooth_heading_sigma = SlamSmootherConfig{}.odom_heading_per_m_prior_sigma;
};
OnlineOptions g_online;

constexpr double kOnlineRadToDeg = 180.0 / 3.14159265358979323846;

}  // namespace

void addOnlineSlamOptions(CLI::App* cmd) {
  cmd->add_flag("--online", g_online.online,
                "Map with the core's online FastSLAM (signlocd's mode: slam) instead of the "
                "offline pose graph; --compare then checks 0.20 m / 3 deg");
  cmd->add_option("--particles", g_online.particles, "--online: particles (each with its map)")
      ->check(CLI::Range(1, static_cast<int>(limits::kMaxSlamParticles)));
  cmd->add_option("--seed", g_online.seed, "--online: random seed");
  cmd->add_option("--noise-scale", g_online.noise_scale,
                  "--online: prediction noise = robot.yaml's odometry sigmas x this")
      ->check(CLI::Range(0.01, 100.0));
  cmd->add_option("--max-range", g_online.max_range_m,
                  "--online: detections farther than this are not used, m")
      ->check(CLI::Range(0.5, 100.0));
  cmd->add_flag("--proposal,!--no-proposal", g_online.proposal,
                "--online: FastSLAM 2.0's proposal (a known sign corrects each particle's pose)");
  cmd->add_option("--proposal-min-observations", g_online.proposal_min_observations,
                  "--online: the proposal only for signs seen at least this often")
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--turn-sigma", g_online.turn_sigma,
                  "--online: prediction heading noise per sqrt(rad) turned, rad")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_flag("!--no-odometry-calibration", g_online.calibrate_odometry,
                "--online: predict with the raw wheel odometry (no online wheel-to-visual fit)");
  cmd->add_flag("--slip-allowance,!--no-slip-allowance", g_online.slip_allowance,
                "--online: the slip switch's acceleration allowance (turn starts and ends stay on "
                "the wheels)");
  cmd->add_option("--heading-bias-sigma", g_online.heading_bias_sigma,
                  "--online: spread of the particles' constant heading bias, rad per metre")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--turn-scale-sigma", g_online.turn_scale_sigma,
                  "--online: spread of the particles' constant turn-scale error")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_flag("--smooth,!--no-smooth", g_online.smooth,
                "--online: smooth the filter's map with the keyframe graph of the drive so far "
                "(on by default)");
  cmd->add_option("--smooth-heading-bias-sigma", g_online.smooth_heading_sigma,
                  "--online: estimate a heading error per metre with the map, this prior sigma "
                  "(rad/m; 0: held at 0)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--smooth-max-range", g_online.smooth_max_range_m,
                  "--online: detections farther than this stay out of the smoothing, m")
      ->check(CLI::Range(0.5, 100.0));
  cmd->add_option("--distance-sigma", g_online.distance_sigma,
                  "--online: prediction position noise per sqrt(m) driven, m")
      ->check(CLI::Range(0.0, 1.0));
}

bool onlineSlamRequested() {
  return g_online.online;
}

int runOnlineSlam(ToolContext& ctx, const std::string& log, const firmware::SlamMapperFiles& files,
                  const std::string& out_dir, platform::SignMap* map) {
  auto mapper = std::make_unique<firmware::SlamMapper>();
  firmware::SlamMapperOptions mo;
  mo.particles = g_online.particles;
  mo.seed = g_online.seed;
  mo.noise_scale = g_online.noise_scale;
  mo.slam.max_range_m = g_online.max_range_m;
  mo.slam.proposal = g_online.proposal;
  mo.slam.proposal_min_observations =
      static_cast<std::uint32_t>(g_online.proposal_min_observations);
  mo.slam.sigma_yaw_per_sqrt_rad = g_online.turn_sigma;
  mo.slam.sigma_xy_per_sqrt_m = g_online.distance_sigma;
  mo.slip_acceleration_allowance = g_online.slip_allowance;
  mo.slam.sigma_heading_bias_rad_per_m = g_online.heading_bias_sigma;
  mo.slam.sigma_turn_scale = g_online.turn_scale_sigma;
  mo.calibrate_odometry = g_online.calibrate_odometry;
  mo.smooth = g_online.smooth;
  mo.smoother_max_range_m = g_online.smooth_max_range_m;
  mo.smoother.odom_heading_per_m_prior_sigma = g_online.smooth_heading_sigma;
  std::string err = mapper->configure(files, mo, ctx.perf);
  platform::RecordingReader reader;
  if (err.empty()) {
    const platform::McapResult opened = reader.open(log);
    if (!opened.ok()) err = opened.error;
  }
  if (!err.empty()) {
    std::fprintf(stderr, "slam: %s\n", err.c_str());
    return kExitBadInput;
  }
  PerfCounter* c_frame = ctx.perf->add("slam.frame", PerfKind::kElapsed);
  std::vector<platform::StampedPose> trajectory;
  std::vector<double> detection_times_s;
  platform::RecordingEvent ev;
  double t_first_s = -1.0, t_last_s = 0.0;
  while (reader.next(&ev)) {
    const double t_s = static_cast<double>(ev.stamp_ns) * 1e-9;
    if (t_first_s < 0.0) t_first_s = t_s;
    t_last_s = std::max(t_last_s, t_s);
    const auto stamp = static_cast<std::int64_t>(ev.stamp_ns);
    if (ev.kind == platform::RecordingEvent::Kind::kWheelTicks) {
      if (mapper->onWheelTicks(static_cast<std::int64_t>(ev.ticks.stamp_ns), ev.ticks.left_ticks,
                               ev.ticks.right_ticks))
        trajectory.push_back({static_cast<double>(ev.ticks.stamp_ns) * 1e-9, mapper->pose()});
    } else if (ev.kind == platform::RecordingEvent::Kind::kVisualOdometry) {
      mapper->onVisualOdometry(static_cast<std::int64_t>(ev.vo.stamp_ns), ev.vo.v_mps,
                               ev.vo.omega_radps);
    } else if (ev.kind == platform::RecordingEvent::Kind::kFrame) {
      PerfScope scope(c_frame);
      if (mapper->onFrame(stamp, ev.frame.view()) > 0) detection_times_s.push_back(t_s);
    }
  }
  const std::vector<std::string> issues = reader.issues();
  for (const std::string& i : issues) std::fprintf(stderr, "slam: warning: %s\n", i.c_str());
  if (trajectory.empty()) {
    std::fprintf(stderr, "slam: %s: no wheel-tick interval could be integrated\n", log.c_str());
    return kExitBadInput;
  }
  *map = mapper->map();
  err = makeOutputDir(out_dir);
  if (err.empty()) err = platform::writeSignMap(out_dir + "/map.yaml", *map);
  if (err.empty()) err = platform::writeTum(out_dir + "/trajectory.tum", trajectory);
  if (err.empty()) {
    sim::Fig7Data fig;
    fig.title = "signloc slam --online: " + log;
    fig.paths.push_back({"online slam (particles' mean)", "#1f77b4", trajectory, false});
    fig.signs = map->signs;
    fig.detection_times_s = detection_times_s;
    fig.detection_path = 0;
    err = sim::writeFig7Svg(out_dir + "/fig7.svg", fig);
  }
  if (!err.empty()) {
    std::fprintf(stderr, "slam: %s\n", err.c_str());
    return kExitFailure;
  }
  const firmware::SlamMapperCounters& mc = mapper->counters();
  const FastSlamCounters& sc = mapper->slam().counters();
  std::printf(
      "slam --online: %s: %.1f s of drive, %zu frames, %zu sign detections (%zu P3P solutions not "
      "upright), %d particles x %zu signs max (%zu bytes of state)\n",
      log.c_str(), t_last_s - t_first_s, mc.frames, mc.detections, mc.rejected_solutions,
      g_online.particles, limits::kMaxSlamSigns,
      FastSlam::stateBytes(static_cast<std::size_t>(g_online.particles), limits::kMaxSlamSigns));
  std::printf(
      "  per particle x detection: %llu re-observations, %llu new signs, %llu tentative dropped, "
      "%llu overflowed; %llu poses drawn from the proposal; %llu resamples; %llu detections beyond "
      "%.1f m not used\n",
      static_cast<unsigned long long>(sc.associations),
      static_cast<unsigned long long>(sc.new_signs),
      static_cast<unsigned long long>(sc.dropped_tentative),
      static_cast<unsigned long long>(sc.sign_overflow),
      static_cast<unsigned long long>(sc.proposals),
      static_cast<unsigned long long>(sc.resamples),
      static_cast<unsigned long long>(sc.far_detections), g_online.max_range_m);
  const SlamSmootherCounters& gc = mapper->smoother().counters();
  if (g_online.smooth) {
    if (mapper->lastSmoothError().empty())
      std::printf(
          "  smoothed: %llu keyframes, %llu detections (%llu associated, %llu outside every "
          "sign's gate), %llu signs merged, %d Gauss-Newton iterations, cost %.1f; %zu bytes of "
          "graph\n",
          static_cast<unsigned long long>(gc.keyframes),
          static_cast<unsigned long long>(gc.observations),
          static_cast<unsigned long long>(gc.associated),
          static_cast<unsigned long long>(gc.unassociated),
          static_cast<unsigned long long>(gc.merged), gc.last_iterations, gc.last_cost,
          SlamSmoother::bytes());
    else
      std::printf("  not smoothed (the filter's map): %s\n", mapper->lastSmoothError().c_str());
  }
  for (const platform::MapSign& s : map->signs)
    std::printf(
        "  sign %d: x %.3f m, y %.3f m, z %.3f m, yaw %.2f deg, sigma %.3f m / %.2f deg, %lld "
        "observations\n",
        s.id, s.x_m, s.y_m, s.z_m, s.yaw_rad * kOnlineRadToDeg,
        std::sqrt(std::max(0.0, s.covariance[0] + s.covariance[4])),
        std::sqrt(std::max(0.0, s.covariance[8])) * kOnlineRadToDeg, static_cast<long long>(s.observations));
  std::printf("  wrote %s/{map.yaml,trajectory.tum,fig7.svg}\n", out_dir.c_str());
  return issues.empty() ? kExitOk : kExitFailure;
}

}  // namespace signloc::tool
