#include "signloc/platform/onboard_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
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

void parseCamera(const YAML::Node& n, OnboardCamera& cam) {
  const std::string p = "camera";
  checkKeys(n, p,
            {"backend", "device", "width", "height", "fps", "buffers", "format", "frame_pool",
             "reopen_interval_ms", "thread"});
  const std::string backend = getChoice(n, "backend", p, "v4l2", {"v4l2", "libcamera", "none"});
  cam.backend = backend == "v4l2"        ? CameraBackend::kV4l2
                : backend == "libcamera" ? CameraBackend::kLibcamera
                                         : CameraBackend::kNone;
  CameraConfig& c = cam.camera;
  c.device =
      getString(n, "device", p, cam.backend == CameraBackend::kLibcamera ? "" : "/dev/video0");
  c.width = static_cast<int>(getInt(n, "width", p, 640, 1, limits::kMaxImageWidth));
  c.height = static_cast<int>(getInt(n, "height", p, 480, 1, limits::kMaxImageHeight));
  c.fps = static_cast<int>(getInt(n, "fps", p, 30, 0, 1000));
  c.buffers = static_cast<int>(getInt(n, "buffers", p, 4, 2, 32));
  c.reopen_interval_ms = static_cast<int>(getInt(n, "reopen_interval_ms", p, 200, 10, 60000));
  const std::string fmt = getString(n, "format", p, "auto");
  if (!parsePixelFormat(fmt, c.format))
    throw ConfigError{p + ".format: unknown pixel format '" + fmt +
                      "' (auto, GREY, YUYV, UYVY, NV12, YU12, RGB3, BGR3)" + where(n["format"])};
  cam.frame_pool = static_cast<int>(
      getInt(n, "frame_pool", p, 4, 2, static_cast<long long>(FramePool::kMaxSlots)));
  cam.thread = parseThread(n, p);
}

OnboardEncoder parseEncoder(const YAML::Node& n, std::size_t index) {
  const std::string p = "encoders[" + std::to_string(index) + "]";
  checkKeys(n, p,
            {"name", "backend", "chip", "mode", "line_a", "line_b", "invert", "ticks_per_metre",
             "thread"});
  OnboardEncoder e;
  e.backend = getChoice(n, "backend", p, "gpiod", {"gpiod", "none"}) == "gpiod"
                  ? EncoderBackend::kGpiod
                  : EncoderBackend::kNone;
  EncoderConfig& c = e.encoder;
  c.name = getString(n, "name", p, "encoder" + std::to_string(index));
  c.chip = getString(n, "chip", p, "gpiochip0");
  c.mode = getChoice(n, "mode", p, "quadrature", {"quadrature", "pulse_direction"}) == "quadrature"
               ? EncoderMode::kQuadrature
               : EncoderMode::kPulseDirection;
  if (!n["line_a"] || !n["line_b"])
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

void parseRoot(const YAML::Node& root, OnboardConfig& out) {
  if (!root || root.IsNull())
    throw ConfigError{"empty document (expected camera:, encoders:, ...)"};
  checkKeys(root, "config",
            {"camera", "encoders", "status_period_s", "merge_hold_ms", "recording"});
  if (root["camera"]) parseCamera(root["camera"], out.camera);
  if (const YAML::Node enc = root["encoders"]) {
    if (!enc.IsSequence()) throw ConfigError{"encoders: expected a list" + where(enc)};
    if (enc.size() > TimeOrderedMerger::kMaxSources - 1)
      throw ConfigError{"encoders: at most " + std::to_string(TimeOrderedMerger::kMaxSources - 1) +
                        " encoders" + where(enc)};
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
  if (const YAML::Node r = root["recording"]) {
    checkKeys(r, "recording", {"enabled", "path", "frame_decimation"});
    out.recording.enabled = getBool(r, "enabled", "recording", false);
    out.recording.path = getString(r, "path", "recording", out.recording.path);
    out.recording.frame_decimation =
        static_cast<int>(getInt(r, "frame_decimation", "recording", 1, 0, 1000000));
  }
}

}  // namespace

DeviceStatus parseOnboardConfig(const std::string& text, const std::string& name,
                                OnboardConfig& out) {
  // Parsed into a local and moved out on success, so `out` is untouched on error. (Also avoids
  // a GCC 12 -O3 false -Wmaybe-uninitialized on `out = OnboardConfig{}`.)
  OnboardConfig parsed;
  try {
    parseRoot(YAML::Load(text), parsed);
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
