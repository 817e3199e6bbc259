#include "residual_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace signloc::firmware {

void ResidualMonitor::reset(const ResidualExpectations& expected) {
  expected_ = expected;
  p3_ = p3_radius_ = dr_ = db_ = dh_ = scale_ = Ring{};
  radial_sum_rad_ = 0.0;
  radial_n_ = 0;
  warned_ = false;
}

void ResidualMonitor::addCheckPoint(double p3_px, double radius_px) {
  if (!std::isfinite(p3_px)) return;
  p3_.push(p3_px);
  p3_radius_.push(std::isfinite(radius_px) && radius_px >= 0.0 ? radius_px : -1.0);
}

bool ResidualMonitor::radialSplit(double* inner_px, double* outer_px, double* radius_px) const {
  const std::size_t n = p3_.size();
  std::array<double, kWindow> r;
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (p3_radius_.v[i] >= 0.0) r[k++] = p3_radius_.v[i];
  if (k < 2 * expected_.min_samples) return false;
  std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(k / 2),
                   r.begin() + static_cast<std::ptrdiff_t>(k));
  const double split = r[k / 2];
  Ring inner, outer;
  for (std::size_t i = 0; i < n; ++i) {
    if (p3_radius_.v[i] < 0.0) continue;
    (p3_radius_.v[i] < split ? inner : outer).push(p3_.v[i]);
  }
  if (inner.size() == 0 || outer.size() == 0) return false;
  *inner_px = median(inner, false);
  *outer_px = median(outer, false);
  *radius_px = split;
  return true;
}

void ResidualMonitor::addInnovation(double range_m, double d_range_m, double d_bearing_rad,
                                    double d_heading_rad) {
  if (!std::isfinite(range_m) || !(range_m > 0.0) || !std::isfinite(d_range_m) ||
      !std::isfinite(d_bearing_rad) || !std::isfinite(d_heading_rad))
    return;
  dr_.push(d_range_m);
  db_.push(d_bearing_rad);
  dh_.push(d_heading_rad);
  scale_.push(d_range_m / range_m);
}

void ResidualMonitor::addRadialResidual(double image_x, double d_azimuth_rad) {
  if (!std::isfinite(image_x) || !std::isfinite(d_azimuth_rad) ||
      !(std::fabs(image_x) >= expected_.radial_min_x))
    return;
  // Image x grows to the right, the azimuth to the left: a sign right of the centre seen
  // nearer it has a positive azimuth innovation, one left of it a negative one.
  const double inward = image_x > 0.0 ? d_azimuth_rad : -d_azimuth_rad;
  radial_sum_rad_ +=
      std::min(std::max(inward, -expected_.radial_clip_rad), expected_.radial_clip_rad);
  ++radial_n_;
}

double ResidualMonitor::median(const Ring& r, bool absolute) {
  const std::size_t n = r.size();
  if (n == 0) return 0.0;
  std::array<double, kWindow> s;
  for (std::size_t i = 0; i < n; ++i) s[i] = absolute ? std::fabs(r.v[i]) : r.v[i];
  std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(n / 2),
                   s.begin() + static_cast<std::ptrdiff_t>(n));
  return s[n / 2];
}

ResidualStats ResidualMonitor::stats() const {
  ResidualStats st;
  st.p3_samples = p3_.n;
  st.innovation_samples = dr_.n;
  st.p3_median_px = median(p3_, false);
  st.range_median_abs_m = median(dr_, true);
  st.bearing_median_abs_rad = median(db_, true);
  st.heading_median_abs_rad = median(dh_, true);
  st.range_scale_median = median(scale_, false);
  st.heading_median_rad = median(dh_, false);
  st.radial_samples = radial_n_;
  st.radial_mean_rad = radial_n_ > 0 ? radial_sum_rad_ / static_cast<double>(radial_n_) : 0.0;
  return st;
}

bool ResidualMonitor::headingDisagrees() const {
  return dr_.n >= expected_.settle_samples + kWindow &&
         median(dh_, true) > expected_.factor * expected_.heading_rad;
}

std::string ResidualMonitor::warningOnce() {
  if (warned_) return "";
  const ResidualStats st = stats();
  const ResidualExpectations& e = expected_;
  // The innovations count once the start's transient has left the window.
  const bool settled = dr_.n >= e.settle_samples + kWindow;
  char buf[400];
  buf[0] = '\0';
  double inner_px = 0.0, outer_px = 0.0, split_px = 0.0;
  if (p3_.size() >= e.min_samples && st.p3_median_px > e.factor * e.p3_px) {
    const bool split = radialSplit(&inner_px, &outer_px, &split_px);
    if (split && outer_px >= e.radial_ratio * inner_px) {
      std::snprintf(buf, sizeof buf,
                    "the P3P check-point error is %.2f px median, %.1fx the expected %.2f px, and "
                    "grows with the distance from the principal point (%.2f px within %.0f px, "
                    "%.2f px beyond): is calib.yaml's distortion right?",
                    st.p3_median_px, st.p3_median_px / e.p3_px, e.p3_px, inner_px, split_px,
                    outer_px);
    } else if (split) {
      std::snprintf(buf, sizeof buf,
                    "the P3P check-point error is %.2f px median, %.1fx the expected %.2f px, "
                    "alike near and far from the principal point (%.2f / %.2f px): is "
                    "calib.yaml's focal length or principal point right?",
                    st.p3_median_px, st.p3_median_px / e.p3_px, e.p3_px, inner_px, outer_px);
    } else {
      std::snprintf(buf, sizeof buf,
                    "the P3P check-point error is %.2f px median, %.1fx the expected %.2f px: is "
                    "calib.yaml (distortion, focal length, principal point) right?",
                    st.p3_median_px, st.p3_median_px / e.p3_px, e.p3_px);
    }
  } else if (st.radial_samples >= e.radial_min_samples &&
             st.radial_mean_rad > e.radial_inward_rad) {
    std::snprintf(buf, sizeof buf,
                  "the signs off the image centre are seen %.3f rad (%.1f deg) nearer the centre "
                  "than the estimate puts them (mean over %zu detections; right inputs give ~0, "
                  "the limit is %.3f rad), as an uncorrected barrel distortion does: is "
                  "calib.yaml's distortion right?",
                  st.radial_mean_rad, st.radial_mean_rad * 57.29577951308232, st.radial_samples,
                  e.radial_inward_rad);
  } else if (settled && std::fabs(st.range_scale_median) > e.range_scale) {
    std::snprintf(buf, sizeof buf,
                  "the sign ranges are %+.1f %% off the estimate's (median), a scale error: is "
                  "calib.yaml's focal length right?",
                  100.0 * st.range_scale_median);
  } else if (settled && (st.range_median_abs_m > e.factor * e.range_m ||
                         st.bearing_median_abs_rad > e.factor * e.bearing_rad ||
                         st.heading_median_abs_rad > e.factor * e.heading_rad)) {
    std::snprintf(buf, sizeof buf,
                  "the detections disagree with the estimate by %.3f m / %.3f rad / %.3f rad "
                  "(range / bearing / heading, median), over %.0fx the expected: is map.yaml "
                  "right, or calib.yaml (distortion, principal point), or robot.yaml (camera "
                  "extrinsics, initial_pose)?",
                  st.range_median_abs_m, st.bearing_median_abs_rad, st.heading_median_abs_rad,
                  e.factor);
  }
  if (buf[0] == '\0') return "";
  warned_ = true;
  return buf;
}

std::string ResidualMonitor::summary() const {
  char buf[400];
  summary(buf, sizeof buf);
  return buf;
}

int ResidualMonitor::summary(char* buf, std::size_t capacity) const {
  const ResidualStats st = stats();
  return std::snprintf(
      buf, capacity,
      "P3P check-point error median %.2f px (n %zu); innovations median |range| %.3f m, "
      "|bearing| %.4f rad, |heading| %.4f rad, range scale %+.2f %%, heading bias "
      "%+.4f rad (n %zu); radial image residual %+.4f rad (n %zu)",
      st.p3_median_px, st.p3_samples, st.range_median_abs_m, st.bearing_median_abs_rad,
      st.heading_median_abs_rad, 100.0 * st.range_scale_median, st.heading_median_rad,
      st.innovation_samples, st.radial_mean_rad, st.radial_samples);
}

}  // namespace signloc::firmware
