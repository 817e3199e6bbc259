// Occluders over sign views in a simulated run (occlusion_stats.hpp).
#include "signloc/sim/occlusion_stats.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "signloc/sim/camera_defects.hpp"
#include "signloc/sim/frame_renderer.hpp"

namespace signloc::sim {

SignView classifySignView(const SignSpec& spec, const Scenario& scenario, const FrameSample& frame,
                          const SignInCamera& sign, double max_view_rad) {
  SignView out;
  const CameraIntrinsics K = intrinsicsOf(scenario.camera);
  const std::array<Eigen::Vector3d, 4> corners = spec.corners();
  bool in_image = true;
  for (std::size_t k = 0; k < 4; ++k) {
    const Eigen::Vector2d p = projectPoint(K, sign.R_cam_sign * corners[k] + sign.t_cam_sign_m);
    out.corners_px[k] = p;
    in_image = in_image && p.x() >= 0.0 && p.y() >= 0.0 && p.x() <= K.width - 1 &&
               p.y() <= K.height - 1;
  }
  const std::array<Eigen::Vector2d, 4>& c = out.corners_px;
  out.e_height_px = 0.5 * ((c[2] - c[0]).norm() + (c[3] - c[1]).norm());
  out.in_image = in_image;
  out.counted = in_image && sign.view_angle_rad <= max_view_rad && out.e_height_px >= 10.0;
  if (!in_image) return out;
  double e_lo = 1e300, e_hi = -1e300, e_top = 1e300, e_bottom = -1e300;
  for (const Eigen::Vector2d& p : c) {
    e_lo = std::min(e_lo, p.x());
    e_hi = std::max(e_hi, p.x());
    e_top = std::min(e_top, p.y());
    e_bottom = std::max(e_bottom, p.y());
  }
  double d_lo = 1e300, d_hi = -1e300;
  for (int a = 0; a < 64; ++a) {
    const double th = a * (2.0 * 3.14159265358979323846 / 64.0);
    const Eigen::Vector3d X(spec.disc_radius_m * std::cos(th), spec.disc_radius_m * std::sin(th),
                            0.0);
    const Eigen::Vector2d p = projectPoint(K, sign.R_cam_sign * X + sign.t_cam_sign_m);
    d_lo = std::min(d_lo, p.x());
    d_hi = std::max(d_hi, p.x());
  }
  const Eigen::Isometry3d T_cam_map = frame.T_map_cam.inverse();
  const Eigen::Vector3d camera_in_map = frame.T_map_cam.translation();
  for (const Occluder& o : scenario.scene.occluders) {
    Eigen::Isometry3d T_map_occ;
    if (!occluderPoseAt(o, frame.exposure_start_s, camera_in_map, &T_map_occ)) continue;
    const Eigen::Isometry3d T_cam_occ = T_cam_map * T_map_occ;
    if (T_cam_occ.translation().norm() >= sign.distance_m) continue;  // behind the sign
    double lo = 1e300, hi = -1e300, top = 1e300, bottom = -1e300;
    int in_front = 0;
    for (int a = 0; a < 4; ++a) {
      const Eigen::Vector3d X = T_cam_occ * Eigen::Vector3d((a & 1 ? 0.5 : -0.5) * o.width_m,
                                                            (a & 2 ? 0.5 : -0.5) * o.height_m, 0.0);
      if (!(X.z() > 0.0)) continue;
      ++in_front;
      const Eigen::Vector2d p = projectPoint(K, X);
      lo = std::min(lo, p.x());
      hi = std::max(hi, p.x());
      top = std::min(top, p.y());
      bottom = std::max(bottom, p.y());
    }
    if (in_front < 4 || bottom < e_top || top > e_bottom) continue;
    out.over_disc = out.over_disc || (hi >= d_lo && lo <= d_hi);
    out.over_e = out.over_e || (hi >= e_lo && lo <= e_hi);
    for (const Eigen::Vector2d& p : c)
      out.over_corner = out.over_corner || (p.x() > lo - 0.5 && p.x() < hi + 0.5 &&
                                            p.y() >= top && p.y() <= bottom);
  }
  return out;
}

SignViewOcclusionStats countSignViewOcclusion(const SignSpec& spec, const Scenario& scenario,
                                              const SimulationResult& run, double max_view_rad) {
  SignViewOcclusionStats out;
  for (const FrameSample& f : run.frames)
    for (const SignInCamera& s : f.signs) {
      const SignView v = classifySignView(spec, scenario, f, s, max_view_rad);
      if (!v.counted) continue;
      SignViewOcclusion& cls = v.e_height_px >= 16.0 ? out.e_ge_16 : out.e_10_16;
      ++cls.views;
      cls.over_disc += v.over_disc;
      cls.over_e += v.over_e;
      cls.over_corner += v.over_corner;
    }
  return out;
}

}  // namespace signloc::sim
