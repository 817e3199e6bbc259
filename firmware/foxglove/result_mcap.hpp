// A localization result as an MCAP file that Foxglove opens as it is (docs/foxglove.md): the
// recording's input channels (same topics, schemas and encodings as log.mcap) plus the
// pipeline's results on Foxglove's well-known schemas, JSON-encoded, schemas embedded:
//
//   /localization/estimate    foxglove.PoseInFrame      {R} in "map": the filter's estimate
//   /localization/truth       foxglove.PoseInFrame      {R} in "map": the ground truth (if logged)
//   /localization/particles   foxglove.PosesInFrame     the particle cloud in "map", decimated
//   /localization/detections  foxglove.SceneUpdate      rays camera -> sign per P3P solution
//   /tf                       foxglove.FrameTransforms  map -> odom -> base_link -> camera
//   /map/signs                foxglove.SceneUpdate      the map's signs, each in its frame
//   sign_<id> /camera/annotations       foxglove.ImageAnnotations detected corners and centre, per
//   frame /camera/calibration       foxglove.CameraCalibration calib.yaml, frame "camera" /log
//   foxglove.Log              one line per warning / control point
//
// Frames: "map" = {M}; "odom" = the wheel dead reckoning's origin (the robot's start pose);
// "base_link" = {R}; "camera" = the camera's optical frame {C} (x right, y down, z forward: the
// frame of /camera/image and its calibration); "sign_<id>" = {E} of map sign <id>.
// Message log times are the sample's stamp (nanoseconds, the recording's clock); call the
// writers in non-decreasing time.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "foxglove_json.hpp"
#include "foxglove_messages.hpp"
#include "signloc/detector/verifier.hpp"
#include "signloc/filter/particle_filter.hpp"
#include "signloc/geometry/pose.hpp"
#include "signloc/platform/recording.hpp"
#include "signloc/platform/run_files.hpp"

namespace signloc::foxglove {

inline constexpr const char* kTopicEstimate = "/localization/estimate";
inline constexpr const char* kTopicTruth = "/localization/truth";
inline constexpr const char* kTopicParticles = "/localization/particles";
inline constexpr const char* kTopicDetections = "/localization/detections";
inline constexpr const char* kTopicTransforms = "/tf";
inline constexpr const char* kTopicSigns = "/map/signs";
inline constexpr const char* kTopicAnnotations = "/camera/annotations";
inline constexpr const char* kTopicCalibration = "/camera/calibration";
inline constexpr const char* kTopicLog = "/log";

struct ResultMcapOptions {
  /// At most this many particles per /localization/particles message (every k-th particle,
  /// k = ceil(N / max_particles)): the cloud's shape at a fraction of the bytes (1000 particles
  /// are ~110 kB of JSON per frame).
  int max_particles = 200;
  /// Side of a sign's plate drawn in the 3-D panel [m] (display only; the detector uses the
  /// sign spec).
  double sign_size_m = 0.6;
  /// How long a detection's rays stay in the 3-D panel [s] (the next frame's replace them).
  double ray_lifetime_s = 0.5;
  /// `name` of the foxglove.Log lines.
  std::string log_name = "signloc";
  /// The MCAP writer's options (docs/recording.md).
  platform::McapWriterOptions mcap = fastZstd();

  /// zstd level 1, not the recorder's 3: re-compressing the copied camera frames is most of
  /// what --mcap costs (docs/foxglove.md, figures).
  static platform::McapWriterOptions fastZstd() {
    platform::McapWriterOptions o;
    o.zstd_level = 1;
    return o;
  }
};

/// What the scene is made of (from the pipeline's configuration files).
struct ResultScene {
  std::vector<platform::MapSign> signs;
  CameraExtrinsics extrinsics;  ///< T_RC, {C} optical
  platform::CameraCalibration calibration;
  platform::RobotDescription robot;  ///< wheel geometry: the "odom" frame's dead reckoning
};

class ResultMcapWriter {
 public:
  /// Creates `path`; "" or a sentence naming it. The static scene (signs, calibration) is
  /// written with the first message.
  std::string open(const std::string& path, const ResultScene& scene,
                   const ResultMcapOptions& options = {});
  /// Copies an input message to its recording channel; wheel ticks also advance "odom".
  void writeInput(const platform::RecordingEvent& event);
  /// The filter's estimate of {R} in {M}: /localization/estimate and /tf.
  void writeEstimate(std::uint64_t stamp_ns, const Pose2& map_robot);
  void writeTruth(std::uint64_t stamp_ns, const Pose2& map_robot);
  void writeParticles(std::uint64_t stamp_ns, const ParticleFilter& filter);
  /// Keeps one detection of the current frame for writeFrameResults().
  void addDetection(const Detection& detection);
  /// /camera/annotations for the frame at stamp_ns (empty when it had no detection) and the
  /// detections' rays; forgets the kept detections.
  void writeFrameResults(std::uint64_t stamp_ns);
  void writeLog(std::uint64_t stamp_ns, LogLevel level, const std::string& message);
  /// Finishes the file; "" or the first error of any call (naming the file).
  std::string close();

  std::uint64_t messageCount() const { return recording_.mcap().messageCount(); }

 private:
  struct Channel {
    const char* topic;
    const char* schema;
    std::uint16_t* id;
  };
  void writeJson(std::uint16_t channel, std::uint64_t stamp_ns);
  void writeStatic(std::uint64_t stamp_ns);
  void keep(const platform::McapResult& r);

  platform::RecordingWriter recording_;
  ResultScene scene_;
  ResultMcapOptions options_;
  std::string error_;
  bool static_written_ = false;
  JsonWriter json_;
  std::vector<Detection> frame_detections_;
  std::vector<Pose2> particles_kept_;
  bool have_ticks_ = false;
  platform::WheelTicks last_ticks_;
  Pose2 odom_robot_{};
  std::uint16_t estimate_ = 0, truth_ = 0, particles_ = 0, detections_ = 0, transforms_ = 0,
                signs_ = 0, annotations_ = 0, calibration_ = 0, log_ = 0;
};

}  // namespace signloc::foxglove
