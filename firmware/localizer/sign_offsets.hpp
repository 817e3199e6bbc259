// Per-sign yaw corrections of map.yaml, estimated online from the heading innovations while
// tracking (docs/global-localization.md, "Map yaw corrections").
// A sign surveyed with its yaw off by e rotates every pose the filter derives from it about the
// sign's centre by e (T_map_robot = T_map_b T_b_robot): a position error of range x e, which
// the likelihood cannot absorb (a rigid rotation of the path fits the odometry). The heading
// innovation (measured - expected heading of the robot in {B}) of a detection matched to sign
// b is e_b minus the estimate's own heading error; the odometry carries the heading from the
// previous signs, so a slow integrator per sign converges to e_b faster than the filter adopts
// the sign's bias. Corrections are bounded, zero-mean over the map (the survey's errors are
// independent: a common rotation is the estimate's, not the map's) and gated.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "signloc/limits.hpp"
#include "signloc/types.hpp"

namespace signloc::firmware {

struct SignOffsetConfig {
  /// Fraction of each heading innovation moved into its sign's correction (0 = off).
  double gain = 0.05;
  /// |correction| bound, rad (3 sigma of a 5 degree survey).
  double max_rad = 0.26;
  /// Innovations with |d_heading| beyond this are not used (a transient or a wrong match), rad.
  double gate_rad = 0.30;
  /// A correction beyond this, after min_updates updates of its sign, is reported, rad.
  double report_rad = 0.05;
  std::size_t min_updates = 30;
};

class SignOffsets {
 public:
  /// The map's beacons (mapFromBeacon poses, map order; at most limits::kMaxBeacons).
  void reset(const std::vector<Pose2>& map_beacons, const SignOffsetConfig& config);
  /// Starts the estimation (the localizer does when ResidualMonitor::headingDisagrees(): with
  /// a right map the corrections stay off, so they cannot cost accuracy). Stays on.
  void enable() { enabled_ = true; }
  bool enabled() const { return enabled_; }
  /// One tracking innovation matched to sign `sign`: once enabled, moves its correction and
  /// writes the corrected yaws into *beacons (same order and size as the map's).
  void addHeadingInnovation(std::size_t sign, double d_heading_rad, std::vector<Pose2>* beacons);
  /// The correction added to sign i's yaw, rad.
  double offsetRad(std::size_t i) const { return i < n_ ? offset_rad_[i] : 0.0; }
  std::size_t updates(std::size_t i) const { return i < n_ ? updates_[i] : 0; }
  std::size_t totalUpdates() const { return total_updates_; }
  /// "" or, once, a sentence naming the sign whose correction is largest beyond report_rad.
  std::string warningOnce(const std::vector<Pose2>& map_beacons);
  /// One line: "sign yaw corrections [deg]: +1.2 -7.0 ...".
  std::string summary() const;

 private:
  SignOffsetConfig config_{};
  std::size_t n_ = 0;
  bool enabled_ = false;
  std::size_t total_updates_ = 0;
  std::array<double, limits::kMaxBeacons> map_yaw_rad_{};
  std::array<double, limits::kMaxBeacons> offset_rad_{};
  std::array<std::size_t, limits::kMaxBeacons> updates_{};
  bool warned_ = false;
};

}  // namespace signloc::firmware
