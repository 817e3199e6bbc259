// The particle cloud as a compact binary message for signlocd's live stream (docs/foxglove.md):
// foxglove.PosesInFrame under its ROS 2 name foxglove_msgs/msg/PosesInFrame (the same fields;
// Foxglove's panels take either name), CDR-encoded (little endian, XCDR1 as rosbag2 writes
// it). 56 bytes per pose copied as doubles instead of ~113 bytes of JSON numbers printed one by
// one: the live stream's dearest JSON message becomes a memcpy-sized one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "signloc/geometry/pose.hpp"

namespace signloc::foxglove {

inline constexpr const char* kPosesInFrameRos2Name = "foxglove_msgs/msg/PosesInFrame";

/// Its ros2msg definition (with geometry_msgs/Pose, Point, Quaternion and builtin_interfaces/Time).
std::string posesInFrameSchemaRos2msg();

/// *out = the CDR message: timestamp {sec, nanosec} of stamp_ns, frame_id, and per pose the
/// position (x, y, 0) and the orientation (0, 0, sin(yaw / 2), cos(yaw / 2)) in that frame.
/// Reuses out's capacity (no allocation once it holds n poses).
void posesInFrameCdr(std::vector<std::uint8_t>* out, std::uint64_t stamp_ns,
                     const std::string& frame_id, const Pose2* poses, std::size_t n);

}  // namespace signloc::foxglove
