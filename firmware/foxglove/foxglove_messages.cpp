#include "foxglove_messages.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>

namespace signloc::foxglove {

namespace {

constexpr double kQuarterTurnRad = 1.57079632679489661923;

const Rgba kDetectionGreen{0.1, 0.9, 0.2, 1.0};
const Rgba kCentreRed{1.0, 0.2, 0.2, 1.0};
const Rgba kTransparent{0.0, 0.0, 0.0, 0.0};
const Rgba kLabelBackground{0.0, 0.0, 0.0, 0.6};
const Rgba kWhite{1.0, 1.0, 1.0, 1.0};
const Rgba kSignRed{0.8, 0.1, 0.1, 1.0};
const Rgba kRayOther{1.0, 0.7, 0.1, 0.8};

std::string signFrame(int id) {
  return "sign_" + std::to_string(id);
}

/// One foxglove.SceneEntity; `parts` fills some of its primitive arrays (by name), the others
/// are written empty (the schema requires every one).
using Filler = std::function<void(JsonWriter&)>;
void writeEntity(JsonWriter& j, std::uint64_t stamp_ns, const std::string& frame_id,
                 const std::string& id, std::uint64_t lifetime_ns,
                 const std::map<std::string, Filler>& parts) {
  j.beginObject().key("timestamp");
  writeTime(j, stamp_ns);
  j.field("frame_id", frame_id).field("id", id).key("lifetime");
  writeDuration(j, lifetime_ns);
  j.field("frame_locked", true).key("metadata").beginArray().endArray();
  for (const char* name :
       {"arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"}) {
    j.key(name).beginArray();
    const auto it = parts.find(name);
    if (it != parts.end()) it->second(j);
    j.endArray();
  }
  j.endObject();
}

/// A FrameTransform parent -> child (the child's pose in the parent).
void writeTransform(JsonWriter& j, std::uint64_t stamp_ns, const char* parent,
                    const std::string& child, const RigidTransform& T) {
  const Eigen::Quaterniond q(T.R);
  j.beginObject().key("timestamp");
  writeTime(j, stamp_ns);
  j.field("parent_frame_id", parent).field("child_frame_id", child).key("translation");
  writeVector3(j, T.t.x(), T.t.y(), T.t.z());
  j.key("rotation");
  writeQuaternion(j, q.x(), q.y(), q.z(), q.w());
  j.endObject();
}

RigidTransform planar(const Pose2& p) {
  RigidTransform T;
  T.R = Eigen::AngleAxisd(p.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.t = Eigen::Vector3d(p.x_m, p.y_m, 0.0);
  return T;
}

/// Detector pixels have the top-left pixel's centre at (0, 0); Foxglove's image coordinates
/// have the top-left pixel's top-left corner there.
constexpr double kPixelCentre = 0.5;

void writePoint2(JsonWriter& j, double u, double v, int downsample) {
  const double d = downsample;
  j.beginObject()
      .field("x", (u + kPixelCentre) / d)
      .field("y", (v + kPixelCentre) / d)
      .endObject();
}

}  // namespace

void poseInFrameMessage(JsonWriter& j, std::uint64_t stamp_ns, const Pose2& map_robot) {
  j.clear();
  j.beginObject().key("timestamp");
  writeTime(j, stamp_ns);
  j.field("frame_id", kMapFrame).key("pose");
  writePose(j, map_robot);
  j.endObject();
}

void robotTransformsMessage(JsonWriter& j, std::uint64_t stamp_ns, const Pose2& map_robot,
                            const Pose2& odom_robot, const RigidTransform& robot_camera) {
  const RigidTransform T_odom_robot = planar(odom_robot);
  const RigidTransform T_map_odom = planar(map_robot) * T_odom_robot.inverse();
  j.clear();
  j.beginObject().key("transforms").beginArray();
  writeTransform(j, stamp_ns, kMapFrame, kOdomFrame, T_map_odom);
  writeTransform(j, stamp_ns, kOdomFrame, kRobotFrame, T_odom_robot);
  writeTransform(j, stamp_ns, kRobotFrame, kCameraFrame, robot_camera);
  j.endArray().endObject();
}

void signTransformsMessage(JsonWriter& j, std::uint64_t stamp_ns,
                           const std::vector<platform::MapSign>& signs) {
  j.clear();
  j.beginObject().key("transforms").beginArray();
  for (const platform::MapSign& s : signs)
    writeTransform(j, stamp_ns, kMapFrame, signFrame(s.id),
                   SignPose{s.x_m, s.y_m, s.z_m, s.yaw_rad}.mapFromSign());
  j.endArray().endObject();
}

void signsSceneMessage(JsonWriter& j, std::uint64_t stamp_ns,
                       const std::vector<platform::MapSign>& signs, double sign_size_m) {
  // A plate in {E} (x right, y up, z out of the face), an arrow along the facing direction (+z
  // of {E}: the arrow's +x turned by -90 deg about y) and a label.
  const double half = 0.5 * sign_size_m;
  j.clear();
  j.beginObject().key("deletions").beginArray().endArray().key("entities").beginArray();
  for (const platform::MapSign& s : signs) {
    const Filler cube = [&](JsonWriter& w) {
      w.beginObject().key("pose");
      writePose(w, RigidTransform{});
      w.key("size");
      writeVector3(w, sign_size_m, sign_size_m, 0.02);
      w.key("color");
      writeColor(w, kSignRed);
      w.endObject();
    };
    const Filler arrow = [&](JsonWriter& w) {
      RigidTransform T;
      T.R = Eigen::AngleAxisd(-kQuarterTurnRad, Eigen::Vector3d::UnitY()).toRotationMatrix();
      w.beginObject().key("pose");
      writePose(w, T);
      w.field("shaft_length", half)
          .field("shaft_diameter", 0.03)
          .field("head_length", 0.12)
          .field("head_diameter", 0.08)
          .key("color");
      writeColor(w, kSignRed);
      w.endObject();
    };
    const Filler text = [&](JsonWriter& w) {
      RigidTransform T;
      T.t = Eigen::Vector3d(0.0, half + 0.15, 0.0);
      w.beginObject().key("pose");
      writePose(w, T);
      w.field("billboard", true)
          .field("font_size", 14.0)
          .field("scale_invariant", true)
          .key("color");
      writeColor(w, kWhite);
      w.field("text", "sign " + std::to_string(s.id)).endObject();
    };
    writeEntity(j, stamp_ns, signFrame(s.id), signFrame(s.id), 0,
                {{"cubes", cube}, {"arrows", arrow}, {"texts", text}});
  }
  j.endArray().endObject();
}

void calibrationMessage(JsonWriter& j, std::uint64_t stamp_ns,
                        const platform::CameraCalibration& c, int downsample) {
  // Shrunk by d: f' = f / d, and the principal point (pixel-centre coordinates) moves as every
  // pixel centre does, c' = (c + 0.5) / d - 0.5.
  const double d = std::max(1, downsample);
  const double fx = c.fx / d, fy = c.fy / d;
  const double cx = downsample > 1 ? (c.cx + 0.5) / d - 0.5 : c.cx;
  const double cy = downsample > 1 ? (c.cy + 0.5) / d - 0.5 : c.cy;
  j.clear();
  j.beginObject().key("timestamp");
  writeTime(j, stamp_ns);
  j.field("frame_id", kCameraFrame)
      .field("width", c.width / std::max(1, downsample))
      .field("height", c.height / std::max(1, downsample))
      .field("distortion_model", "plumb_bob")
      .key("D")
      .beginArray();
  for (const double k : c.distortion) j.value(k);
  j.endArray().key("K").beginArray();
  for (const double k : {fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0}) j.value(k);
  j.endArray().key("R").beginArray();
  for (const double r : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}) j.value(r);
  j.endArray().key("P").beginArray();
  for (const double p : {fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0}) j.value(p);
  j.endArray().endObject();
}

std::size_t particleStride(std::size_t n, int max_particles) {
  const std::size_t max = static_cast<std::size_t>(std::max(1, max_particles));
  return std::max<std::size_t>(1, (n + max - 1) / max);
}

void particlesMessage(JsonWriter& j, std::uint64_t stamp_ns, const Pose2* poses, std::size_t n) {
  j.clear();
  j.beginObject().key("timestamp");
  writeTime(j, stamp_ns);
  j.field("frame_id", kMapFrame).key("poses").beginArray();
  for (std::size_t i = 0; i < n; ++i) writePose(j, poses[i]);
  j.endArray().endObject();
}

void annotationsMessage(JsonWriter& j, std::uint64_t stamp_ns, const Detection* detections,
                        std::size_t n, int downsample) {
  const int ds = std::max(1, downsample);
  j.clear();
  j.beginObject().key("timestamp");
  writeTime(j, stamp_ns);
  j.key("circles").beginArray();
  for (std::size_t i = 0; i < n; ++i) {
    const Detection& d = detections[i];
    j.beginObject().key("timestamp");
    writeTime(j, stamp_ns);
    j.key("position");
    writePoint2(j, d.centre.x(), d.centre.y(), ds);
    j.field("diameter", 8.0).field("thickness", 2.0).key("fill_color");
    writeColor(j, kTransparent);
    j.key("outline_color");
    writeColor(j, kCentreRed);
    j.endObject();
  }
  j.endArray().key("points").beginArray();
  for (std::size_t i = 0; i < n; ++i)
    for (const int type : {2 /* LINE_LOOP */, 1 /* POINTS */}) {
      j.beginObject().key("timestamp");
      writeTime(j, stamp_ns);
      j.field("type", type).key("points").beginArray();
      for (const Eigen::Vector2f& p : detections[i].corners) writePoint2(j, p.x(), p.y(), ds);
      j.endArray().key("outline_color");
      writeColor(j, kDetectionGreen);
      j.key("outline_colors").beginArray().endArray().key("fill_color");
      writeColor(j, kTransparent);
      j.field("thickness", type == 1 ? 6.0 : 2.0).endObject();
    }
  j.endArray().key("texts").beginArray();
  for (std::size_t i = 0; i < n; ++i) {
    const Detection& d = detections[i];
    char label[64];
    std::snprintf(label, sizeof label, "NCC %.2f, %d P3P", static_cast<double>(d.ncc),
                  d.pose.count);
    j.beginObject().key("timestamp");
    writeTime(j, stamp_ns);
    j.key("position");
    writePoint2(j, d.corners[0].x(), static_cast<double>(d.corners[0].y()) - 12.0 * ds, ds);
    j.field("text", label).field("font_size", 12.0).key("text_color");
    writeColor(j, kWhite);
    j.key("background_color");
    writeColor(j, kLabelBackground);
    j.endObject();
  }
  j.endArray().endObject();
}

void raysMessage(JsonWriter& j, std::uint64_t stamp_ns, const Detection* detections,
                 std::size_t n, double lifetime_s) {
  const Filler rays = [&](JsonWriter& w) {
    w.beginObject().field("type", 2 /* LINE_LIST */).key("pose");
    writePose(w, RigidTransform{});
    w.field("thickness", 2.0).field("scale_invariant", true).key("points").beginArray();
    for (std::size_t i = 0; i < n; ++i)
      for (int k = 0; k < detections[i].pose.count; ++k) {
        const Eigen::Vector3d& t = detections[i].pose.solutions[static_cast<std::size_t>(k)].t;
        writeVector3(w, 0.0, 0.0, 0.0);
        writeVector3(w, t.x(), t.y(), t.z());
      }
    w.endArray().key("color");
    writeColor(w, kRayOther);
    w.key("colors").beginArray();
    for (std::size_t i = 0; i < n; ++i)
      for (int k = 0; k < detections[i].pose.count; ++k) {
        writeColor(w, k == 0 ? kDetectionGreen : kRayOther);
        writeColor(w, k == 0 ? kDetectionGreen : kRayOther);
      }
    w.endArray().key("indices").beginArray().endArray().endObject();
  };
  j.clear();
  j.beginObject().key("deletions").beginArray().endArray().key("entities").beginArray();
  writeEntity(j, stamp_ns, kCameraFrame, "detection_rays",
              static_cast<std::uint64_t>(std::llround(lifetime_s * 1e9)), {{"lines", rays}});
  j.endArray().endObject();
}

void logMessage(JsonWriter& j, std::uint64_t stamp_ns, LogLevel level, const std::string& message,
                const std::string& name) {
  j.clear();
  j.beginObject().key("timestamp");
  writeTime(j, stamp_ns);
  j.field("level", static_cast<int>(level))
      .field("message", message)
      .field("name", name)
      .field("file", "")
      .field("line", 0)
      .endObject();
}

}  // namespace signloc::foxglove
