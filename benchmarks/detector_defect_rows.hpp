// bench_detector --defects N: the detector on renders over real photos, one row per camera
// defect (docs/camera-defects.md) and all of them together, next to the clean row; then a
// distractor set (R-6a "No parking", "No stopping", an EXIT plate with the sign's own E) none of
// which may be detected. Same scenes (seed) in every row: only the defect differs.
// Under the table, per row, the stage that loses each missed sign (E >= 10 px, <= 50 deg): no
// SIFT keypoint within 0.3 E heights of the centre, the perceptron rejecting all of them, or the
// verifier's first failing stage on the best-scoring one (blob, corners, NCC, ring, pose); and
// the verifier's verdict from the true centre (what a perfect keypoint would give).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "signloc/detector/detector.hpp"
#include "signloc/sim/camera_defects.hpp"
#include "signloc/sim/occlusion_stats.hpp"
#include "signloc/sim/scenes.hpp"

namespace signloc::bench {

/// One defect: how the scene's render parameters change and what happens to the frame after.
struct DefectRow {
  const char* name;
  std::function<void(sim::RenderParams&)> params;  ///< before rendering (blur, gain)
  bool shade_half = false;                         ///< the sign's right half at 0.4 light
  double gradient = 0.0;      ///< frame light from (1 - g*0.65) at the left to (1 + g*0.35) right
  double vignetting = 0.0;    ///< light lost at the corners
  bool sensor_noise = false;  ///< shot + read noise of paper-5-real's sensor
  double occluder_probability = 0.0;  ///< a post covering 30 % of the disc's width
  /// The post beside the E (over the disc and ring, 0-3 cm from the E's side) instead of
  /// anywhere within 0.7 disc radii of the centre.
  bool occluder_beside_e = false;
  /// Posts as often as in a scenario's sign views (sim::countSignViewOcclusion, by E height:
  /// >= 16 px, 10-16 px): with these probabilities the post lies over an E corner, over the E
  /// but no corner, over the disc clear of the E's columns (else none), and anywhere over the
  /// disc within that place (occluder_probability unused).
  bool occluder_from_views = false;
  std::array<double, 3> place_probability_ge16{}, place_probability_10_16{};
};

/// Where a row's post lies relative to the E (columns of the image; the post is vertical).
enum class OccluderPlace { kNone, kClearOfE, kOverE, kOverCorner };

/// The three place probabilities of one class of views (over a corner, over the E but no
/// corner, over the disc clear of the E's columns).
inline std::array<double, 3> placeProbabilities(const sim::SignViewOcclusion& v) {
  if (v.views <= 0) return {0.0, 0.0, 0.0};
  const double n = v.views;
  return {v.over_corner / n, std::max(0, v.over_e - v.over_corner) / n,
          std::max(0, v.over_disc - v.over_e) / n};
}

/// The rows; with `views` (a scenario's sign views) also "all" with the posts as often as there.
inline std::vector<DefectRow> defectRows(const sim::SignViewOcclusionStats* views = nullptr) {
  auto none = [](sim::RenderParams&) {};
  std::vector<DefectRow> rows;
  rows.push_back({"clean", none});
  rows.push_back({"motion blur 9 px horizontal", [](sim::RenderParams& p) {
                    p.motion_length_px = 9.0;
                    p.motion_angle_rad = 0.0;
                  }});
  // The 9 px row's spread as the renderer drew it with samples rounded to whole pixels (a box
  // of about 10 px).
  rows.push_back({"motion blur 10 px horizontal", [](sim::RenderParams& p) {
                    p.motion_length_px = 10.0;
                    p.motion_angle_rad = 0.0;
                  }});
  rows.push_back({"motion blur 5 px horizontal", [](sim::RenderParams& p) {
                    p.motion_length_px = 5.0;
                    p.motion_angle_rad = 0.0;
                  }});
  rows.push_back({"motion blur 5 px vertical", [](sim::RenderParams& p) {
                    p.motion_length_px = 5.0;
                    p.motion_angle_rad = M_PI / 2.0;
                  }});
  rows.push_back({"under-exposed (gain 0.4)", [](sim::RenderParams& p) {
                    p.gain = 0.4;
                    p.offset = 0.0;
                  }});
  rows.push_back({"defocus (disc radius 1.5 px)", [](sim::RenderParams& p) {
                    p.defocus_radius_px = 1.5;
                  }});
  DefectRow shade{"lit / shaded halves (x0.4)", none};
  shade.shade_half = true;
  rows.push_back(shade);
  DefectRow grad{"light gradient across the frame x0.35..x1.35", none};
  grad.gradient = 1.0;
  rows.push_back(grad);
  DefectRow vig{"vignetting 35 % at the corners", none};
  vig.vignetting = 0.35;
  rows.push_back(vig);
  DefectRow noise{"shot + read noise (4500 e-, 6 e-)", none};
  noise.sensor_noise = true;
  rows.push_back(noise);
  DefectRow occ{"occluder over 30 % of the disc", none};
  occ.occluder_probability = 1.0;
  rows.push_back(occ);
  DefectRow beside{"occluder over the disc beside the E", none};
  beside.occluder_probability = 1.0;
  beside.occluder_beside_e = true;
  rows.push_back(beside);
  DefectRow all{"all (paper-5-real-like)", [](sim::RenderParams& p) {
                  p.motion_length_px = std::max(p.motion_length_px, 5.0);
                  p.motion_angle_rad = 0.0;
                  p.gain *= 0.6;
                  p.defocus_radius_px = std::max(p.defocus_radius_px, 0.6);
                }};
  all.gradient = 0.3;
  all.vignetting = 0.35;
  all.sensor_noise = true;
  all.occluder_probability = 0.2;
  rows.push_back(all);
  if (views != nullptr && views->e_ge_16.views > 0) {
    DefectRow real = all;
    real.name = "all, posts as often as in the scenario";
    real.occluder_probability = 0.0;
    real.occluder_from_views = true;
    real.place_probability_ge16 = placeProbabilities(views->e_ge_16);
    real.place_probability_10_16 = placeProbabilities(views->e_10_16);
    rows.push_back(real);
  }
  return rows;
}

inline sim::GrayFImage toFloatImage(const sim::Gray8Image& g) {
  sim::GrayFImage f(g.width, g.height);
  for (std::size_t i = 0; i < g.pixels.size(); ++i) f.pixels[i] = g.pixels[i];
  return f;
}

/// Draws `gray` (a face of radius `radius_m` at the scene's pose) over the scene's background and
/// applies its gain, offset and noise (no blur).
inline sim::Gray8Image renderFace(const sim::Scene& s, double radius_m,
                                  const std::function<float(double, double)>& gray) {
  sim::GrayFImage img = toFloatImage(s.background);
  if (img.width != s.params.camera.width || img.height != s.params.camera.height)
    img = sim::GrayFImage(s.params.camera.width, s.params.camera.height, 128.0f);
  (void)sim::drawSurface(s.params.camera, s.params.R, s.params.t, radius_m, 3, gray, img);
  std::mt19937_64 rng(s.params.seed);
  std::normal_distribution<double> n(0.0, 1.0);
  sim::Gray8Image out(img.width, img.height);
  for (std::size_t i = 0; i < img.pixels.size(); ++i) {
    const double g = s.params.gain * static_cast<double>(img.pixels[i]) + s.params.offset +
                     s.params.noise_sigma * n(rng);
    out.pixels[i] = static_cast<std::uint8_t>(std::clamp(std::lround(g), 0L, 255L));
  }
  return out;
}

/// The frame-level defects of a row (gradient, vignetting, sensor noise, occluder), in place;
/// returns where the post lies: clear of the E's columns, over the E but no corner (a correct
/// detection is possible), over a corner (within half a pixel of its columns: none is).
inline OccluderPlace applyFrameDefects(const DefectRow& row, const sim::GroundTruth& gt,
                                       const sim::SimCamera& cam, std::mt19937_64& rng,
                                       sim::Gray8Image& img) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::normal_distribution<double> N(0.0, 1.0);
  const double r_corner2 = cam.cx * cam.cx + cam.cy * cam.cy;
  double e_lo = 1e9, e_hi = -1e9;
  for (const Eigen::Vector2d& c : gt.corners_px) {
    e_lo = std::min(e_lo, c.x());
    e_hi = std::max(e_hi, c.x());
  }
  // Where a post over columns u0..u1 lies.
  const auto placeOf = [&gt, e_lo, e_hi](int u0, int u1) {
    if (u0 > u1) return OccluderPlace::kNone;
    bool corner = false;
    for (const Eigen::Vector2d& c : gt.corners_px)
      corner = corner || (c.x() > u0 - 0.5 && c.x() < u1 + 0.5);
    if (corner) return OccluderPlace::kOverCorner;
    return u1 + 0.5 < e_lo || u0 - 0.5 > e_hi ? OccluderPlace::kClearOfE : OccluderPlace::kOverE;
  };
  int occ_u0 = 1, occ_u1 = 0, occ_v0 = 0, occ_v1 = -1;
  const double radius_px = 0.5 * gt.e_height_px / 0.24 * 0.5;  // disc radius: E = 0.24 of 0.5
  if (row.occluder_from_views) {
    const std::array<double, 3>& p =
        gt.e_height_px >= 16.0 ? row.place_probability_ge16 : row.place_probability_10_16;
    const double x = U(rng);
    const OccluderPlace want = x < p[0]                 ? OccluderPlace::kOverCorner
                               : x < p[0] + p[1]        ? OccluderPlace::kOverE
                               : x < p[0] + p[1] + p[2] ? OccluderPlace::kClearOfE
                                                        : OccluderPlace::kNone;
    // Anywhere over the disc (its centre within a disc radius and a half width of the sign's),
    // until it lies at the place drawn.
    for (int tries = 0; want != OccluderPlace::kNone && tries < 100000; ++tries) {
      const double centre = gt.centre_px.x() + (2.0 * U(rng) - 1.0) * radius_px * 1.3;
      const int u0 = static_cast<int>(std::lround(centre - 0.3 * radius_px));
      const int u1 = static_cast<int>(std::lround(centre + 0.3 * radius_px));
      if (placeOf(u0, u1) != want) continue;
      occ_u0 = u0;
      occ_u1 = u1;
      occ_v0 = static_cast<int>(std::lround(gt.centre_px.y() - 3.0 * radius_px));
      occ_v1 = static_cast<int>(std::lround(gt.centre_px.y() + 3.0 * radius_px));
      break;
    }
  } else if (U(rng) < row.occluder_probability) {
    const double centre = gt.centre_px.x() + (2.0 * U(rng) - 1.0) * radius_px * 0.7;
    double lo = centre - 0.3 * radius_px, hi = centre + 0.3 * radius_px;
    if (row.occluder_beside_e) {
      const double gap_px = U(rng) * 0.03 * gt.e_height_px / 0.24;
      lo = U(rng) < 0.5 ? e_hi + gap_px : e_lo - gap_px - 0.6 * radius_px;
      hi = lo + 0.6 * radius_px;
    }
    occ_u0 = static_cast<int>(std::lround(lo));
    occ_u1 = static_cast<int>(std::lround(hi));
    occ_v0 = static_cast<int>(std::lround(gt.centre_px.y() - 3.0 * radius_px));
    occ_v1 = static_cast<int>(std::lround(gt.centre_px.y() + 3.0 * radius_px));
  }
  for (int v = 0; v < img.height; ++v)
    for (int u = 0; u < img.width; ++u) {
      double g = img.at(u, v);
      if (row.gradient != 0.0)
        g *= 1.0 + row.gradient * (static_cast<double>(u) / (img.width - 1) - 0.65);
      if (row.vignetting > 0.0)
        g *= 1.0 - row.vignetting * ((u - cam.cx) * (u - cam.cx) + (v - cam.cy) * (v - cam.cy)) /
                       r_corner2;
      if (u >= occ_u0 && u <= occ_u1 && v >= occ_v0 && v <= occ_v1) g = 60.0;
      if (row.sensor_noise) {
        const double e = std::clamp(g, 0.0, 255.0) / 255.0 * 4500.0;
        g = (e + std::sqrt(e) * N(rng) + 6.0 * N(rng)) * 255.0 / 4500.0;
      }
      img.at(u, v) = static_cast<std::uint8_t>(std::clamp(std::lround(g), 0L, 255L));
    }
  return placeOf(occ_u0, occ_u1);
}

/// The verifier stage named by a kNotFound message of SignVerifier::verify.
inline const char* stageOf(const Status& s) {
  if (s) return "verified";
  const std::string m = s.message();
  auto has = [&m](const char* w) { return m.find(w) != std::string::npos; };
  if (has("darker than the threshold")) return "blob (seed not dark)";
  if (has("region of interest")) return "blob (leaks to the ROI edge)";
  if (has("too small to be")) return "blob (too small)";
  if (has("corner") || has("line, not") || has("quad side") || has("open side") ||
      has("sides do not") || has("blob too small"))
    return "corners";
  if (has("E too small")) return "corners";
  if (has("NCC")) return "ncc";
  if (has("ring")) return "ring";
  if (has("smeared")) return "smear";
  if (has("post beside")) return "post cut (E ends at the post)";
  return "pose";
}

/// Counts of missed signs per losing stage (see the header comment).
struct StageBreakdown {
  std::map<std::string, int> at_keypoint;     ///< the detector's path
  std::map<std::string, int> at_true_centre;  ///< the verifier from the true centre
};

/// Diagnoses one missed sign (image `view`, truth `gt`) into `out`.
inline void diagnoseMiss(Detector& det, SiftDetector& sift, KeypointVector& kps,
                         SignVerifier& verifier, const GrayView& view, const sim::GroundTruth& gt,
                         StageBreakdown& out) {
  const DetectorConfig& cfg = det.config();
  const auto verifyAt = [&](float u, float v, int roi) {
    Detection d;
    Status s = verifier.verify(view, u, v, roi, d);
    if (!s && roi < cfg.roi_max_half_px && s.code() == StatusCode::kNotFound &&
        verifier.lastBlobTouchedRoiEdge())
      s = verifier.verify(view, u, v, cfg.roi_max_half_px, d);
    return s;
  };
  {
    const int roi = det.roiHalfFor(static_cast<float>(gt.e_height_px) / 4.0f);
    ++out.at_true_centre[stageOf(verifyAt(static_cast<float>(gt.centre_px.x()),
                                          static_cast<float>(gt.centre_px.y()), roi))];
  }
  if (!sift.detect(view, kps)) kps.clear();
  const Keypoint* best = nullptr;
  float best_score = -1e30f;
  for (const Keypoint& kp : kps) {
    if ((Eigen::Vector2d(kp.u, kp.v) - gt.centre_px).norm() > 0.3 * gt.e_height_px) continue;
    const float sc = det.perceptron().score(kp.descriptor);
    if (sc > best_score) {
      best_score = sc;
      best = &kp;
    }
  }
  if (best == nullptr) {
    ++out.at_keypoint["keypoint"];
  } else if (!(best_score > cfg.perceptron_threshold)) {
    ++out.at_keypoint["perceptron"];
  } else {
    const char* st = stageOf(verifyAt(best->u, best->v, det.roiHalfFor(best->scale)));
    ++out.at_keypoint[std::string(st) == "verified" ? "other (cap, seed search)" : st];
  }
}

inline std::string formatStages(const std::map<std::string, int>& m) {
  std::string s;
  char buf[64];
  for (const auto& e : m) {
    std::snprintf(buf, sizeof buf, "%s%s %d", s.empty() ? "" : ", ", e.first.c_str(), e.second);
    s += buf;
  }
  return s.empty() ? "-" : s;
}

/// One detection without the correct pose (bench_detector --defects N --show-pose-failures K):
/// its corners' errors (px), each solution's rotation error (deg) / translation error (% of the
/// range), and the poses from its corners without the rim, from the true corners with and
/// without it (which of corners and rim carries the error).
inline void printPoseFailure(const SignSpec& spec, const DetectorCamera& camera, const char* row,
                             const sim::GroundTruth& gt, const Detection& d, const GrayView& view) {
  const auto errors = [&gt](const PoseSolutions& ps) {
    std::string o;
    for (int k = 0; k < ps.count; ++k) {
      const PoseSolution& p = ps.solutions[static_cast<std::size_t>(k)];
      char b[48];
      std::snprintf(b, sizeof b, " %.1f/%.1f%%",
                    Eigen::AngleAxisd(p.R * gt.R.transpose()).angle() * 180.0 / M_PI,
                    100.0 * (p.t - gt.t).norm() / gt.t.norm());
      o += b;
    }
    return o;
  };
  std::printf("pose failure (%s): E %.1f px, view %.1f deg, smear %.2f / %.2f px, blur fit %s; "
              "corner errors",
              row, gt.e_height_px, gt.view_angle_deg, static_cast<double>(d.smear.across_left_px),
              static_cast<double>(d.smear.across_top_px), d.blur_refined ? "kept" : "no");
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d e = d.corners[static_cast<std::size_t>(k)].cast<double>() - gt.corners_px[k];
    std::printf(" p%d (%.2f, %.2f)", k, e.x(), e.y());
  }
  Quad truth;
  for (int k = 0; k < 4; ++k) truth[static_cast<std::size_t>(k)] = gt.corners_px[k].cast<float>();
  PoseSolutions no_rim, true_rim, true_no_rim;
  (void)solveSignPose(spec, camera, d.corners, no_rim, nullptr);
  (void)solveSignPose(spec, camera, truth, true_rim, &view);
  (void)solveSignPose(spec, camera, truth, true_no_rim, nullptr);
  std::printf("\n    solutions deg / %%:%s | its corners, no rim:%s | true corners, rim:%s | "
              "true corners, no rim:%s\n",
              errors(d.pose).c_str(), errors(no_rim).c_str(), errors(true_rim).c_str(),
              errors(true_no_rim).c_str());
}

/// Runs every row whose name contains `rows` on `frames` scenes and `distractor_frames`
/// distractors; prints the table (and, with `csv_path`, one line per detection of a sign).
inline void runDefectRows(Detector& det, const SignSpec& spec, const sim::SimCamera& cam,
                          const std::vector<std::string>& photos, std::uint64_t seed, int frames,
                          int distractor_frames, const std::string& rows,
                          const char* csv_path = nullptr,
                          const sim::SignViewOcclusionStats* views = nullptr,
                          int show_pose_failures = 0) {
  int shown_pose_failures = 0;
  std::FILE* csv = csv_path != nullptr ? std::fopen(csv_path, "w") : nullptr;
  if (csv != nullptr)
    std::fprintf(csv, "row,e_height_px,view_deg,smear_left_px,smear_top_px,corner_rms_px,pose_ok\n");
  auto found = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
  auto diag_sift = std::make_unique<SiftDetector>(det.config().sift);  // no keypoint filter
  auto diag_kps = std::make_unique<KeypointVector>();
  auto diag = std::make_unique<SignVerifier>();
  if (!diag->configure(spec, det.verifier().camera(), det.config().verifier, nullptr)) return;
  std::vector<std::pair<std::string, StageBreakdown>> breakdowns;
  // Per occluder row: E >= 16 px signs (<= 50 deg) and hits by OccluderPlace (1..3).
  std::vector<std::pair<std::string, std::array<int, 8>>> places;
  sim::SceneRanges ranges;
  ranges.e_height_min_px = 8.0;
  ranges.e_height_max_px = 120.0;
  std::printf(
      "bench_detector --defects: %d renders per row over held-out photos / textures (seed %llu); "
      "recall within 50 deg of frontal\n",
      frames, static_cast<unsigned long long>(seed));
  std::printf("  %-46s %14s %14s %8s %9s %9s %7s\n", "defect", "recall E>=16", "recall 10-16",
              "E>=10", "corner px", "pose ok", "false");
  for (const DefectRow& row : defectRows(views)) {
    if (std::string(row.name).find(rows) == std::string::npos) continue;
    sim::SceneSampler sampler(cam, ranges, photos, seed);
    std::mt19937_64 rng(seed ^ 0xDEFEC7ull);
    int t16 = 0, f16 = 0, t10 = 0, f10 = 0, true_det = 0, pose_ok = 0, false_det = 0;
    double se = 0.0;
    StageBreakdown stages;
    std::array<int, 8> place_counts{};
    for (int f = 0; f < frames; ++f) {
      sim::Scene s = sampler.next();
      row.params(s.params);
      sim::Gray8Image img;
      sim::GroundTruth gt;
      if (row.shade_half) {
        const auto c = spec.corners();
        for (int k = 0; k < 4; ++k) gt.corners_px[k] = cam.project(s.params.R * c[k] + s.params.t);
        gt.centre_px = cam.project(s.params.t);
        gt.e_height_px = 0.5 * ((gt.corners_px[0] - gt.corners_px[2]).norm() +
                                (gt.corners_px[1] - gt.corners_px[3]).norm());
        gt.R = s.params.R;
        gt.t = s.params.t;
        const Eigen::Vector3d cam_in_sign = -s.params.R.transpose() * s.params.t;
        gt.view_angle_deg =
            std::acos(std::clamp(cam_in_sign.normalized().z(), -1.0, 1.0)) * 180.0 / M_PI;
        img = renderFace(s, spec.disc_radius_m, [&spec](double x, double y) {
          const float g = spec.grayAt(x, y);
          return g < 0.0f || x <= 0.0 ? g : 0.4f * g;
        });
      } else {
        gt = sim::renderSign(spec, s.params, s.background, img);
      }
      const OccluderPlace place = applyFrameDefects(row, gt, cam, rng, img);
      if (!det.detect(img.view(), *found)) found->clear();
      bool hit = false;
      for (const Detection& d : *found) {
        double e2 = 0.0;
        for (int k = 0; k < 4; ++k)
          e2 += (d.corners[k].cast<double>() - gt.corners_px[k]).squaredNorm();
        if (std::sqrt(e2 / 4.0) > 0.15 * gt.e_height_px || hit) {
          ++false_det;
          continue;
        }
        hit = true;
        ++true_det;
        se += e2;
        bool ok = false;
        for (int k = 0; k < d.pose.count && !ok; ++k) {
          const PoseSolution& p = d.pose.solutions[static_cast<std::size_t>(k)];
          const double ang = Eigen::AngleAxisd(p.R * gt.R.transpose()).angle() * 180.0 / M_PI;
          ok = ang < 5.0 && (p.t - gt.t).norm() / gt.t.norm() < 0.05;
        }
        pose_ok += ok;
        if (!ok && shown_pose_failures < show_pose_failures) {
          ++shown_pose_failures;
          printPoseFailure(spec, det.verifier().camera(), row.name, gt, d, img.view());
        }
        if (csv != nullptr)
          std::fprintf(csv, "\"%s\",%.2f,%.1f,%.2f,%.2f,%.3f,%d\n", row.name, gt.e_height_px,
                       gt.view_angle_deg, static_cast<double>(d.smear.across_left_px),
                       static_cast<double>(d.smear.across_top_px),
                       std::sqrt(e2 / 4.0), ok ? 1 : 0);
      }
      if (gt.view_angle_deg > 50.0) continue;
      if (!hit && gt.e_height_px >= 10.0)
        diagnoseMiss(det, *diag_sift, *diag_kps, *diag, img.view(), gt, stages);
      if (gt.e_height_px >= 16.0) {
        ++t16;
        f16 += hit;
        const int p = static_cast<int>(place);
        place_counts[static_cast<std::size_t>(2 * p)] += 1;
        place_counts[static_cast<std::size_t>(2 * p + 1)] += hit;
      } else if (gt.e_height_px >= 10.0) {
        ++t10;
        f10 += hit;
      }
    }
    auto pct = [](int a, int b) { return b ? 100.0 * a / b : 0.0; };
    std::printf("  %-46s %6.1f %% %5d %6.1f %% %5d %6.1f %% %9.3f %7.1f %% %7d\n", row.name,
                pct(f16, t16), t16, pct(f10, t10), t10, pct(f16 + f10, t16 + t10),
                true_det ? std::sqrt(se / (4.0 * true_det)) : 0.0, pct(pose_ok, true_det),
                false_det);
    breakdowns.emplace_back(row.name, stages);
    if (row.occluder_probability > 0.0 || row.occluder_from_views)
      places.emplace_back(row.name, place_counts);
  }
  std::printf("occluder rows, E >= 16 px found / signs by where the post lies (clear of the E's "
              "columns | over the E, no corner | over a corner: no correct detection possible | "
              "no post):\n");
  for (const auto& p : places)
    std::printf("  %-46s %d / %d | %d / %d | %d / %d | %d / %d\n", p.first.c_str(), p.second[3],
                p.second[2], p.second[5], p.second[4], p.second[7], p.second[6], p.second[1],
                p.second[0]);
  if (csv != nullptr) std::fclose(csv);
  std::printf("missed signs E >= 10 px, <= 50 deg, by losing stage (detector path | verifier from "
              "the true centre):\n");
  for (const auto& b : breakdowns)
    std::printf("  %-46s %s | %s\n", b.first.c_str(), formatStages(b.second.at_keypoint).c_str(),
                formatStages(b.second.at_true_centre).c_str());
  // Distractors over real photos: every detection is false.
  sim::SceneRanges dr = ranges;
  dr.photo_probability = 1.0;
  sim::SceneSampler sampler(cam, dr, photos, seed + 7);
  const sim::DistractorKind kinds[] = {sim::DistractorKind::kNoParking,
                                       sim::DistractorKind::kNoStopping,
                                       sim::DistractorKind::kTextE};
  const char* names[] = {"no parking (R-6a)", "no stopping", "EXIT plate"};
  int n[3] = {0, 0, 0}, det_count[3] = {0, 0, 0};
  for (int f = 0; f < distractor_frames; ++f) {
    const sim::Scene s = sampler.next();
    const sim::DistractorKind k = kinds[f % 3];
    const sim::Gray8Image img =
        renderFace(s, sim::distractorRadius(spec, k), [&spec, k](double x, double y) {
          return sim::distractorGrayAt(spec, k, x, y);
        });
    ++n[f % 3];
    if (det.detect(img.view(), *found)) det_count[f % 3] += static_cast<int>(found->size());
  }
  std::printf("distractors over held-out photos (target: 0 detections):\n");
  for (int i = 0; i < 3; ++i)
    std::printf("  %-20s %5d frames  %5d detections\n", names[i], n[i], det_count[i]);
}

}  // namespace signloc::bench
