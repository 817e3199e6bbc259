// The JSON payloads of signloc's Foxglove channels (docs/foxglove.md, "Channels"), one function
// per message: written by `localize --mcap` (result_mcap.hpp) and streamed by signlocd's live
// server (live_server.hpp) with the same topics, schemas and frames. Each function starts `j`
// over (JsonWriter::clear) and leaves one complete message in it.
//
// Frames: "map" = {M}; "odom" = the wheel dead reckoning's origin; "base_link" = {R};
// "camera" = the optical frame {C}; "sign_<id>" = {E} of map sign <id>.
// Image coordinates: `downsample` = d means the image was shrunk by d in both directions (block
// averages); the detector's pixel (u, v) (top-left pixel's centre at 0) is then drawn at
// ((u + 0.5) / d, (v + 0.5) / d) (Foxglove's origin is the top-left pixel's corner).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "foxglove_json.hpp"
#include "signloc/detector/verifier.hpp"
#include "signloc/filter/particle_filter.hpp"
#include "signloc/geometry/pose.hpp"
#include "signloc/platform/run_files.hpp"

namespace signloc::foxglove {

inline constexpr const char* kMapFrame = "map";
inline constexpr const char* kOdomFrame = "odom";
inline constexpr const char* kRobotFrame = "base_link";
inline constexpr const char* kCameraFrame = "camera";

/// foxglove.Log levels.
enum class LogLevel : int { kDebug = 1, kInfo = 2, kWarning = 3, kError = 4 };

/// foxglove.PoseInFrame: {R} in "map".
void poseInFrameMessage(JsonWriter& j, std::uint64_t stamp_ns, const Pose2& map_robot);
/// foxglove.FrameTransforms map -> odom -> base_link -> camera, with T_map_odom =
/// T_map_robot * T_odom_robot^-1 (the filter's correction of the dead reckoning).
void robotTransformsMessage(JsonWriter& j, std::uint64_t stamp_ns, const Pose2& map_robot,
                            const Pose2& odom_robot, const RigidTransform& robot_camera);
/// foxglove.FrameTransforms map -> sign_<id> per map sign.
void signTransformsMessage(JsonWriter& j, std::uint64_t stamp_ns,
                           const std::vector<platform::MapSign>& signs);
/// foxglove.SceneUpdate: per sign, in its frame, a plate of side sign_size_m, an arrow along
/// its facing direction (+z of {E}) and a label.
void signsSceneMessage(JsonWriter& j, std::uint64_t stamp_ns,
                       const std::vector<platform::MapSign>& signs, double sign_size_m);
/// foxglove.CameraCalibration of calib.yaml (plumb_bob, R = I, P = [K | 0]) for the image
/// shrunk by `downsample`.
void calibrationMessage(JsonWriter& j, std::uint64_t stamp_ns,
                        const platform::CameraCalibration& calib, int downsample = 1);
/// The stride that keeps at most max_particles of n (every k-th, k = ceil(n / max)).
std::size_t particleStride(std::size_t n, int max_particles);
/// foxglove.PosesInFrame in "map", z = 0.
void particlesMessage(JsonWriter& j, std::uint64_t stamp_ns, const Pose2* poses, std::size_t n);
/// foxglove.ImageAnnotations: per detection the corner quadrilateral (LINE_LOOP) and corners
/// (POINTS) green, the centre red, a label "NCC 0.93, 2 P3P"; no detection = empty (clears).
void annotationsMessage(JsonWriter& j, std::uint64_t stamp_ns, const Detection* detections,
                        std::size_t n, int downsample = 1);
/// foxglove.SceneUpdate, entity "detection_rays" in "camera": a line to the sign's centre per
/// P3P solution (t of T_CE; the best green, the others orange), kept lifetime_s.
void raysMessage(JsonWriter& j, std::uint64_t stamp_ns, const Detection* detections,
                 std::size_t n, double lifetime_s);
/// foxglove.Log.
void logMessage(JsonWriter& j, std::uint64_t stamp_ns, LogLevel level, const std::string& message,
                const std::string& name);

}  // namespace signloc::foxglove
