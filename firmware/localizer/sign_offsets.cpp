#include "sign_offsets.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "signloc/geometry/pose.hpp"

namespace signloc::firmware {

void SignOffsets::reset(const std::vector<Pose2>& map_beacons, const SignOffsetConfig& config) {
  config_ = config;
  n_ = std::min(map_beacons.size(), limits::kMaxBeacons);
  enabled_ = false;
  total_updates_ = 0;
  warned_ = false;
  for (std::size_t i = 0; i < n_; ++i) {
    map_yaw_rad_[i] = map_beacons[i].yaw_rad;
    offset_rad_[i] = 0.0;
    updates_[i] = 0;
  }
}

void SignOffsets::addHeadingInnovation(std::size_t sign, double d_heading_rad,
                                       std::vector<Pose2>* beacons) {
  if (!enabled_ || sign >= n_ || !(config_.gain > 0.0) || !std::isfinite(d_heading_rad) ||
      std::fabs(d_heading_rad) > config_.gate_rad)
    return;
  // d_heading = (expected yaw of x_B) - (true yaw of x_B): the map's yaw is too large by it.
  const double step = -config_.gain * d_heading_rad;
  offset_rad_[sign] += step;
  ++updates_[sign];
  ++total_updates_;
  // Zero mean over the map, then the bound.
  double mean = 0.0;
  for (std::size_t i = 0; i < n_; ++i) mean += offset_rad_[i];
  mean /= static_cast<double>(n_);
  for (std::size_t i = 0; i < n_; ++i)
    offset_rad_[i] = std::clamp(offset_rad_[i] - mean, -config_.max_rad, config_.max_rad);
  for (std::size_t i = 0; i < n_ && i < beacons->size(); ++i)
    (*beacons)[i].yaw_rad = wrapAngle(map_yaw_rad_[i] + offset_rad_[i]);
}

std::string SignOffsets::warningOnce(const std::vector<Pose2>& map_beacons) {
  if (warned_) return "";
  std::size_t worst = n_;
  for (std::size_t i = 0; i < n_; ++i)
    if (updates_[i] >= config_.min_updates && std::fabs(offset_rad_[i]) > config_.report_rad &&
        (worst == n_ || std::fabs(offset_rad_[i]) > std::fabs(offset_rad_[worst])))
      worst = i;
  if (worst == n_ || worst >= map_beacons.size()) return "";
  warned_ = true;
  char buf[240];
  std::snprintf(buf, sizeof buf,
                "the sign at (%.2f, %.2f) m looks %+.1f deg off its yaw in map.yaml (from %zu "
                "detections): is map.yaml right?",
                map_beacons[worst].x_m, map_beacons[worst].y_m,
                offset_rad_[worst] * 57.29577951308232, updates_[worst]);
  return buf;
}

std::string SignOffsets::summary() const {
  if (!(config_.gain > 0.0)) return "map yaw corrections: off (gain 0)";
  if (!enabled_) return "map yaw corrections: off (the headings agree)";
  std::string s = "map yaw corrections [deg]:";
  char buf[32];
  for (std::size_t i = 0; i < n_ && i < 16; ++i) {
    std::snprintf(buf, sizeof buf, " %+.1f", offset_rad_[i] * 57.29577951308232);
    s += buf;
  }
  if (n_ > 16) s += " ...";
  return s;
}

}  // namespace signloc::firmware
