// Scenario YAML parser: strict (unknown keys are errors, so typos do not silently fall back to
// defaults), every error names the file, the line and the field.
#include "signloc/sim/scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

namespace signloc::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

struct ParseError {
  std::string message;
};

class Fields {
 public:
  Fields(const YAML::Node& node, std::string where, const std::string& source)
      : node_(node), where_(std::move(where)), source_(source) {
    if (!node_.IsMap()) fail(node_, where_ + ": expected a mapping of fields");
  }

  [[noreturn]] void fail(const YAML::Node& at, const std::string& what) const {
    std::ostringstream s;
    s << source_;
    if (at.Mark().line >= 0) s << ":" << at.Mark().line + 1;
    s << ": " << what;
    throw ParseError{s.str()};
  }
  std::string name(const char* key) const { return where_.empty() ? key : where_ + "." + key; }

  bool has(const char* key) {
    used_.insert(key);
    return static_cast<bool>(node_[key]);
  }
  YAML::Node get(const char* key, bool required) {
    used_.insert(key);
    YAML::Node n = node_[key];
    if (!n && required) fail(node_, name(key) + ": missing (required)");
    return n;
  }

  /// A finite number in [lo, hi]; `fallback` if absent and not required.
  double number(const char* key, bool required, double fallback,
                double lo = -std::numeric_limits<double>::infinity(),
                double hi = std::numeric_limits<double>::infinity()) {
    const YAML::Node n = get(key, required);
    if (!n) return fallback;
    return numberOf(n, name(key), lo, hi);
  }
  double numberOf(const YAML::Node& n, const std::string& what, double lo, double hi) const {
    if (!n.IsScalar()) fail(n, what + ": expected a number");
    double v = 0.0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(n, what + ": expected a number, got '" + n.Scalar() + "'");
    }
    if (!std::isfinite(v)) fail(n, what + ": must be finite, got '" + n.Scalar() + "'");
    if (v < lo || v > hi) {
      std::ostringstream s;
      s << what << ": " << v << " is outside [" << lo << ", " << hi << "]";
      fail(n, s.str());
    }
    return v;
  }
  double positive(const char* key, bool required, double fallback) {
    const double v = number(key, required, fallback);
    if (v <= 0.0) fail(node_[key], name(key) + ": must be > 0");
    return v;
  }
  std::int64_t integer(const char* key, bool required, std::int64_t fallback, std::int64_t lo,
                       std::int64_t hi) {
    const YAML::Node n = get(key, required);
    if (!n) return fallback;
    std::int64_t v = 0;
    try {
      v = n.as<std::int64_t>();
    } catch (const YAML::Exception&) {
      fail(n, name(key) + ": expected an integer, got '" + (n.IsScalar() ? n.Scalar() : "?") + "'");
    }
    if (v < lo || v > hi)
      fail(n, name(key) + ": " + std::to_string(v) + " is outside [" + std::to_string(lo) + ", " +
                  std::to_string(hi) + "]");
    return v;
  }
  std::string string(const char* key, bool required, const std::string& fallback) {
    const YAML::Node n = get(key, required);
    if (!n) return fallback;
    if (!n.IsScalar() || n.Scalar().empty()) fail(n, name(key) + ": expected a non-empty string");
    return n.Scalar();
  }
  /// Rejects keys that no call asked for (typos).
  void finish() const {
    for (const auto& kv : node_) {
      const std::string key = kv.first.as<std::string>();
      if (!used_.count(key)) fail(kv.first, name(key.c_str()) + ": unknown field");
    }
  }

  const std::string& source() const { return source_; }
  const std::string& where() const { return where_; }

 private:
  YAML::Node node_;
  std::string where_;
  const std::string& source_;
  std::set<std::string> used_;
};

void parseMotion(Fields f, MotionSpec* m) {
  m->max_speed_mps = f.positive("max_speed_mps", true, 0.0);
  m->min_cruise_speed_mps =
      f.number("min_cruise_speed_mps", false, m->max_speed_mps * 0.5, 0.01, m->max_speed_mps);
  m->speed_wobble_mps = f.number("speed_wobble_mps", false, 0.0, 0.0, m->max_speed_mps);
  m->speed_wobble_period_s = f.positive("speed_wobble_period_s", false, 7.0);
  m->accel_mps2 = f.positive("accel_mps2", true, 0.0);
  m->turn_rate_radps = f.positive("turn_rate_radps", true, 0.0);
  m->turn_accel_radps2 = f.positive("turn_accel_radps2", true, 0.0);
  m->dwell_s = f.number("dwell_s", false, 1.5, 0.0, 60.0);
  m->start_dwell_s = f.number("start_dwell_s", false, 2.0, 0.0, 60.0);
  m->sample_rate_hz = f.number("sample_rate_hz", false, 200.0, 10.0, 10000.0);
  f.finish();
}

void parseRobot(Fields f, RobotSpec* r) {
  r->wheel_radius_left_m = f.positive("wheel_radius_left_m", true, 0.0);
  r->wheel_radius_right_m = f.positive("wheel_radius_right_m", true, 0.0);
  r->track_width_m = f.positive("track_width_m", true, 0.0);
  r->nominal_wheel_radius_m = f.positive("nominal_wheel_radius_m", true, 0.0);
  r->nominal_track_width_m = f.positive("nominal_track_width_m", true, 0.0);
  r->ticks_per_revolution = f.integer("ticks_per_revolution", true, 0, 1, 100000000);
  r->ticks_rate_hz = f.number("ticks_rate_hz", false, 50.0, 1.0, 10000.0);
  r->odometry_v_sigma_mps = f.number("odometry_v_sigma_mps", false, 0.02, 0.0, 10.0);
  r->odometry_omega_sigma_radps = f.number("odometry_omega_sigma_radps", false, 0.03, 0.0, 10.0);
  f.finish();
}

void parseSlip(Fields f, SlipSpec* s) {
  if (f.has("episodes")) {
    const YAML::Node eps = f.get("episodes", true);
    if (!eps.IsSequence()) f.fail(eps, f.name("episodes") + ": expected a list");
    for (std::size_t i = 0; i < eps.size(); ++i) {
      Fields e(eps[i], f.name("episodes") + "[" + std::to_string(i) + "]", f.source());
      SlipEpisode ep;
      ep.start_s = e.number("start_s", true, 0.0, 0.0);
      ep.duration_s = e.positive("duration_s", true, 0.0);
      ep.left = e.number("left", true, 0.0, 0.0, 10.0);
      ep.right = e.number("right", true, 0.0, 0.0, 10.0);
      e.finish();
      s->episodes.push_back(ep);
    }
  }
  s->random_rate_per_min = f.number("random_rate_per_min", false, 0.0, 0.0, 60.0);
  s->random_min_duration_s = f.positive("random_min_duration_s", false, 0.5);
  s->random_max_duration_s =
      f.number("random_max_duration_s", false, std::max(2.0, s->random_min_duration_s),
               s->random_min_duration_s, 600.0);
  s->random_max_slip = f.number("random_max_slip", false, 0.3, 0.0, 10.0);
  f.finish();
}

void parseKidnap(Fields f, std::size_t path_size, KidnapSpec* k) {
  k->enabled = true;
  const double index =
      f.number("after_path_index", true, 0.0, 0.0, static_cast<double>(path_size) - 2.0);
  if (index != std::floor(index))
    f.fail(f.get("after_path_index", true), f.name("after_path_index") + ": expected an integer");
  k->after_path_index = static_cast<int>(index);
  k->x_m = f.number("x_m", true, 0.0);
  k->y_m = f.number("y_m", true, 0.0);
  k->yaw_rad = f.number("yaw_deg", true, 0.0, -360.0, 360.0) * kPi / 180.0;
  k->put_down_s = f.number("put_down_s", false, 1.0, 0.0, 600.0);
  f.finish();
}

void parseVo(Fields f, VisualOdometrySpec* v) {
  v->rate_hz = f.number("rate_hz", true, 0.0, 0.5, 1000.0);
  v->v_sigma_mps = f.number("v_sigma_mps", true, 0.0, 0.0, 10.0);
  v->omega_sigma_radps = f.number("omega_sigma_radps", true, 0.0, 0.0, 10.0);
  v->bump_fraction = f.number("bump_fraction", false, 0.0, 0.0, 1.0);
  v->bump_tau_s = f.positive("bump_tau_s", false, 0.5);
  f.finish();
}

void parseCamera(Fields f, CameraSpec* c) {
  c->width = static_cast<int>(f.integer("width", true, 0, 1, 8192));
  c->height = static_cast<int>(f.integer("height", true, 0, 1, 8192));
  c->rate_hz = f.number("rate_hz", true, 0.0, 0.1, 200.0);
  c->fx = f.positive("fx", true, 0.0);
  c->fy = f.positive("fy", true, 0.0);
  c->cx = f.number("cx", true, 0.0, -1.0, c->width);
  c->cy = f.number("cy", true, 0.0, -1.0, c->height);
  if (f.has("distortion")) {
    const YAML::Node d = f.get("distortion", true);
    if (!d.IsSequence() || d.size() != 5)
      f.fail(d, f.name("distortion") + ": expected 5 plumb_bob coefficients [k1, k2, p1, p2, k3]");
    for (std::size_t i = 0; i < 5; ++i)
      c->distortion[i] =
          f.numberOf(d[i], f.name("distortion") + "[" + std::to_string(i) + "]", -10.0, 10.0);
  }
  c->max_range_m = f.positive("max_range_m", false, 15.0);
  Fields e(f.get("extrinsics", true), f.name("extrinsics"), f.source());
  c->x_m = e.number("x_m", true, 0.0, -10.0, 10.0);
  c->y_m = e.number("y_m", true, 0.0, -10.0, 10.0);
  c->z_m = e.number("z_m", true, 0.0, -10.0, 10.0);
  c->roll_rad = e.number("roll_deg", false, 0.0, -180.0, 180.0) * kPi / 180.0;
  c->pitch_rad = e.number("pitch_deg", false, 0.0, -90.0, 90.0) * kPi / 180.0;
  c->yaw_rad = e.number("yaw_deg", false, 0.0, -180.0, 180.0) * kPi / 180.0;
  e.finish();
  f.finish();
}

void parseCameraDefects(Fields f, CameraDefectsSpec* d) {
  d->enabled = true;
  d->max_subframe_motion_px = f.number("max_subframe_motion_px", false, 0.5, 0.05, 10.0);
  if (f.has("exposure")) {
    Fields e(f.get("exposure", true), f.name("exposure"), f.source());
    ExposureSpec& x = d->exposure;
    if (e.has("auto")) {
      const YAML::Node a = e.get("auto", true);
      try {
        x.auto_exposure = a.as<bool>();
      } catch (const YAML::Exception&) {
        e.fail(a, e.name("auto") + ": expected true or false");
      }
    }
    x.exposure_s = e.number("exposure_s", false, 0.0, 0.0, 1.0);
    x.gain = e.number("gain", false, 1.0, 0.01, 64.0);
    x.max_exposure_s = e.number("max_exposure_s", false, 0.033, 1e-5, 1.0);
    x.max_gain = e.number("max_gain", false, 8.0, 1.0, 64.0);
    x.target_gray = e.number("target_gray", false, 110.0, 1.0, 254.0);
    x.time_constant_s = e.number("time_constant_s", false, 0.4, 0.0, 60.0);
    x.delay_frames = static_cast<int>(e.integer("delay_frames", false, 2, 0, 30));
    e.finish();
  }
  if (f.has("sensor")) {
    Fields e(f.get("sensor", true), f.name("sensor"), f.source());
    SensorSpec& x = d->sensor;
    x.full_well_e = e.number("full_well_e", false, 0.0, 0.0, 1e7);
    x.read_noise_e = e.number("read_noise_e", false, 0.0, 0.0, 1e4);
    x.white_exposure_s = e.positive("white_exposure_s", false, 0.004);
    x.vignetting_corner = e.number("vignetting_corner", false, 0.0, 0.0, 0.95);
    x.line_readout_s = e.number("line_readout_s", false, 0.0, 0.0, 1e-3);
    e.finish();
  }
  if (f.has("optics")) {
    Fields e(f.get("optics", true), f.name("optics"), f.source());
    d->optics.aperture_mm = e.number("aperture_mm", false, 0.0, 0.0, 100.0);
    d->optics.focus_distance_m = e.positive("focus_distance_m", false, 2.0);
    e.finish();
  }
  if (f.has("timing")) {
    Fields e(f.get("timing", true), f.name("timing"), f.source());
    d->timing.latency_s = e.number("latency_s", false, 0.0, 0.0, 1.0);
    d->timing.jitter_s = e.number("jitter_s", false, 0.0, 0.0, 0.1);
    d->timing.drop_probability = e.number("drop_probability", false, 0.0, 0.0, 0.9);
    e.finish();
  }
  f.finish();
}

/// `list` of mappings, each parsed by `item(Fields, index)`.
template <typename F>
void parseList(Fields& f, const char* key, F item) {
  if (!f.has(key)) return;
  const YAML::Node list = f.get(key, true);
  if (!list.IsSequence()) f.fail(list, f.name(key) + ": expected a list");
  for (std::size_t i = 0; i < list.size(); ++i)
    item(Fields(list[i], f.name(key) + "[" + std::to_string(i) + "]", f.source()));
}

void parseScene(Fields f, SceneSpec* sc) {
  if (f.has("illumination")) {
    Fields e(f.get("illumination", true), f.name("illumination"), f.source());
    IlluminationSpec& x = sc->illumination;
    x.dusk_start_s = e.number("dusk_start_s", false, 0.0, 0.0, 1e6);
    x.dusk_duration_s = e.number("dusk_duration_s", false, 0.0, 0.0, 1e6);
    x.dusk_factor = e.number("dusk_factor", false, 1.0, 0.001, 1.0);
    x.horizontal_gradient = e.number("horizontal_gradient", false, 0.0, -1.9, 1.9);
    parseList(e, "shade_regions", [&x](Fields r) {
      ShadeRegion g;
      g.x_m = r.number("x_m", true, 0.0);
      g.y_m = r.number("y_m", true, 0.0);
      g.radius_m = r.positive("radius_m", true, 0.0);
      g.factor = r.number("factor", true, 0.0, 0.001, 10.0);
      r.finish();
      x.shade_regions.push_back(g);
    });
    e.finish();
  }
  parseList(f, "occluders", [sc](Fields r) {
    Occluder o;
    o.x_m = r.number("x_m", true, 0.0);
    o.y_m = r.number("y_m", true, 0.0);
    o.width_m = r.positive("width_m", true, 0.0);
    o.height_m = r.positive("height_m", true, 0.0);
    o.gray = r.number("gray", false, 60.0, 0.0, 255.0);
    o.vx_mps = r.number("vx_mps", false, 0.0, -10.0, 10.0);
    o.vy_mps = r.number("vy_mps", false, 0.0, -10.0, 10.0);
    o.start_s = r.number("start_s", false, 0.0, 0.0);
    o.end_s = r.number("end_s", false, 1e9, o.start_s);
    r.finish();
    sc->occluders.push_back(o);
  });
  parseList(f, "distractors", [sc](Fields r) {
    Distractor d;
    const std::string kind = r.string("kind", true, "");
    if (!distractorKindFromName(kind, &d.kind))
      r.fail(r.get("kind", true), r.name("kind") + ": '" + kind +
                                      "' is not one of no_parking, no_stopping, text_e");
    d.x_m = r.number("x_m", true, 0.0);
    d.y_m = r.number("y_m", true, 0.0);
    d.z_m = r.number("z_m", true, 0.0, 0.0, 20.0);
    d.yaw_rad = r.number("yaw_deg", true, 0.0, -360.0, 360.0) * kPi / 180.0;
    r.finish();
    sc->distractors.push_back(d);
  });
  f.finish();
}

void parseGroundCamera(Fields f, GroundCameraSpec* g) {
  g->enabled = true;
  g->width = static_cast<int>(f.integer("width", false, 160, 1, 4096));
  g->height = static_cast<int>(f.integer("height", false, 120, 1, 4096));
  g->rate_hz = f.number("rate_hz", false, 30.0, 1.0, 1000.0);
  g->fx = f.positive("fx", false, 120.0);
  g->fy = f.positive("fy", false, 120.0);
  g->cx = f.number("cx", false, 0.5 * (g->width - 1), -1.0, g->width);
  g->cy = f.number("cy", false, 0.5 * (g->height - 1), -1.0, g->height);
  g->x_m = f.number("x_m", false, 0.25, -10.0, 10.0);
  g->y_m = f.number("y_m", false, 0.0, -10.0, 10.0);
  g->height_m = f.number("height_m", false, 0.2, 0.01, 5.0);
  g->yaw_rad = f.number("yaw_deg", false, 0.0, -180.0, 180.0) * kPi / 180.0;
  g->surface = f.string("surface", false, "asphalt");
  if (g->surface != "asphalt" && g->surface != "concrete" && g->surface != "paving" &&
      g->surface != "grass")
    f.fail(f.get("surface", true), f.name("surface") + ": '" + g->surface +
                                       "' is not one of asphalt, concrete, paving, grass");
  g->bump_sigma_m = f.number("bump_sigma_m", false, 0.004, 0.0, 0.5 * g->height_m);
  g->bump_tau_s = f.positive("bump_tau_s", false, 0.3);
  g->exposure_s = f.number("exposure_s", false, 0.004, 0.0, 1.0 / g->rate_hz);
  g->gain_sigma = f.number("gain_sigma", false, 0.15, 0.0, 0.5);
  g->gain_tau_s = f.positive("gain_tau_s", false, 5.0);
  g->noise_sigma = f.number("noise_sigma", false, 2.0, 0.0, 50.0);
  f.finish();
}

Scenario parseRoot(const YAML::Node& root, const std::string& source) {
  Fields f(root, "", source);
  Scenario s;
  s.source = source;
  s.name = f.string("name", true, "");
  s.seed = static_cast<std::uint64_t>(f.integer("seed", false, 1, 0, (1LL << 62)));
  s.groundtruth_rate_hz = f.number("groundtruth_rate_hz", false, 50.0, 1.0, 10000.0);

  const YAML::Node cps = f.get("control_points", true);
  if (!cps.IsSequence() || cps.size() < 2)
    f.fail(cps, "control_points: expected a list of at least two points");
  for (std::size_t i = 0; i < cps.size(); ++i) {
    Fields c(cps[i], "control_points[" + std::to_string(i) + "]", source);
    ControlPoint p;
    p.name = c.string("name", true, "");
    p.x_m = c.number("x_m", true, 0.0);
    p.y_m = c.number("y_m", true, 0.0);
    c.finish();
    if (s.controlPointIndex(p.name) >= 0)
      c.fail(cps[i],
             "control_points[" + std::to_string(i) + "].name: '" + p.name + "' is used twice");
    s.control_points.push_back(p);
  }

  const YAML::Node path = f.get("path", true);
  if (!path.IsSequence() || path.size() < 2)
    f.fail(path, "path: expected a list of at least two control point names");
  for (std::size_t i = 0; i < path.size(); ++i) {
    const std::string where = "path[" + std::to_string(i) + "]";
    if (!path[i].IsScalar()) f.fail(path[i], where + ": expected a control point name");
    const std::string name = path[i].Scalar();
    if (s.controlPointIndex(name) < 0)
      f.fail(path[i], where + ": '" + name + "' is not one of control_points");
    if (!s.path.empty() && s.path.back() == name)
      f.fail(path[i], where + ": '" + name + "' repeats the previous point");
    s.path.push_back(name);
  }

  const YAML::Node signs = f.get("signs", true);
  if (!signs.IsSequence()) f.fail(signs, "signs: expected a list");
  for (std::size_t i = 0; i < signs.size(); ++i) {
    Fields g(signs[i], "signs[" + std::to_string(i) + "]", source);
    SignPlacement p;
    p.x_m = g.number("x_m", true, 0.0);
    p.y_m = g.number("y_m", true, 0.0);
    p.z_m = g.number("z_m", true, 0.0, 0.0, 20.0);
    p.yaw_rad = g.number("yaw_deg", true, 0.0, -360.0, 360.0) * kPi / 180.0;
    g.finish();
    s.signs.push_back(p);
  }

  parseMotion(Fields(f.get("motion", true), "motion", source), &s.motion);
  parseRobot(Fields(f.get("robot", true), "robot", source), &s.robot);
  if (f.has("slip")) parseSlip(Fields(f.get("slip", true), "slip", source), &s.slip);
  if (f.has("kidnap"))
    parseKidnap(Fields(f.get("kidnap", true), "kidnap", source), s.path.size(), &s.kidnap);
  parseVo(Fields(f.get("visual_odometry", true), "visual_odometry", source), &s.visual_odometry);
  parseCamera(Fields(f.get("camera", true), "camera", source), &s.camera);
  if (f.has("camera_defects"))
    parseCameraDefects(Fields(f.get("camera_defects", true), "camera_defects", source),
                       &s.camera_defects);
  if (f.has("scene")) parseScene(Fields(f.get("scene", true), "scene", source), &s.scene);
  if (f.has("ground_camera"))
    parseGroundCamera(Fields(f.get("ground_camera", true), "ground_camera", source),
                      &s.ground_camera);
  f.finish();
  return s;
}

}  // namespace

int Scenario::controlPointIndex(const std::string& name_) const {
  for (std::size_t i = 0; i < control_points.size(); ++i)
    if (control_points[i].name == name_) return static_cast<int>(i);
  return -1;
}

ScenarioResult parseScenario(const std::string& yaml_text, const std::string& source) {
  ScenarioResult result;
  try {
    const YAML::Node root = YAML::Load(yaml_text);
    if (!root || root.IsNull()) {
      result.error = source + ": empty scenario file";
      return result;
    }
    if (root.IsMap() && root["extends"]) {
      // `extends: other.yaml` (relative to this file): the other scenario with this file's
      // top-level sections replacing its own, e.g. a variant that adds `kidnap`.
      const YAML::Node ext = root["extends"];
      const std::string base_path =
          (std::filesystem::path(source).parent_path() / ext.as<std::string>()).string();
      std::ifstream in(base_path);
      if (!in) {
        result.error = source + ":" + std::to_string(ext.Mark().line + 1) +
                       ": extends: cannot open " + base_path;
        return result;
      }
      std::stringstream text;
      text << in.rdbuf();
      YAML::Node base = YAML::Load(text.str());
      if (!base.IsMap() || base["extends"]) {
        result.error = base_path + ": an extended scenario must be a mapping without `extends`";
        return result;
      }
      for (const auto& kv : root)
        if (kv.first.as<std::string>() != "extends") base[kv.first.as<std::string>()] = kv.second;
      result.scenario = parseRoot(base, source + " (extends " + base_path + ")");
      return result;
    }
    result.scenario = parseRoot(root, source);
  } catch (const ParseError& e) {
    result.error = e.message;
  } catch (const YAML::ParserException& e) {
    result.error = source + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg;
  } catch (const YAML::Exception& e) {
    result.error = source + ": " + e.what();
  }
  return result;
}

ScenarioResult loadScenario(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    ScenarioResult r;
    r.error = path + ": cannot open the scenario file";
    return r;
  }
  std::stringstream text;
  text << in.rdbuf();
  return parseScenario(text.str(), path);
}

}  // namespace signloc::sim
