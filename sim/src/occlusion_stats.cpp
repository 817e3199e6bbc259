// Occluders over sign views in a simulated run (occlusion_stats.hpp).
#include "signloc/sim/occlusion_stats.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "signloc/sim/camera_defects.hpp"
#include "signloc/sim/frame_renderer.hpp"

namespace signloc::sim {

SignViewOcclusionStats countSignViewOcclusion(const SignSpec& spec, const Scenario& scenario,
                                              const SimulationResult& run, double max_view_rad) {
  SignViewOcclusionStats out;
  const CameraIntrinsics K = intrinsicsOf(scenario.camera);
  const std::array<Eigen::Vector3d, 4> corners = spec.corners();
  const auto inside = [&K](const Eigen::Vector2d& p) {
    return p.x() >= 0.0 && p.y() >= 0.0 && p.x() <= K.width - 1 && p.y() <= K.height - 1;
  };
  for (const FrameSample& f : run.frames) {
    const Eigen::Isometry3d T_cam_map = f.T_map_cam.inverse();
    const Eigen::Vector3d camera_in_map = f.T_map_cam.translation();
    for (const SignInCamera& s : f.signs) {
      if (s.view_angle_rad > max_view_rad) continue;
      std::array<Eigen::Vector2d, 4> c;
      bool in_image = true;
      for (std::size_t k = 0; k < 4; ++k) {
        c[k] = projectPoint(K, s.R_cam_sign * corners[k] + s.t_cam_sign_m);
        in_image = in_image && inside(c[k]);
      }
      if (!in_image) continue;
      const double e_height_px = 0.5 * ((c[2] - c[0]).norm() + (c[3] - c[1]).norm());
      if (e_height_px < 10.0) continue;
      SignViewOcclusion& cls = e_height_px >= 16.0 ? out.e_ge_16 : out.e_10_16;
      ++cls.views;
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
        const Eigen::Vector2d p = projectPoint(K, s.R_cam_sign * X + s.t_cam_sign_m);
        d_lo = std::min(d_lo, p.x());
        d_hi = std::max(d_hi, p.x());
      }
      bool disc = false, e = false, corner = false;
      for (const Occluder& o : scenario.scene.occluders) {
        Eigen::Isometry3d T_map_occ;
        if (!occluderPoseAt(o, f.exposure_start_s, camera_in_map, &T_map_occ)) continue;
        const Eigen::Isometry3d T_cam_occ = T_cam_map * T_map_occ;
        if (T_cam_occ.translation().norm() >= s.distance_m) continue;  // behind the sign
        double lo = 1e300, hi = -1e300, top = 1e300, bottom = -1e300;
        int in_front = 0;
        for (int a = 0; a < 4; ++a) {
          const Eigen::Vector3d X =
              T_cam_occ * Eigen::Vector3d((a & 1 ? 0.5 : -0.5) * o.width_m,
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
        disc = disc || (hi >= d_lo && lo <= d_hi);
        e = e || (hi >= e_lo && lo <= e_hi);
        for (const Eigen::Vector2d& p : c)
          corner = corner || (p.x() > lo - 0.5 && p.x() < hi + 0.5 && p.y() >= top && p.y() <= bottom);
      }
      cls.over_disc += disc;
      cls.over_e += e;
      cls.over_corner += corner;
    }
  }
  return out;
}

}  // namespace signloc::sim
