#include "live_server.hpp"

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <map>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include "foxglove_cdr.hpp"
#include "foxglove_messages.hpp"
#include "signloc/platform/clock.hpp"
#include "signloc/platform/recording.hpp"
#include "signloc/sim/replay.hpp"

namespace signloc::foxglove {

namespace {

using Server = websocketpp::server<websocketpp::config::asio>;
using Hdl = websocketpp::connection_hdl;
using Json = nlohmann::json;

constexpr const char* kSubprotocol = "foxglove.websocket.v1";
constexpr std::uint8_t kOpMessageData = 0x01;  // binary: op, u32 subscription, u64 time, payload
/// The longest the server thread sleeps while it finds no new snapshot (the ring is lock-free:
/// the producer wakes nobody): half the snapshot period, within [5, 100] ms.
std::int64_t maxPollNs(double rate_hz) {
  return static_cast<std::int64_t>(std::clamp(0.5e9 / rate_hz, 5e6, 100e6));
}
/// One CPU-clock read (CLOCK_THREAD_CPUTIME_ID: a system call, ~1-5 us on a virtual machine)
/// per message of every kTimedEvery-th snapshot gives the per-channel figures; odd, so the
/// snapshots with and without the image are both sampled.
constexpr std::uint64_t kTimedEvery = 7;

std::int64_t threadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// The channels, in advertise order (channel id = index + 1).
enum Channel : std::size_t {
  kImage,
  kAnnotations,
  kCalibration,
  kEstimate,
  kParticles,
  kDetections,
  kTransforms,
  kSigns,
  kLog,
  kChannelCount
};
static_assert(kChannelCount == kLiveChannelCount, "live_server.hpp names the channel count");
struct ChannelInfo {
  const char* topic;
  const char* schema_name;
};
constexpr std::array<ChannelInfo, kChannelCount> kChannels = {{
    {platform::kTopicCameraImage, "sensor_msgs/msg/Image"},
    {"/camera/annotations", "foxglove.ImageAnnotations"},
    {"/camera/calibration", "foxglove.CameraCalibration"},
    {"/localization/estimate", "foxglove.PoseInFrame"},
    {"/localization/particles", kPosesInFrameRos2Name},
    {"/localization/detections", "foxglove.SceneUpdate"},
    {"/tf", "foxglove.FrameTransforms"},
    {"/map/signs", "foxglove.SceneUpdate"},
    {"/log", "foxglove.Log"},
}};

constexpr std::uint32_t bit(std::size_t channel) { return 1u << channel; }
/// The channels a frame snapshot feeds (the others are static or warnings).
constexpr std::uint32_t kFrameChannels = bit(kImage) | bit(kAnnotations) | bit(kEstimate) |
                                         bit(kParticles) | bit(kDetections) | bit(kTransforms);

/// One hand-over from the localization loop: plain data, capacities reserved at start. A part
/// is filled only when a channel that needs it had a subscriber at offerFrame (the has_* flags).
struct Snapshot {
  bool is_warning = false;
  std::int64_t stamp_ns = 0;
  std::int64_t claim_ns = 0;  ///< monotonic time offerFrame took the slot (0: a warning)
  bool image_turn = false;  ///< a snapshot at image_rate_hz: the image and its annotations
  bool has_image = false;
  int width = 0, height = 0;  ///< of the image shrunk by image_downsample
  std::vector<std::uint8_t> pixels;  ///< width x height, packed (capacity reserved at start)
  bool has_estimate = false;
  Pose2 estimate{};  ///< Localizer::estimate (refined mode) in {M}, computed by the loop
  bool has_cloud = false;
  std::vector<Pose2> cloud;  ///< every k-th particle, at most max_particles (reserved at start)
  bool has_detections = false;
  std::array<Detection, limits::kMaxDetectionsPerFrame> detections{};
  std::size_t detection_count = 0;
  std::int64_t left_ticks = 0, right_ticks = 0;
  std::array<char, 512> warning{};
};

/// The d x d block means of `in` (width and height in / d, rounded down), packed into `out`
/// (room for them). d = 1: the rows copied.
void downsample(const GrayView& in, int d, std::uint8_t* out) {
  const int w = in.width / d, h = in.height / d;
  if (d == 1) {
    for (int y = 0; y < h; ++y)
      std::memcpy(out + static_cast<std::ptrdiff_t>(y) * w, in.row(y), static_cast<std::size_t>(w));
    return;
  }
  if (d == 2) {  // the default: each pixel pair read as one 16-bit word (contiguous loads the
                 // compiler vectorizes; the sum of its two bytes is the same in either order)
    for (int y = 0; y < h; ++y) {
      const std::uint8_t* r0 = in.row(2 * y);
      const std::uint8_t* r1 = in.row(2 * y + 1);
      std::uint8_t* o = out + static_cast<std::ptrdiff_t>(y) * w;
      for (int x = 0; x < w; ++x) {
        std::uint16_t a = 0, b = 0;
        std::memcpy(&a, r0 + 2 * x, 2);
        std::memcpy(&b, r1 + 2 * x, 2);
        o[x] = static_cast<std::uint8_t>(((a & 0xffu) + (a >> 8) + (b & 0xffu) + (b >> 8) + 2u) >> 2);
      }
    }
    return;
  }
  const int area = d * d;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      int sum = 0;
      for (int dy = 0; dy < d; ++dy) {
        const std::uint8_t* row = in.row(y * d + dy) + x * d;
        for (int dx = 0; dx < d; ++dx) sum += row[dx];
      }
      out[static_cast<std::ptrdiff_t>(y) * w + x] = static_cast<std::uint8_t>((sum + area / 2) / area);
    }
}

}  // namespace

struct LiveStream::Impl {
  LiveStreamOptions options;
  LiveScene scene;
  asio::io_context io;
  Server server;
  asio::steady_timer timer{io};
  std::thread thread;
  std::atomic<bool> finished{false};
  std::string url;

  // ---- the ring (single producer: the localization loop; single consumer: the server) ----
  std::vector<Snapshot> slots;
  std::atomic<std::uint64_t> head{0}, tail{0};
  std::int64_t last_offer_ns = INT64_MIN / 2;
  std::int64_t period_ns = 0;
  std::int64_t last_image_ns = INT64_MIN / 2;
  std::int64_t image_period_ns = 0;
  std::int64_t last_claim_ns = 0;  ///< monotonic time of the latest claim (the loop's)
  std::int64_t max_poll_ns = 100'000'000;  ///< maxPollNs(rate_hz)
  std::int64_t retry_ns = 0;  ///< the server's next sleep while no snapshot comes (doubles)
  /// Bit c set = some client subscribes to channel c (kept by the server thread): offerFrame
  /// copies only what a subscribed channel needs, and nothing while no per-frame one is set.
  std::atomic<std::uint32_t> wanted{0};

  // ---- counters ----
  std::atomic<int> clients_count{0};
  std::atomic<int> subscribed_count{0};  ///< clients with at least one subscription
  std::atomic<std::uint64_t> snapshots{0}, image_snapshots{0}, queue_drops{0}, sent{0},
      client_drops{0};
  std::atomic<std::size_t> max_buffered{0};
  std::atomic<std::int64_t> server_cpu_ns{0};  ///< the server thread's CPU time so far
  /// Server-thread CPU time per channel (encoding + sending) over its channel_timed messages
  /// (those of every kTimedEvery-th snapshot), and its messages encoded.
  std::array<std::atomic<std::int64_t>, kChannelCount> channel_cpu_ns{};
  std::array<std::atomic<std::uint64_t>, kChannelCount> channel_encoded{};
  /// offerFrame's CPU time (the loop's share): measured on every kTimedEvery-th snapshot,
  /// offer_ns = their sum x offers / timed_offers.
  std::int64_t timed_offer_ns = 0;
  std::uint64_t offers = 0, timed_offers = 0;
  std::atomic<std::int64_t> offer_ns{0};
  std::array<std::atomic<std::uint64_t>, kChannelCount> channel_timed{};  ///< messages timed

  // ---- server thread only ----
  struct Client {
    std::map<std::uint32_t, std::size_t> channel_of;       ///< subscription id -> channel
    std::array<std::int64_t, kChannelCount> subscription;  ///< channel -> id, -1 = none
  };
  std::map<Hdl, Client, std::owner_less<Hdl>> clients;
  JsonWriter json;
  std::array<std::vector<Server::message_ptr>, kChannelCount> message_pool;  ///< takeMessage
  std::vector<std::uint8_t> binary;  ///< a CDR message being encoded
  std::string image_schema;
  std::uint64_t latest_stamp_ns = 0;
  std::int64_t mark_ns = 0;  ///< this thread's CPU clock after the latest charge()
  std::uint64_t published = 0;  ///< snapshots published
  bool timed = false;  ///< this snapshot's messages are timed (every kTimedEvery-th)
  bool have_ticks = false;
  platform::WheelTicks last_ticks{};
  Pose2 odom_robot{};

  // ---------------------------------------------------------------------------------------
  /// A binary message of `channel` free for reuse (no queue holds it any more), or a new one:
  /// the pool keeps at most kPooledPerChannel per channel, so in steady state a snapshot
  /// allocates no message and its payload is copied once, into place (websocketpp sends a
  /// prepared message as it is: no copy for framing).
  static constexpr std::size_t kPooledPerChannel = 4;
  Server::message_ptr takeMessage(std::size_t channel) {
    std::vector<Server::message_ptr>& pool = message_pool[channel];
    for (const Server::message_ptr& m : pool)
      if (m.use_count() == 1) return m;
    auto m = std::make_shared<Server::message_ptr::element_type>(
        Server::message_ptr::element_type::con_msg_man_ptr(), websocketpp::frame::opcode::binary);
    if (pool.size() < kPooledPerChannel) pool.push_back(m);
    return m;
  }
  /// Sends `channel`'s message to client c (when it subscribes and its backlog is below the
  /// limit): op 1, u32 subscription id, u64 stamp, then the body_size bytes that
  /// fill(std::uint8_t*) writes.
  template <typename Fill>
  void send(Hdl hdl, Client& c, std::size_t channel, std::uint64_t stamp_ns, std::size_t body_size,
            Fill fill) {
    const std::int64_t sub = c.subscription[channel];
    if (sub < 0) return;
    websocketpp::lib::error_code ec;
    const Server::connection_ptr con = server.get_con_from_hdl(hdl, ec);
    if (ec || !con) return;
    if (con->get_buffered_amount() > options.client_buffer_bytes) {
      client_drops.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    const Server::message_ptr msg = takeMessage(channel);
    std::string& payload = msg->get_raw_payload();
    payload.resize(13 + body_size);
    auto* p = reinterpret_cast<std::uint8_t*>(&payload[0]);
    p[0] = kOpMessageData;
    const auto id = static_cast<std::uint32_t>(sub);
    for (int i = 0; i < 4; ++i) p[1 + i] = static_cast<std::uint8_t>((id >> (8 * i)) & 0xffu);
    for (int i = 0; i < 8; ++i) p[5 + i] = static_cast<std::uint8_t>((stamp_ns >> (8 * i)) & 0xffu);
    fill(p + 13);
    namespace frame = websocketpp::frame;
    msg->set_header(frame::prepare_header(frame::basic_header(frame::opcode::binary, payload.size(),
                                                              true, false),
                                          frame::extended_header(payload.size())));
    msg->set_prepared(true);
    if (con->send(msg)) return;  // not open (closing)
    sent.fetch_add(1, std::memory_order_relaxed);
    const std::size_t buffered = con->get_buffered_amount();
    if (buffered > max_buffered.load(std::memory_order_relaxed))
      max_buffered.store(buffered, std::memory_order_relaxed);
  }
  void sendBytes(Hdl hdl, Client& c, std::size_t channel, std::uint64_t stamp_ns, const void* data,
                 std::size_t size) {
    send(hdl, c, channel, stamp_ns, size, [&](std::uint8_t* out) { std::memcpy(out, data, size); });
  }
  void sendJson(Hdl hdl, Client& c, std::size_t channel, std::uint64_t stamp_ns) {
    sendBytes(hdl, c, channel, stamp_ns, json.str().data(), json.str().size());
  }
  /// Encodes `channel`'s message once (`encode` fills json) for every client subscribed to it.
  template <typename Encode>
  void broadcastJson(std::size_t channel, std::uint64_t stamp_ns, Encode encode) {
    if ((wanted.load(std::memory_order_relaxed) & bit(channel)) == 0) return;
    encode();
    for (auto& [hdl, c] : clients) sendJson(hdl, c, channel, stamp_ns);
    account(channel);
  }
  /// Counts `channel`'s message; in a timed snapshot the CPU time since mark_ns goes to it.
  void account(std::size_t channel) {
    channel_encoded[channel].fetch_add(1, std::memory_order_relaxed);
    if (!timed) return;
    const std::int64_t now = threadCpuNs();
    channel_cpu_ns[channel].fetch_add(now - mark_ns, std::memory_order_relaxed);
    channel_timed[channel].fetch_add(1, std::memory_order_relaxed);
    mark_ns = now;
  }
  void updateWanted() {
    std::uint32_t mask = 0;
    int subscribed = 0;
    for (const auto& kv : clients) {
      std::uint32_t own = 0;
      for (std::size_t ch = 0; ch < kChannelCount; ++ch)
        if (kv.second.subscription[ch] >= 0) own |= 1u << ch;
      mask |= own;
      subscribed += own != 0 ? 1 : 0;
    }
    wanted.store(mask, std::memory_order_relaxed);
    subscribed_count.store(subscribed, std::memory_order_relaxed);
  }

  void status(Hdl hdl, int level, const std::string& message) {
    const Json j = {{"op", "status"}, {"level", level}, {"message", message}};
    websocketpp::lib::error_code ec;
    server.send(hdl, j.dump(), websocketpp::frame::opcode::text, ec);
  }

  void onOpen(Hdl hdl) {
    websocketpp::lib::error_code e;
    if (const Server::connection_ptr con = server.get_con_from_hdl(hdl, e); !e && con) {
      // The kernel's share of a stalled client's backlog is bounded like ours (Linux doubles
      // the value for its bookkeeping); without it, autotuning lets it grow to tcp_wmem's max.
      asio::error_code ec;
      con->get_socket().set_option(
          asio::socket_base::send_buffer_size(static_cast<int>(
              std::min<std::size_t>(options.client_buffer_bytes, std::size_t{1} << 30))),
          ec);
      con->get_socket().set_option(asio::ip::tcp::no_delay(true), ec);
    }
    Client c;
    c.subscription.fill(-1);
    clients.emplace(hdl, c);
    clients_count.store(static_cast<int>(clients.size()));
    Json info = {{"op", "serverInfo"},
                 {"name", "signlocd"},
                 {"capabilities", Json::array()},
                 {"metadata", Json::object()},
                 {"sessionId", std::to_string(platform::monotonicNowNs())}};
    Json channels = Json::array();
    for (std::size_t i = 0; i < kChannelCount; ++i) {
      const bool cdr = i == kImage || i == kParticles;
      channels.push_back({{"id", i + 1},
                          {"topic", kChannels[i].topic},
                          {"encoding", cdr ? "cdr" : "json"},
                          {"schemaName", kChannels[i].schema_name},
                          {"schema", i == kImage       ? image_schema
                                     : i == kParticles ? posesInFrameSchemaRos2msg()
                                                       : schemaJson(kChannels[i].schema_name)},
                          {"schemaEncoding", cdr ? "ros2msg" : "jsonschema"}});
    }
    const Json advertise = {{"op", "advertise"}, {"channels", channels}};
    websocketpp::lib::error_code ec;
    server.send(hdl, info.dump(), websocketpp::frame::opcode::text, ec);
    if (!ec) server.send(hdl, advertise.dump(), websocketpp::frame::opcode::text, ec);
  }

  void onClose(Hdl hdl) {
    const auto it = clients.find(hdl);
    if (it == clients.end()) return;
    clients.erase(it);
    updateWanted();
    clients_count.store(static_cast<int>(clients.size()));
  }

  /// The static scene, at once, to a new subscriber of its channel.
  void sendStatic(Hdl hdl, Client& c, std::size_t channel) {
    if (channel == kSigns) {
      signsSceneMessage(json, latest_stamp_ns, scene.signs, options.sign_size_m);
      sendJson(hdl, c, kSigns, latest_stamp_ns);
    } else if (channel == kTransforms) {
      signTransformsMessage(json, latest_stamp_ns, scene.signs);
      sendJson(hdl, c, kTransforms, latest_stamp_ns);
    } else if (channel == kLog) {
      logMessage(json, latest_stamp_ns, LogLevel::kInfo, scene.banner, "signlocd");
      sendJson(hdl, c, kLog, latest_stamp_ns);
    } else if (channel == kCalibration) {
      calibrationMessage(json, latest_stamp_ns, scene.calibration, options.image_downsample);
      sendJson(hdl, c, kCalibration, latest_stamp_ns);
    }
  }

  void onMessage(Hdl hdl, const Server::message_ptr& msg) {
    const auto it = clients.find(hdl);
    if (it == clients.end()) return;
    Client& c = it->second;
    if (msg->get_opcode() != websocketpp::frame::opcode::text) {
      status(hdl, 2, "signlocd accepts no binary client messages (no clientPublish capability)");
      return;
    }
    const Json j = Json::parse(msg->get_payload(), nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("op") || !j["op"].is_string()) {
      status(hdl, 2, "not a JSON object with a string \"op\"");
      return;
    }
    const std::string op = j["op"].get<std::string>();
    if (op == "subscribe" && j.contains("subscriptions") && j["subscriptions"].is_array()) {
      for (const Json& s : j["subscriptions"]) {
        if (!s.is_object() || !s.contains("id") || !s.contains("channelId") ||
            !s["id"].is_number_unsigned() || !s["channelId"].is_number_unsigned()) {
          status(hdl, 2, "subscribe: each subscription needs unsigned \"id\" and \"channelId\"");
          continue;
        }
        const auto id = s["id"].get<std::uint64_t>();
        const auto channel_id = s["channelId"].get<std::uint64_t>();
        if (id > UINT32_MAX || channel_id < 1 || channel_id > kChannelCount) {
          status(hdl, 2, "subscribe: unknown channel " + std::to_string(channel_id));
          continue;
        }
        const std::size_t ch = static_cast<std::size_t>(channel_id - 1);
        if (c.channel_of.count(static_cast<std::uint32_t>(id)) != 0 || c.subscription[ch] >= 0) {
          status(hdl, 2, "subscribe: subscription id or channel already in use");
          continue;
        }
        c.channel_of[static_cast<std::uint32_t>(id)] = ch;
        c.subscription[ch] = static_cast<std::int64_t>(id);
        updateWanted();
        sendStatic(hdl, c, ch);
      }
    } else if (op == "unsubscribe" && j.contains("subscriptionIds") &&
               j["subscriptionIds"].is_array()) {
      for (const Json& s : j["subscriptionIds"]) {
        if (!s.is_number_unsigned()) continue;
        const auto f = c.channel_of.find(static_cast<std::uint32_t>(s.get<std::uint64_t>()));
        if (f == c.channel_of.end()) continue;
        c.subscription[f->second] = -1;
        c.channel_of.erase(f);
        updateWanted();
      }
    } else {
      status(hdl, 1, "unsupported op '" + op + "' (signlocd serves subscribe / unsubscribe)");
    }
  }

  // ---------------------------------------------------------------------------------------
  void publish(const Snapshot& s) {
    const auto stamp = static_cast<std::uint64_t>(std::max<std::int64_t>(0, s.stamp_ns));
    latest_stamp_ns = stamp;
    timed = published++ % kTimedEvery == 0;
    if (timed) mark_ns = threadCpuNs();
    if (s.is_warning) {
      broadcastJson(kLog, stamp, [&] {
        logMessage(json, stamp, LogLevel::kWarning, s.warning.data(), "signlocd");
      });
      return;
    }
    // "odom": the dead reckoning of the counts, at the snapshots' pace.
    platform::WheelTicks ticks{stamp, s.left_ticks, s.right_ticks};
    if (have_ticks) odom_robot = sim::advanceDeadReckoning(odom_robot, last_ticks, ticks, scene.robot);
    last_ticks = ticks;
    have_ticks = true;

    if (s.has_detections) {
      if (s.image_turn)  // with the image they are drawn on (the Image panel pairs by stamp)
        broadcastJson(kAnnotations, stamp, [&] {
          annotationsMessage(json, stamp, s.detections.data(), s.detection_count,
                             options.image_downsample);
        });
      if (s.detection_count > 0)
        broadcastJson(kDetections, stamp, [&] {
          raysMessage(json, stamp, s.detections.data(), s.detection_count, options.ray_lifetime_s);
        });
    }
    if (s.has_estimate) {
      broadcastJson(kEstimate, stamp, [&] { poseInFrameMessage(json, stamp, s.estimate); });
      broadcastJson(kTransforms, stamp, [&] {
        robotTransformsMessage(json, stamp, s.estimate, odom_robot, scene.robot_camera);
      });
    }
    if (s.has_cloud && (wanted.load(std::memory_order_relaxed) & bit(kParticles)) != 0) {
      posesInFrameCdr(&binary, stamp, kMapFrame, s.cloud.data(), s.cloud.size());
      for (auto& [hdl, c] : clients) sendBytes(hdl, c, kParticles, stamp, binary.data(), binary.size());
      account(kParticles);
    }
    // The image last: the small messages go out even when it takes a client's buffer past the
    // limit, and the next snapshot's image waits until the client has read this one.
    if (s.has_image && (wanted.load(std::memory_order_relaxed) & bit(kImage)) != 0) {
      const std::vector<std::uint8_t> cdr =
          platform::encodeImageCdr(stamp, GrayView(s.pixels.data(), s.width, s.height), kCameraFrame);
      for (auto& [hdl, c] : clients) sendBytes(hdl, c, kImage, stamp, cdr.data(), cdr.size());
      account(kImage);
    }
  }

  /// Publishes the new snapshots, then sleeps until the next one is due: a period after the
  /// latest one's claim, plus a tenth (the camera's frames and the loop's work jitter it); when
  /// none came, a tenth of the period, doubling up to max_poll_ns. So a wake-up mostly finds one.
  void poll() {
    std::uint64_t t = tail.load(std::memory_order_relaxed);
    std::int64_t latest_claim_ns = 0;
    const bool any = t < head.load(std::memory_order_acquire);
    while (t < head.load(std::memory_order_acquire)) {
      const Snapshot& s = slots[t % slots.size()];
      publish(s);
      latest_claim_ns = std::max(latest_claim_ns, s.claim_ns);
      ++t;
      tail.store(t, std::memory_order_release);
    }
    if (any) server_cpu_ns.store(threadCpuNs(), std::memory_order_relaxed);
    const std::int64_t period = std::max<std::int64_t>(period_ns, 10'000'000);
    std::int64_t sleep_ns = retry_ns;
    if (latest_claim_ns > 0) {
      sleep_ns = latest_claim_ns + period + period / 10 - platform::monotonicNowNs();
      retry_ns = std::min(period / 10, max_poll_ns);
    } else if (!any) {
      retry_ns = std::min(2 * retry_ns, max_poll_ns);
    }
    sleep_ns = std::clamp<std::int64_t>(sleep_ns, 1'000'000, period + period / 10);
    timer.expires_after(std::chrono::nanoseconds(sleep_ns));
    timer.async_wait([this](const asio::error_code& ec) {
      if (!ec) poll();
    });
  }

  void stopFromServerThread() {
    asio::error_code ec;
    timer.cancel();
    server.stop_listening(ec);
    for (auto& kv : clients) {
      websocketpp::lib::error_code wec;
      server.close(kv.first, websocketpp::close::status::going_away, "signlocd stops", wec);
    }
  }

  // ---- producer side (the localization loop) -----------------------------------------
  /// The slot to fill, or null (rate limit, nobody subscribed, ring full: counted).
  Snapshot* claim(bool rate_limited, std::uint32_t needs) {
    if ((wanted.load(std::memory_order_relaxed) & needs) == 0) return nullptr;
    if (rate_limited) {
      const std::int64_t now = platform::monotonicNowNs();
      // 10 % slack: a camera at the stream's rate, with jitter, is not halved.
      if (now - last_offer_ns < period_ns - period_ns / 10) return nullptr;
      last_offer_ns = now;
      last_claim_ns = now;
    }
    const std::uint64_t h = head.load(std::memory_order_relaxed);
    if (h - tail.load(std::memory_order_acquire) >= slots.size()) {
      queue_drops.fetch_add(1, std::memory_order_relaxed);
      return nullptr;
    }
    return &slots[h % slots.size()];
  }
  void commit() { head.store(head.load(std::memory_order_relaxed) + 1, std::memory_order_release); }
};

LiveStream::LiveStream(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

std::unique_ptr<LiveStream> LiveStream::start(const LiveStreamOptions& options,
                                              const LiveScene& scene, std::string* error) {
  auto impl = std::make_unique<Impl>();
  Impl& m = *impl;
  m.options = options;
  m.options.image_downsample = std::max(1, options.image_downsample);
  m.scene = scene;
  m.period_ns = options.rate_hz > 0.0 ? static_cast<std::int64_t>(1e9 / options.rate_hz) : 0;
  m.image_period_ns = options.image_rate_hz > 0.0
                          ? std::max(m.period_ns, static_cast<std::int64_t>(1e9 / options.image_rate_hz))
                          : m.period_ns;
  m.max_poll_ns = maxPollNs(options.rate_hz > 0.0 ? options.rate_hz : 10.0);
  m.retry_ns = m.max_poll_ns;
  m.image_schema = platform::imageSchemaRos2msg();
  m.binary.reserve(64 + 56 * static_cast<std::size_t>(std::max(1, options.max_particles)));
  m.slots.resize(static_cast<std::size_t>(std::max(1, options.queue_slots)));
  for (Snapshot& s : m.slots) {
    s.pixels.reserve(static_cast<std::size_t>(limits::kMaxImageWidth / m.options.image_downsample) *
                     static_cast<std::size_t>(limits::kMaxImageHeight / m.options.image_downsample));
    s.cloud.reserve(static_cast<std::size_t>(std::max(1, options.max_particles)));
  }
  const std::string where = options.address + ":" + std::to_string(options.port);

  m.server.clear_access_channels(websocketpp::log::alevel::all);
  m.server.clear_error_channels(websocketpp::log::elevel::all);
  m.server.set_error_channels(websocketpp::log::elevel::fatal);
  m.server.get_elog().set_ostream(&std::cerr);
  websocketpp::lib::error_code ec;
  m.server.init_asio(&m.io, ec);
  if (ec) {
    *error = where + ": " + ec.message();
    return nullptr;
  }
  m.server.set_reuse_addr(true);
  Impl* self = impl.get();
  m.server.set_validate_handler([self](Hdl hdl) {
    websocketpp::lib::error_code e;
    const Server::connection_ptr con = self->server.get_con_from_hdl(hdl, e);
    if (e || !con) return false;
    const std::vector<std::string>& asked = con->get_requested_subprotocols();
    if (std::find(asked.begin(), asked.end(), kSubprotocol) == asked.end()) {
      con->set_status(websocketpp::http::status_code::bad_request);
      con->set_body(std::string("signlocd speaks the ") + kSubprotocol + " subprotocol only\n");
      return false;
    }
    if (static_cast<int>(self->clients.size()) >= self->options.max_clients) {
      con->set_status(websocketpp::http::status_code::service_unavailable);
      return false;
    }
    con->select_subprotocol(kSubprotocol, e);
    return !e;
  });
  m.server.set_open_handler([self](Hdl hdl) { self->onOpen(hdl); });
  m.server.set_close_handler([self](Hdl hdl) { self->onClose(hdl); });
  m.server.set_fail_handler([self](Hdl hdl) { self->onClose(hdl); });
  m.server.set_message_handler(
      [self](Hdl hdl, Server::message_ptr msg) { self->onMessage(hdl, msg); });

  asio::ip::address address = asio::ip::make_address(options.address, ec);
  if (ec) {
    *error = where + ": not an IP address (" + ec.message() + ")";
    return nullptr;
  }
  m.server.listen(asio::ip::tcp::endpoint(address, static_cast<unsigned short>(options.port)), ec);
  if (!ec) m.server.start_accept(ec);
  if (ec) {
    *error = where + ": cannot listen: " + ec.message();
    return nullptr;
  }
  const asio::ip::tcp::endpoint bound = m.server.get_local_endpoint(ec);
  m.url = "ws://" + options.address + ":" + std::to_string(ec ? options.port : bound.port());
  asio::post(m.io, [self] { self->poll(); });  // on the server thread (its CPU clock)
  m.thread = std::thread([self] {
    // Below every normal thread: the sensor and filter threads are never delayed by it.
    sched_param sp{};
    (void)pthread_setschedparam(pthread_self(), SCHED_IDLE, &sp);
    (void)pthread_setname_np(pthread_self(), "live_stream");
    for (;;) {
      try {
        self->io.run();
        self->server_cpu_ns.store(threadCpuNs());
        break;
      } catch (const std::exception& e) {
        std::cerr << "signlocd: live stream: " << e.what() << "\n";
      }
    }
    self->finished.store(true);
  });
  return std::unique_ptr<LiveStream>(new LiveStream(std::move(impl)));
}

LiveStream::~LiveStream() {
  if (!impl_) return;
  Impl* self = impl_.get();
  asio::post(self->io, [self] { self->stopFromServerThread(); });
  // A client that does not read never completes the closing handshake: give the others 0.5 s.
  for (int i = 0; i < 50 && !self->finished.load(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  self->io.stop();
  if (self->thread.joinable()) self->thread.join();
}

std::string LiveStream::url() const {
  return impl_->url;
}

void LiveStream::offerFrame(std::int64_t stamp_ns, GrayView image, firmware::Localizer* localizer,
                            std::int64_t left_ticks, std::int64_t right_ticks) {
  Snapshot* s = impl_->claim(true, kFrameChannels);
  if (s == nullptr) return;
  const bool timed = impl_->offers++ % kTimedEvery == 0;
  const std::int64_t t0 = timed ? threadCpuNs() : 0;
  const std::uint32_t wanted = impl_->wanted.load(std::memory_order_relaxed);
  s->is_warning = false;
  s->stamp_ns = stamp_ns;
  s->claim_ns = impl_->last_claim_ns;
  s->left_ticks = left_ticks;
  s->right_ticks = right_ticks;
  s->image_turn = impl_->last_claim_ns - impl_->last_image_ns >=
                  impl_->image_period_ns - impl_->image_period_ns / 10;
  if (s->image_turn) impl_->last_image_ns = impl_->last_claim_ns;
  s->has_image = s->image_turn && (wanted & bit(kImage)) != 0;
  if (s->has_image) {
    impl_->image_snapshots.fetch_add(1, std::memory_order_relaxed);
    // Shrunk here (the loop reads the frame once either way; the slot holds 1/d^2 of it).
    const int d = impl_->options.image_downsample;
    const GrayView in(image.data, std::clamp(image.width, 0, limits::kMaxImageWidth),
                      std::clamp(image.height, 0, limits::kMaxImageHeight), image.stride);
    s->width = in.width / d;
    s->height = in.height / d;
    s->pixels.resize(static_cast<std::size_t>(s->width) * static_cast<std::size_t>(s->height));
    downsample(in, d, s->pixels.data());
  }
  // The estimate (the status line's: mode search and mean shift on the localizer's own
  // filter, no copy of it) and every k-th particle (k = ceil(N / max_particles): at most
  // max_particles, the capacity reserved at start).
  FilterEstimate e;
  s->has_estimate = localizer != nullptr && (wanted & (bit(kEstimate) | bit(kTransforms))) != 0 &&
                    localizer->estimate(&e);
  if (s->has_estimate) s->estimate = e.mode.pose;
  s->cloud.clear();
  s->has_cloud = localizer != nullptr && (wanted & bit(kParticles)) != 0 &&
                 localizer->filter().size() > 0;
  if (s->has_cloud) {
    const ParticleFilter& f = localizer->filter();
    const std::size_t stride = particleStride(f.size(), impl_->options.max_particles);
    for (std::size_t i = 0; i < f.size() && s->cloud.size() < s->cloud.capacity(); i += stride)
      s->cloud.push_back(f.particle(i));
  }
  s->detection_count = 0;
  s->has_detections =
      localizer != nullptr &&
      (wanted & (bit(kDetections) | (s->image_turn ? bit(kAnnotations) : 0u))) != 0;
  if (s->has_detections)
    for (const Detection& d : localizer->frameDetections())
      if (s->detection_count < s->detections.size()) s->detections[s->detection_count++] = d;
  impl_->snapshots.fetch_add(1, std::memory_order_relaxed);
  impl_->commit();
  if (timed) {
    impl_->timed_offer_ns += threadCpuNs() - t0;
    ++impl_->timed_offers;
    impl_->offer_ns.store(impl_->timed_offer_ns * static_cast<std::int64_t>(impl_->offers) /
                              static_cast<std::int64_t>(impl_->timed_offers),
                          std::memory_order_relaxed);
  }
}

void LiveStream::offerWarning(std::int64_t stamp_ns, const std::string& message) {
  Snapshot* s = impl_->claim(false, bit(kLog));
  if (s == nullptr) return;
  s->is_warning = true;
  s->stamp_ns = stamp_ns;
  s->claim_ns = 0;
  const std::size_t n = std::min(message.size(), s->warning.size() - 1);
  std::memcpy(s->warning.data(), message.data(), n);
  s->warning[n] = '\0';
  impl_->commit();
}

LiveStreamStats LiveStream::stats() const {
  LiveStreamStats st;
  st.clients = impl_->clients_count.load();
  st.snapshots = impl_->snapshots.load();
  st.image_snapshots = impl_->image_snapshots.load();
  st.queue_drops = impl_->queue_drops.load();
  st.messages_sent = impl_->sent.load();
  st.client_drops = impl_->client_drops.load();
  st.max_buffered_bytes = impl_->max_buffered.load();
  st.server_cpu_ns = impl_->server_cpu_ns.load();
  st.offer_ns = impl_->offer_ns.load();
  for (std::size_t c = 0; c < kChannelCount; ++c) {
    st.channel_cpu_ns[c] = impl_->channel_cpu_ns[c].load();
    st.channel_encoded[c] = impl_->channel_encoded[c].load();
    st.channel_timed[c] = impl_->channel_timed[c].load();
  }
  return st;
}

int LiveStream::subscribedClients() const {
  return impl_->subscribed_count.load(std::memory_order_relaxed);
}

std::string LiveStream::statusText() const {
  const LiveStreamStats st = stats();
  char line[320];
  std::snprintf(line, sizeof line,
                "live clients=%d snapshots=%llu queue_drops=%llu sent=%llu client_drops=%llu "
                "max_buffered_kib=%zu images=%llu cpu_ms server=%.1f loop=%.1f",
                st.clients, static_cast<unsigned long long>(st.snapshots),
                static_cast<unsigned long long>(st.queue_drops),
                static_cast<unsigned long long>(st.messages_sent),
                static_cast<unsigned long long>(st.client_drops), st.max_buffered_bytes / 1024,
                static_cast<unsigned long long>(st.image_snapshots),
                static_cast<double>(st.server_cpu_ns) / 1e6, static_cast<double>(st.offer_ns) / 1e6);
  std::string text = line;
  const char* sep = " us_per_msg";
  for (std::size_t c = 0; c < kChannelCount; ++c) {
    if (st.channel_timed[c] == 0) continue;
    std::snprintf(line, sizeof line, "%s %s=%.0f", sep, kChannels[c].topic,
                  static_cast<double>(st.channel_cpu_ns[c]) / 1e3 /
                      static_cast<double>(st.channel_timed[c]));
    text += line;
    sep = "";
  }
  return text;
}

std::unique_ptr<LiveStream> startLiveStream(const platform::OnboardLiveStream& config,
                                            const std::string& calib_path,
                                            const firmware::Localizer& localizer,
                                            std::string* error) {
  LiveStreamOptions o;
  o.address = config.address;
  o.port = config.port;
  o.rate_hz = config.rate_hz;
  o.image_rate_hz = config.image_rate_hz;
  o.image_downsample = config.image_downsample;
  o.max_particles = config.max_particles;
  o.queue_slots = config.queue_slots;
  o.max_clients = config.max_clients;
  o.client_buffer_bytes = static_cast<std::size_t>(config.client_buffer_kib) * 1024;
  LiveScene scene;
  if (const std::string e = platform::loadCameraCalibration(calib_path, &scene.calibration);
      !e.empty()) {
    *error = e;
    return nullptr;
  }
  scene.signs = localizer.map().signs;
  scene.robot = localizer.robot();
  scene.robot_camera = localizer.extrinsics().robot_from_camera;
  char banner[200];
  std::snprintf(banner, sizeof banner,
                "signlocd: %zu map signs, %zu particles; live stream at <= %.1f Hz, image 1/%d at <= %.1f Hz",
                scene.signs.size(), localizer.filter().size(), o.rate_hz, o.image_downsample,
                std::min(o.image_rate_hz, o.rate_hz));
  scene.banner = banner;
  return LiveStream::start(o, scene, error);
}

}  // namespace signloc::foxglove
