#include "signloc/platform/onboard_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <initializer_list>
#include <set>
#include <sstream>

namespace signloc::platform {
namespace {

// Thrown inside the parser only; turned into a DeviceStatus at the API boundary.
struct ConfigError {
  std::string message;
};

std::string where(const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  return m.line >= 0 ? " (line " + std::to_string(m.line + 1) + ")" : "";
}

void checkKeys(const YAML::Node& map, const std::string& path,
               std::initializer_list<const char*> allowed) {
  if (!map.IsMap()) throw ConfigError{path + ": expected a mapping" + where(map)};
  const std::set<std::string> ok(allowed.begin(), allowed.end());
  for (const auto& kv : map) {
    const std::string key = kv.first.as<std::string>();
    if (ok.count(key) == 0) {
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      throw ConfigError{path + "." + key + ": unknown key" + where(kv.first) +
                        " (allowed: " + list + ")"};
    }
  }
}

long long getInt(const YAML::Node& map, const char* key, const std::string& path, long long def,
                 long long lo, long long hi) {
  const YAML::Node n = map[key];
  if (!n) return def;
  long long v = 0;
  if (!n.IsScalar() || !YAML::convert<long long>::decode(n, v))
    throw ConfigError{path + "." + key + ": expected an integer" + where(n)};
  if (v < lo || v > hi)
    throw ConfigError{path + "." + key + ": " + std::to_string(v) + " is outside " +
                      std::to_string(lo) + ".." + std::to_string(hi) + where(n)};
  return v;
}

double getDouble(const YAML::Node& map, const char* key, const std::string& path, double def,
                 double lo, double hi) {
  const YAML::Node n = map[key];
  if (!n) return def;
  double v = 0.0;
  if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v))
    throw ConfigError{path + "." + key + ": expected a finite number" + where(n)};
  if (v < lo || v > hi) {
    std::ostringstream s;
    s << path << "." << key << ": " << v << " is outside " << lo << ".." << hi << where(n);
    throw ConfigError{s.str()};
  }
  return v;
}

bool getBool(const YAML::Node& map, const char* key, const std::string& path, bool def) {
  const YAML::Node n = map[key];
  if (!n) return def;
  bool v = false;
  if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v))
    throw ConfigError{path + "." + key + ": expected true or false" + where(n)};
  return v;
}

std::string getString(const YAML::Node& map, const char* key, const std::string& path,
                      const std::string& def) {
  const YAML::Node n = map[key];
  if (!n) return def;
  if (!n.IsScalar()) throw ConfigError{path + "." + key + ": expected a string" + where(n)};
  return n.as<std::string>();
}

std::string getChoice(const YAML::Node& map, const char* key, const std::string& path,
                      const std::string& def, std::initializer_list<const char*> choices) {
  const std::string v = getString(map, key, path, def);
  std::string list;
  for (const char* c : choices) {
    if (v == c) return v;
    list += (list.empty() ? "" : ", ") + std::string(c);
  }
  throw ConfigError{path + "." + key + ": '" + v + "' is not one of " + list + where(map[key])};
}

ThreadPolicy parseThread(const YAML::Node& parent, const std::string& path) {
  ThreadPolicy p;
  const YAML::Node n = parent["thread"];
  if (!n) return p;
  const std::string tp = path + ".thread";
  checkKeys(n, tp, {"fifo_priority", "cpu"});
  p.fifo_priority = static_cast<int>(getInt(n, "fifo_priority", tp, 0, 0, 99));
  p.cpu = static_cast<int>(getInt(n, "cpu", tp, -1, -1, 1023));
  return p;
}

/// One camera: `camera:` (p = "camera", the single signs camera) or `cameras[i]` (role required).
OnboardCamera parseCamera(const YAML::Node& n, const std::string& p, bool in_list) {
  if (in_list)
    checkKeys(n, p,
              {"name", "role", "backend", "device", "width", "height", "fps", "buffers", "format",
               "frame_pool", "reopen_interval_ms", "exposure_us", "analogue_gain",
               "stall_timeout_ms", "max_unavailable_s", "thread"});
  else
    checkKeys(n, p,
              {"backend", "device", "width", "height", "fps", "buffers", "format", "frame_pool",
               "reopen_interval_ms", "exposure_us", "analogue_gain", "stall_timeout_ms",
               "max_unavailable_s", "thread"});
  OnboardCamera cam;
  cam.key = p;
  if (in_list) {
    if (!n["role"]) throw ConfigError{p + ".role: required (signs or ground)" + where(n)};
    cam.role = getChoice(n, "role", p, "signs", {"signs", "ground"}) == "ground"
                   ? CameraRole::kGround
                   : CameraRole::kSigns;
    cam.name = getString(n, "name", p, toString(cam.role));
    if (cam.name.empty()) throw ConfigError{p + ".name: empty" + where(n["name"])};
  }
  const std::string backend =
      getChoice(n, "backend", p, "v4l2", {"v4l2", "libcamera", "none", "replay"});
  cam.backend = backend == "v4l2"        ? CameraBackend::kV4l2
                : backend == "libcamera" ? CameraBackend::kLibcamera
                : backend == "replay"    ? CameraBackend::kReplay
                                         : CameraBackend::kNone;
  CameraConfig& c = cam.camera;
  c.device =
      getString(n, "device", p, cam.backend == CameraBackend::kLibcamera ? "" : "/dev/video0");
  c.width = static_cast<int>(getInt(n, "width", p, 640, 1, limits::kMaxImageWidth));
  c.height = static_cast<int>(getInt(n, "height", p, 480, 1, limits::kMaxImageHeight));
  c.fps = static_cast<int>(getInt(n, "fps", p, 30, 0, 1000));
  c.buffers = static_cast<int>(getInt(n, "buffers", p, 4, 2, 32));
  c.reopen_interval_ms = static_cast<int>(getInt(n, "reopen_interval_ms", p, 200, 10, 60000));
  c.exposure_us = static_cast<int>(getInt(n, "exposure_us", p, 0, 0, 10000000));
  c.analogue_gain = getDouble(n, "analogue_gain", p, 0.0, 0.0, 1000.0);
  if (c.analogue_gain > 0.0 && c.analogue_gain < 1.0)
    throw ConfigError{p + ".analogue_gain: " + std::to_string(c.analogue_gain) +
                      " is below 1 (0 = automatic, else >= 1)" + where(n["analogue_gain"])};
  c.stall_timeout_ms = static_cast<int>(getInt(n, "stall_timeout_ms", p, 2000, 100, 600000));
  const std::string fmt = getString(n, "format", p, "auto");
  if (!parsePixelFormat(fmt, c.format))
    throw ConfigError{p + ".format: unknown pixel format '" + fmt +
                      "' (auto, GREY, YUYV, UYVY, NV12, YU12, RGB3, BGR3)" + where(n["format"])};
  cam.frame_pool = static_cast<int>(
      getInt(n, "frame_pool", p, 4, 2, static_cast<long long>(FramePool::kMaxSlots)));
  cam.max_unavailable_s = getDouble(n, "max_unavailable_s", p, 0.0, 0.0, 86400.0);
  // Giving up before the first reopen attempt would restart on every short glitch.
  if (cam.max_unavailable_s > 0.0 && cam.max_unavailable_s * 1000.0 < c.reopen_interval_ms) {
    std::ostringstream m;
    m << p << ".max_unavailable_s: " << cam.max_unavailable_s
      << " s is shorter than reopen_interval_ms " << c.reopen_interval_ms
      << " (0 = wait forever, else at least one reopen interval)" << where(n["max_unavailable_s"]);
    throw ConfigError{m.str()};
  }
  cam.thread = parseThread(n, p);
  return cam;
}

/// `camera:` (one signs camera) or `cameras:` (a list with roles); the default is one v4l2
/// signs camera.
void parseCameras(const YAML::Node& root, std::vector<OnboardCamera>& out) {
  const YAML::Node one = root["camera"], list = root["cameras"];
  if (one && list)
    throw ConfigError{"cameras: give either camera: (one signs camera) or cameras: (a list), "
                      "not both" + where(list)};
  if (one) {
    out = {parseCamera(one, "camera", false)};
    return;
  }
  if (!list) return;
  if (!list.IsSequence() || list.size() == 0)
    throw ConfigError{"cameras: expected a list of at least one camera" + where(list)};
  if (list.size() > kMaxOnboardCameras)
    throw ConfigError{"cameras: " + std::to_string(list.size()) + " cameras, at most " +
                      std::to_string(kMaxOnboardCameras) + where(list)};
  out.clear();
  std::set<std::string> names;
  int ground = 0;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string p = "cameras[" + std::to_string(i) + "]";
    out.push_back(parseCamera(list[i], p, true));
    const OnboardCamera& c = out.back();
    if (!names.insert(c.name).second)
      throw ConfigError{p + ".name: duplicate name '" + c.name + "'" + where(list[i])};
    if (c.role == CameraRole::kGround && ++ground > 1)
      throw ConfigError{p + ".role: a second ground camera (robot.yaml describes one "
                        "ground_camera)" + where(list[i]["role"])};
  }
}

OnboardEncoder parseEncoder(const YAML::Node& n, std::size_t index) {
  const std::string p = "encoders[" + std::to_string(index) + "]";
  checkKeys(n, p,
            {"name", "backend", "chip", "mode", "line_a", "line_b", "invert", "ticks_per_metre",
             "thread"});
  OnboardEncoder e;
  const std::string backend = getChoice(n, "backend", p, "gpiod", {"gpiod", "none", "replay"});
  e.backend = backend == "gpiod"    ? EncoderBackend::kGpiod
              : backend == "replay" ? EncoderBackend::kReplay
                                    : EncoderBackend::kNone;
  EncoderConfig& c = e.encoder;
  c.name = getString(n, "name", p, "encoder" + std::to_string(index));
  c.chip = getString(n, "chip", p, "gpiochip0");
  c.mode = getChoice(n, "mode", p, "quadrature", {"quadrature", "pulse_direction"}) == "quadrature"
               ? EncoderMode::kQuadrature
               : EncoderMode::kPulseDirection;
  if (e.backend != EncoderBackend::kReplay && (!n["line_a"] || !n["line_b"]))
    throw ConfigError{p + ": line_a and line_b are required" + where(n)};
  c.line_a = static_cast<unsigned>(getInt(n, "line_a", p, 0, 0, 1023));
  c.line_b = static_cast<unsigned>(getInt(n, "line_b", p, 1, 0, 1023));
  if (c.line_a == c.line_b) throw ConfigError{p + ": line_a and line_b must differ" + where(n)};
  c.invert = getBool(n, "invert", p, false);
  c.consumer = "signlocd";
  e.ticks_per_metre = getDouble(n, "ticks_per_metre", p, 0.0, 0.0, 1e9);
  e.thread = parseThread(n, p);
  return e;
}

/// `path` as written, or joined to the configuration file's directory when relative.
std::string resolvePath(const std::string& path, const std::string& config_dir) {
  if (path.empty() || path[0] == '/' || config_dir.empty()) return path;
  return config_dir + "/" + path;
}

std::string getPath(const YAML::Node& map, const char* key, const std::string& p,
                    const std::string& config_dir) {
  if (!map[key]) throw ConfigError{p + "." + key + ": required" + where(map)};
  const std::string v = getString(map, key, p, "");
  if (v.empty()) throw ConfigError{p + "." + key + ": empty path" + where(map[key])};
  return resolvePath(v, config_dir);
}

void parseReplayFaults(const YAML::Node& n, ReplayFaultPlan& f) {
  const std::string p = "replay.faults";
  checkKeys(n, p,
            {"camera_unplug_every_s", "camera_unplug_for_s", "camera_stall_at_s",
             "camera_stall_for_s", "encoder_stop_index", "encoder_stop_at_s",
             "encoder_stop_for_s", "tick_counter_bits", "tick_offset", "stamp_backwards_every",
             "stamp_duplicate_every", "stamp_jump_at_s", "stamp_jump_s", "nonfinite_every"});
  constexpr double kDay = 86400.0;
  f.camera_unplug_every_s = getDouble(n, "camera_unplug_every_s", p, 0.0, 0.0, kDay);
  f.camera_unplug_for_s = getDouble(n, "camera_unplug_for_s", p, 0.5, 0.0, kDay);
  if (f.camera_unplug_every_s > 0.0 && !(f.camera_unplug_for_s < f.camera_unplug_every_s))
    throw ConfigError{p + ".camera_unplug_for_s: must be shorter than camera_unplug_every_s" +
                      where(n)};
  f.camera_stall_at_s = getDouble(n, "camera_stall_at_s", p, 0.0, 0.0, kDay);
  f.camera_stall_for_s = getDouble(n, "camera_stall_for_s", p, 0.0, 0.0, kDay);
  f.encoder_stop_index = static_cast<int>(getInt(n, "encoder_stop_index", p, -1, -1, 1));
  f.encoder_stop_at_s = getDouble(n, "encoder_stop_at_s", p, 0.0, 0.0, kDay);
  f.encoder_stop_for_s = getDouble(n, "encoder_stop_for_s", p, 0.0, 0.0, kDay);
  f.tick_counter_bits = static_cast<int>(getInt(n, "tick_counter_bits", p, 64, 2, 64));
  f.tick_offset = getInt(n, "tick_offset", p, 0, INT64_MIN, INT64_MAX);
  f.stamp_backwards_every = static_cast<int>(getInt(n, "stamp_backwards_every", p, 0, 0, 1000000));
  f.stamp_duplicate_every = static_cast<int>(getInt(n, "stamp_duplicate_every", p, 0, 0, 1000000));
  f.stamp_jump_at_s = getDouble(n, "stamp_jump_at_s", p, 0.0, 0.0, kDay);
  f.stamp_jump_s = getDouble(n, "stamp_jump_s", p, 0.0, -kDay, kDay);
  f.nonfinite_every = static_cast<int>(getInt(n, "nonfinite_every", p, 0, 0, 1000000));
}

void parseReplay(const YAML::Node& n, const std::string& config_dir, OnboardReplay& r) {
  const std::string p = "replay";
  checkKeys(n, p, {"path", "speed", "stop_at_end", "loop", "faults"});
  r.present = true;
  r.path = getPath(n, "path", p, config_dir);
  r.speed = getDouble(n, "speed", p, 1.0, 0.01, 1000.0);
  r.stop_at_end = getBool(n, "stop_at_end", p, true);
  r.loop = getBool(n, "loop", p, false);
  if (const YAML::Node f = n["faults"]) parseReplayFaults(f, r.faults);
}

void parseLocalization(const YAML::Node& n, const std::string& config_dir, OnboardLocalization& l) {
  const std::string p = "localization";
  checkKeys(n, p,
            {"map", "calib", "robot", "sign", "weights", "seed", "particles", "noise_scale",
             "odometry_calibration", "alpha_slow", "alpha_fast", "kidnap_sigma_m",
             "inject_after_collapses", "wheel_period_ms", "max_frame_age_ms", "init", "region",
             "frame_budget_ms", "frame_budget_reserve_ms", "mode", "map_period_s"});
  l.enabled = true;
  const std::string mode = getString(n, "mode", p, "localize");
  if (mode != "localize" && mode != "slam")
    throw ConfigError{p + ".mode: expected localize or slam, got '" + mode + "'" + where(n)};
  l.slam_mode = mode == "slam";
  l.map_period_s = getDouble(n, "map_period_s", p, 10.0, 0.0, 1e6);
  l.map = getPath(n, "map", p, config_dir);
  l.calib = getPath(n, "calib", p, config_dir);
  l.robot = getPath(n, "robot", p, config_dir);
  l.sign = getPath(n, "sign", p, config_dir);
  l.weights = getPath(n, "weights", p, config_dir);
  l.seed = getInt(n, "seed", p, 1, 0, 1LL << 53);
  l.particles = static_cast<int>(
      l.slam_mode ? getInt(n, "particles", p, 300, 1, static_cast<long long>(limits::kMaxSlamParticles))
                  : getInt(n, "particles", p, 1000, 1, static_cast<long long>(limits::kMaxParticles)));
  l.noise_scale = getDouble(n, "noise_scale", p, l.slam_mode ? 1.0 : 2.0, 0.01, 1000.0);
  l.odometry_calibration = getBool(n, "odometry_calibration", p, true);
  l.alpha_slow = getDouble(n, "alpha_slow", p, 0.05, 0.0, 1.0);
  l.alpha_fast = getDouble(n, "alpha_fast", p, 0.5, 0.0, 1.0);
  l.kidnap_sigma_m = getDouble(n, "kidnap_sigma_m", p, 5.0, 0.0, 1e6);
  l.inject_after_collapses =
      static_cast<int>(getInt(n, "inject_after_collapses", p, 3, 1, 1000000));
  const std::string init = getString(n, "init", p, "pose");
  if (init != "pose" && init != "global")
    throw ConfigError{p + ".init: expected pose or global, got '" + init + "'" + where(n)};
  l.global_init = init == "global";
  if (const YAML::Node r = n["region"]) {
    if (!r.IsSequence() || r.size() != 4)
      throw ConfigError{p + ".region: expected [x0, y0, x1, y1] in metres" + where(r)};
    for (std::size_t i = 0; i < 4; ++i) {
      try {
        l.region[i] = r[i].as<double>();
      } catch (const YAML::Exception&) {
        throw ConfigError{p + ".region[" + std::to_string(i) + "]: expected a number" + where(r)};
      }
      if (!std::isfinite(l.region[i]))
        throw ConfigError{p + ".region[" + std::to_string(i) + "]: must be finite" + where(r)};
    }
    if (!(l.region[2] > l.region[0]) || !(l.region[3] > l.region[1]))
      throw ConfigError{p + ".region: need x1 > x0 and y1 > y0" + where(r)};
    l.has_region = true;
  }
  if (l.alpha_slow > 0.0 && !(l.alpha_fast > l.alpha_slow))
    throw ConfigError{p + ".alpha_fast: must be greater than alpha_slow" + where(n)};
  l.wheel_period_ms = getDouble(n, "wheel_period_ms", p, 10.0, 0.0, 10000.0);
  l.max_frame_age_ms = getDouble(n, "max_frame_age_ms", p, 500.0, 1.0, 1e9);
  l.frame_budget_ms = getDouble(n, "frame_budget_ms", p, 0.0, 0.0, 10000.0);
  l.frame_budget_reserve_ms = getDouble(n, "frame_budget_reserve_ms", p, 0.1, 0.0, 10000.0);
  if (l.frame_budget_ms > 0.0 && !(l.frame_budget_reserve_ms < l.frame_budget_ms)) {
    std::ostringstream s;
    s << p << ".frame_budget_reserve_ms: " << l.frame_budget_reserve_ms
      << " must be less than frame_budget_ms (" << l.frame_budget_ms << ")" << where(n);
    throw ConfigError{s.str()};
  }
}

void parseLiveStream(const YAML::Node& n, OnboardLiveStream& l) {
  const std::string p = "live_stream";
  checkKeys(n, p,
            {"enabled", "address", "port", "rate_hz", "image_rate_hz", "image_downsample", "max_particles",
             "queue_slots", "max_clients", "client_buffer_kib", "wait_for_clients"});
  l.enabled = getBool(n, "enabled", p, true);
  l.address = getString(n, "address", p, l.address);
  if (l.address.empty()) throw ConfigError{p + ".address: empty" + where(n["address"])};
  l.port = static_cast<int>(getInt(n, "port", p, l.port, 0, 65535));
  l.rate_hz = getDouble(n, "rate_hz", p, l.rate_hz, 0.1, 100.0);
  l.image_rate_hz = getDouble(n, "image_rate_hz", p, l.image_rate_hz, 0.1, 100.0);
  l.image_downsample = static_cast<int>(getInt(n, "image_downsample", p, l.image_downsample, 1, 16));
  l.max_particles = static_cast<int>(getInt(n, "max_particles", p, l.max_particles, 1,
                                            static_cast<long long>(limits::kMaxParticles)));
  l.queue_slots = static_cast<int>(getInt(n, "queue_slots", p, l.queue_slots, 1, 16));
  l.max_clients = static_cast<int>(getInt(n, "max_clients", p, l.max_clients, 1, 64));
  l.client_buffer_kib =
      static_cast<int>(getInt(n, "client_buffer_kib", p, l.client_buffer_kib, 16, 65536));
  l.wait_for_clients =
      static_cast<int>(getInt(n, "wait_for_clients", p, l.wait_for_clients, 0, l.max_clients));
}

void parseRoot(const YAML::Node& root, const std::string& config_dir, OnboardConfig& out) {
  if (!root || root.IsNull())
    throw ConfigError{"empty document (expected camera:, encoders:, ...)"};
  checkKeys(root, "config",
            {"camera", "cameras", "encoders", "status_period_s", "merge_hold_ms", "recording",
             "visual_odometry", "replay", "localization", "lock_memory", "live_stream"});
  parseCameras(root, out.cameras);
  if (const YAML::Node enc = root["encoders"]) {
    if (!enc.IsSequence()) throw ConfigError{"encoders: expected a list" + where(enc)};
    // Every camera, every encoder and the replayed visual odometry is one merger source.
    const std::size_t max_encoders = TimeOrderedMerger::kMaxSources - 1 - out.cameras.size();
    if (enc.size() > max_encoders)
      throw ConfigError{"encoders: " + std::to_string(enc.size()) + " encoders, at most " +
                        std::to_string(max_encoders) + " beside " +
                        std::to_string(out.cameras.size()) + " camera(s)" + where(enc)};
    std::set<std::string> names;
    for (std::size_t i = 0; i < enc.size(); ++i) {
      out.encoders.push_back(parseEncoder(enc[i], i));
      if (!names.insert(out.encoders.back().encoder.name).second)
        throw ConfigError{"encoders[" + std::to_string(i) + "].name: duplicate name '" +
                          out.encoders.back().encoder.name + "'" + where(enc[i])};
    }
  }
  out.status_period_s = getDouble(root, "status_period_s", "config", 1.0, 0.05, 3600.0);
  out.merge_hold_ms = getDouble(root, "merge_hold_ms", "config", 20.0, 0.0, 10000.0);
  out.lock_memory = getBool(root, "lock_memory", "config", false);
  if (const YAML::Node r = root["recording"]) {
    checkKeys(r, "recording", {"enabled", "path", "frame_decimation"});
    out.recording.enabled = getBool(r, "enabled", "recording", false);
    out.recording.path = getString(r, "path", "recording", out.recording.path);
    out.recording.frame_decimation =
        static_cast<int>(getInt(r, "frame_decimation", "recording", 1, 0, 1000000));
  }
  if (const YAML::Node v = root["visual_odometry"]) {
    checkKeys(v, "visual_odometry", {"backend"});
    out.visual_odometry_replay =
        getChoice(v, "backend", "visual_odometry", "none", {"none", "replay"}) == "replay";
  }
  if (const YAML::Node r = root["replay"]) parseReplay(r, config_dir, out.replay);
  if (const YAML::Node l = root["localization"]) parseLocalization(l, config_dir, out.localization);
  if (const YAML::Node l = root["live_stream"]) parseLiveStream(l, out.live_stream);
  if (out.live_stream.enabled && !out.localization.enabled)
    throw ConfigError{"live_stream: needs the localization: section (it streams its results)"};
  // Replay sensors stamp samples on the recording's timeline: they cannot be mixed with live
  // ones (whose stamps are the board's clock), and they need the recording.
  bool any_replay = out.visual_odometry_replay, any_live = false;
  int signs = 0;
  for (const OnboardCamera& c : out.cameras) {
    any_replay = any_replay || c.backend == CameraBackend::kReplay;
    any_live = any_live || c.backend == CameraBackend::kV4l2 || c.backend == CameraBackend::kLibcamera;
    signs += c.role == CameraRole::kSigns ? 1 : 0;
  }
  if (signs > 1 && (out.localization.enabled || out.recording.enabled))
    throw ConfigError{"cameras: " + std::to_string(signs) +
                      " signs cameras; localization: and recording: take one (one calibration, "
                      "one /camera/image channel)"};
  if (out.visual_odometry_replay && out.cameraOf(CameraRole::kGround) != nullptr)
    throw ConfigError{"visual_odometry: backend replay and a ground camera both give visual "
                      "odometry: choose one"};
  for (const OnboardEncoder& e : out.encoders) {
    any_replay = any_replay || e.backend == EncoderBackend::kReplay;
    any_live = any_live || e.backend == EncoderBackend::kGpiod;
  }
  if (any_replay && !out.replay.present)
    throw ConfigError{"a replay backend is selected but there is no replay: section (replay.path)"};
  if (any_replay && any_live)
    throw ConfigError{
        "replay and live (v4l2 / libcamera / gpiod) backends cannot be mixed: their time bases "
        "differ"};
  for (std::size_t i = 2; i < out.encoders.size(); ++i)
    if (out.encoders[i].backend == EncoderBackend::kReplay)
      throw ConfigError{"encoders[" + std::to_string(i) +
                        "]: replay plays two wheels only (encoders[0] = left, [1] = right)"};
}

}  // namespace

const char* toString(CameraRole role) noexcept {
  return role == CameraRole::kGround ? "ground" : "signs";
}

DeviceStatus parseOnboardConfig(const std::string& text, const std::string& name,
                                OnboardConfig& out) {
  // Parsed into a local and moved out on success, so `out` is untouched on error. (Also avoids
  // a GCC 12 -O3 false -Wmaybe-uninitialized on `out = OnboardConfig{}`.)
  OnboardConfig parsed;
  try {
    const std::size_t slash = name.rfind('/');
    const std::string dir = slash == std::string::npos ? std::string(".") : name.substr(0, slash);
    parseRoot(YAML::Load(text), slash == 0 ? std::string("/") : dir, parsed);
  } catch (const ConfigError& e) {
    return DeviceStatus::error(EINVAL, name + ": " + e.message);
  } catch (const YAML::Exception& e) {
    return DeviceStatus::error(EINVAL, name + ": malformed YAML: " + e.what());
  }
  out = std::move(parsed);
  return DeviceStatus::success();
}

DeviceStatus loadOnboardConfig(const std::string& path, OnboardConfig& out) {
  std::ifstream f(path, std::ios::binary);
  if (!f)
    return DeviceStatus::fromErrno(errno != 0 ? errno : ENOENT,
                                   path + ": cannot read configuration");
  std::ostringstream s;
  s << f.rdbuf();
  return parseOnboardConfig(s.str(), path, out);
}

}  // namespace signloc::platform
