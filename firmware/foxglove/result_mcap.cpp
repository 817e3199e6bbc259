#include "result_mcap.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <utility>

#include "signloc/sim/replay.hpp"

namespace signloc::foxglove {

namespace {

constexpr double kQuarterTurnRad = 1.57079632679489661923;
constexpr const char* kMapFrame = "map";
constexpr const char* kOdomFrame = "odom";
constexpr const char* kRobotFrame = "base_link";
constexpr const char* kCameraFrame = "camera";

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

void writePoint2(JsonWriter& j, double u, double v) {
  j.beginObject().field("x", u + kPixelCentre).field("y", v + kPixelCentre).endObject();
}

}  // namespace

std::string ResultMcapWriter::open(const std::string& path, const ResultScene& scene,
                                   const ResultMcapOptions& options) {
  scene_ = scene;
  options_ = options;
  options_.max_particles = std::max(1, options_.max_particles);
  platform::McapResult r = recording_.open(path, options_.mcap);
  if (!r.ok()) return r.error;
  platform::McapWriter& mcap = recording_.mcap();
  std::map<std::string, std::uint16_t> schema_ids;
  for (const std::string& name : schemaNames()) {
    std::uint16_t id = 0;
    r = mcap.addSchema(name, "jsonschema", schemaJson(name), &id);
    if (!r.ok()) return r.error;
    schema_ids[name] = id;
  }
  const Channel channels[] = {
      {kTopicEstimate, "foxglove.PoseInFrame", &estimate_},
      {kTopicTruth, "foxglove.PoseInFrame", &truth_},
      {kTopicParticles, "foxglove.PosesInFrame", &particles_},
      {kTopicDetections, "foxglove.SceneUpdate", &detections_},
      {kTopicTransforms, "foxglove.FrameTransforms", &transforms_},
      {kTopicSigns, "foxglove.SceneUpdate", &signs_},
      {kTopicAnnotations, "foxglove.ImageAnnotations", &annotations_},
      {kTopicCalibration, "foxglove.CameraCalibration", &calibration_},
      {kTopicLog, "foxglove.Log", &log_},
  };
  for (const Channel& c : channels) {
    r = mcap.addChannel(c.topic, "json", schema_ids.at(c.schema), {}, c.id);
    if (!r.ok()) return r.error;
  }
  return "";
}

void ResultMcapWriter::keep(const platform::McapResult& r) {
  if (!r.ok() && error_.empty()) error_ = r.error;
}

void ResultMcapWriter::writeJson(std::uint16_t channel, std::uint64_t stamp_ns) {
  if (!static_written_) writeStatic(stamp_ns);
  keep(recording_.mcap().write(channel, stamp_ns, json_.str().data(), json_.str().size()));
}

void ResultMcapWriter::writeStatic(std::uint64_t stamp_ns) {
  static_written_ = true;
  // The signs' frames, then the signs: a plate in {E} (x right, y up, z out of the face), an
  // arrow along the facing direction (+z of {E}: the arrow's +x turned by -90 deg about y) and
  // a label.
  json_.clear();
  json_.beginObject().key("transforms").beginArray();
  for (const platform::MapSign& s : scene_.signs)
    writeTransform(json_, stamp_ns, kMapFrame, signFrame(s.id),
                   SignPose{s.x_m, s.y_m, s.z_m, s.yaw_rad}.mapFromSign());
  json_.endArray().endObject();
  keep(recording_.mcap().write(transforms_, stamp_ns, json_.str().data(), json_.str().size()));

  const double half = 0.5 * options_.sign_size_m;
  json_.clear();
  json_.beginObject().key("deletions").beginArray().endArray().key("entities").beginArray();
  for (const platform::MapSign& s : scene_.signs) {
    const Filler cube = [&](JsonWriter& j) {
      j.beginObject().key("pose");
      writePose(j, RigidTransform{});
      j.key("size");
      writeVector3(j, options_.sign_size_m, options_.sign_size_m, 0.02);
      j.key("color");
      writeColor(j, kSignRed);
      j.endObject();
    };
    const Filler arrow = [&](JsonWriter& j) {
      RigidTransform T;
      T.R = Eigen::AngleAxisd(-kQuarterTurnRad, Eigen::Vector3d::UnitY()).toRotationMatrix();
      j.beginObject().key("pose");
      writePose(j, T);
      j.field("shaft_length", half)
          .field("shaft_diameter", 0.03)
          .field("head_length", 0.12)
          .field("head_diameter", 0.08)
          .key("color");
      writeColor(j, kSignRed);
      j.endObject();
    };
    const Filler text = [&](JsonWriter& j) {
      RigidTransform T;
      T.t = Eigen::Vector3d(0.0, half + 0.15, 0.0);
      j.beginObject().key("pose");
      writePose(j, T);
      j.field("billboard", true)
          .field("font_size", 14.0)
          .field("scale_invariant", true)
          .key("color");
      writeColor(j, kWhite);
      j.field("text", "sign " + std::to_string(s.id)).endObject();
    };
    writeEntity(json_, stamp_ns, signFrame(s.id), signFrame(s.id), 0,
                {{"cubes", cube}, {"arrows", arrow}, {"texts", text}});
  }
  json_.endArray().endObject();
  keep(recording_.mcap().write(signs_, stamp_ns, json_.str().data(), json_.str().size()));

  // calib.yaml as a CameraCalibration: K row-major, R = I, P = [K | 0].
  const platform::CameraCalibration& c = scene_.calibration;
  json_.clear();
  json_.beginObject().key("timestamp");
  writeTime(json_, stamp_ns);
  json_.field("frame_id", kCameraFrame)
      .field("width", c.width)
      .field("height", c.height)
      .field("distortion_model", "plumb_bob")
      .key("D")
      .beginArray();
  for (const double d : c.distortion) json_.value(d);
  json_.endArray().key("K").beginArray();
  for (const double k : {c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0}) json_.value(k);
  json_.endArray().key("R").beginArray();
  for (const double r : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}) json_.value(r);
  json_.endArray().key("P").beginArray();
  for (const double p : {c.fx, 0.0, c.cx, 0.0, 0.0, c.fy, c.cy, 0.0, 0.0, 0.0, 1.0, 0.0})
    json_.value(p);
  json_.endArray().endObject();
  keep(recording_.mcap().write(calibration_, stamp_ns, json_.str().data(), json_.str().size()));
}

void ResultMcapWriter::writeInput(const platform::RecordingEvent& ev) {
  if (!static_written_) writeStatic(ev.stamp_ns);
  using Kind = platform::RecordingEvent::Kind;
  switch (ev.kind) {
    case Kind::kFrame:
      keep(recording_.write(ev.frame));
      break;
    case Kind::kWheelTicks:
      if (have_ticks_)
        odom_robot_ = sim::advanceDeadReckoning(odom_robot_, last_ticks_, ev.ticks, scene_.robot);
      last_ticks_ = ev.ticks;
      have_ticks_ = true;
      keep(recording_.write(ev.ticks));
      break;
    case Kind::kVisualOdometry:
      keep(recording_.write(ev.vo));
      break;
    case Kind::kControlPoint:
      keep(recording_.write(ev.control_point));
      break;
    case Kind::kGroundTruth:
      keep(recording_.write(ev.ground_truth));
      break;
    case Kind::kGroundFrame:
      // The ground camera's frames (30-100 Hz) feed the visual odometry, whose result is in the
      // estimate; copying them would double the result's size for a view nobody reads.
      break;
  }
}

void ResultMcapWriter::writePoseInFrame(std::uint16_t channel, std::uint64_t stamp_ns,
                                        const Pose2& map_robot) {
  json_.clear();
  json_.beginObject().key("timestamp");
  writeTime(json_, stamp_ns);
  json_.field("frame_id", kMapFrame).key("pose");
  writePose(json_, map_robot);
  json_.endObject();
  writeJson(channel, stamp_ns);
}

void ResultMcapWriter::writeEstimate(std::uint64_t stamp_ns, const Pose2& map_robot) {
  writePoseInFrame(estimate_, stamp_ns, map_robot);

  // map -> odom is what the filter corrects: T_map_odom = T_map_robot * T_odom_robot^-1.
  const RigidTransform odom_robot = planar(odom_robot_);
  const RigidTransform map_odom = planar(map_robot) * odom_robot.inverse();
  json_.clear();
  json_.beginObject().key("transforms").beginArray();
  writeTransform(json_, stamp_ns, kMapFrame, kOdomFrame, map_odom);
  writeTransform(json_, stamp_ns, kOdomFrame, kRobotFrame, odom_robot);
  writeTransform(json_, stamp_ns, kRobotFrame, kCameraFrame, scene_.extrinsics.robot_from_camera);
  json_.endArray().endObject();
  writeJson(transforms_, stamp_ns);
}

void ResultMcapWriter::writeTruth(std::uint64_t stamp_ns, const Pose2& map_robot) {
  writePoseInFrame(truth_, stamp_ns, map_robot);
}

void ResultMcapWriter::writeParticles(std::uint64_t stamp_ns, const ParticleFilter& filter) {
  const std::size_t n = filter.size();
  const std::size_t max = static_cast<std::size_t>(options_.max_particles);
  const std::size_t stride = std::max<std::size_t>(1, (n + max - 1) / max);
  json_.clear();
  json_.beginObject().key("timestamp");
  writeTime(json_, stamp_ns);
  json_.field("frame_id", kMapFrame).key("poses").beginArray();
  for (std::size_t i = 0; i < n; i += stride) writePose(json_, filter.particle(i));
  json_.endArray().endObject();
  writeJson(particles_, stamp_ns);
}

void ResultMcapWriter::addDetection(const Detection& detection) {
  frame_detections_.push_back(detection);
}

void ResultMcapWriter::writeFrameResults(std::uint64_t stamp_ns) {
  // The image: per detection the corner quadrilateral and its corners (green), the centre (red)
  // and a label with the NCC score and the number of P3P solutions.
  json_.clear();
  json_.beginObject().key("timestamp");
  writeTime(json_, stamp_ns);
  json_.key("circles").beginArray();
  for (const Detection& d : frame_detections_) {
    json_.beginObject().key("timestamp");
    writeTime(json_, stamp_ns);
    json_.key("position");
    writePoint2(json_, d.centre.x(), d.centre.y());
    json_.field("diameter", 8.0).field("thickness", 2.0).key("fill_color");
    writeColor(json_, kTransparent);
    json_.key("outline_color");
    writeColor(json_, kCentreRed);
    json_.endObject();
  }
  json_.endArray().key("points").beginArray();
  for (const Detection& d : frame_detections_)
    for (const int type : {2 /* LINE_LOOP */, 1 /* POINTS */}) {
      json_.beginObject().key("timestamp");
      writeTime(json_, stamp_ns);
      json_.field("type", type).key("points").beginArray();
      for (const Eigen::Vector2f& p : d.corners) writePoint2(json_, p.x(), p.y());
      json_.endArray().key("outline_color");
      writeColor(json_, kDetectionGreen);
      json_.key("outline_colors").beginArray().endArray().key("fill_color");
      writeColor(json_, kTransparent);
      json_.field("thickness", type == 1 ? 6.0 : 2.0).endObject();
    }
  json_.endArray().key("texts").beginArray();
  for (const Detection& d : frame_detections_) {
    char label[64];
    std::snprintf(label, sizeof label, "NCC %.2f, %d P3P", static_cast<double>(d.ncc),
                  d.pose.count);
    json_.beginObject().key("timestamp");
    writeTime(json_, stamp_ns);
    json_.key("position");
    writePoint2(json_, d.corners[0].x(), static_cast<double>(d.corners[0].y()) - 12.0);
    json_.field("text", label).field("font_size", 12.0).key("text_color");
    writeColor(json_, kWhite);
    json_.key("background_color");
    writeColor(json_, kLabelBackground);
    json_.endObject();
  }
  json_.endArray().endObject();
  writeJson(annotations_, stamp_ns);

  if (frame_detections_.empty()) return;
  // 3-D: a ray from the camera to the sign's centre per P3P solution (T_CE's translation), in
  // the camera frame at the frame's time; the best solution green, the others orange.
  const Filler rays = [&](JsonWriter& j) {
    j.beginObject().field("type", 2 /* LINE_LIST */).key("pose");
    writePose(j, RigidTransform{});
    j.field("thickness", 2.0).field("scale_invariant", true).key("points").beginArray();
    for (const Detection& d : frame_detections_)
      for (int k = 0; k < d.pose.count; ++k) {
        const Eigen::Vector3d& t = d.pose.solutions[static_cast<std::size_t>(k)].t;
        writeVector3(j, 0.0, 0.0, 0.0);
        writeVector3(j, t.x(), t.y(), t.z());
      }
    j.endArray().key("color");
    writeColor(j, kRayOther);
    j.key("colors").beginArray();
    for (const Detection& d : frame_detections_)
      for (int k = 0; k < d.pose.count; ++k) {
        writeColor(j, k == 0 ? kDetectionGreen : kRayOther);
        writeColor(j, k == 0 ? kDetectionGreen : kRayOther);
      }
    j.endArray().key("indices").beginArray().endArray().endObject();
  };
  json_.clear();
  json_.beginObject().key("deletions").beginArray().endArray().key("entities").beginArray();
  writeEntity(json_, stamp_ns, kCameraFrame, "detection_rays",
              static_cast<std::uint64_t>(std::llround(options_.ray_lifetime_s * 1e9)),
              {{"lines", rays}});
  json_.endArray().endObject();
  writeJson(detections_, stamp_ns);
  frame_detections_.clear();
}

void ResultMcapWriter::writeLog(std::uint64_t stamp_ns, LogLevel level,
                                const std::string& message) {
  json_.clear();
  json_.beginObject().key("timestamp");
  writeTime(json_, stamp_ns);
  json_.field("level", static_cast<int>(level))
      .field("message", message)
      .field("name", options_.log_name)
      .field("file", "")
      .field("line", 0)
      .endObject();
  writeJson(log_, stamp_ns);
}

std::string ResultMcapWriter::close() {
  keep(recording_.close());
  return error_;
}

}  // namespace signloc::foxglove
