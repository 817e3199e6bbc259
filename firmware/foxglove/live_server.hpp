// signlocd's live stream (docs/foxglove.md, "Live stream"): a Foxglove WebSocket server
// (subprotocol foxglove.websocket.v1, https://github.com/foxglove/ws-protocol/blob/main/docs/spec.md)
// that streams the channels of `localize --mcap` (foxglove_messages.hpp) from the running
// localizer: the camera image (shrunk by image_downsample) with its annotations and calibration,
// the estimate, the decimated particle cloud, the detection rays, the transform tree, the map's
// signs and the log (an INFO line on subscription, then the localizer's warnings).
//
// Threads: the localization loop calls offerFrame() after a frame; it takes the localizer's
// estimate (Localizer::estimate on its own filter: the stream keeps no copy of the particles)
// and copies plain data (the frame shrunk by image_downsample at image_rate_hz, every k-th
// particle, the frame's detections, the wheel counts; each only while a channel needing it is
// subscribed) into a free slot of a fixed ring (`queue_slots`, allocated at start) or, when
// none is free, counts a drop: it never waits, never allocates and does nothing while no
// client subscribes. The server thread (SCHED_IDLE: it runs only when the sensor and filter
// threads leave a core idle) wakes when the next snapshot is due (the loop wakes nobody), takes
// the snapshots, encodes the channels (JSON; the image and the cloud CDR) and sends them with
// websocketpp over asio, as prepared messages from a small pool. A client whose unsent data exceeds
// client_buffer_bytes gets no new message until it has read (counted per client); so a client
// that stops reading costs at most that buffer (the socket's kernel send buffer is set to the
// same size).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "localizer.hpp"
#include "signloc/image.hpp"
#include "signloc/platform/onboard_config.hpp"
#include "signloc/platform/run_files.hpp"

namespace signloc::foxglove {

/// The channels the live server advertises.
inline constexpr std::size_t kLiveChannelCount = 9;

struct LiveStreamOptions {
  std::string address = "127.0.0.1";  ///< listen address (loopback: only this machine)
  int port = 8765;                    ///< TCP port; 0 = any free port (printed at start)
  double rate_hz = 5.0;               ///< at most this many snapshots per second
  double image_rate_hz = 2.5;         ///< of which carry the image at most (above rate_hz: all)
  int image_downsample = 2;           ///< the image is sent at 1/N of its width and height
  int max_particles = 200;            ///< particles per cloud message at most
  int queue_slots = 2;                ///< snapshots between the loop and the server thread
  int max_clients = 4;                ///< further connections are refused
  std::size_t client_buffer_bytes = 1 << 20;  ///< unsent bytes per client before drops
  double ray_lifetime_s = 0.5;
  double sign_size_m = 0.6;
};

/// What the server tells a subscriber once (the static scene) and needs to draw the rest.
struct LiveScene {
  std::vector<platform::MapSign> signs;
  platform::CameraCalibration calibration;
  platform::RobotDescription robot;  ///< wheel geometry of the "odom" dead reckoning
  RigidTransform robot_camera;       ///< T_RC, {C} optical
  std::string banner;  ///< the INFO line /log opens with (what the daemon runs)
};

/// Counters for signlocd's status line (cumulative).
struct LiveStreamStats {
  int clients = 0;
  std::uint64_t snapshots = 0;      ///< taken by offerFrame
  std::uint64_t image_snapshots = 0;  ///< of which carried the image
  std::uint64_t queue_drops = 0;    ///< offerFrame found no free slot
  std::uint64_t messages_sent = 0;  ///< data messages handed to a client's socket
  std::uint64_t client_drops = 0;   ///< data messages not sent: the client's buffer was full
  /// The largest backlog queued for a client, after a send (not counting the batch being
  /// written, which is at most as large: the whole backlog is below 2 x (limit + one snapshot)).
  std::size_t max_buffered_bytes = 0;
  /// The server thread's CPU time (CLOCK_THREAD_CPUTIME_ID), after its latest snapshot.
  std::int64_t server_cpu_ns = 0;
  /// The localization loop's CPU time in offerFrame: every 7th call timed, scaled to all.
  std::int64_t offer_ns = 0;
  /// Per channel (advertise order): the server thread's CPU time encoding and sending the
  /// messages of every 7th snapshot (channel_timed of them), and how many it encoded (once for
  /// every subscribed client).
  std::array<std::int64_t, kLiveChannelCount> channel_cpu_ns{};
  std::array<std::uint64_t, kLiveChannelCount> channel_timed{};
  std::array<std::uint64_t, kLiveChannelCount> channel_encoded{};
};

class LiveStream {
 public:
  /// Binds and starts the server thread; nullptr and *error (naming address:port) on failure.
  static std::unique_ptr<LiveStream> start(const LiveStreamOptions& options, const LiveScene& scene,
                                           std::string* error);
  ~LiveStream();  ///< stops the server thread (closing every connection) and joins it
  LiveStream(const LiveStream&) = delete;
  LiveStream& operator=(const LiveStream&) = delete;

  /// "ws://address:port" (the bound port when options.port was 0).
  std::string url() const;
  /// From the localization loop, after the frame at stamp_ns went through the localizer
  /// (`localizer`: configured, or null: image only). left/right: the wheels' cumulative counts.
  /// Copies only what a subscribed channel needs: the shrunk pixels for the image, the estimate
  /// (Localizer::estimate) for the estimate and /tf, every k-th particle for the cloud, the
  /// detections for annotations and rays.
  void offerFrame(std::int64_t stamp_ns, GrayView image, firmware::Localizer* localizer,
                  std::int64_t left_ticks, std::int64_t right_ticks);
  /// A foxglove.Log WARNING line (from the localization loop; dropped when the ring is full).
  void offerWarning(std::int64_t stamp_ns, const std::string& message);
  LiveStreamStats stats() const;
  /// Connected clients that subscribe to at least one channel (signlocd's wait_for_clients).
  int subscribedClients() const;
  /// "live clients=1 snapshots=... queue_drops=... sent=... client_drops=... max_buffered_kib=...
  /// images=... cpu_ms server=... loop=... us_per_msg /camera/image=... ..." (the channels encoded so far)
  std::string statusText() const;

 private:
  struct Impl;
  explicit LiveStream(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// signlocd's `live_stream:` section: calib.yaml (the calibration the scene shows) and the
/// localizer's map, robot and camera mounting make the scene. nullptr and *error on failure.
std::unique_ptr<LiveStream> startLiveStream(const platform::OnboardLiveStream& config,
                                            const std::string& calib_path,
                                            const firmware::Localizer& localizer,
                                            std::string* error);

}  // namespace signloc::foxglove
