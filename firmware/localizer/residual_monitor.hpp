// Running statistics of the localizer's own residuals, and the one warning that names the input
// that looks wrong (docs/global-localization.md, "Warnings").
//   - the P3P check-point error: the reprojection error of the sign's 4th corner p3 (pixels) of
//     the best P3P solution (P3P is solved on p0..p2, so p3 checks the camera model), with the
//     sign's distance from the principal point (a distortion error grows with it, a focal or
//     principal-point error does not);
//   - the innovations of each detection against the estimate while tracking: range, bearing
//     and heading of the (sign, solution) pair nearest the estimate, in the sign's frame {B};
//   - the radial image residual: the innovation of the sign's azimuth from the robot
//     (d_bearing - d_heading, rad) signed so that > 0 is "seen nearer the image centre than the
//     estimate puts it", for signs off the centre column (|x/z| >= radial_min_x). A barrel lens
//     whose distortion the calibration lacks pulls every such sign inwards, wherever it is and
//     whichever sign it is; map and start errors pull in either direction.
// The last kWindow values of each are kept (fixed arrays; no allocation); the radial residual is
// accumulated over the whole run (a clipped mean).
#pragma once

#include <array>
#include <cstddef>
#include <limits>
#include <string>

namespace signloc::firmware {

/// What a clean input produces (paper-5, the simulator's exact files; measured, see
/// docs/global-localization.md) and how far beyond it a statistic must be before it is reported.
struct ResidualExpectations {
  double p3_px = 0.30;         ///< median P3P check-point error with a right calibration, px
  double range_m = 0.05;       ///< median |range innovation| with right inputs, m
  double bearing_rad = 0.015;  ///< median |bearing innovation|, rad
  double heading_rad = 0.015;  ///< median |heading innovation|, rad
  double factor = 3.0;         ///< a median above factor x expected is suspect
  /// Median range innovation / range above this (a scale error) points at the focal length.
  double range_scale = 0.015;
  std::size_t min_samples = 30;  ///< no verdict from fewer detections
  /// A check-point error beyond factor x p3_px is radial (a distortion error grows with the
  /// distance from the principal point) when the median of the detections beyond the median
  /// radius is at least this many times the median of those within it.
  double radial_ratio = 2.0;
  /// The innovation verdicts wait until this many innovations have left the window (a wrong
  /// start pose makes the first detections disagree with the estimate until it converges).
  std::size_t settle_samples = 64;
  /// Radial image residual (distortion): only signs with |x/z| >= radial_min_x in the image
  /// (normalised coordinates, 0.15 = 78 px at f = 520) count, each clipped to
  /// +-radial_clip_rad; after radial_min_samples of them a mean beyond radial_inward_rad
  /// names the distortion. paper-5 seed 1 (docs/global-localization.md): right inputs -0.000,
  /// focal +2 % / principal point +4 px +0.007 (running mean <= 0.014 after 150), map
  /// sigma 10 cm / 5 deg -0.005, calibration without distortion +0.026 rad.
  double radial_min_x = 0.15;
  double radial_clip_rad = 0.1;
  double radial_inward_rad = 0.02;
  std::size_t radial_min_samples = 150;
};

struct ResidualStats {
  std::size_t p3_samples = 0;          ///< detections seen (all time)
  std::size_t innovation_samples = 0;  ///< detections compared with a tracking estimate
  double p3_median_px = 0.0;           ///< over the window
  double range_median_abs_m = 0.0;
  double bearing_median_abs_rad = 0.0;
  double heading_median_abs_rad = 0.0;
  double range_scale_median = 0.0;  ///< median of (range innovation / range): a scale error
  double heading_median_rad = 0.0;  ///< signed: a bias
  std::size_t radial_samples = 0;   ///< detections off the centre column (all time)
  double radial_mean_rad = 0.0;     ///< their clipped mean radial residual (> 0: inwards)
};

class ResidualMonitor {
 public:
  static constexpr std::size_t kWindow = 128;

  void reset(const ResidualExpectations& expected);
  /// One detection's P3P check-point error, with the distance of the sign's centre from the
  /// principal point (px; NaN when unknown: then the error is not split by radius).
  void addCheckPoint(double p3_px, double radius_px = std::numeric_limits<double>::quiet_NaN());
  /// One detection's innovation (measured - expected from the estimate) at range_m.
  void addInnovation(double range_m, double d_range_m, double d_bearing_rad, double d_heading_rad);
  /// The same detection's radial image residual: image_x = x/z of the sign centre's undistorted
  /// ray (camera frame, x right), d_azimuth_rad = d_bearing - d_heading (the sign's azimuth from
  /// the robot, measured - expected, counter-clockwise). Ignored when not finite or within
  /// radial_min_x of the centre column.
  void addRadialResidual(double image_x, double d_azimuth_rad);
  ResidualStats stats() const;
  /// Whether the settled innovations' median |heading| is beyond factor x expected: the
  /// signature of a sign whose yaw in map.yaml is off (it turns every pose derived from it).
  bool headingDisagrees() const;
  /// "" or, the first time a statistic is beyond its expectation, one sentence naming the input
  /// that looks wrong; "" ever after (the warning is given once).
  std::string warningOnce();
  /// One line: "p3 0.21 px (n 234), innovations range 0.031 m bearing ... (n 230)".
  std::string summary() const;
  /// The same into `buffer` (NUL-terminated, truncated to `capacity`), without allocating: for
  /// signlocd's status line. Returns what snprintf returns.
  int summary(char* buffer, std::size_t capacity) const;
  const ResidualExpectations& expectations() const { return expected_; }

 private:
  struct Ring {
    std::array<double, kWindow> v{};
    std::size_t n = 0;  ///< total pushed
    void push(double x) { v[n++ % kWindow] = x; }
    std::size_t size() const { return n < kWindow ? n : kWindow; }
  };
  static double median(const Ring& r, bool absolute);
  /// Medians of the check-point errors within and beyond the median radius; false when fewer
  /// than 2 x min_samples carry a radius.
  bool radialSplit(double* inner_px, double* outer_px, double* radius_px) const;

  ResidualExpectations expected_{};
  Ring p3_, p3_radius_, dr_, db_, dh_, scale_;
  double radial_sum_rad_ = 0.0;
  std::size_t radial_n_ = 0;
  bool warned_ = false;
};

}  // namespace signloc::firmware
