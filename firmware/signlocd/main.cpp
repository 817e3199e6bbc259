// `signlocd` — onboard daemon: one thread per sensor (each camera: cameras.hpp; each wheel
// encoder; visual odometry when replayed) publishes time-stamped samples into lock-free queues;
// the main thread (the localization loop) consumes them in timestamp order, feeds the localizer
// (the same pipeline as `signloc localize`: firmware/localizer), offers them to the recorder and
// prints a status line every status_period_s: per-camera rates and drops, capture latency
// (buffer timestamp -> loop), frame -> estimate latency, encoder counts and the current estimate
// (x, y, theta and their standard deviations). SIGTERM / SIGINT stop it cleanly (threads joined,
// streaming stopped, recorder flushed); with the replay backends it also stops at the end of the
// recording; a camera unavailable beyond its max_unavailable_s exits 3 (cameras.hpp).
#include <signal.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "cameras.hpp"
#include "config_reload.hpp"
#include "localizer.hpp"
#include "recorder_guard.hpp"
#include "sample_checks.hpp"
#include "service.hpp"
#include "slam_mode.hpp"
#include "signloc/build_config.hpp"
#include "signloc/platform/camera.hpp"
#include "signloc/platform/clock.hpp"
#include "signloc/platform/encoder.hpp"
#include "signloc/platform/onboard_config.hpp"
#include "signloc/platform/recorder.hpp"
#include "signloc/platform/replay_source.hpp"
#include "signloc/platform/sensor_threads.hpp"
#include "signloc/platform/v4l2_camera.hpp"
#include "signloc/profiling.hpp"
#include "live_server.hpp"

namespace {

using namespace signloc::platform;

std::atomic<int> g_stop_signal{0};
void onSignal(int sig) {
  g_stop_signal.store(sig);
}

void installSignalHandlers() {
  struct sigaction sa {};
  sa.sa_handler = onSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  signal(SIGXFSZ, SIG_IGN);  // a file-size limit fails the write (EFBIG) instead of killing
  signloc::firmware::ConfigReload::installHandler();
}

struct EncoderState {
  std::unique_ptr<Encoder> encoder;
  std::unique_ptr<EncoderThread> thread;
  double ticks_per_metre = 0.0;
  std::int64_t ticks = 0;
  std::uint64_t edges = 0, edges_at_last_status = 0;
  std::uint32_t glitches = 0;
};

std::int64_t monotonicNs() noexcept {
  return monotonicNowNs();
}

/// The wheel encoders publish separately (one sample per batch of edges); the localizer wants
/// both wheels' counts at one time. The latest counts are fed as one reading once the merged
/// stream has moved past their timestamp (every sample of that time has been seen: a replayed
/// recording's message is fed exactly as `signloc localize` feeds it), at most one reading per
/// wheel_period, and always before a frame so that the filter is predicted up to it.
class WheelReadings {
 public:
  explicit WheelReadings(std::int64_t period_ns) : period_ns_(period_ns) {}
  void onEncoder(std::int64_t t_ns, std::uint8_t source, std::int64_t ticks,
                 signloc::firmware::Localizer& loc) {
    if (pending_ && t_ns > t_ns_ && t_ns_ - fed_ns_ >= period_ns_) feed(loc);
    if (source == 1) left_ = ticks, seen_ |= 1u;
    if (source == 2) right_ = ticks, seen_ |= 2u;
    t_ns_ = std::max(t_ns_, t_ns);
    pending_ = true;
  }
  /// Before another kind of sample at t_ns: the readings up to it go first.
  void before(std::int64_t t_ns, signloc::firmware::Localizer& loc) {
    if (pending_ && t_ns >= t_ns_) feed(loc);
  }
  void finish(signloc::firmware::Localizer& loc) {
    if (pending_) feed(loc);
  }

 private:
  void feed(signloc::firmware::Localizer& loc) {
    // Only once both wheels reported: a count not yet seen is not 0 (a register need not start
    // at 0, and one that does would make the first interval a jump of its whole value).
    if (seen_ == 3u) (void)loc.onWheelTicks(t_ns_, left_, right_);
    fed_ns_ = t_ns_;
    pending_ = false;
  }
  std::int64_t period_ns_;
  std::int64_t left_ = 0, right_ = 0;
  unsigned seen_ = 0;  ///< bit 0: left reported, bit 1: right reported
  std::int64_t t_ns_ = INT64_MIN;
  std::int64_t fed_ns_ = INT64_MIN / 2;
  bool pending_ = false;
};

void printEstimate(const char* prefix, signloc::firmware::Localizer& loc, double t_s) {
  signloc::firmware::LocalizerEstimate e;
  if (!loc.estimateWithCovariance(&e)) {
    std::printf("%sestimate: none", prefix);
    return;
  }
  char residuals[320];  // not a std::string: the status line must not allocate
  loc.residuals().summary(residuals, sizeof residuals);
  std::printf(
      "%sestimate t=%.3fs x=%.3fm y=%.3fm theta=%.4frad sigma x=%.3fm y=%.3fm theta=%.4frad "
      "state=%s modes=%zu | residuals: %s",
      prefix, t_s, e.pose.x_m, e.pose.y_m, e.pose.yaw_rad,
      std::sqrt(std::max(0.0, e.covariance(0, 0))), std::sqrt(std::max(0.0, e.covariance(1, 1))),
      std::sqrt(std::max(0.0, e.covariance(2, 2))), signloc::firmware::toString(e.state), e.modes,
      residuals);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"signlocd " SIGNLOC_VERSION_STRING " — onboard localization daemon"};
  std::string config_path;
  double duration_s = 0.0;
  app.add_option("--config", config_path, "Onboard configuration (YAML)")->required();
  app.add_option("--duration-s", duration_s, "Stop after this many seconds (0 = until SIGTERM)")
      ->check(CLI::NonNegativeNumber);
  bool check_only = false;
  app.add_flag("--check", check_only,
               "Check the configuration (and the localization files), open no device, exit");
  app.set_version_flag("--version", SIGNLOC_VERSION_STRING);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help / --version exit 0; every usage error exits 2 (CLI11's own codes are 105, 106...).
    return app.exit(e) == 0 ? 0 : 2;
  }
  std::setvbuf(stdout, nullptr, _IOLBF, 0);

  OnboardConfig config;
  if (const DeviceStatus s = loadOnboardConfig(config_path, config); !s) {
    std::fprintf(stderr, "signlocd: %s\n", s.message.c_str());
    return 2;
  }
  installSignalHandlers();

  // ---- localizer (its files are checked before any device is opened) -----------------------
  std::unique_ptr<signloc::firmware::Localizer> localizer;
  signloc::PerfRegistry perf(&monotonicNs);
  std::unique_ptr<signloc::firmware::SlamMode> slam;  // localization.mode: slam (slam_mode.hpp)
  if (config.localization.enabled && config.localization.slam_mode) {
    slam = std::make_unique<signloc::firmware::SlamMode>();
    if (const std::string err = slam->configure(config.localization, &perf); !err.empty()) {
      std::fprintf(stderr, "signlocd: %s: localization: %s\n", config_path.c_str(), err.c_str());
      return 2;
    }
  }
  if (config.localization.enabled && !slam) {
    const OnboardLocalization& l = config.localization;
    signloc::firmware::LocalizerOptions lo;
    lo.seed = static_cast<std::uint64_t>(l.seed);
    lo.particles = l.particles;
    lo.frame_budget_ms = l.frame_budget_ms;
    lo.frame_budget_reserve_ms = l.frame_budget_reserve_ms;
    lo.noise_scale = l.noise_scale;
    lo.calibrate_odometry = l.odometry_calibration;
    lo.alpha_slow = l.alpha_slow;
    lo.alpha_fast = l.alpha_fast;
    lo.kidnap_sigma_m = l.kidnap_sigma_m;
    lo.inject_after_collapses = l.inject_after_collapses;
    lo.global_init = l.global_init;
    lo.has_region = l.has_region;
    lo.region = {l.region[0], l.region[1], l.region[2], l.region[3]};
    localizer = std::make_unique<signloc::firmware::Localizer>();
    const std::string err =
        localizer->configure({l.map, l.calib, l.robot, l.sign, l.weights}, lo, &perf);
    if (!err.empty()) {
      std::fprintf(stderr, "signlocd: %s: localization: %s\n", config_path.c_str(), err.c_str());
      return 2;
    }
    if (const std::string e =
            signloc::firmware::checkCamerasAgainstLocalizer(config, config_path, *localizer);
        !e.empty()) {
      std::fprintf(stderr, "signlocd: %s\n", e.c_str());
      return 2;
    }
    if (localizer->globalStart()) {
      const signloc::Region2& r = localizer->startRegion();
      std::printf("signlocd: localizer: %zu signs in %s, %d particles, global start over "
                  "[%.1f, %.1f] x [%.1f, %.1f] m\n",
                  localizer->map().signs.size(), l.map.c_str(), l.particles, r.min_x_m,
                  r.max_x_m, r.min_y_m, r.max_y_m);
    } else {
      std::printf("signlocd: localizer: %zu signs in %s, %d particles, start (%.3f, %.3f, %.3f)\n",
                  localizer->map().signs.size(), l.map.c_str(), l.particles,
                  localizer->robot().initial_pose.x_m, localizer->robot().initial_pose.y_m,
                  localizer->robot().initial_pose.yaw_rad);
    }
  }
  if (check_only) {
    std::printf("signlocd: %s: configuration ok%s\n", config_path.c_str(),
                localizer ? "" : " (no localization: section)");
    return 0;
  }
  std::shared_ptr<ReplayTimeline> replay;
  if (config.replay.present) {
    ReplayConfig rc;
    rc.path = config.replay.path;
    rc.speed = config.replay.speed;
    rc.loop = config.replay.loop;
    rc.faults = config.replay.faults;
    if (const DeviceStatus s = ReplayTimeline::create(rc, replay); !s) {
      std::fprintf(stderr, "signlocd: %s\n", s.message.c_str());
      return 1;
    }
  }

  // ---- sensors (opened before any thread starts: failures are reported and fatal) ----------
  signloc::firmware::CameraSet cameras;
  {
    int code = 1;
    if (const std::string e = cameras.open(config, config_path, replay, &code); !e.empty()) {
      std::fprintf(stderr, "signlocd: %s\n", e.c_str());
      return code;
    }
  }

  std::vector<EncoderState> encoders(config.encoders.size());
  for (std::size_t i = 0; i < encoders.size(); ++i) {
    const OnboardEncoder& oc = config.encoders[i];
    encoders[i].encoder = oc.backend == EncoderBackend::kGpiod ? makeGpiodEncoder()
                          : oc.backend == EncoderBackend::kReplay
                              ? makeReplayEncoder(replay, static_cast<int>(i))
                              : makeNullEncoder();
    if (const DeviceStatus s = encoders[i].encoder->open(oc.encoder); !s) {
      std::fprintf(stderr, "signlocd: encoder %s\n", s.message.c_str());
      return 1;
    }
    encoders[i].ticks_per_metre = oc.ticks_per_metre;
    encoders[i].thread = std::make_unique<EncoderThread>(
        oc.encoder.name, static_cast<std::uint8_t>(i + 1), *encoders[i].encoder);
    std::printf("signlocd: encoder: %s\n", encoders[i].encoder->describe().c_str());
  }

  std::unique_ptr<VisualOdometrySource> vo;
  std::unique_ptr<VisualOdometryThread> vo_thread;
  if (config.visual_odometry_replay) {
    vo = makeReplayVisualOdometry(replay);
    if (const DeviceStatus s = vo->open(); !s) {
      std::fprintf(stderr, "signlocd: visual odometry: %s\n", s.message.c_str());
      return 1;
    }
    vo_thread = std::make_unique<VisualOdometryThread>(
        "visual_odometry", static_cast<std::uint8_t>(encoders.size() + 1), *vo);
    std::printf("signlocd: %s\n", vo->describe().c_str());
  }

  // A recorder that cannot open (read-only or full disk) is reported; localization runs on.
  auto recorder = std::make_unique<signloc::firmware::GuardedRecorder>(
      makeRecorder(config.recording), config.recording.enabled);
  if (const DeviceStatus s = recorder->open(config.recording); !s)
    std::printf("signlocd: warning: recording: %s (not recording)\n", s.message.c_str());
  std::printf("signlocd: recorder: %s\n", recorder->describe().c_str());
  // Foxglove live stream (docs/foxglove.md): its own thread; the loop only offers snapshots.
  std::unique_ptr<signloc::foxglove::LiveStream> live;
  if (config.live_stream.enabled && !localizer) {
    std::fprintf(stderr, "signlocd: %s: live_stream: needs a localization: section in mode "
                 "localize (it streams the localizer's results)\n", config_path.c_str());
    return 1;
  }
  if (config.live_stream.enabled) {
    std::string err;
    live = signloc::foxglove::startLiveStream(config.live_stream, config.localization.calib,
                                              *localizer, &err);
    if (!live) {
      std::fprintf(stderr, "signlocd: %s: live_stream: %s\n", config_path.c_str(), err.c_str());
      return 1;
    }
    std::printf("signlocd: live stream: %s (foxglove.websocket.v1)\n", live->url().c_str());
    if (config.live_stream.wait_for_clients > 0) {  // the stream shows the run from its start
      std::printf("signlocd: live stream: waiting for %d subscribed clients\n",
                  config.live_stream.wait_for_clients);
      while (live->subscribedClients() < config.live_stream.wait_for_clients &&
             g_stop_signal.load() == 0)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      if (replay) replay->restartClock();
    }
  }

  // ---- threads -------------------------------------------------------------------------------
  TimeOrderedMerger merger(static_cast<std::int64_t>(config.merge_hold_ms * 1e6));
  if (localizer && localizer->hasGroundCamera()) {
    if (const std::string e = cameras.attachGroundOdometry(
            signloc::firmware::groundVoConfigOf(localizer->robot()), replay.get());
        !e.empty()) {
      std::fprintf(stderr, "signlocd: %s\n", e.c_str());
      return 2;
    }
  }
  cameras.start(merger);
  for (std::size_t i = 0; i < encoders.size(); ++i) {
    (void)merger.addSource(&encoders[i].thread->queue());
    encoders[i].thread->start(config.encoders[i].thread);
  }
  if (vo_thread) {
    (void)merger.addSource(&vo_thread->queue());
    vo_thread->start(ThreadPolicy{});
  }
  // Scheduling messages appear once the threads applied their policy.
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  cameras.printMessages("signlocd: warning: ");
  for (EncoderState& e : encoders)
    if (const std::string m = e.thread->lastMessage(); !m.empty())
      std::printf("signlocd: warning: %s\n", m.c_str());
  // Every buffer is allocated and every thread runs: lock the memory, then report ready.
  if (config.lock_memory) {
    const std::string m = signloc::firmware::lockMemory();
    if (m.empty())
      std::printf("signlocd: memory locked (mlockall)\n");
    else
      std::printf("signlocd: warning: %s\n", m.c_str());
  }
  signloc::firmware::ServiceNotifier service;
  std::printf("signlocd: %s\n", service.describe().c_str());
  service.ready("running: " + cameras.describe());
  // A sensor thread is alive when it finished a bounded wait (<= ~100 ms) within this time.
  constexpr std::int64_t kThreadStallNs = 1'000'000'000;
  const auto threadsAlive = [&](std::int64_t now_ns) {
    if (!cameras.alive(now_ns, kThreadStallNs)) return false;
    for (const EncoderState& e : encoders)
      if (!e.thread->alive(now_ns, kThreadStallNs)) return false;
    return !vo_thread || vo_thread->alive(now_ns, kThreadStallNs);
  };

  // ---- localization loop -------------------------------------------------------------------
  signloc::PerfCounter* latency = perf.add("capture_latency", signloc::PerfKind::kElapsed);
  // Buffer timestamp -> the estimate that includes the frame (capture latency + localizer).
  signloc::PerfCounter* estimate_latency =
      perf.add("estimate_latency", signloc::PerfKind::kElapsed);
  signloc::PerfCounter* frame_time = perf.add("localizer_frame", signloc::PerfKind::kElapsed);
  WheelReadings wheels(static_cast<std::int64_t>(config.localization.wheel_period_ms * 1e6));
  std::int64_t last_sensor_ns = 0;
  bool replay_ended = false;
  std::array<std::int64_t, signloc::PerfCounter::kWindow> scratch{};
  const std::int64_t t_start = monotonicNowNs();
  auto period_ns = static_cast<std::int64_t>(config.status_period_s * 1e9);
  std::int64_t next_status = t_start + period_ns;
  std::uint64_t frames = 0, frame_drops = 0, recorded_frames = 0;
  std::uint64_t vo_samples = 0, stale_frames = 0;
  auto max_frame_age_ns =
      static_cast<std::int64_t>(config.localization.max_frame_age_ms * 1e6);
  std::int64_t last_status_ns = t_start;
  int exit_code = 0;  // kExitCameraUnavailable when a camera stayed away too long
  int decimation = config.recording.enabled ? config.recording.frame_decimation : 0;
  signloc::firmware::SampleChecks checks(localizer ? localizer->robot().tick_counter_bits : 64);
  signloc::firmware::ConfigReload reload;

  while (g_stop_signal.load() == 0) {
    std::int64_t now = monotonicNowNs();
    service.feed(now, threadsAlive(now));
    checks.poll(now);
    if (signloc::firmware::ConfigReload::requested()) {
      std::printf("signlocd: %s\n", reload.apply(config_path, config).c_str());
      period_ns = static_cast<std::int64_t>(config.status_period_s * 1e9);
      max_frame_age_ns = static_cast<std::int64_t>(config.localization.max_frame_age_ms * 1e6);
      decimation = config.recording.enabled ? config.recording.frame_decimation : 0;
    }
    if (duration_s > 0.0 && now - t_start >= static_cast<std::int64_t>(duration_s * 1e9)) break;
    if (const std::string gone = cameras.unavailableTooLong(now); !gone.empty()) {
      std::fprintf(stderr, "signlocd: %s\n", gone.c_str());
      exit_code = signloc::firmware::kExitCameraUnavailable;
      break;
    }
    SensorSample s;
    bool any = false;
    while (merger.next(s, monotonicNowNs())) {
      any = true;
      if (!checks.accept(s, monotonicNowNs())) {  // a bad stamp or value: counted, dropped
        if (signloc::firmware::CameraUnit* c =
                s.kind == SampleKind::kFrame ? cameras.ofSample(s) : nullptr)
          c->pool->release(s.slot);
        continue;
      }
      const std::int64_t buffer_ns = s.t_ns;
      // The localizer and the recorder see sensor time: the board's clock live, the
      // recording's own time base when replaying (so a faster replay is not a faster robot).
      if (replay) s.t_ns = replay->sensorNs(s.t_ns);
      last_sensor_ns = s.t_ns;
      signloc::firmware::CameraUnit* cam =
          s.kind == SampleKind::kFrame ? cameras.ofSample(s) : nullptr;
      if (slam && (cam == nullptr || cam->config.role == CameraRole::kSigns)) {
        signloc::GrayView pixels{};  // read for frames only
        if (cam != nullptr) pixels = cam->pool->view(s.slot);
        slam->onSample(s, pixels);
      }
      if (cam != nullptr && cam->config.role == CameraRole::kGround) {
        ++cam->frames;  // no localizer: its visual odometry runs in the capture thread
        cam->pool->release(s.slot);
      } else if (cam != nullptr) {
        latency->record(monotonicNowNs() - buffer_ns);  // buffer timestamp -> localization input
        ++frames;
        ++cam->frames;
        frame_drops += s.dropped_before;
        const signloc::GrayView image = cam->pool->view(s.slot);
        if (localizer && monotonicNowNs() - buffer_ns > max_frame_age_ns) {
          ++stale_frames;  // the loop is behind: odometry first, this frame is not detected
        } else if (localizer) {
          wheels.before(s.t_ns, *localizer);
          const std::int64_t t0 = monotonicNowNs();
          (void)localizer->onFrame(s.t_ns, image,
                                   {s.t_ns, s.exposure_us, s.analogue_gain});
          const std::int64_t t1 = monotonicNowNs();
          frame_time->record(t1 - t0);
          estimate_latency->record(t1 - buffer_ns);
        }
        const bool keep = decimation > 0 && frames % static_cast<std::uint64_t>(decimation) == 0;
        if (keep) ++recorded_frames;
        (void)recorder->write(s, keep ? &image : nullptr);
        if (live)
          live->offerFrame(s.t_ns, image, localizer.get(), encoders.empty() ? 0 : encoders[0].ticks,
                           encoders.size() < 2 ? 0 : encoders[1].ticks);
        cam->pool->release(s.slot);
      } else if (s.kind == SampleKind::kVisualOdometry) {
        ++vo_samples;
        if (localizer) {
          wheels.before(s.t_ns, *localizer);
          localizer->onVisualOdometry(s.t_ns, s.v_mps, s.omega_radps);
        }
        (void)recorder->write(s, nullptr);
      } else if (s.kind == SampleKind::kEncoder && s.source >= 1 && s.source <= encoders.size()) {
        EncoderState& e = encoders[s.source - 1];
        e.ticks = s.ticks;
        e.edges = s.edges;
        e.glitches = s.glitches;
        if (localizer) wheels.onEncoder(s.t_ns, s.source, s.ticks, *localizer);
        (void)recorder->write(s, nullptr);
      }
      if (monotonicNowNs() >= next_status) break;  // a lagging loop still reports its status
    }
    // The end of a replay: every sensor played its last message and the queues are drained.
    if (replay && config.replay.stop_at_end && !any && replay->allFinished() &&
        now - replay->finishedNs() >
            static_cast<std::int64_t>(config.merge_hold_ms * 1e6) + 100'000'000) {
      replay_ended = true;
      break;
    }
    now = monotonicNowNs();
    if (now >= next_status) {
      const double dt_s = static_cast<double>(now - last_status_ns) / 1e9;
      const signloc::PerfStats ls = latency->stats(scratch);
      std::printf("status t=%.1fs ", static_cast<double>(now - t_start) / 1e9);
      cameras.printStatus(dt_s);
      std::printf(" | latency_ms median=%.2f p99=%.2f max=%.2f",
                  static_cast<double>(ls.median_ns) / 1e6, static_cast<double>(ls.p99_ns) / 1e6,
                  static_cast<double>(ls.max_ns) / 1e6);
      for (EncoderState& e : encoders) {
        std::printf(" | %s %.0f edges/s ticks=%lld glitches=%u queue_full=%llu",
                    e.thread->name().c_str(),
                    static_cast<double>(e.edges - e.edges_at_last_status) / dt_s,
                    static_cast<long long>(e.ticks), e.glitches,
                    static_cast<unsigned long long>(e.thread->stats().queue_full.load()));
        if (e.ticks_per_metre > 0.0)
          std::printf(" dist=%.3fm", static_cast<double>(e.ticks) / e.ticks_per_metre);
        e.edges_at_last_status = e.edges;
      }
      char checks_status[256], reload_status[96];  // stack buffers: the loop does not allocate
      checks.formatStatus(checks_status, sizeof checks_status);
      reload.formatStatus(reload_status, sizeof reload_status);
      std::printf(" | out_of_order=%llu%s%s%s",
                  static_cast<unsigned long long>(merger.outOfOrder()), checks_status,
                  recorder->status().c_str(), reload_status);
      if (service.watchdogEnabled())
        std::printf(" | watchdog pings=%llu withheld=%llu",
                    static_cast<unsigned long long>(service.pings()),
                    static_cast<unsigned long long>(service.withheld()));
      if (vo_thread || config.cameraOf(CameraRole::kGround) != nullptr)
        std::printf(" | visual_odometry %llu", static_cast<unsigned long long>(vo_samples));
      if (live) std::printf(" | %s", live->statusText().c_str());
      if (localizer) {
        const signloc::PerfStats fs = frame_time->stats(scratch);
        const signloc::PerfStats es = estimate_latency->stats(scratch);
        const signloc::firmware::LocalizerCounters& lc = localizer->counters();
        std::printf(
            " | localizer detections=%zu corrections=%zu stale_frames=%llu frame_ms median=%.1f "
            "max=%.1f buffer_to_estimate_ms median=%.1f p99=%.1f | ",
            lc.detections, lc.corrections, static_cast<unsigned long long>(stale_frames),
            static_cast<double>(fs.median_ns) / 1e6, static_cast<double>(fs.max_ns) / 1e6,
            static_cast<double>(es.median_ns) / 1e6, static_cast<double>(es.p99_ns) / 1e6);
        printEstimate("", *localizer, static_cast<double>(last_sensor_ns) / 1e9);
        std::printf("\n");
        if (const std::string w = localizer->takeWarning(); !w.empty()) {
          std::printf("signlocd: localizer: warning: %s\n", w.c_str());
          if (live) live->offerWarning(last_sensor_ns, w);
        }
      } else if (slam) {
        slam->printStatus();
      } else {
        std::printf(" | estimate: n/a (no localization: section in the configuration)\n");
      }
      if (const std::string m = recorder->takeNewError(); !m.empty())
        std::printf("signlocd: recording stopped: %s\n", m.c_str());
      cameras.printMessages("signlocd: ");
      last_status_ns = now;
      next_status += period_ns;
      if (next_status < now) next_status = now + period_ns;
    }
    if (!any) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }

  // ---- shutdown ----------------------------------------------------------------------------
  const int sig = g_stop_signal.load();
  service.stopping();
  if (live) std::printf("signlocd: %s\n", live->statusText().c_str());
  live.reset();
  for (EncoderState& e : encoders) e.thread->requestStop();
  if (vo_thread) vo_thread->requestStop();
  cameras.stop();
  for (EncoderState& e : encoders) e.thread->join();
  if (vo_thread) vo_thread->join();
  for (EncoderState& e : encoders) e.encoder->close();
  const DeviceStatus flushed = recorder->flush();
  recorder->close();
  std::printf("signlocd: final counters%s%s%s\n", checks.status().c_str(),
              recorder->status().c_str(), reload.status().c_str());
  {
    const signloc::PerfStats ls = latency->stats(scratch);
    const signloc::PerfStats es = estimate_latency->stats(scratch);
    std::printf(
        "signlocd: latency buffer timestamp -> loop: %llu frames, median %.2f ms p99 %.2f ms max "
        "%.2f ms (median/p99 of the last %zu); buffer -> estimate: median %.2f ms p99 %.2f ms "
        "max %.2f ms\n",
        static_cast<unsigned long long>(ls.count), static_cast<double>(ls.median_ns) / 1e6,
        static_cast<double>(ls.p99_ns) / 1e6, static_cast<double>(ls.max_ns) / 1e6,
        signloc::PerfCounter::kWindow, static_cast<double>(es.median_ns) / 1e6,
        static_cast<double>(es.p99_ns) / 1e6, static_cast<double>(es.max_ns) / 1e6);
  }
  if (localizer) {
    wheels.finish(*localizer);
    const signloc::firmware::LocalizerCounters& lc = localizer->counters();
    std::printf(
        "signlocd: localizer: %zu frames, %zu detections, %zu corrections, %zu wheel readings, "
        "%zu ground frames, %zu gave visual odometry\n",
        lc.frames, lc.detections, lc.corrections, lc.wheel_readings,
        lc.ground_frames + static_cast<std::size_t>(cameras.groundOdometryFrames()),
        lc.ground_vo_used + static_cast<std::size_t>(cameras.groundOdometryEstimates()));
    printEstimate("signlocd: final ", *localizer, static_cast<double>(last_sensor_ns) / 1e9);
    std::printf("\n");
  }
  const bool slam_written = !slam || slam->finish();
  std::printf("signlocd: shutdown (%s) after %.1f s: %llu frames, %llu recorded%s\n",
              sig == SIGTERM  ? "SIGTERM"
              : sig == SIGINT ? "SIGINT"
              : replay_ended  ? "end of replay"
              : exit_code != 0 ? "camera unavailable"
                              : "duration reached",
              static_cast<double>(monotonicNowNs() - t_start) / 1e9,
              static_cast<unsigned long long>(frames),
              static_cast<unsigned long long>(recorded_frames),
              flushed ? "" : (", recorder flush failed: " + flushed.message).c_str());
  return exit_code != 0 ? exit_code : flushed && slam_written ? 0 : 1;
}
