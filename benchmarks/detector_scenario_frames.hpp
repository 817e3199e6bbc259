// bench_detector --scenario YAML [--scenario-seeds K]: the detector on a scenario's own frames,
// rendered as `signloc simulate` renders them (DefectCameraRenderer in time order, so the
// auto-exposure keeps its state; every camera defect and scene effect at the scenario's values,
// in the proportions its drive produces them), against each sign's truth:
//   - a view: a sign of the frame (within the camera's range) with its four E corners in the
//     image (occlusion_stats.hpp's SignView), E >= 10 px, <= 50 deg of frontal; recall per
//     E-height class, all views and those without an occluder over an E corner; detections are
//     matched against every sign in front of the camera (one just beyond the range is drawn);
//   - truth corners at their own rows' mid-exposure (rolling shutter: row v's exposure starts
//     v * line_readout_s after row 0's), the truth pose at the E centre row's;
//   - a detection is the view's when its corner RMS is <= 0.15 E heights (as the --defects rows),
//     its pose correct when a solution is within 5 deg and 5 % of the range; every other
//     detection is false (distractors and photos alike);
//   - the whole-frame time (thread CPU), median and max.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "signloc/detector/detector.hpp"
#include "signloc/sim/camera_defects.hpp"
#include "signloc/sim/occlusion_stats.hpp"
#include "signloc/sim/scenario.hpp"
#include "signloc/sim/simulator.hpp"

namespace signloc::bench {

/// The detector's camera for a scenario's (the lens included).
inline DetectorCamera detectorCameraOf(const sim::CameraSpec& c) {
  DetectorCamera d;
  d.width = c.width;
  d.height = c.height;
  d.fx = c.fx;
  d.fy = c.fy;
  d.cx = c.cx;
  d.cy = c.cy;
  d.k1 = c.distortion[0];
  d.k2 = c.distortion[1];
  d.p1 = c.distortion[2];
  d.p2 = c.distortion[3];
  d.k3 = c.distortion[4];
  return d;
}

/// Runs the detector (configured with `config` and `perceptron` on the scenario's camera) over
/// the frames of seeds 1..seeds; prints the figures. 0, or 1 with a message on stderr.
inline int runScenarioFrames(const SignSpec& spec, const DetectorConfig& config,
                             const Perceptron& perceptron, const std::string& path, int seeds,
                             std::int64_t (*cpu_ns)()) {
  const sim::ScenarioResult loaded = sim::loadScenario(path);
  if (!loaded.ok()) {
    std::fprintf(stderr, "bench_detector: %s\n", loaded.error.c_str());
    return 1;
  }
  const sim::Scenario& sc = loaded.scenario;
  auto det = std::make_unique<Detector>();
  const Status configured = det->configure(spec, detectorCameraOf(sc.camera), config, perceptron,
                                           nullptr);
  if (!configured) {
    std::fprintf(stderr, "bench_detector: %s: %s\n", path.c_str(), configured.message());
    return 1;
  }
  auto found = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
  const sim::CameraIntrinsics K = sim::intrinsicsOf(sc.camera);
  const std::array<Eigen::Vector3d, 4> corners = spec.corners();
  const double line_s = sc.camera_defects.enabled ? sc.camera_defects.sensor.line_readout_s : 0.0;
  // [class][0: all, 1: no occluder over a corner] views / found; class 0: E >= 16, 1: 10-16 px.
  int views[2][2] = {{0, 0}, {0, 0}}, hits[2][2] = {{0, 0}, {0, 0}};
  int true_det = 0, pose_ok = 0, false_det = 0, frames = 0;
  int false_at[3] = {0, 0, 0};  // on a sign (corners off), on a distractor, elsewhere
  int true_det_counted = 0, pose_ok_counted = 0;  // of views <= 50 deg, E >= 10 px
  double se = 0.0;
  std::vector<double> times_ms;
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(K.width) * K.height);
  for (int seed = 1; seed <= seeds; ++seed) {
    const sim::SimulationResult run = sim::simulate(sc, static_cast<std::uint64_t>(seed));
    sim::DefectCameraRenderer renderer(spec, sc, run, 128.0);
    for (std::size_t i = 0; i < run.frames.size(); ++i) {
      const sim::FrameSample& f = run.frames[i];
      sim::FrameRequest req;
      req.stamp_ns = f.stamp_ns;
      req.frame_index = i;
      req.camera = K;
      req.signs = f.signs;
      req.noise_seed = (static_cast<std::uint64_t>(seed) << 32) ^ (i * 0x9E3779B97F4A7C15ull);
      req.exposure_start_s = f.exposure_start_s;
      MutableGrayView out(pixels.data(), K.width, K.height);
      std::string why;
      if (!renderer.render(req, out, &why)) {
        std::fprintf(stderr, "bench_detector: %s: frame %zu: %s\n", path.c_str(), i, why.c_str());
        return 1;
      }
      ++frames;
      const GrayView view(pixels.data(), K.width, K.height);
      const std::int64_t t0 = cpu_ns();
      if (!det->detect(view, *found)) found->clear();
      times_ms.push_back(static_cast<double>(cpu_ns() - t0) * 1e-6);
      std::vector<bool> used(found->size(), false);
      const double exposure_s = renderer.lastFrame().exposure_s;
      // Every sign in front of the camera, also just beyond the camera's range (the frame's list
      // is cut at max_range_m at the frame's pose; the renderer, at each row's).
      std::vector<sim::SignInCamera> in_front;
      const Eigen::Isometry3d T_cam_map = f.T_map_cam.inverse();
      for (std::size_t k = 0; k < sc.signs.size(); ++k) {
        const Eigen::Isometry3d T = T_cam_map * sim::signToMap(sc.signs[k]);
        const Eigen::Vector3d cam_in_sign = T.inverse().translation();
        sim::SignInCamera s;
        s.sign_index = static_cast<int>(k);
        s.R_cam_sign = T.linear();
        s.t_cam_sign_m = T.translation();
        s.distance_m = T.translation().norm();
        s.view_angle_rad = std::acos(std::clamp(cam_in_sign.normalized().z(), -1.0, 1.0));
        if (T.translation().z() > 0.0 && s.view_angle_rad < 0.5 * M_PI) in_front.push_back(s);
      }
      for (const sim::SignInCamera& s : in_front) {
        const sim::SignView v = sim::classifySignView(spec, sc, f, s, 80.0 * M_PI / 180.0);
        if (!v.in_image) continue;
        // Truth at each corner's row (two passes: the row moves with the pose).
        const Eigen::Isometry3d T_map_sign = sim::signToMap(sc.signs[static_cast<std::size_t>(s.sign_index)]);
        const auto poseAt = [&](double row_v) {
          const double t = f.exposure_start_s + row_v * line_s + 0.5 * exposure_s;
          return Eigen::Isometry3d(sim::cameraPoseAt(sc, run, t).inverse() * T_map_sign);
        };
        std::array<Eigen::Vector2d, 4> truth = v.corners_px;
        bool corners_in_front = true;
        for (int pass = 0; pass < 2; ++pass)
          for (std::size_t k = 0; k < 4; ++k) {
            const Eigen::Vector3d X = poseAt(truth[k].y()) * corners[k];
            corners_in_front = corners_in_front && X.z() > 0.0;
            truth[k] = sim::projectPoint(K, X);
          }
        if (!corners_in_front) continue;
        const double centre_v = 0.25 * (truth[0].y() + truth[1].y() + truth[2].y() + truth[3].y());
        const Eigen::Isometry3d T_cam_sign = poseAt(centre_v);
        int hit = -1;
        bool last_ok = false;  // the hit's pose
        double hit_e2 = 0.0;
        for (std::size_t j = 0; j < found->size(); ++j) {
          if (used[j]) continue;
          double e2 = 0.0;
          for (std::size_t k = 0; k < 4; ++k)
            e2 += ((*found)[j].corners[k].cast<double>() - truth[k]).squaredNorm();
          if (std::sqrt(e2 / 4.0) <= 0.15 * v.e_height_px) {
            hit = static_cast<int>(j);
            hit_e2 = e2;
            break;
          }
        }
        if (hit >= 0) {
          used[static_cast<std::size_t>(hit)] = true;
          ++true_det;
          se += hit_e2;
          const Detection& d = (*found)[static_cast<std::size_t>(hit)];
          bool ok = false;
          for (int k = 0; k < d.pose.count && !ok; ++k) {
            const PoseSolution& p = d.pose.solutions[static_cast<std::size_t>(k)];
            const double ang =
                Eigen::AngleAxisd(p.R * T_cam_sign.linear().transpose()).angle() * 180.0 / M_PI;
            ok = ang < 5.0 && (p.t - T_cam_sign.translation()).norm() /
                                      T_cam_sign.translation().norm() < 0.05;
          }
          pose_ok += ok;
          last_ok = ok;
        }
        if (v.e_height_px < 10.0 || s.view_angle_rad > 50.0 * M_PI / 180.0 ||
            s.distance_m > sc.camera.max_range_m)
          continue;  // recall over the frame's own views
        const int cls = v.e_height_px >= 16.0 ? 0 : 1;
        if (hit >= 0) {
          ++true_det_counted;
          pose_ok_counted += last_ok;
        }
        for (int open = 0; open < 2; ++open) {
          if (open == 1 && v.over_corner) continue;
          ++views[cls][open];
          hits[cls][open] += hit >= 0;
        }
      }
      // Each false detection by where it lies: on a sign of the frame (its corners off), on a
      // distractor (within its face's radius, projected), elsewhere.
      const auto within = [&](const Eigen::Isometry3d& T_map_face, double radius_m,
                              const Eigen::Vector2f& c) {
        const Eigen::Isometry3d T = T_cam_map * T_map_face;
        if (!(T.translation().z() > 0.0)) return false;
        const Eigen::Vector2d centre = sim::projectPoint(K, T.translation());
        const double r_px = radius_m * K.fx / T.translation().z();
        return (c.cast<double>() - centre).norm() <= r_px;
      };
      for (std::size_t j = 0; j < found->size(); ++j) {
        if (used[j]) continue;
        ++false_det;
        const Eigen::Vector2f c = (*found)[j].centre;
        bool on_sign = false, on_distractor = false;
        for (const sim::SignInCamera& s : in_front)
          on_sign = on_sign ||
                    within(sim::signToMap(sc.signs[static_cast<std::size_t>(s.sign_index)]),
                           spec.disc_radius_m, c);
        for (const sim::Distractor& dd : sc.scene.distractors)
          on_distractor = on_distractor ||
                          within(sim::signToMap(sim::SignPlacement{dd.x_m, dd.y_m, dd.z_m, dd.yaw_rad}),
                                 sim::distractorRadius(spec, dd.kind), c);
        ++false_at[on_sign ? 0 : on_distractor ? 1 : 2];
      }
    }
  }
  auto pct = [](int a, int b) { return b ? 100.0 * a / b : 0.0; };
  std::sort(times_ms.begin(), times_ms.end());
  std::printf("bench_detector --scenario %s, seeds 1-%d: %d frames rendered with the scenario's "
              "camera defects and scene\n",
              path.c_str(), seeds, frames);
  std::printf("  recall (<= 50 deg)            E >= 16 px %6.1f %% (%d / %d)   10-16 px %6.1f %% "
              "(%d / %d)   E >= 10 px %6.1f %%\n",
              pct(hits[0][0], views[0][0]), hits[0][0], views[0][0], pct(hits[1][0], views[1][0]),
              hits[1][0], views[1][0], pct(hits[0][0] + hits[1][0], views[0][0] + views[1][0]));
  std::printf("  no occluder over an E corner  E >= 16 px %6.1f %% (%d / %d)   10-16 px %6.1f %% "
              "(%d / %d)   E >= 10 px %6.1f %%\n",
              pct(hits[0][1], views[0][1]), hits[0][1], views[0][1], pct(hits[1][1], views[1][1]),
              hits[1][1], views[1][1], pct(hits[0][1] + hits[1][1], views[0][1] + views[1][1]));
  std::printf("  verified detections %d: corner RMS %.3f px, pose ok %.1f %% (%d; of those <= 50 "
              "deg, E >= 10 px: %.1f %%, %d / %d)\n",
              true_det, true_det ? std::sqrt(se / (4.0 * true_det)) : 0.0, pct(pose_ok, true_det),
              pose_ok, pct(pose_ok_counted, true_det_counted), pose_ok_counted, true_det_counted);
  std::printf("  false detections %d: on a sign, its corners off %d; on a distractor %d; "
              "elsewhere %d\n",
              false_det, false_at[0], false_at[1], false_at[2]);
  if (!times_ms.empty())
    std::printf("  whole frame (thread CPU): median %.2f ms, max %.2f ms\n",
                times_ms[times_ms.size() / 2], times_ms.back());
  return 0;
}

}  // namespace signloc::bench
