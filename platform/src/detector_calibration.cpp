#include "signloc/platform/detector_calibration.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

namespace signloc::platform {

namespace {
struct Bad {
  std::string what;
};

std::vector<double> numbers(const YAML::Node& n, const std::string& field) {
  if (!n || !n.IsSequence()) throw Bad{"field '" + field + "' must be a list of numbers"};
  std::vector<double> v;
  for (const auto& e : n) {
    double x = 0.0;
    if (!e.IsScalar() || !YAML::convert<double>::decode(e, x) || !std::isfinite(x))
      throw Bad{"field '" + field + "' has a non-numeric or non-finite entry"};
    v.push_back(x);
  }
  return v;
}

int positiveInt(const YAML::Node& root, const char* key) {
  const YAML::Node n = root[key];
  int v = 0;
  if (!n) throw Bad{std::string("missing field '") + key + "'"};
  if (!n.IsScalar() || !YAML::convert<int>::decode(n, v) || v <= 0)
    throw Bad{std::string("field '") + key + "' must be a positive integer"};
  return v;
}
}  // namespace

DetectorCalibrationResult parseDetectorCalibration(const std::string& text_in,
                                                   const std::string& name) {
  DetectorCalibrationResult r;
  try {
    std::string text = text_in;
    // OpenCV writes a YAML 1.0 directive ("%YAML:1.0") yaml-cpp does not accept.
    if (text.rfind("%YAML", 0) == 0)
      text = text.substr(text.find('\n') == std::string::npos ? text.size() : text.find('\n') + 1);
    const YAML::Node root = YAML::Load(text);
    if (!root || !root.IsMap()) throw Bad{"not a YAML mapping (empty or wrong file?)"};
    DetectorCamera c;
    c.width = positiveInt(root, "image_width");
    c.height = positiveInt(root, "image_height");
    const YAML::Node K = root["camera_matrix"];
    if (!K) throw Bad{"missing field 'camera_matrix'"};
    const std::vector<double> k = numbers(K["data"], "camera_matrix.data");
    if (k.size() != 9) throw Bad{"field 'camera_matrix.data' must have 9 numbers"};
    c.fx = k[0];
    c.cx = k[2];
    c.fy = k[4];
    c.cy = k[5];
    if (k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0)
      throw Bad{"field 'camera_matrix' must be [fx 0 cx; 0 fy cy; 0 0 1] (no skew)"};
    if (root["distortion_model"]) {
      const std::string model = root["distortion_model"].as<std::string>();
      if (model != "plumb_bob" && model != "rational_polynomial")
        throw Bad{"unsupported distortion_model '" + model + "' (plumb_bob only)"};
    }
    const YAML::Node D = root["distortion_coefficients"];
    if (!D) throw Bad{"missing field 'distortion_coefficients'"};
    const std::vector<double> d = numbers(D["data"], "distortion_coefficients.data");
    if (d.size() != 4 && d.size() != 5 && d.size() != 8)
      throw Bad{"field 'distortion_coefficients.data' must have 4, 5 or 8 numbers"};
    if (d.size() == 8 && (d[5] != 0.0 || d[6] != 0.0 || d[7] != 0.0))
      throw Bad{"rational distortion terms k4..k6 are not supported"};
    c.k1 = d[0];
    c.k2 = d[1];
    c.p1 = d[2];
    c.p2 = d[3];
    c.k3 = d.size() >= 5 ? d[4] : 0.0;
    const Status s = c.validate();
    if (!s) throw Bad{s.message()};
    r.camera = c;
    r.ok = true;
  } catch (const Bad& b) {
    r.error = name + ": " + b.what;
  } catch (const YAML::Exception& e) {
    r.error = name + ": malformed YAML: " + e.what();
  }
  return r;
}

DetectorCalibrationResult readDetectorCalibration(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    DetectorCalibrationResult r;
    r.error = path + ": cannot open calibration file";
    return r;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return parseDetectorCalibration(ss.str(), path);
}

}  // namespace signloc::platform
