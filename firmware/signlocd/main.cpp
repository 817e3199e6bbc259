// `signlocd` — onboard daemon: one thread per sensor (camera, each wheel encoder) publishes
// time-stamped samples into lock-free queues; the main thread (the localization loop) consumes
// them in timestamp order, offers them to the recorder and prints a status line every
// status_period_s: rates, drops, capture latency (buffer timestamp -> loop), encoder counts.
// SIGTERM / SIGINT stop it cleanly (threads joined, streaming stopped, recorder flushed).
//
// The localizer itself (core detector + particle filter) is wired in by the integration of the
// core issues; until then the status line says so instead of printing an estimate.
#include <signal.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "signloc/build_config.hpp"
#include "signloc/platform/camera.hpp"
#include "signloc/platform/clock.hpp"
#include "signloc/platform/encoder.hpp"
#include "signloc/platform/onboard_config.hpp"
#include "signloc/platform/recorder.hpp"
#include "signloc/platform/sensor_threads.hpp"
#include "signloc/platform/v4l2_camera.hpp"
#include "signloc/profiling.hpp"
#ifdef SIGNLOC_HAVE_LIBCAMERA
#include "signloc/platform/libcamera_camera.hpp"
#endif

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
}

std::unique_ptr<Camera> makeCamera(CameraBackend backend, std::string& why_not) {
  why_not.clear();
  switch (backend) {
    case CameraBackend::kV4l2:
      return makeV4l2Camera();
    case CameraBackend::kLibcamera:
#ifdef SIGNLOC_HAVE_LIBCAMERA
      return makeLibcameraCamera();
#else
      why_not =
          "camera.backend libcamera: this build has no libcamera backend "
          "(SIGNLOC_WITH_LIBCAMERA=OFF)";
      return nullptr;
#endif
    case CameraBackend::kNone:
      return makeNullCamera();
  }
  return nullptr;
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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"signlocd " SIGNLOC_VERSION_STRING " — onboard localization daemon"};
  std::string config_path;
  double duration_s = 0.0;
  app.add_option("--config", config_path, "Onboard configuration (YAML)")->required();
  app.add_option("--duration-s", duration_s, "Stop after this many seconds (0 = until SIGTERM)")
      ->check(CLI::NonNegativeNumber);
  app.set_version_flag("--version", SIGNLOC_VERSION_STRING);
  CLI11_PARSE(app, argc, argv);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);

  OnboardConfig config;
  if (const DeviceStatus s = loadOnboardConfig(config_path, config); !s) {
    std::fprintf(stderr, "signlocd: %s\n", s.message.c_str());
    return 2;
  }
  installSignalHandlers();

  // ---- sensors (opened before any thread starts: failures are reported and fatal) ----------
  std::string why_not;
  std::unique_ptr<Camera> camera = makeCamera(config.camera.backend, why_not);
  if (!camera) {
    std::fprintf(stderr, "signlocd: %s: %s\n", config_path.c_str(), why_not.c_str());
    return 2;
  }
  if (DeviceStatus s = camera->open(config.camera.camera); !s || !(s = camera->start())) {
    std::fprintf(stderr, "signlocd: camera: %s\n", s.message.c_str());
    return 1;
  }
  std::printf("signlocd: camera: %s\n", camera->describe().c_str());
  auto pool = std::make_unique<FramePool>(static_cast<std::size_t>(config.camera.frame_pool),
                                          config.camera.camera.width, config.camera.camera.height);
  auto camera_thread = std::make_unique<CameraThread>("camera", 0, *camera, *pool);

  std::vector<EncoderState> encoders(config.encoders.size());
  for (std::size_t i = 0; i < encoders.size(); ++i) {
    const OnboardEncoder& oc = config.encoders[i];
    encoders[i].encoder =
        oc.backend == EncoderBackend::kGpiod ? makeGpiodEncoder() : makeNullEncoder();
    if (const DeviceStatus s = encoders[i].encoder->open(oc.encoder); !s) {
      std::fprintf(stderr, "signlocd: encoder %s\n", s.message.c_str());
      return 1;
    }
    encoders[i].ticks_per_metre = oc.ticks_per_metre;
    encoders[i].thread = std::make_unique<EncoderThread>(
        oc.encoder.name, static_cast<std::uint8_t>(i + 1), *encoders[i].encoder);
    std::printf("signlocd: encoder: %s\n", encoders[i].encoder->describe().c_str());
  }

  std::unique_ptr<Recorder> recorder = makeRecorder(config.recording);
  if (const DeviceStatus s = recorder->open(config.recording); !s) {
    std::fprintf(stderr, "signlocd: recording: %s\n", s.message.c_str());
    return 1;
  }
  std::printf("signlocd: recorder: %s\n", recorder->describe().c_str());

  // ---- threads -------------------------------------------------------------------------------
  TimeOrderedMerger merger(static_cast<std::int64_t>(config.merge_hold_ms * 1e6));
  (void)merger.addSource(&camera_thread->queue());
  camera_thread->start(config.camera.thread);
  for (std::size_t i = 0; i < encoders.size(); ++i) {
    (void)merger.addSource(&encoders[i].thread->queue());
    encoders[i].thread->start(config.encoders[i].thread);
  }
  // Scheduling messages appear once the threads applied their policy.
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  if (const std::string m = camera_thread->lastMessage(); !m.empty())
    std::printf("signlocd: warning: %s\n", m.c_str());
  for (EncoderState& e : encoders)
    if (const std::string m = e.thread->lastMessage(); !m.empty())
      std::printf("signlocd: warning: %s\n", m.c_str());

  // ---- localization loop -------------------------------------------------------------------
  signloc::PerfRegistry perf(&monotonicNs);
  signloc::PerfCounter* latency = perf.add("capture_latency", signloc::PerfKind::kElapsed);
  std::array<std::int64_t, signloc::PerfCounter::kWindow> scratch{};
  const std::int64_t t_start = monotonicNowNs();
  const auto period_ns = static_cast<std::int64_t>(config.status_period_s * 1e9);
  std::int64_t next_status = t_start + period_ns;
  std::uint64_t frames = 0, frames_at_last_status = 0, frame_drops = 0, recorded_frames = 0;
  std::int64_t last_status_ns = t_start;
  std::string last_camera_message;
  const int decimation = config.recording.enabled ? config.recording.frame_decimation : 0;

  while (g_stop_signal.load() == 0) {
    const std::int64_t now = monotonicNowNs();
    if (duration_s > 0.0 && now - t_start >= static_cast<std::int64_t>(duration_s * 1e9)) break;
    SensorSample s;
    bool any = false;
    while (merger.next(s, monotonicNowNs())) {
      any = true;
      if (s.kind == SampleKind::kFrame) {
        latency->record(monotonicNowNs() - s.t_ns);  // buffer timestamp -> localization input
        ++frames;
        frame_drops += s.dropped_before;
        const signloc::GrayView image = pool->view(s.slot);
        const bool keep = decimation > 0 && frames % static_cast<std::uint64_t>(decimation) == 0;
        if (keep) ++recorded_frames;
        (void)recorder->write(s, keep ? &image : nullptr);
        pool->release(s.slot);
      } else if (s.source >= 1 && s.source <= encoders.size()) {
        EncoderState& e = encoders[s.source - 1];
        e.ticks = s.ticks;
        e.edges = s.edges;
        e.glitches = s.glitches;
        (void)recorder->write(s, nullptr);
      }
    }
    if (now >= next_status) {
      const double dt_s = static_cast<double>(now - last_status_ns) / 1e9;
      const signloc::PerfStats ls = latency->stats(scratch);
      const CameraStats cs = camera->stats();
      std::printf(
          "status t=%.1fs camera %.1f fps frames=%llu dropped=%llu pool_full=%llu queue_full=%llu "
          "disconnects=%llu reopens=%llu latency_ms median=%.2f p99=%.2f max=%.2f",
          static_cast<double>(now - t_start) / 1e9,
          static_cast<double>(frames - frames_at_last_status) / dt_s,
          static_cast<unsigned long long>(frames), static_cast<unsigned long long>(cs.dropped),
          static_cast<unsigned long long>(camera_thread->stats().no_free_slot.load()),
          static_cast<unsigned long long>(camera_thread->stats().queue_full.load()),
          static_cast<unsigned long long>(cs.disconnects),
          static_cast<unsigned long long>(cs.reopens), static_cast<double>(ls.median_ns) / 1e6,
          static_cast<double>(ls.p99_ns) / 1e6, static_cast<double>(ls.max_ns) / 1e6);
      for (EncoderState& e : encoders) {
        std::printf(" | %s %.0f edges/s ticks=%lld glitches=%u", e.thread->name().c_str(),
                    static_cast<double>(e.edges - e.edges_at_last_status) / dt_s,
                    static_cast<long long>(e.ticks), e.glitches);
        if (e.ticks_per_metre > 0.0)
          std::printf(" dist=%.3fm", static_cast<double>(e.ticks) / e.ticks_per_metre);
        e.edges_at_last_status = e.edges;
      }
      std::printf(" | out_of_order=%llu | estimate: n/a (localizer not wired in this build)\n",
                  static_cast<unsigned long long>(merger.outOfOrder()));
      if (const std::string m = camera_thread->lastMessage(); m != last_camera_message) {
        if (!m.empty()) std::printf("signlocd: camera: %s\n", m.c_str());
        last_camera_message = m;
      }
      frames_at_last_status = frames;
      last_status_ns = now;
      next_status += period_ns;
      if (next_status < now) next_status = now + period_ns;
    }
    if (!any) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }

  // ---- shutdown ----------------------------------------------------------------------------
  const int sig = g_stop_signal.load();
  camera_thread->requestStop();
  for (EncoderState& e : encoders) e.thread->requestStop();
  camera_thread->join();
  for (EncoderState& e : encoders) e.thread->join();
  camera->stop();
  camera->close();
  for (EncoderState& e : encoders) e.encoder->close();
  const DeviceStatus flushed = recorder->flush();
  recorder->close();
  std::printf("signlocd: shutdown (%s) after %.1f s: %llu frames, %llu recorded%s\n",
              sig == SIGTERM  ? "SIGTERM"
              : sig == SIGINT ? "SIGINT"
                              : "duration reached",
              static_cast<double>(monotonicNowNs() - t_start) / 1e9,
              static_cast<unsigned long long>(frames),
              static_cast<unsigned long long>(recorded_frames),
              flushed ? "" : (", recorder flush failed: " + flushed.message).c_str());
  return flushed ? 0 : 1;
}
