#include "foxglove_json.hpp"

#include <charconv>

#include <Eigen/Geometry>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <utility>

namespace signloc::foxglove {

// ---- JsonWriter -------------------------------------------------------------------------------

void JsonWriter::separate() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (!first_.empty()) {
    if (!first_.back()) out_ += ',';
    first_.back() = false;
  }
}

JsonWriter& JsonWriter::beginObject() {
  separate();
  out_ += '{';
  first_.push_back(true);
  return *this;
}

JsonWriter& JsonWriter::endObject() {
  out_ += '}';
  first_.pop_back();
  return *this;
}

JsonWriter& JsonWriter::beginArray() {
  separate();
  out_ += '[';
  first_.push_back(true);
  return *this;
}

JsonWriter& JsonWriter::endArray() {
  out_ += ']';
  first_.pop_back();
  return *this;
}

JsonWriter& JsonWriter::key(const char* name) {
  separate();
  out_ += '"';
  out_ += name;  // keys are the schemas' field names: plain ASCII, nothing to escape
  out_ += "\":";
  after_key_ = true;
  return *this;
}

JsonWriter& JsonWriter::value(double v) {
  separate();
  if (!std::isfinite(v)) {
    out_ += "null";
    return *this;
  }
  // std::to_chars with a precision formats as printf's %.10g does, several times faster (the
  // live stream writes ~1500 numbers per snapshot).
  char buf[32];
  const std::to_chars_result r =
      std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 10);
  out_.append(buf, r.ptr);
  return *this;
}

JsonWriter& JsonWriter::value(std::int64_t v) {
  separate();
  out_ += std::to_string(v);
  return *this;
}

JsonWriter& JsonWriter::value(std::uint64_t v) {
  separate();
  out_ += std::to_string(v);
  return *this;
}

JsonWriter& JsonWriter::value(bool v) {
  separate();
  out_ += v ? "true" : "false";
  return *this;
}

JsonWriter& JsonWriter::value(const std::string& v) {
  separate();
  out_ += '"';
  for (const char c : v) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out_ += '\\';
      out_ += c;
    } else if (u < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", u);
      out_ += buf;
    } else {
      out_ += c;
    }
  }
  out_ += '"';
  return *this;
}

void JsonWriter::clear() {
  out_.clear();
  first_.clear();
  after_key_ = false;
}

// ---- message parts ----------------------------------------------------------------------------

void writeTime(JsonWriter& j, std::uint64_t stamp_ns) {
  j.beginObject()
      .field("sec", static_cast<std::uint64_t>(stamp_ns / 1000000000u))
      .field("nsec", static_cast<std::uint64_t>(stamp_ns % 1000000000u))
      .endObject();
}

void writeDuration(JsonWriter& j, std::uint64_t duration_ns) {
  writeTime(j, duration_ns);
}

void writeVector3(JsonWriter& j, double x, double y, double z) {
  j.beginObject().field("x", x).field("y", y).field("z", z).endObject();
}

void writeQuaternion(JsonWriter& j, double x, double y, double z, double w) {
  j.beginObject().field("x", x).field("y", y).field("z", z).field("w", w).endObject();
}

void writePose(JsonWriter& j, const Pose2& pose, double z_m) {
  j.beginObject().key("position");
  writeVector3(j, pose.x_m, pose.y_m, z_m);
  j.key("orientation");
  writeQuaternion(j, 0.0, 0.0, std::sin(0.5 * pose.yaw_rad), std::cos(0.5 * pose.yaw_rad));
  j.endObject();
}

void writePose(JsonWriter& j, const RigidTransform& T) {
  const Eigen::Quaterniond q(T.R);
  j.beginObject().key("position");
  writeVector3(j, T.t.x(), T.t.y(), T.t.z());
  j.key("orientation");
  writeQuaternion(j, q.x(), q.y(), q.z(), q.w());
  j.endObject();
}

void writeColor(JsonWriter& j, const Rgba& c) {
  j.beginObject().field("r", c.r).field("g", c.g).field("b", c.b).field("a", c.a).endObject();
}

// ---- schemas ----------------------------------------------------------------------------------

namespace {

/// A field of an object schema: name (a trailing '?' marks it optional) and its schema.
using Field = std::pair<std::string, std::string>;

std::string quoted(const std::string& s) {
  return "\"" + s + "\"";
}

std::string object(const std::string& title, const std::vector<Field>& fields) {
  std::string props, required;
  for (const Field& f : fields) {
    const bool optional = !f.first.empty() && f.first.back() == '?';
    const std::string name = optional ? f.first.substr(0, f.first.size() - 1) : f.first;
    props += (props.empty() ? "" : ",") + quoted(name) + ":" + f.second;
    if (!optional) required += (required.empty() ? "" : ",") + quoted(name);
  }
  return "{\"title\":" + quoted(title) + ",\"type\":\"object\",\"properties\":{" + props +
         "},\"required\":[" + required + "]}";
}

std::string arrayOf(const std::string& items) {
  return "{\"type\":\"array\",\"items\":" + items + "}";
}

std::string enumeration(const std::string& title,
                        const std::vector<std::pair<std::string, int>>& values) {
  std::string alternatives;
  for (const auto& v : values)
    alternatives += (alternatives.empty() ? "" : ",") + std::string("{\"title\":") +
                    quoted(v.first) + ",\"const\":" + std::to_string(v.second) + "}";
  return "{\"title\":" + quoted(title) + ",\"oneOf\":[" + alternatives + "]}";
}

const std::string kNumber = "{\"type\":\"number\"}";
const std::string kString = "{\"type\":\"string\"}";
const std::string kBoolean = "{\"type\":\"boolean\"}";
const std::string kUnsigned = "{\"type\":\"integer\",\"minimum\":0}";
const std::string kInteger = "{\"type\":\"integer\"}";
const std::string kNanoseconds = "{\"type\":\"integer\",\"minimum\":0,\"maximum\":999999999}";
const std::string kBase64 = "{\"type\":\"string\",\"contentEncoding\":\"base64\"}";

std::string time() {
  return object("time", {{"sec?", kUnsigned}, {"nsec?", kNanoseconds}});
}
std::string duration() {
  return object("duration", {{"sec?", kInteger}, {"nsec?", kNanoseconds}});
}
std::string xyz(const char* title) {
  return object(title, {{"x", kNumber}, {"y", kNumber}, {"z", kNumber}});
}
std::string vector3() {
  return xyz("foxglove.Vector3");
}
std::string point3() {
  return xyz("foxglove.Point3");
}
std::string point2() {
  return object("foxglove.Point2", {{"x", kNumber}, {"y", kNumber}});
}
std::string quaternion() {
  return object("foxglove.Quaternion",
                {{"x", kNumber}, {"y", kNumber}, {"z", kNumber}, {"w", kNumber}});
}
std::string pose() {
  return object("foxglove.Pose", {{"position", vector3()}, {"orientation", quaternion()}});
}
std::string color() {
  return object("foxglove.Color", {{"r", kNumber}, {"g", kNumber}, {"b", kNumber}, {"a", kNumber}});
}
std::string keyValues() {
  return arrayOf(object("foxglove.KeyValuePair", {{"key", kString}, {"value", kString}}));
}

std::string poseInFrame() {
  return object("foxglove.PoseInFrame",
                {{"timestamp", time()}, {"frame_id", kString}, {"pose", pose()}});
}
std::string posesInFrame() {
  return object("foxglove.PosesInFrame",
                {{"timestamp", time()}, {"frame_id", kString}, {"poses", arrayOf(pose())}});
}
std::string frameTransforms() {
  const std::string transform = object("foxglove.FrameTransform", {{"timestamp", time()},
                                                                   {"parent_frame_id", kString},
                                                                   {"child_frame_id", kString},
                                                                   {"translation", vector3()},
                                                                   {"rotation", quaternion()}});
  return object("foxglove.FrameTransforms", {{"transforms", arrayOf(transform)}});
}
std::string log() {
  const std::string level = enumeration(
      "foxglove.LogLevel",
      {{"UNKNOWN", 0}, {"DEBUG", 1}, {"INFO", 2}, {"WARNING", 3}, {"ERROR", 4}, {"FATAL", 5}});
  return object("foxglove.Log", {{"timestamp", time()},
                                 {"level", level},
                                 {"message", kString},
                                 {"name", kString},
                                 {"file", kString},
                                 {"line", kUnsigned}});
}
std::string imageAnnotations() {
  const std::string circle = object("foxglove.CircleAnnotation", {{"timestamp", time()},
                                                                  {"position", point2()},
                                                                  {"diameter", kNumber},
                                                                  {"thickness", kNumber},
                                                                  {"fill_color", color()},
                                                                  {"outline_color", color()},
                                                                  {"metadata?", keyValues()}});
  const std::string points_type = enumeration(
      "foxglove.PointsAnnotationType",
      {{"UNKNOWN", 0}, {"POINTS", 1}, {"LINE_LOOP", 2}, {"LINE_STRIP", 3}, {"LINE_LIST", 4}});
  const std::string points =
      object("foxglove.PointsAnnotation", {{"timestamp", time()},
                                           {"type", points_type},
                                           {"points", arrayOf(point2())},
                                           {"outline_color", color()},
                                           {"outline_colors", arrayOf(color())},
                                           {"fill_color", color()},
                                           {"thickness", kNumber},
                                           {"metadata?", keyValues()}});
  const std::string text = object("foxglove.TextAnnotation", {{"timestamp", time()},
                                                              {"position", point2()},
                                                              {"text", kString},
                                                              {"font_size", kNumber},
                                                              {"text_color", color()},
                                                              {"background_color", color()},
                                                              {"metadata?", keyValues()}});
  return object("foxglove.ImageAnnotations", {{"timestamp?", time()},
                                              {"circles", arrayOf(circle)},
                                              {"points", arrayOf(points)},
                                              {"texts", arrayOf(text)},
                                              {"metadata?", keyValues()}});
}
std::string sceneUpdate() {
  const std::string deletion_type =
      enumeration("foxglove.SceneEntityDeletionType", {{"MATCHING_ID", 0}, {"ALL", 1}});
  const std::string deletion =
      object("foxglove.SceneEntityDeletion",
             {{"timestamp", time()}, {"type", deletion_type}, {"id", kString}});
  const std::string arrow = object("foxglove.ArrowPrimitive", {{"pose", pose()},
                                                               {"shaft_length", kNumber},
                                                               {"shaft_diameter", kNumber},
                                                               {"head_length", kNumber},
                                                               {"head_diameter", kNumber},
                                                               {"color", color()}});
  const auto box = [](const char* title) {
    return object(title, {{"pose", pose()}, {"size", vector3()}, {"color", color()}});
  };
  const std::string cylinder = object("foxglove.CylinderPrimitive", {{"pose", pose()},
                                                                     {"size", vector3()},
                                                                     {"bottom_scale", kNumber},
                                                                     {"top_scale", kNumber},
                                                                     {"color", color()}});
  const std::string line_type =
      enumeration("foxglove.LineType", {{"LINE_STRIP", 0}, {"LINE_LOOP", 1}, {"LINE_LIST", 2}});
  const std::string line = object("foxglove.LinePrimitive", {{"type", line_type},
                                                             {"pose", pose()},
                                                             {"thickness", kNumber},
                                                             {"scale_invariant", kBoolean},
                                                             {"points", arrayOf(point3())},
                                                             {"color", color()},
                                                             {"colors", arrayOf(color())},
                                                             {"indices", arrayOf(kUnsigned)}});
  const std::string triangles =
      object("foxglove.TriangleListPrimitive", {{"pose", pose()},
                                                {"points", arrayOf(point3())},
                                                {"color", color()},
                                                {"colors", arrayOf(color())},
                                                {"indices", arrayOf(kUnsigned)}});
  const std::string text = object("foxglove.TextPrimitive", {{"pose", pose()},
                                                             {"billboard", kBoolean},
                                                             {"font_size", kNumber},
                                                             {"scale_invariant", kBoolean},
                                                             {"color", color()},
                                                             {"text", kString}});
  const std::string model = object("foxglove.ModelPrimitive", {{"pose", pose()},
                                                               {"scale", vector3()},
                                                               {"color", color()},
                                                               {"override_color", kBoolean},
                                                               {"url", kString},
                                                               {"media_type", kString},
                                                               {"data", kBase64}});
  const std::string entity =
      object("foxglove.SceneEntity", {{"timestamp", time()},
                                      {"frame_id", kString},
                                      {"id", kString},
                                      {"lifetime", duration()},
                                      {"frame_locked", kBoolean},
                                      {"metadata", keyValues()},
                                      {"arrows", arrayOf(arrow)},
                                      {"cubes", arrayOf(box("foxglove.CubePrimitive"))},
                                      {"spheres", arrayOf(box("foxglove.SpherePrimitive"))},
                                      {"cylinders", arrayOf(cylinder)},
                                      {"lines", arrayOf(line)},
                                      {"triangles", arrayOf(triangles)},
                                      {"texts", arrayOf(text)},
                                      {"models", arrayOf(model)}});
  return object("foxglove.SceneUpdate",
                {{"deletions", arrayOf(deletion)}, {"entities", arrayOf(entity)}});
}
std::string cameraCalibration() {
  return object("foxglove.CameraCalibration", {{"timestamp", time()},
                                               {"frame_id", kString},
                                               {"width", kUnsigned},
                                               {"height", kUnsigned},
                                               {"distortion_model", kString},
                                               {"D", arrayOf(kNumber)},
                                               {"K", arrayOf(kNumber)},
                                               {"R", arrayOf(kNumber)},
                                               {"P", arrayOf(kNumber)}});
}

}  // namespace

const std::vector<std::string>& schemaNames() {
  static const std::vector<std::string> kNames = {
      "foxglove.PoseInFrame",      "foxglove.PosesInFrame",
      "foxglove.FrameTransforms",  "foxglove.Log",
      "foxglove.ImageAnnotations", "foxglove.SceneUpdate",
      "foxglove.CameraCalibration"};
  return kNames;
}

std::string schemaJson(const std::string& name) {
  if (name == "foxglove.PoseInFrame") return poseInFrame();
  if (name == "foxglove.PosesInFrame") return posesInFrame();
  if (name == "foxglove.FrameTransforms") return frameTransforms();
  if (name == "foxglove.Log") return log();
  if (name == "foxglove.ImageAnnotations") return imageAnnotations();
  if (name == "foxglove.SceneUpdate") return sceneUpdate();
  if (name == "foxglove.CameraCalibration") return cameraCalibration();
  return "";
}

}  // namespace signloc::foxglove
