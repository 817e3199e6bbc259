#include "result_mcap.hpp"

#include <algorithm>
#include <map>
#include <utility>

#include "signloc/sim/replay.hpp"

namespace signloc::foxglove {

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
  signTransformsMessage(json_, stamp_ns, scene_.signs);
  keep(recording_.mcap().write(transforms_, stamp_ns, json_.str().data(), json_.str().size()));
  signsSceneMessage(json_, stamp_ns, scene_.signs, options_.sign_size_m);
  keep(recording_.mcap().write(signs_, stamp_ns, json_.str().data(), json_.str().size()));
  calibrationMessage(json_, stamp_ns, scene_.calibration);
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

void ResultMcapWriter::writeEstimate(std::uint64_t stamp_ns, const Pose2& map_robot) {
  poseInFrameMessage(json_, stamp_ns, map_robot);
  writeJson(estimate_, stamp_ns);
  robotTransformsMessage(json_, stamp_ns, map_robot, odom_robot_,
                         scene_.extrinsics.robot_from_camera);
  writeJson(transforms_, stamp_ns);
}

void ResultMcapWriter::writeTruth(std::uint64_t stamp_ns, const Pose2& map_robot) {
  poseInFrameMessage(json_, stamp_ns, map_robot);
  writeJson(truth_, stamp_ns);
}

void ResultMcapWriter::writeParticles(std::uint64_t stamp_ns, const ParticleFilter& filter) {
  const std::size_t stride = particleStride(filter.size(), options_.max_particles);
  particles_kept_.clear();
  for (std::size_t i = 0; i < filter.size(); i += stride) particles_kept_.push_back(filter.particle(i));
  particlesMessage(json_, stamp_ns, particles_kept_.data(), particles_kept_.size());
  writeJson(particles_, stamp_ns);
}

void ResultMcapWriter::addDetection(const Detection& detection) {
  frame_detections_.push_back(detection);
}

void ResultMcapWriter::writeFrameResults(std::uint64_t stamp_ns) {
  annotationsMessage(json_, stamp_ns, frame_detections_.data(), frame_detections_.size());
  writeJson(annotations_, stamp_ns);
  if (frame_detections_.empty()) return;
  raysMessage(json_, stamp_ns, frame_detections_.data(), frame_detections_.size(),
              options_.ray_lifetime_s);
  writeJson(detections_, stamp_ns);
  frame_detections_.clear();
}

void ResultMcapWriter::writeLog(std::uint64_t stamp_ns, LogLevel level,
                                const std::string& message) {
  logMessage(json_, stamp_ns, level, message, options_.log_name);
  writeJson(log_, stamp_ns);
}

std::string ResultMcapWriter::close() {
  keep(recording_.close());
  return error_;
}

}  // namespace signloc::foxglove
