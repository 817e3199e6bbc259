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
/// How often the server thread looks for new snapshots (the ring is lock-free: the producer
/// wakes nobody): half the snapshot period, within [5, 50] ms.
std::chrono::microseconds pollPeriod(double rate_hz) {
  const double us = std::clamp(0.5e6 / rate_hz, 5e3, 50e3);
  return std::chrono::microseconds(static_cast<std::int64_t>(us));
}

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
struct ChannelInfo {
  const char* topic;
  const char* schema_name;
};
constexpr std::array<ChannelInfo, kChannelCount> kChannels = {{
    {platform::kTopicCameraImage, "sensor_msgs/msg/Image"},
    {"/camera/annotations", "foxglove.ImageAnnotations"},
    {"/camera/calibration", "foxglove.CameraCalibration"},
    {"/localization/estimate", "foxglove.PoseInFrame"},
    {"/localization/particles", "foxglove.PosesInFrame"},
    {"/localization/detections", "foxglove.SceneUpdate"},
    {"/tf", "foxglove.FrameTransforms"},
    {"/map/signs", "foxglove.SceneUpdate"},
    {"/log", "foxglove.Log"},
}};

/// One hand-over from the localization loop; capacities reserved at start.
struct Snapshot {
  bool is_warning = false;
  std::int64_t stamp_ns = 0;
  int width = 0, height = 0;
  std::vector<std::uint8_t> pixels;  ///< width x height, packed
  bool has_estimate = false;
  Pose2 estimate{};
  std::vector<Pose2> particles;
  std::array<Detection, limits::kMaxDetectionsPerFrame> detections{};
  std::size_t detection_count = 0;
  std::int64_t left_ticks = 0, right_ticks = 0;
  std::array<char, 512> warning{};
};

/// w x h block means of `in` (h, w = floor of in / d).
void downsample(const std::uint8_t* in, int in_w, int in_h, int d, std::vector<std::uint8_t>* out,
                int* out_w, int* out_h) {
  const int w = in_w / d, h = in_h / d;
  out->resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  *out_w = w;
  *out_h = h;
  if (d == 2) {  // the default: a loop the compiler vectorizes
    for (int y = 0; y < h; ++y) {
      const std::uint8_t* r0 = in + static_cast<std::ptrdiff_t>(2 * y) * in_w;
      const std::uint8_t* r1 = r0 + in_w;
      std::uint8_t* o = out->data() + static_cast<std::ptrdiff_t>(y) * w;
      for (int x = 0; x < w; ++x)
        o[x] = static_cast<std::uint8_t>((r0[2 * x] + r0[2 * x + 1] + r1[2 * x] + r1[2 * x + 1] + 2) / 4);
    }
    return;
  }
  const int area = d * d;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      int sum = 0;
      for (int dy = 0; dy < d; ++dy) {
        const std::uint8_t* row = in + static_cast<std::ptrdiff_t>(y * d + dy) * in_w + x * d;
        for (int dx = 0; dx < d; ++dx) sum += row[dx];
      }
      (*out)[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) +
             static_cast<std::size_t>(x)] = static_cast<std::uint8_t>((sum + area / 2) / area);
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
  std::chrono::microseconds poll_period{10000};
  std::atomic<int> subscriptions{0};  ///< over every client: 0 = offerFrame does nothing

  // ---- counters ----
  std::atomic<int> clients_count{0};
  std::atomic<std::uint64_t> snapshots{0}, queue_drops{0}, sent{0}, client_drops{0};
  std::atomic<std::size_t> max_buffered{0};
  std::atomic<std::int64_t> server_cpu_ns{0};  ///< the server thread's CPU time so far
  std::int64_t offer_ns = 0;                   ///< CPU time of offerFrame (the loop's share)

  // ---- server thread only ----
  struct Client {
    std::map<std::uint32_t, std::size_t> channel_of;       ///< subscription id -> channel
    std::array<std::int64_t, kChannelCount> subscription;  ///< channel -> id, -1 = none
  };
  std::map<Hdl, Client, std::owner_less<Hdl>> clients;
  JsonWriter json;
  std::string frame;  ///< a binary message being assembled
  std::vector<std::uint8_t> small;
  std::string image_schema;
  std::uint64_t latest_stamp_ns = 0;
  bool have_ticks = false;
  platform::WheelTicks last_ticks{};
  Pose2 odom_robot{};

  // ---------------------------------------------------------------------------------------
  void send(Hdl hdl, Client& c, std::size_t channel, std::uint64_t stamp_ns, const void* data,
            std::size_t size) {
    const std::int64_t sub = c.subscription[channel];
    if (sub < 0) return;
    websocketpp::lib::error_code ec;
    const Server::connection_ptr con = server.get_con_from_hdl(hdl, ec);
    if (ec || !con) return;
    if (con->get_buffered_amount() > options.client_buffer_bytes) {
      client_drops.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    // Header, then the payload appended (a resize would zero-fill it first).
    char header[13];
    header[0] = static_cast<char>(kOpMessageData);
    const auto id = static_cast<std::uint32_t>(sub);
    for (int i = 0; i < 4; ++i) header[1 + i] = static_cast<char>((id >> (8 * i)) & 0xffu);
    for (int i = 0; i < 8; ++i) header[5 + i] = static_cast<char>((stamp_ns >> (8 * i)) & 0xffu);
    frame.assign(header, sizeof header);
    frame.append(static_cast<const char*>(data), size);
    con->send(frame.data(), frame.size(), websocketpp::frame::opcode::binary);
    sent.fetch_add(1, std::memory_order_relaxed);
    const std::size_t buffered = con->get_buffered_amount();
    if (buffered > max_buffered.load(std::memory_order_relaxed))
      max_buffered.store(buffered, std::memory_order_relaxed);
  }
  void sendJson(Hdl hdl, Client& c, std::size_t channel, std::uint64_t stamp_ns) {
    send(hdl, c, channel, stamp_ns, json.str().data(), json.str().size());
  }
  /// Encodes `channel`'s message once (`encode` fills json) for every client subscribed to it.
  template <typename Encode>
  void broadcastJson(std::size_t channel, std::uint64_t stamp_ns, Encode encode) {
    bool encoded = false;
    for (auto& [hdl, c] : clients) {
      if (c.subscription[channel] < 0) continue;
      if (!encoded) encode();
      encoded = true;
      sendJson(hdl, c, channel, stamp_ns);
    }
  }
  bool anySubscribed(std::size_t channel) const {
    for (const auto& kv : clients)
      if (kv.second.subscription[channel] >= 0) return true;
    return false;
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
      const bool cdr = i == kImage;
      channels.push_back({{"id", i + 1},
                          {"topic", kChannels[i].topic},
                          {"encoding", cdr ? "cdr" : "json"},
                          {"schemaName", kChannels[i].schema_name},
                          {"schema", cdr ? image_schema : schemaJson(kChannels[i].schema_name)},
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
    subscriptions.fetch_sub(static_cast<int>(it->second.channel_of.size()));
    clients.erase(it);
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
        subscriptions.fetch_add(1);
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
        subscriptions.fetch_sub(1);
      }
    } else {
      status(hdl, 1, "unsupported op '" + op + "' (signlocd serves subscribe / unsubscribe)");
    }
  }

  // ---------------------------------------------------------------------------------------
  void publish(const Snapshot& s) {
    const auto stamp = static_cast<std::uint64_t>(std::max<std::int64_t>(0, s.stamp_ns));
    latest_stamp_ns = stamp;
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

    broadcastJson(kAnnotations, stamp, [&] {
      annotationsMessage(json, stamp, s.detections.data(), s.detection_count,
                         options.image_downsample);
    });
    if (s.has_estimate) {
      broadcastJson(kEstimate, stamp, [&] { poseInFrameMessage(json, stamp, s.estimate); });
      broadcastJson(kTransforms, stamp, [&] {
        robotTransformsMessage(json, stamp, s.estimate, odom_robot, scene.robot_camera);
      });
      broadcastJson(kParticles, stamp, [&] {
        particlesMessage(json, stamp, s.particles.data(), s.particles.size());
      });
    }
    if (s.detection_count > 0)
      broadcastJson(kDetections, stamp, [&] {
        raysMessage(json, stamp, s.detections.data(), s.detection_count, options.ray_lifetime_s);
      });
    // The image last: the small messages go out even when it takes a client's buffer past the
    // limit, and the next snapshot's image waits until the client has read this one.
    if (anySubscribed(kImage)) {
      int w = s.width, h = s.height;
      const std::uint8_t* px = s.pixels.data();
      if (options.image_downsample > 1) {
        downsample(s.pixels.data(), s.width, s.height, options.image_downsample, &small, &w, &h);
        px = small.data();
      }
      const std::vector<std::uint8_t> cdr =
          platform::encodeImageCdr(stamp, GrayView(px, w, h), kCameraFrame);
      for (auto& [hdl, c] : clients) send(hdl, c, kImage, stamp, cdr.data(), cdr.size());
    }
  }

  void poll() {
    std::uint64_t t = tail.load(std::memory_order_relaxed);
    while (t < head.load(std::memory_order_acquire)) {
      publish(slots[t % slots.size()]);
      ++t;
      tail.store(t, std::memory_order_release);
    }
    server_cpu_ns.store(threadCpuNs(), std::memory_order_relaxed);
    timer.expires_after(poll_period);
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
  Snapshot* claim(bool rate_limited) {
    if (subscriptions.load(std::memory_order_relaxed) == 0) return nullptr;
    if (rate_limited) {
      const std::int64_t now = platform::monotonicNowNs();
      // 10 % slack: a camera at the stream's rate, with jitter, is not halved.
      if (now - last_offer_ns < period_ns - period_ns / 10) return nullptr;
      last_offer_ns = now;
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
  m.scene = scene;
  m.period_ns = options.rate_hz > 0.0 ? static_cast<std::int64_t>(1e9 / options.rate_hz) : 0;
  m.poll_period = pollPeriod(options.rate_hz > 0.0 ? options.rate_hz : 10.0);
  m.image_schema = platform::imageSchemaRos2msg();
  m.slots.resize(static_cast<std::size_t>(std::max(1, options.queue_slots)));
  for (Snapshot& s : m.slots) {
    s.pixels.reserve(limits::kMaxImagePixels);
    s.particles.reserve(static_cast<std::size_t>(std::max(1, options.max_particles)));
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
  Snapshot* s = impl_->claim(true);
  if (s == nullptr) return;
  const std::int64_t t0 = threadCpuNs();
  s->is_warning = false;
  s->stamp_ns = stamp_ns;
  s->width = std::clamp(image.width, 0, limits::kMaxImageWidth);
  s->height = std::clamp(image.height, 0, limits::kMaxImageHeight);
  s->pixels.resize(static_cast<std::size_t>(s->width) * static_cast<std::size_t>(s->height));
  for (int y = 0; y < s->height; ++y)
    std::memcpy(s->pixels.data() + static_cast<std::ptrdiff_t>(y) * s->width, image.row(y),
                static_cast<std::size_t>(s->width));
  s->left_ticks = left_ticks;
  s->right_ticks = right_ticks;
  s->has_estimate = false;
  s->particles.clear();
  s->detection_count = 0;
  FilterEstimate e;
  if (localizer != nullptr && localizer->estimate(&e)) {
    s->has_estimate = true;
    s->estimate = e.mode.pose;
    const ParticleFilter& f = localizer->filter();
    const std::size_t stride = particleStride(f.size(), impl_->options.max_particles);
    for (std::size_t i = 0; i < f.size() && s->particles.size() < s->particles.capacity();
         i += stride)
      s->particles.push_back(f.particle(i));
    for (const Detection& d : localizer->frameDetections())
      if (s->detection_count < s->detections.size()) s->detections[s->detection_count++] = d;
  }
  impl_->snapshots.fetch_add(1, std::memory_order_relaxed);
  impl_->commit();
  impl_->offer_ns += threadCpuNs() - t0;
}

void LiveStream::offerWarning(std::int64_t stamp_ns, const std::string& message) {
  Snapshot* s = impl_->claim(false);
  if (s == nullptr) return;
  s->is_warning = true;
  s->stamp_ns = stamp_ns;
  const std::size_t n = std::min(message.size(), s->warning.size() - 1);
  std::memcpy(s->warning.data(), message.data(), n);
  s->warning[n] = '\0';
  impl_->commit();
}

LiveStreamStats LiveStream::stats() const {
  LiveStreamStats st;
  st.clients = impl_->clients_count.load();
  st.snapshots = impl_->snapshots.load();
  st.queue_drops = impl_->queue_drops.load();
  st.messages_sent = impl_->sent.load();
  st.client_drops = impl_->client_drops.load();
  st.max_buffered_bytes = impl_->max_buffered.load();
  st.server_cpu_ns = impl_->server_cpu_ns.load();
  st.offer_ns = impl_->offer_ns;
  return st;
}

std::string LiveStream::statusText() const {
  const LiveStreamStats st = stats();
  char line[320];
  std::snprintf(line, sizeof line,
                "live clients=%d snapshots=%llu queue_drops=%llu sent=%llu client_drops=%llu "
                "max_buffered_kib=%zu cpu_ms server=%.1f loop=%.1f",
                st.clients, static_cast<unsigned long long>(st.snapshots),
                static_cast<unsigned long long>(st.queue_drops),
                static_cast<unsigned long long>(st.messages_sent),
                static_cast<unsigned long long>(st.client_drops), st.max_buffered_bytes / 1024,
                static_cast<double>(st.server_cpu_ns) / 1e6, static_cast<double>(st.offer_ns) / 1e6);
  return line;
}

std::unique_ptr<LiveStream> startLiveStream(const platform::OnboardLiveStream& config,
                                            const std::string& calib_path,
                                            const firmware::Localizer& localizer,
                                            std::string* error) {
  LiveStreamOptions o;
  o.address = config.address;
  o.port = config.port;
  o.rate_hz = config.rate_hz;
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
                "signlocd: %zu map signs, %zu particles; live stream at <= %.1f Hz, image 1/%d",
                scene.signs.size(), localizer.filter().size(), o.rate_hz, o.image_downsample);
  scene.banner = banner;
  return LiveStream::start(o, scene, error);
}

}  // namespace signloc::foxglove
