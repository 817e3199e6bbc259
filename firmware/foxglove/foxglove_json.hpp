// JSON for Foxglove's well-known message types (https://docs.foxglove.dev/docs/sdk/schemas):
// a small streaming JSON writer, the jsonschema text of each type signloc writes (embedded in
// the MCAP Schema record / advertised on a live channel), and writers of the nested parts that
// recur in them (time, pose, colour).
//
// Encoding rules of Foxglove's JSON encoding: `time` is {"sec": uint32, "nsec": 0..999999999};
// enums are their integer values; every field the published schema marks required is written,
// empty arrays included. A non-finite number is written as `null` (JSON has no NaN), which a
// schema-checking client rejects: the writers below never pass one for a finite input.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "signloc/geometry/pose.hpp"
#include "signloc/types.hpp"

namespace signloc::foxglove {

/// Appends JSON text to a string; commas between members and elements are inserted for you.
/// key() must precede each value inside an object. No validation beyond that.
class JsonWriter {
 public:
  JsonWriter& beginObject();
  JsonWriter& endObject();
  JsonWriter& beginArray();
  JsonWriter& endArray();
  JsonWriter& key(const char* name);
  JsonWriter& value(double v);  ///< 10 significant digits (0.1 mm at 100 km); null if non-finite
  JsonWriter& value(std::int64_t v);
  JsonWriter& value(std::uint64_t v);
  JsonWriter& value(int v) { return value(static_cast<std::int64_t>(v)); }
  JsonWriter& value(bool v);
  JsonWriter& value(const std::string& v);
  JsonWriter& value(const char* v) { return value(std::string(v)); }
  /// key(name) followed by value(v).
  template <typename T>
  JsonWriter& field(const char* name, const T& v) {
    key(name);
    return value(v);
  }
  /// Starts over (keeps the capacity).
  void clear();
  const std::string& str() const { return out_; }

 private:
  void separate();
  std::string out_;
  std::vector<bool> first_;  ///< per open container: no member written yet
  bool after_key_ = false;
};

/// RGBA, each in [0, 1].
struct Rgba {
  double r = 0.0, g = 0.0, b = 0.0, a = 1.0;
};

/// The parts that recur in the messages (each writes one JSON value; precede it by key()).
void writeTime(JsonWriter& j, std::uint64_t stamp_ns);
void writeDuration(JsonWriter& j, std::uint64_t duration_ns);
void writeVector3(JsonWriter& j, double x, double y, double z);
void writeQuaternion(JsonWriter& j, double x, double y, double z, double w);
/// A planar pose at height z_m: rotation yaw_rad about z.
void writePose(JsonWriter& j, const Pose2& pose, double z_m = 0.0);
/// A 3-D pose (T_parent_child: translation t, rotation R).
void writePose(JsonWriter& j, const RigidTransform& T);
void writeColor(JsonWriter& j, const Rgba& c);

/// The well-known schema names signloc writes ("foxglove.PoseInFrame", ...), in a fixed order.
const std::vector<std::string>& schemaNames();
/// The jsonschema text of `name` (one of schemaNames()); "" for any other name. Written from
/// Foxglove's published definitions: same field names, types, enums and required fields (the
/// test suite compares them with the @foxglove/schemas npm package).
std::string schemaJson(const std::string& name);

}  // namespace signloc::foxglove
