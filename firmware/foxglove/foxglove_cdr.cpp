#include "foxglove_cdr.hpp"

#include <cmath>
#include <cstring>

namespace signloc::foxglove {

namespace {

constexpr const char* kPosesInFrameSchema =
    "builtin_interfaces/Time timestamp\n"
    "string frame_id\n"
    "geometry_msgs/Pose[] poses\n"
    "================================================================================\n"
    "MSG: builtin_interfaces/Time\n"
    "int32 sec\n"
    "uint32 nanosec\n"
    "================================================================================\n"
    "MSG: geometry_msgs/Pose\n"
    "geometry_msgs/Point position\n"
    "geometry_msgs/Quaternion orientation\n"
    "================================================================================\n"
    "MSG: geometry_msgs/Point\n"
    "float64 x\n"
    "float64 y\n"
    "float64 z\n"
    "================================================================================\n"
    "MSG: geometry_msgs/Quaternion\n"
    "float64 x 0\n"
    "float64 y 0\n"
    "float64 z 0\n"
    "float64 w 1\n";

/// Little-endian fields at CDR alignment (relative to the end of the 4-byte encapsulation
/// header) into a pre-sized buffer.
class CdrOut {
 public:
  explicit CdrOut(std::uint8_t* data) : p_(data) {
    const std::uint8_t header[4] = {0x00, 0x01, 0x00, 0x00};  // CDR_LE, no options
    std::memcpy(p_, header, 4);
  }
  void align(std::size_t n) {
    while (pos_ % n != 0) p_[4 + pos_++] = 0;
  }
  void u32(std::uint32_t v) {
    align(4);
    for (int i = 0; i < 4; ++i) p_[4 + pos_++] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  void f64(double v) {
    align(8);
    std::uint64_t bits = 0;
    std::memcpy(&bits, &v, 8);
    for (int i = 0; i < 8; ++i) p_[4 + pos_++] = static_cast<std::uint8_t>(bits >> (8 * i));
  }
  void str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size() + 1));
    std::memcpy(p_ + 4 + pos_, s.data(), s.size());
    pos_ += s.size();
    p_[4 + pos_++] = 0;
  }
  std::size_t size() const { return 4 + pos_; }

 private:
  std::uint8_t* p_;
  std::size_t pos_ = 0;
};

}  // namespace

std::string posesInFrameSchemaRos2msg() {
  return kPosesInFrameSchema;
}

void posesInFrameCdr(std::vector<std::uint8_t>* out, std::uint64_t stamp_ns,
                     const std::string& frame_id, const Pose2* poses, std::size_t n) {
  // 4 header + 8 time + (4 + len + 1 + pad to 4) frame_id + 4 count + pad to 8 + 56 per pose.
  out->resize(4 + 8 + 4 + frame_id.size() + 1 + 3 + 4 + 7 + 56 * n);
  CdrOut w(out->data());
  w.u32(static_cast<std::uint32_t>(stamp_ns / 1000000000ull));  // int32 sec
  w.u32(static_cast<std::uint32_t>(stamp_ns % 1000000000ull));  // uint32 nanosec
  w.str(frame_id);
  w.u32(static_cast<std::uint32_t>(n));
  for (std::size_t i = 0; i < n; ++i) {
    w.f64(poses[i].x_m);
    w.f64(poses[i].y_m);
    w.f64(0.0);
    w.f64(0.0);
    w.f64(0.0);
    w.f64(std::sin(0.5 * poses[i].yaw_rad));
    w.f64(std::cos(0.5 * poses[i].yaw_rad));
  }
  out->resize(w.size());
}

}  // namespace signloc::foxglove
