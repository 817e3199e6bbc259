// The onboard configuration of signlocd (`signlocd --config onboard.yaml`): which cameras and
// encoders to open, their threads' scheduling, status output and recording. Parsed strictly:
// unknown keys, wrong types and out-of-range values are errors naming the file, the key and
// the line (library target signloc::platform_config, yaml-cpp).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "signloc/platform/camera.hpp"
#include "signloc/platform/device_status.hpp"
#include "signloc/platform/encoder.hpp"
#include "signloc/platform/recorder.hpp"
#include "signloc/platform/replay_faults.hpp"
#include "signloc/platform/sensor_threads.hpp"

namespace signloc::platform {

/// kReplay: a recording played through the same threads (replay_source.hpp; `replay:` section).
enum class CameraBackend { kV4l2, kLibcamera, kNone, kReplay };
enum class EncoderBackend { kGpiod, kNone, kReplay };

/// What a camera's frames are for: kSigns = the sign detector (calib.yaml, robot.yaml's camera
/// extrinsics); kGround = the ground-facing visual odometry (robot.yaml's ground_camera).
enum class CameraRole { kSigns, kGround };
const char* toString(CameraRole role) noexcept;

/// One camera (`cameras:` list entry, or the single `camera:` section = one kSigns camera).
struct OnboardCamera {
  std::string name = "signs";  ///< unique; names the thread and the status-line group
  std::string key = "camera";  ///< where it was configured ("camera" or "cameras[i]"), for messages
  CameraRole role = CameraRole::kSigns;
  CameraBackend backend = CameraBackend::kV4l2;
  CameraConfig camera{};
  int frame_pool = 4;  ///< gray frame slots between the capture thread and the consumer
  ThreadPolicy thread{};
  /// A camera that stays unavailable (unplugged, or parked by the libcamera backend, which can
  /// only reopen in a new process) this long makes signlocd exit with status 3, so that the
  /// service manager restarts it (Restart=on-failure); seconds, 0 = wait forever.
  double max_unavailable_s = 0.0;
};

/// Most cameras signlocd runs (each has a capture thread and a frame pool).
inline constexpr std::size_t kMaxOnboardCameras = 4;

struct OnboardEncoder {
  EncoderBackend backend = EncoderBackend::kGpiod;
  EncoderConfig encoder{};
  double ticks_per_metre = 0.0;  ///< 0 = unknown (distance not reported)
  ThreadPolicy thread{};
};

/// `replay:` — the recording the replay backends play.
struct OnboardReplay {
  bool present = false;
  std::string path;         ///< relative paths: to the configuration file's directory
  double speed = 1.0;       ///< 1 = recorded pace
  bool stop_at_end = true;  ///< signlocd stops (exit 0) once the whole recording was played
  bool loop = false;        ///< play it again and again, as one endless drive (ReplayConfig::loop)
  /// `faults:` — sensor faults injected into the replay (tests; replay_faults.hpp).
  ReplayFaultPlan faults{};
};

/// `localization:` — the files of the pipeline (firmware/localizer) and its tuning. Relative
/// paths are resolved against the configuration file's directory. Absent = no localization.
struct OnboardLocalization {
  bool enabled = false;
  std::string map, calib, robot, sign, weights;  ///< all required when the section is present
  long long seed = 1;
  int particles = 1000;
  double noise_scale = 2.0;          ///< firmware::LocalizerOptions (the same defaults as localize)
  bool odometry_calibration = true;  ///< wheel odometry fitted online against visual odometry
  double alpha_slow = 0.05;          ///< augmented MCL (0 = off; else alpha_fast > alpha_slow)
  double alpha_fast = 0.5;
  /// Kidnap prior of the injection, m (0 = every pose the detection allows equally likely).
  double kidnap_sigma_m = 5.0;
  /// Inject only after this many consecutive collapsed detections (1 = Thrun's rule).
  int inject_after_collapses = 3;
  /// Start: "pose" (robot.yaml's initial_pose) or "global" (anywhere, any heading; also chosen
  /// when robot.yaml has no initial_pose). docs/global-localization.md.
  bool global_init = false;
  /// Global start region [x0, y0, x1, y1] in the map, m; absent = where the signs can be seen.
  bool has_region = false;
  double region[4] = {0.0, 0.0, 0.0, 0.0};
  /// Minimum interval between two wheel readings fed to the filter: the encoder threads publish
  /// per batch of edges (kHz when fast); the filter integrates at <= 1 / wheel_period.
  double wheel_period_ms = 10.0;
  /// A frame older than this (buffer timestamp -> loop) when the loop gets to it is not run
  /// through the detector (counted as stale): a loop that cannot keep up catches up instead of
  /// falling further behind until the sensor queues overflow and odometry is lost.
  double max_frame_age_ms = 500.0;
  /// Detector frame budget, ms: bounded work per stage (DetectorConfig::frame_budget_ms,
  /// docs/realtime.md); 0 = unbounded.
  double frame_budget_ms = 0.0;
  /// Under a frame budget, the time a verification step must leave before the deadline, ms
  /// (DetectorConfig::budget_reserve_ms): it pays detect()'s tail. Less than frame_budget_ms.
  double frame_budget_reserve_ms = 0.1;
  /// `mode: slam`: no map is read; the online SLAM (firmware/signlocd/slam_mode.hpp) builds it
  /// from robot.yaml's start pose and writes it to `map` (crash-safe) every map_period_s
  /// seconds of sensor time (0 = only at the end) and on SIGTERM / at the end of a replay.
  /// `particles` then defaults to 300 (at most limits::kMaxSlamParticles) and `noise_scale` to 1
  /// (firmware::SlamMapperOptions). Default: localize.
  bool slam_mode = false;
  double map_period_s = 10.0;
};

/// `live_stream:` — signlocd's Foxglove WebSocket server (docs/foxglove.md, "Live stream").
/// Needs the localization: section. Absent or enabled: false = no server, no cost.
struct OnboardLiveStream {
  bool enabled = false;
  std::string address = "127.0.0.1";  ///< listen address; loopback = this machine only
  int port = 8765;                    ///< TCP port (Foxglove's default); 0 = any free port
  /// Snapshots per second at most (one per camera frame at most): 0.1..100. The default keeps
  /// the stream's CPU within 2 % of the daemon's (docs/foxglove.md, figures).
  double rate_hz = 5.0;
  /// Snapshots per second that carry the camera image at most (its bytes and copies dominate
  /// the stream's cost): 0.1..100; above rate_hz = every snapshot.
  double image_rate_hz = 2.5;
  int image_downsample = 2;  ///< the image is sent at 1/N of its width and height: 1..16
  int max_particles = 200;   ///< particles per cloud message at most: 1..kMaxParticles
  /// Snapshots between the localization loop and the server thread (a full ring drops): 1..16.
  int queue_slots = 2;
  int max_clients = 4;  ///< further connections are refused: 1..64
  /// Unsent data per client above which it gets no new message (counted): 16..65536 KiB.
  int client_buffer_kib = 1024;
  /// The sensor threads (and a replay) start once this many clients subscribed to a channel:
  /// 0..max_clients, 0 = at once (a replay shown from its first frame; tests).
  int wait_for_clients = 0;
};

struct OnboardConfig {
  /// At least one; at most one kGround camera, and at most one kSigns camera when localizing or
  /// recording (one calibration, one /camera/image channel).
  std::vector<OnboardCamera> cameras{OnboardCamera{}};
  std::vector<OnboardEncoder> encoders;
  double status_period_s = 1.0;
  double merge_hold_ms =
      20.0;  ///< TimeOrderedMerger hold: how long a sample waits for silent sources
  RecorderConfig recording{};
  bool visual_odometry_replay = false;  ///< `visual_odometry: {backend: replay}`
  OnboardReplay replay{};
  OnboardLocalization localization{};
  OnboardLiveStream live_stream{};
  /// mlockall(MCL_CURRENT | MCL_FUTURE) once every device and thread is started, so the loop
  /// never waits on a page fault; not permitted (no CAP_IPC_LOCK / LimitMEMLOCK) is a warning.
  bool lock_memory = false;

  /// The first camera of `role`, or nullptr.
  const OnboardCamera* cameraOf(CameraRole role) const noexcept {
    for (const OnboardCamera& c : cameras)
      if (c.role == role) return &c;
    return nullptr;
  }
};

/// Parses YAML text; `name` (the file path) prefixes every message. `out` is unchanged on error.
DeviceStatus parseOnboardConfig(const std::string& text, const std::string& name,
                                OnboardConfig& out);
/// Reads and parses a file (-ENOENT etc. when it cannot be read).
DeviceStatus loadOnboardConfig(const std::string& path, OnboardConfig& out);

}  // namespace signloc::platform
