#include "residual_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace signloc::firmware {

void ResidualMonitor::reset(const ResidualExpectations& expected) {
  expected_ = expected;
  p3_ = dr_ = db_ = dh_ = scale_ = Ring{};
  warned_ = false;
}

void ResidualMonitor::addCheckPoint(double p3_px) {
  if (std::isfinite(p3_px)) p3_.push(p3_px);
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
  return st;
}

std::string ResidualMonitor::warningOnce() {
  if (warned_) return "";
  const ResidualStats st = stats();
  const ResidualExpectations& e = expected_;
  // The innovations count once the start's transient has left the window.
  const bool settled = dr_.n >= e.settle_samples + kWindow;
  char buf[400];
  buf[0] = '\0';
  if (p3_.size() >= e.min_samples && st.p3_median_px > e.factor * e.p3_px) {
    std::snprintf(buf, sizeof buf,
                  "the P3P check-point error is %.2f px median, %.1fx the expected %.2f px: is "
                  "calib.yaml's distortion right?",
                  st.p3_median_px, st.p3_median_px / e.p3_px, e.p3_px);
  } else if (settled && std::fabs(st.range_scale_median) > e.range_scale) {
    std::snprintf(buf, sizeof buf,
                  "the sign ranges are %+.1f %% off the estimate's (median), a scale error: is "
                  "calib.yaml's focal length right?",
                  100.0 * st.range_scale_median);
  } else if (settled &&
             (st.range_median_abs_m > e.factor * e.range_m ||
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
  char buf[320];
  summary(buf, sizeof buf);
  return buf;
}

int ResidualMonitor::summary(char* buf, std::size_t capacity) const {
  const ResidualStats st = stats();
  return std::snprintf(buf, capacity,
                "P3P check-point error median %.2f px (n %zu); innovations median |range| %.3f m, "
                "|bearing| %.4f rad, |heading| %.4f rad, range scale %+.2f %%, heading bias "
                "%+.4f rad (n %zu)",
                st.p3_median_px, st.p3_samples, st.range_median_abs_m, st.bearing_median_abs_rad,
                st.heading_median_abs_rad, 100.0 * st.range_scale_median, st.heading_median_rad,
                st.innovation_samples);
}

}  // namespace signloc::firmware
