#include "signloc/platform/calibration.hpp"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

namespace signloc::platform {
namespace {

// Thrown inside this file only; turned into CalibrationResult::error at the API boundary.
struct FieldError {
  std::string field;
  std::string problem;
};

std::string formatNumber(double x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

YAML::Node requireKey(const YAML::Node& map, const char* key, const std::string& parent) {
  const std::string field = parent.empty() ? std::string(key) : parent + "." + key;
  if (!map.IsMap()) throw FieldError{parent.empty() ? "(document)" : parent, "is not a mapping"};
  YAML::Node n = map[key];
  if (!n.IsDefined() || n.IsNull()) throw FieldError{field, "missing"};
  return n;
}

double readDouble(const YAML::Node& n, const std::string& field) {
  if (!n.IsScalar()) throw FieldError{field, "must be a number"};
  double x = 0.0;
  if (!YAML::convert<double>::decode(n, x))
    throw FieldError{field, "not a number: '" + n.Scalar() + "'"};
  if (!std::isfinite(x)) throw FieldError{field, "must be finite (got '" + n.Scalar() + "')"};
  return x;
}

int readInt(const YAML::Node& n, const std::string& field) {
  if (!n.IsScalar()) throw FieldError{field, "must be an integer"};
  int x = 0;
  if (!YAML::convert<int>::decode(n, x))
    throw FieldError{field, "not an integer: '" + n.Scalar() + "'"};
  return x;
}

int readPositiveInt(const YAML::Node& map, const char* key) {
  const int v = readInt(requireKey(map, key, ""), key);
  if (v <= 0) throw FieldError{key, "must be > 0 (got " + std::to_string(v) + ")"};
  return v;
}

struct Matrix {
  int rows = 0;
  int cols = 0;
  std::vector<double> data;
};

// {rows, cols, [dt,] data}; data must hold rows * cols finite numbers.
Matrix readMatrix(const YAML::Node& root, const char* key, bool opencv) {
  const YAML::Node m = requireKey(root, key, "");
  if (!m.IsMap()) throw FieldError{key, "must be a matrix mapping with rows, cols and data"};
  const std::string field(key);
  Matrix out;
  out.rows = readInt(requireKey(m, "rows", field), field + ".rows");
  out.cols = readInt(requireKey(m, "cols", field), field + ".cols");
  if (out.rows <= 0 || out.cols <= 0)
    throw FieldError{field, "rows and cols must be > 0 (got " + std::to_string(out.rows) + " x " +
                                std::to_string(out.cols) + ")"};
  if (opencv) {
    const YAML::Node dt = requireKey(m, "dt", field);
    const std::string t = dt.IsScalar() ? dt.Scalar() : "";
    if (t != "d" && t != "f")
      throw FieldError{field + ".dt", "element type must be 'd' or 'f' (got '" + t + "')"};
  }
  const YAML::Node data = requireKey(m, "data", field);
  if (!data.IsSequence()) throw FieldError{field + ".data", "must be a list of numbers"};
  const std::size_t expected =
      static_cast<std::size_t>(out.rows) * static_cast<std::size_t>(out.cols);
  if (data.size() != expected)
    throw FieldError{field + ".data", "has " + std::to_string(data.size()) + " numbers but " +
                                          std::to_string(out.rows) + " x " +
                                          std::to_string(out.cols) + " needs " +
                                          std::to_string(expected)};
  out.data.reserve(expected);
  for (std::size_t i = 0; i < data.size(); ++i)
    out.data.push_back(readDouble(data[i], field + ".data[" + std::to_string(i) + "]"));
  return out;
}

void requireShape(const Matrix& m, const char* key, int rows, int cols) {
  if (m.rows != rows || m.cols != cols)
    throw FieldError{key, "must be " + std::to_string(rows) + " x " + std::to_string(cols) +
                              " (got " + std::to_string(m.rows) + " x " + std::to_string(m.cols) +
                              ")"};
}

PinholeIntrinsics intrinsicsFrom(const Matrix& K) {
  requireShape(K, "camera_matrix", 3, 3);
  const auto& d = K.data;
  if (!(d[0] > 0.0))
    throw FieldError{"camera_matrix.data[0]",
                     "focal length fx must be > 0 (got " + formatNumber(d[0]) + ")"};
  if (!(d[4] > 0.0))
    throw FieldError{"camera_matrix.data[4]",
                     "focal length fy must be > 0 (got " + formatNumber(d[4]) + ")"};
  if (d[1] != 0.0)
    throw FieldError{"camera_matrix.data[1]",
                     "skew must be 0 (got " + formatNumber(d[1]) + "; not supported)"};
  if (d[3] != 0.0 || d[6] != 0.0 || d[7] != 0.0 || d[8] != 1.0)
    throw FieldError{"camera_matrix.data", "must have the form [fx 0 cx; 0 fy cy; 0 0 1]"};
  return PinholeIntrinsics{d[0], d[4], d[2], d[5]};
}

// 4, 5, 8, 12 or 14 coefficients in OpenCV order; only plumb_bob terms may be nonzero.
PlumbBobDistortion distortionFrom(const Matrix& D, const char* key, bool allow_opencv_lengths) {
  if (D.rows != 1 && D.cols != 1)
    throw FieldError{key, "must be a row or column vector (got " + std::to_string(D.rows) + " x " +
                              std::to_string(D.cols) + ")"};
  const std::size_t n = D.data.size();
  const bool ok_len =
      allow_opencv_lengths ? (n == 4 || n == 5 || n == 8 || n == 12 || n == 14) : (n == 5);
  if (!ok_len)
    throw FieldError{key, "plumb_bob needs " + std::string(allow_opencv_lengths ? "4 or 5" : "5") +
                              " coefficients (k1, k2, p1, p2, k3); got " + std::to_string(n)};
  for (std::size_t i = 5; i < n; ++i) {
    if (D.data[i] != 0.0)
      throw FieldError{std::string(key) + ".data[" + std::to_string(i) + "]",
                       "unsupported distortion model: rational / thin-prism / tilt coefficient " +
                           formatNumber(D.data[i]) + " is not 0 (signloc implements plumb_bob)"};
  }
  return PlumbBobDistortion{D.data[0], D.data[1], D.data[2], D.data[3], n >= 5 ? D.data[4] : 0.0};
}

CalibrationResult finish(const std::string& source, int width, int height,
                         const PinholeIntrinsics& k, const PlumbBobDistortion& d,
                         CalibrationFormat format, std::string name) {
  CalibrationResult r;
  auto model = CameraModel::create(width, height, k, d);
  if (!model.isOk()) {
    r.error = source + ": " + model.status().message();
    return r;
  }
  r.ok = true;
  r.calibration.camera = model.value();
  r.calibration.camera_name = std::move(name);
  r.calibration.format = format;
  return r;
}

template <typename Body>
CalibrationResult guarded(const std::string& source, Body body) {
  CalibrationResult r;
  try {
    return body();
  } catch (const FieldError& e) {
    r.error = source + ": " + e.field + ": " + e.problem;
  } catch (const YAML::ParserException& e) {
    r.error =
        source + ": YAML syntax error at line " + std::to_string(e.mark.line + 1) + ": " + e.msg;
  } catch (const YAML::Exception& e) {
    r.error = source + ": YAML error: " + e.what();
  } catch (const std::exception& e) {
    r.error = source + ": " + e.what();
  }
  return r;
}

YAML::Node loadRoot(const std::string& text) {
  YAML::Node root = YAML::Load(text);
  if (!root.IsMap()) throw FieldError{"(document)", "is not a YAML mapping of calibration fields"};
  return root;
}

bool readFile(const std::string& path, std::string& text, std::string& error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = path + ": cannot open file (" + std::strerror(errno) + ")";
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) {
    error = path + ": read error";
    return false;
  }
  text = ss.str();
  return true;
}

}  // namespace

CalibrationResult parseRosCameraInfo(const std::string& text, const std::string& source) {
  return guarded(source, [&]() {
    const YAML::Node root = loadRoot(text);
    const int width = readPositiveInt(root, "image_width");
    const int height = readPositiveInt(root, "image_height");
    std::string name;
    if (root["camera_name"].IsDefined() && root["camera_name"].IsScalar())
      name = root["camera_name"].Scalar();
    const PinholeIntrinsics k = intrinsicsFrom(readMatrix(root, "camera_matrix", false));
    const YAML::Node model = requireKey(root, "distortion_model", "");
    const std::string model_name = model.IsScalar() ? model.Scalar() : "";
    if (model_name != "plumb_bob")
      throw FieldError{"distortion_model", "unknown or unsupported distortion model '" +
                                               model_name + "' (signloc implements plumb_bob)"};
    const Matrix D = readMatrix(root, "distortion_coefficients", false);
    const PlumbBobDistortion d = distortionFrom(D, "distortion_coefficients", false);
    if (root["rectification_matrix"].IsDefined())
      requireShape(readMatrix(root, "rectification_matrix", false), "rectification_matrix", 3, 3);
    if (root["projection_matrix"].IsDefined())
      requireShape(readMatrix(root, "projection_matrix", false), "projection_matrix", 3, 4);
    return finish(source, width, height, k, d, CalibrationFormat::kRosCameraInfo, name);
  });
}

CalibrationResult parseOpenCvCalibration(const std::string& text, const std::string& source) {
  return guarded(source, [&]() {
    // OpenCV writes "%YAML:1.0" (a colon, not YAML's "%YAML 1.x" directive): drop that line.
    std::string body = text;
    if (body.rfind("%YAML:", 0) == 0) {
      const std::size_t eol = body.find('\n');
      body = eol == std::string::npos ? std::string() : body.substr(eol + 1);
    }
    const YAML::Node root = loadRoot(body);
    const int width = readPositiveInt(root, "image_width");
    const int height = readPositiveInt(root, "image_height");
    const PinholeIntrinsics k = intrinsicsFrom(readMatrix(root, "camera_matrix", true));
    const PlumbBobDistortion d = distortionFrom(readMatrix(root, "distortion_coefficients", true),
                                                "distortion_coefficients", true);
    return finish(source, width, height, k, d, CalibrationFormat::kOpenCvFileStorage, "");
  });
}

CalibrationResult loadCalibration(const std::string& path, CalibrationFormat format) {
  CalibrationResult r;
  std::string text;
  if (!readFile(path, text, r.error)) return r;
  return format == CalibrationFormat::kOpenCvFileStorage ? parseOpenCvCalibration(text, path)
                                                         : parseRosCameraInfo(text, path);
}

CalibrationResult parseCalibration(const std::string& text, const std::string& source) {
  const bool opencv =
      text.rfind("%YAML:", 0) == 0 || text.find("!!opencv-matrix") != std::string::npos;
  return opencv ? parseOpenCvCalibration(text, source) : parseRosCameraInfo(text, source);
}

CalibrationResult loadCalibration(const std::string& path) {
  CalibrationResult r;
  std::string text;
  if (!readFile(path, text, r.error)) return r;
  return parseCalibration(text, path);
}

}  // namespace signloc::platform
