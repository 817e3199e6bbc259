// map.yaml, calib.yaml, robot.yaml, TUM and control-point CSV files (see run_files.hpp).
#include "signloc/platform/run_files.hpp"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "signloc/limits.hpp"

namespace signloc::platform {

namespace {

constexpr double kPi = 3.14159265358979323846;
/// Two map signs closer than this in x, y and z and kSameYawRad in yaw are one pose (an error).
constexpr double kSamePoseM = 1e-3;
constexpr double kSameYawRad = 1e-3;

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

std::string openForWrite(const std::string& path, File* f) {
  f->reset(std::fopen(path.c_str(), "w"));
  if (!*f) return path + ": cannot create: " + std::strerror(errno);
  return "";
}

std::string finishWrite(const std::string& path, File* f) {
  const bool bad = std::ferror(f->get()) != 0;
  const int rc = std::fclose(f->release());
  if (bad || rc != 0) return path + ": write failed: " + std::strerror(errno);
  return "";
}

struct LoadError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Field access with messages "<file>:<line>: <field>: <problem>".
class Yaml {
 public:
  explicit Yaml(const std::string& path) : path_(path) {}

  YAML::Node load() {
    std::ifstream in(path_);
    if (!in) throw LoadError(path_ + ": cannot open: " + std::strerror(errno));
    try {
      YAML::Node root = YAML::Load(in);
      if (!root.IsMap()) throw LoadError(path_ + ": expected a YAML mapping at the top level");
      return root;
    } catch (const YAML::ParserException& e) {
      throw LoadError(path_ + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
    }
  }
  [[noreturn]] void fail(const YAML::Node& at, const std::string& what) const {
    std::string where = path_;
    if (at.Mark().line >= 0) where += ":" + std::to_string(at.Mark().line + 1);
    throw LoadError(where + ": " + what);
  }
  YAML::Node child(const YAML::Node& parent, const std::string& key, const std::string& name) {
    if (!parent.IsMap()) fail(parent, name + ": expected a mapping");
    YAML::Node n = parent[key];
    if (!n) fail(parent, name + "." + key + ": missing");
    return n;
  }
  double number(const YAML::Node& n, const std::string& name) {
    if (!n.IsScalar()) fail(n, name + ": expected a number");
    double v = 0.0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(n, name + ": expected a number, got '" + n.Scalar() + "'");
    }
    if (!std::isfinite(v)) fail(n, name + ": must be finite");
    return v;
  }
  double number(const YAML::Node& parent, const std::string& key, const std::string& name) {
    return number(child(parent, key, name), name.empty() ? key : name + "." + key);
  }
  double positive(const YAML::Node& parent, const std::string& key, const std::string& name) {
    const double v = number(parent, key, name);
    if (v <= 0.0) fail(parent[key], name + "." + key + ": must be > 0, got " + formatValue(v));
    return v;
  }
  static std::string formatValue(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
  }
  std::int64_t integer(const YAML::Node& parent, const std::string& key, const std::string& name) {
    const YAML::Node n = child(parent, key, name);
    try {
      return n.as<std::int64_t>();
    } catch (const YAML::Exception&) {
      fail(n, name + "." + key + ": expected an integer");
    }
  }
  std::vector<double> numbers(const YAML::Node& n, const std::string& name, std::size_t count) {
    if (!n.IsSequence() || n.size() != count)
      fail(n, name + ": expected a list of " + std::to_string(count) + " numbers");
    std::vector<double> v;
    for (std::size_t i = 0; i < count; ++i)
      v.push_back(number(n[i], name + "[" + std::to_string(i) + "]"));
    return v;
  }

 private:
  std::string path_;
};

template <typename Fn>
std::string guarded(const std::string& path, Fn fn) {
  try {
    fn();
  } catch (const LoadError& e) {
    return e.what();
  } catch (const YAML::Exception& e) {
    return path + ": " + e.what();
  }
  return "";
}

std::string readLines(const std::string& path, std::vector<std::string>* lines) {
  std::ifstream in(path);
  if (!in) return path + ": cannot open: " + std::strerror(errno);
  std::string line;
  while (std::getline(in, line)) lines->push_back(line);
  return "";
}

}  // namespace

std::string writeSignMap(const std::string& path, const SignMap& map) {
  File f;
  std::string err = openForWrite(path, &f);
  if (!err.empty()) return err;
  std::fprintf(
      f.get(),
      "# signloc sign map: the {E} frame origin of each sign (centre of the E) in the map\n"
      "# frame (metres), and yaw = the direction its face looks, counter-clockwise from\n"
      "# the map's x axis (radians). See docs/recording.md.\n"
      "frame_id: %s\nsigns:\n",
      map.frame_id.c_str());
  for (const MapSign& s : map.signs) {
    std::fprintf(f.get(), "  - {id: %d, x_m: %.12g, y_m: %.12g, z_m: %.12g, yaw_rad: %.12g", s.id,
                 s.x_m, s.y_m, s.z_m, s.yaw_rad);
    if (s.observations > 0)
      std::fprintf(f.get(), ", observations: %lld", static_cast<long long>(s.observations));
    if (s.has_covariance) {
      std::fprintf(f.get(), ",\n     covariance: [");
      for (std::size_t k = 0; k < 9; ++k)
        std::fprintf(f.get(), "%s%.6g", k == 0 ? "" : ", ", s.covariance[k]);
      std::fprintf(f.get(), "]");
    }
    std::fprintf(f.get(), "}  # %.1f deg\n", s.yaw_rad * 180.0 / kPi);
  }
  return finishWrite(path, &f);
}

std::string loadSignMap(const std::string& path, SignMap* map) {
  return guarded(path, [&] {
    Yaml y(path);
    const YAML::Node root = y.load();
    SignMap m;
    if (root["frame_id"]) m.frame_id = root["frame_id"].as<std::string>();
    const YAML::Node signs = y.child(root, "signs", "");
    if (!signs.IsSequence()) y.fail(signs, "signs: expected a list");
    // Never truncated: the filter's beacon tables hold limits::kMaxBeacons signs.
    if (signs.size() > limits::kMaxBeacons)
      y.fail(signs, "signs: " + std::to_string(signs.size()) +
                        " signs, more than the build's capacity of " +
                        std::to_string(limits::kMaxBeacons) + " (limits::kMaxBeacons)");
    for (std::size_t i = 0; i < signs.size(); ++i) {
      const std::string name = "signs[" + std::to_string(i) + "]";
      MapSign s;
      s.id =
          signs[i]["id"] ? static_cast<int>(y.integer(signs[i], "id", name)) : static_cast<int>(i);
      s.x_m = y.number(signs[i], "x_m", name);
      s.y_m = y.number(signs[i], "y_m", name);
      s.z_m = y.number(signs[i], "z_m", name);
      s.yaw_rad = y.number(signs[i], "yaw_rad", name);
      // Two identical unlabelled signs at one pose would count every detection of it twice.
      // Back-to-back signs (same place, different yaw) are allowed.
      for (std::size_t j = 0; j < m.signs.size(); ++j) {
        const MapSign& o = m.signs[j];
        if (std::fabs(o.x_m - s.x_m) < kSamePoseM && std::fabs(o.y_m - s.y_m) < kSamePoseM &&
            std::fabs(o.z_m - s.z_m) < kSamePoseM &&
            std::fabs(std::remainder(o.yaw_rad - s.yaw_rad, 2.0 * kPi)) < kSameYawRad)
          y.fail(signs[i], name + ": same pose as signs[" + std::to_string(j) + "] (x_m " +
                               Yaml::formatValue(s.x_m) + ", y_m " + Yaml::formatValue(s.y_m) +
                               ", z_m " + Yaml::formatValue(s.z_m) + ", yaw_rad " +
                               Yaml::formatValue(s.yaw_rad) + ")");
      }
      if (signs[i]["observations"]) {
        s.observations = y.integer(signs[i], "observations", name);
        if (s.observations < 0) y.fail(signs[i]["observations"], name + ".observations: must be >= 0");
      }
      if (signs[i]["covariance"]) {
        const YAML::Node cn = signs[i]["covariance"];
        const std::vector<double> cv = y.numbers(cn, name + ".covariance", 9);
        for (std::size_t k = 0; k < 9; ++k) s.covariance[k] = cv[k];
        if (!(cv[0] >= 0.0 && cv[4] >= 0.0 && cv[8] >= 0.0))
          y.fail(cn, name + ".covariance: the diagonal must be >= 0");
        s.has_covariance = true;
      }
      m.signs.push_back(s);
    }
    *map = m;
  });
}

std::string writeCameraCalibration(const std::string& path, const CameraCalibration& c) {
  File f;
  std::string err = openForWrite(path, &f);
  if (!err.empty()) return err;
  const auto& d = c.distortion;
  std::fprintf(f.get(),
               "# Camera intrinsics, ROS camera_info YAML (camera_calibration_parsers format).\n"
               "image_width: %d\nimage_height: %d\ncamera_name: %s\n"
               "camera_matrix:\n  rows: 3\n  cols: 3\n"
               "  data: [%.12g, 0, %.12g, 0, %.12g, %.12g, 0, 0, 1]\n"
               "distortion_model: plumb_bob\n"
               "distortion_coefficients:\n  rows: 1\n  cols: 5\n"
               "  data: [%.12g, %.12g, %.12g, %.12g, %.12g]\n"
               "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
               "projection_matrix:\n  rows: 3\n  cols: 4\n"
               "  data: [%.12g, 0, %.12g, 0, 0, %.12g, %.12g, 0, 0, 0, 1, 0]\n",
               c.width, c.height, c.camera_name.c_str(), c.fx, c.cx, c.fy, c.cy, d[0], d[1], d[2],
               d[3], d[4], c.fx, c.cx, c.fy, c.cy);
  return finishWrite(path, &f);
}

std::string loadCameraCalibration(const std::string& path, CameraCalibration* calib) {
  return guarded(path, [&] {
    Yaml y(path);
    const YAML::Node root = y.load();
    CameraCalibration c;
    c.width = static_cast<int>(y.integer(root, "image_width", ""));
    c.height = static_cast<int>(y.integer(root, "image_height", ""));
    if (c.width <= 0 || c.height <= 0) y.fail(root, "image_width/image_height: must be > 0");
    if (c.width > limits::kMaxImageWidth || c.height > limits::kMaxImageHeight)
      y.fail(root, "image_width/image_height: " + std::to_string(c.width) + "x" +
                       std::to_string(c.height) + " exceeds the build's maximum frame " +
                       std::to_string(limits::kMaxImageWidth) + "x" +
                       std::to_string(limits::kMaxImageHeight));
    if (root["camera_name"]) c.camera_name = root["camera_name"].as<std::string>();
    const YAML::Node k = y.child(y.child(root, "camera_matrix", ""), "data", "camera_matrix");
    const std::vector<double> kv = y.numbers(k, "camera_matrix.data", 9);
    c.fx = kv[0];
    c.cx = kv[2];
    c.fy = kv[4];
    c.cy = kv[5];
    if (c.fx <= 0.0 || c.fy <= 0.0) y.fail(k, "camera_matrix.data: fx and fy must be > 0");
    if (root["distortion_model"] && root["distortion_model"].as<std::string>() != "plumb_bob")
      y.fail(root["distortion_model"], "distortion_model: only plumb_bob is supported, got '" +
                                           root["distortion_model"].as<std::string>() + "'");
    const YAML::Node dn =
        y.child(y.child(root, "distortion_coefficients", ""), "data", "distortion_coefficients");
    if (!dn.IsSequence() || (dn.size() != 5 && dn.size() != 4 && dn.size() != 0))
      y.fail(dn, "distortion_coefficients.data: expected 5 plumb_bob coefficients");
    const std::vector<double> dv = y.numbers(dn, "distortion_coefficients.data", dn.size());
    for (std::size_t i = 0; i < dv.size(); ++i) c.distortion[i] = dv[i];
    *calib = c;
  });
}

std::string writeRobotDescription(const std::string& path, const RobotDescription& r) {
  File f;
  std::string err = openForWrite(path, &f);
  if (!err.empty()) return err;
  std::fprintf(
      f.get(),
      "# signloc robot description (see docs/recording.md). Metres, radians, seconds.\n"
      "wheels:                      # differential drive, cumulative encoder ticks\n"
      "  radius_left_m: %.12g\n  radius_right_m: %.12g\n  track_width_m: %.12g\n"
      "  ticks_per_revolution: %lld\n"
      "odometry:                    # wheel odometry noise, 1 sigma\n"
      "  v_sigma_mps: %.12g\n  omega_sigma_radps: %.12g\n"
      "visual_odometry:             # visual odometry noise, 1 sigma (immune to slip)\n"
      "  v_sigma_mps: %.12g\n  omega_sigma_radps: %.12g\n"
      "camera_extrinsics:           # camera body (x fwd, y left, z up) in the robot frame;\n"
      "                             # optical frame = ROS camera_link -> optical; +pitch = down\n"
      "  x_m: %.12g\n  y_m: %.12g\n  z_m: %.12g\n"
      "  roll_rad: %.12g\n  pitch_rad: %.12g\n  yaw_rad: %.12g\n",
      r.wheel_radius_left_m, r.wheel_radius_right_m, r.track_width_m,
      static_cast<long long>(r.ticks_per_revolution), r.odometry_v_sigma_mps,
      r.odometry_omega_sigma_radps, r.visual_odometry_v_sigma_mps,
      r.visual_odometry_omega_sigma_radps, r.camera_x_m, r.camera_y_m, r.camera_z_m,
      r.camera_roll_rad, r.camera_pitch_rad, r.camera_yaw_rad);
  if (r.has_initial_pose)  // without it the localizer starts globally
    std::fprintf(f.get(),
                 "initial_pose:                # where the run starts, in the map\n"
                 "  x_m: %.12g\n  y_m: %.12g\n  yaw_rad: %.12g\n",
                 r.initial_pose.x_m, r.initial_pose.y_m, r.initial_pose.yaw_rad);
  if (r.has_ground_camera)
    std::fprintf(f.get(),
                 "ground_camera:               # downward visual-odometry camera (pinhole), optical\n"
                 "                             # centre at (x_m, y_m) in the robot frame, height_m\n"
                 "                             # above the ground; yaw 0 = image up is forward\n"
                 "  width: %d\n  height: %d\n  fx: %.12g\n  fy: %.12g\n  cx: %.12g\n  cy: %.12g\n"
                 "  x_m: %.12g\n  y_m: %.12g\n  height_m: %.12g\n  yaw_rad: %.12g\n"
                 "  height_sigma_m: %.12g\n",
                 r.ground_width, r.ground_height, r.ground_fx, r.ground_fy, r.ground_cx,
                 r.ground_cy, r.ground_x_m, r.ground_y_m, r.ground_height_m, r.ground_yaw_rad,
                 r.ground_height_sigma_m);
  return finishWrite(path, &f);
}

std::string loadRobotDescription(const std::string& path, RobotDescription* robot) {
  return guarded(path, [&] {
    Yaml y(path);
    const YAML::Node root = y.load();
    RobotDescription r;
    const YAML::Node w = y.child(root, "wheels", "");
    r.wheel_radius_left_m = y.positive(w, "radius_left_m", "wheels");
    r.wheel_radius_right_m = y.positive(w, "radius_right_m", "wheels");
    r.track_width_m = y.positive(w, "track_width_m", "wheels");
    r.ticks_per_revolution = y.integer(w, "ticks_per_revolution", "wheels");
    if (r.ticks_per_revolution <= 0) y.fail(w, "wheels.ticks_per_revolution: must be > 0");
    if (w["tick_counter_bits"]) {
      const std::int64_t bits = y.integer(w, "tick_counter_bits", "wheels");
      if (bits < 2 || bits > 64)
        y.fail(w["tick_counter_bits"],
               "wheels.tick_counter_bits: must be in 2..64, got " + std::to_string(bits));
      r.tick_counter_bits = static_cast<int>(bits);
    }
    const YAML::Node o = y.child(root, "odometry", "");
    r.odometry_v_sigma_mps = y.positive(o, "v_sigma_mps", "odometry");
    r.odometry_omega_sigma_radps = y.positive(o, "omega_sigma_radps", "odometry");
    const YAML::Node v = y.child(root, "visual_odometry", "");
    r.visual_odometry_v_sigma_mps = y.positive(v, "v_sigma_mps", "visual_odometry");
    r.visual_odometry_omega_sigma_radps = y.positive(v, "omega_sigma_radps", "visual_odometry");
    const YAML::Node e = y.child(root, "camera_extrinsics", "");
    r.camera_x_m = y.number(e, "x_m", "camera_extrinsics");
    r.camera_y_m = y.number(e, "y_m", "camera_extrinsics");
    r.camera_z_m = y.number(e, "z_m", "camera_extrinsics");
    r.camera_roll_rad = y.number(e, "roll_rad", "camera_extrinsics");
    r.camera_pitch_rad = y.number(e, "pitch_rad", "camera_extrinsics");
    r.camera_yaw_rad = y.number(e, "yaw_rad", "camera_extrinsics");
    // initial_pose is optional: without it the start is unknown (global localization).
    r.has_initial_pose = static_cast<bool>(root["initial_pose"]);
    if (r.has_initial_pose) {
      const YAML::Node p = y.child(root, "initial_pose", "");
      r.initial_pose.x_m = y.number(p, "x_m", "initial_pose");
      r.initial_pose.y_m = y.number(p, "y_m", "initial_pose");
      r.initial_pose.yaw_rad = y.number(p, "yaw_rad", "initial_pose");
    }
    if (root["ground_camera"]) {
      const YAML::Node g = y.child(root, "ground_camera", "");
      r.has_ground_camera = true;
      r.ground_width = static_cast<int>(y.integer(g, "width", "ground_camera"));
      r.ground_height = static_cast<int>(y.integer(g, "height", "ground_camera"));
      if (r.ground_width <= 0 || r.ground_height <= 0)
        y.fail(g, "ground_camera.width/height: must be > 0");
      r.ground_fx = y.positive(g, "fx", "ground_camera");
      r.ground_fy = y.positive(g, "fy", "ground_camera");
      r.ground_cx = y.number(g, "cx", "ground_camera");
      r.ground_cy = y.number(g, "cy", "ground_camera");
      r.ground_x_m = y.number(g, "x_m", "ground_camera");
      r.ground_y_m = y.number(g, "y_m", "ground_camera");
      r.ground_height_m = y.positive(g, "height_m", "ground_camera");
      r.ground_yaw_rad = y.number(g, "yaw_rad", "ground_camera");
      r.ground_height_sigma_m = y.number(g, "height_sigma_m", "ground_camera");
      if (r.ground_height_sigma_m < 0.0) y.fail(g, "ground_camera.height_sigma_m: must be >= 0");
    }
    *robot = r;
  });
}

std::string writeTum(const std::string& path, const std::vector<StampedPose>& poses) {
  File f;
  std::string err = openForWrite(path, &f);
  if (!err.empty()) return err;
  std::fprintf(f.get(), "# t x y z qx qy qz qw  (TUM; seconds, metres; robot frame in the map)\n");
  for (const StampedPose& p : poses)
    std::fprintf(f.get(), "%.9f %.6f %.6f 0 0 0 %.9f %.9f\n", p.t_s, p.pose.x_m, p.pose.y_m,
                 std::sin(0.5 * p.pose.yaw_rad), std::cos(0.5 * p.pose.yaw_rad));
  return finishWrite(path, &f);
}

std::string loadTum(const std::string& path, std::vector<StampedPose>* poses) {
  std::vector<std::string> lines;
  std::string err = readLines(path, &lines);
  if (!err.empty()) return err;
  std::vector<StampedPose> out;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string& l = lines[i];
    if (l.empty() || l[0] == '#') continue;
    double v[8];
    std::istringstream in(l);
    for (double& x : v) in >> x;
    if (!in || !std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
      return path + ":" + std::to_string(i + 1) + ": expected 't x y z qx qy qz qw', got '" + l +
             "'";
    StampedPose p;
    p.t_s = v[0];
    p.pose.x_m = v[1];
    p.pose.y_m = v[2];
    // Yaw of the rotation (planar trajectories: about z).
    p.pose.yaw_rad =
        std::atan2(2.0 * (v[7] * v[6] + v[4] * v[5]), 1.0 - 2.0 * (v[5] * v[5] + v[6] * v[6]));
    out.push_back(p);
  }
  *poses = out;
  return "";
}

std::string writeControlPoints(const std::string& path,
                               const std::vector<ControlPointRecord>& points) {
  File f;
  std::string err = openForWrite(path, &f);
  if (!err.empty()) return err;
  std::fprintf(f.get(), "name,t,x,y\n");
  for (const ControlPointRecord& p : points)
    std::fprintf(f.get(), "%s,%.9f,%.6f,%.6f\n", p.name.c_str(), p.t_s, p.x_m, p.y_m);
  return finishWrite(path, &f);
}

std::string loadControlPoints(const std::string& path, std::vector<ControlPointRecord>* points) {
  std::vector<std::string> lines;
  std::string err = readLines(path, &lines);
  if (!err.empty()) return err;
  if (lines.empty() || lines[0].rfind("name,t,x,y", 0) != 0)
    return path + ":1: expected the header 'name,t,x,y'";
  std::vector<ControlPointRecord> out;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    if (lines[i].empty()) continue;
    ControlPointRecord p;
    const std::size_t c = lines[i].find(',');
    char tail = 0;
    if (c == std::string::npos || c == 0 ||
        std::sscanf(lines[i].c_str() + c, ",%lf,%lf,%lf%c", &p.t_s, &p.x_m, &p.y_m, &tail) != 3 ||
        !std::isfinite(p.t_s) || !std::isfinite(p.x_m) || !std::isfinite(p.y_m))
      return path + ":" + std::to_string(i + 1) + ": expected 'name,t,x,y', got '" + lines[i] + "'";
    p.name = lines[i].substr(0, c);
    out.push_back(p);
  }
  *points = out;
  return "";
}

}  // namespace signloc::platform
