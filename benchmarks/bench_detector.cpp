// Detector evaluation on held-out renders it generates (and sign-free real photos). Prints:
// recall by E height (within 50 deg of frontal), corner RMS, the rate at which the correct pose
// is among the P3P solutions, false detections per 1000 sign-free photo frames, and the median
// whole-frame time. Plain main, figures only (never fails on a slow machine).
//
// The whole-frame time is measured on a detector without perf counters: the counters read the
// thread CPU clock, a system call of ~1.4 us on the 2-vCPU build VM, and SIFT reads it three
// times per keypoint, i.e. ~1.6 ms per frame of instrumentation (measured: median 5.60 vs
// 3.98 ms). The per-stage table comes from a second, instrumented detector run on the same
// frames outside that timer (--stage-times 0 skips it; its whole-frame median is printed too).
//
//   bench_detector --help  prints the options (kUsage below).
// --sift-* override trainedDetectorSiftParams() (only meaningful with weights trained on them).
// --defects N prints instead one row per camera defect on N renders each, and the distractor
// set (detector_defect_rows.hpp, docs/camera-defects.md); --defect-rows: only the rows whose
// name contains TEXT. The last row, "all, posts as often as in the scenario", draws the posts
// with the frequencies of --occlusion-scenario's sign views (default paper-5-real, seeds 1 ..
// --occlusion-seeds, 3; "" leaves the row out; sim/occlusion_stats.hpp), printed above the table.
// --detections-csv (with --defects) writes one line per detection of a sign: row, E height,
// view angle, smear across the left and the top sides (px), corner RMS (px), pose ok.
// --scenario YAML runs the detector on the scenario's own frames instead (seeds 1 ..
// --scenario-seeds, 3; detector_scenario_frames.hpp).
// --show-pose-failures K prints the first K detections without the correct pose (with
// --defects: their corner errors, solutions, and the poses from the true corners).
// --show-misses prints, for missed signs without a keypoint on the E, the keypoints within one
// E height (offset and scale in E heights, octave, perceptron score).
// Held-out: the scene seed differs from `signloc train`'s, and backgrounds use the odd-indexed
// opencv-doc photos (training uses the even ones) plus procedural textures.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <time.h>

#include <Eigen/Geometry>

#include "bench_args.hpp"
#include "signloc/detector/detector.hpp"
#include "signloc/platform/perceptron_file.hpp"
#include "signloc/platform/sign_spec_file.hpp"
#include "signloc/sim/occlusion_stats.hpp"
#include "signloc/sim/scenario.hpp"
#include "signloc/sim/scenes.hpp"
#include "signloc/sim/simulator.hpp"
#include "detector_defect_rows.hpp"
#include "detector_scenario_frames.hpp"

using namespace signloc;

namespace {
// CPU time of this thread: the machine is shared, so wall time measures the neighbours too.
std::int64_t threadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}
std::int64_t threadCpuClock() noexcept {
  return threadCpuNs();
}
struct Bucket {
  const char* name;
  double lo, hi;
  int total = 0, found = 0;
};

constexpr char kUsage[] =
    "Usage: bench_detector [--frames N] [--photo-frames M] [--seed S]\n"
    "    [--weights data/detector/perceptron.txt] [--photos DIR] [--show-pose-failures K]\n"
    "    [--show-misses K] [--perceptron-threshold T] [--seed-search-scales S]\n"
    "    [--refine-passes P]\n"
    "    [--rim 0|1] [--ring 0|1] [--ring-no-ring-white F] [--ring-band-fraction F] [--post-cut 0|1]\n"
    "    [--post-gap-min-gray G]\n"
    "    [--local-light 0|1] [--local-light-after-leak 0|1]\n"
    "    [--bridge-level L] [--bridge-check-smear 0|1] [--smear-bridge-level L]\n"
    "    [--smear-bridge-run-strokes K] [--smear-bridge-check-view 0|1]\n"
    "    [--blur-refine 0|1] [--blur-refine-replaces-checks 0|1] [--blur-refine-min-r2 R]\n"
    "    [--blur-refine-ring-first-below PX]\n"
    "    [--vertical-smear-min-px P] [--vertical-smear-check-view 0|1]\n"
    "    [--halves-ncc 0|1] [--stage-times 0|1] [--prefilter 0|1] [--prefilter-max-pixels N]\n"
    "    [--frame-budget-ms B]\n"
    "    [--defects N [--distractor-frames M] [--defect-rows TEXT]\n"
    "     [--occlusion-scenario YAML] [--occlusion-seeds K]] [--scenario YAML [--scenario-seeds K]]\n"
    "    [--sift-extra-layers N]\n"
    "    [--sift-contrast C] [--smear 0|1] [--max-smear-per-height F] [--detections-csv FILE]\n";
}  // namespace

int main(int argc, char** argv) {
  const int help_status = bench::checkPairedOptions(argc, argv, "bench_detector", kUsage);
  if (help_status >= 0) return help_status;
  int frames = 1000, photo_frames = 1000, show_pose_failures = 0, show_misses = 0;
  int defect_frames = 0, distractor_frames = 2000;
  const char* defect_rows = "";
  const char* detections_csv = nullptr;
  bool stage_times = true;
  DetectorConfig config;  // defaults; --perceptron-threshold / --seed-search-scales override
  std::uint64_t seed = 20261214;
  std::string weights = std::string(SIGNLOC_BENCH_SOURCE_DIR) + "/data/detector/perceptron.txt";
  std::string spec_path = std::string(SIGNLOC_BENCH_SOURCE_DIR) + "/data/signs/parking-e.yaml";
  std::string photos_dir = "/usr/share/doc/opencv-doc/examples/data";
  std::string occlusion_scenario =
      std::string(SIGNLOC_BENCH_SOURCE_DIR) + "/data/scenarios/paper-5-real.yaml";
  int occlusion_seeds = 3;
  std::string scenario_frames;
  int scenario_seeds = 3;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--frames"))
      frames = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--photo-frames"))
      photo_frames = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--seed"))
      seed = std::strtoull(argv[i + 1], nullptr, 10);
    else if (!std::strcmp(argv[i], "--weights"))
      weights = argv[i + 1];
    else if (!std::strcmp(argv[i], "--show-pose-failures"))
      show_pose_failures = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--perceptron-threshold"))
      config.perceptron_threshold = static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--seed-search-scales"))
      config.seed_search_scales = static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--rim"))
      config.verifier.refine_pose_on_rim = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--local-light"))
      config.verifier.local_light.enabled = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--local-light-after-leak"))
      config.verifier.local_light.after_leak = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--bridge-level"))
      config.verifier.local_light.bridge_level = static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--bridge-check-smear"))
      config.verifier.local_light.bridge_check_smear = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--smear-bridge-level"))
      config.verifier.local_light.smear_bridge_level = static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--smear-bridge-run-strokes"))
      config.verifier.local_light.smear_bridge_run_strokes =
          static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--blur-refine"))
      config.verifier.blur_refine.enabled = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--blur-refine-replaces-checks"))
      config.verifier.blur_refine.replaces_smear_checks = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--blur-refine-ring-first-below"))
      config.verifier.blur_refine.ring_first_below_smear_px =
          static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--blur-refine-min-r2"))
      config.verifier.blur_refine.min_r2 = static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--smear-bridge-check-view"))
      config.verifier.local_light.smear_bridge_check_view = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--vertical-smear-min-px"))
      config.verifier.local_light.vertical_smear_min_px =
          static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--vertical-smear-check-view"))
      config.verifier.local_light.vertical_smear_check_view = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--halves-ncc"))
      config.verifier.halves_ncc = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--ring"))
      config.verifier.ring.enabled = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--ring-band-fraction"))
      config.verifier.ring.ring_band_fraction = static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--ring-no-ring-white"))
      config.verifier.ring.min_no_ring_white_contrast = static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--post-cut"))
      config.verifier.post_cut = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--post-gap-min-gray"))
      config.verifier.post_gap_min_gray = static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--smear"))
      config.verifier.smear.enabled = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--max-smear-per-height"))
      config.verifier.smear.max_smear_per_height = static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--detections-csv"))
      detections_csv = argv[i + 1];
    else if (!std::strcmp(argv[i], "--refine-passes"))
      config.verifier.refine_passes = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--show-misses"))
      show_misses = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--prefilter"))
      config.prefilter_keypoints = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--prefilter-max-pixels"))
      config.prefilter_max_pixels = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--stage-times"))
      stage_times = std::atoi(argv[i + 1]) != 0;
    else if (!std::strcmp(argv[i], "--photos"))
      photos_dir = argv[i + 1];
    else if (!std::strcmp(argv[i], "--defect-rows"))
      defect_rows = argv[i + 1];
    else if (!std::strcmp(argv[i], "--defects"))
      defect_frames = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--occlusion-scenario"))
      occlusion_scenario = argv[i + 1];
    else if (!std::strcmp(argv[i], "--scenario"))
      scenario_frames = argv[i + 1];
    else if (!std::strcmp(argv[i], "--scenario-seeds"))
      scenario_seeds = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--occlusion-seeds"))
      occlusion_seeds = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--distractor-frames"))
      distractor_frames = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--sift-extra-layers"))
      config.sift.first_octave_extra_layers = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--sift-contrast"))
      config.sift.contrast_threshold = static_cast<float>(std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--frame-budget-ms"))
      config.frame_budget_ms = static_cast<float>(std::atof(argv[i + 1]));
    else {
      std::fprintf(stderr, "bench_detector: unknown option %s (try --help)\n", argv[i]);
      return 2;
    }
  }
  const auto spec = platform::readSignSpecFile(spec_path);
  const auto w = platform::readPerceptronFile(weights);
  if (!spec.ok || !w.ok) {
    std::fprintf(stderr, "bench_detector: %s%s\n", spec.error.c_str(), w.error.c_str());
    return 1;
  }
  const auto all_photos = sim::opencvDocPhotos(photos_dir);
  std::vector<std::string> test_photos;
  for (std::size_t i = 1; i < all_photos.size(); i += 2) test_photos.push_back(all_photos[i]);
  sim::SimCamera cam;
  DetectorCamera dc;  // same intrinsics as SimCamera's defaults
  dc.width = cam.width;
  dc.height = cam.height;
  dc.fx = cam.fx;
  dc.fy = cam.fy;
  dc.cx = cam.cx;
  dc.cy = cam.cy;
  auto det = std::make_unique<Detector>();  // timed, no perf counters (see the header comment)
  // With --frame-budget-ms its deadlines need a clock: the thread CPU time (work, not load).
  auto budget_clock = std::make_unique<PerfRegistry>(&threadCpuClock);
  const Status configured = det->configure(spec.spec, dc, config, w.perceptron,
                                           config.frame_budget_ms > 0.0f ? budget_clock.get()
                                                                         : nullptr);
  if (!configured) {
    std::fprintf(stderr, "bench_detector: %s\n", configured.message());
    return 1;
  }
  if (!scenario_frames.empty())
    return bench::runScenarioFrames(spec.spec, config, w.perceptron, scenario_frames,
                                    scenario_seeds, &threadCpuNs);
  if (defect_frames > 0) {
    sim::SignViewOcclusionStats views;
    if (!occlusion_scenario.empty()) {
      const sim::ScenarioResult sc = sim::loadScenario(occlusion_scenario);
      if (!sc.ok()) {
        std::fprintf(stderr, "bench_detector: %s\n", sc.error.c_str());
        return 1;
      }
      for (int k = 1; k <= occlusion_seeds; ++k) {
        const sim::SignViewOcclusionStats v = sim::countSignViewOcclusion(
            spec.spec, sc.scenario, sim::simulate(sc.scenario, static_cast<std::uint64_t>(k)),
            50.0 * M_PI / 180.0);
        for (auto [to, from] : {std::pair{&views.e_ge_16, &v.e_ge_16},
                                std::pair{&views.e_10_16, &v.e_10_16}}) {
          to->views += from->views;
          to->over_disc += from->over_disc;
          to->over_e += from->over_e;
          to->over_corner += from->over_corner;
        }
      }
      for (auto [name, v] : {std::pair{"E >= 16 px", &views.e_ge_16},
                             std::pair{"E 10-16 px", &views.e_10_16}}) {
        const double n = v->views > 0 ? v->views : 1;
        std::printf("%s, seeds 1-%d: %s views (<= 50 deg) %d, an occluder over the disc %.1f %%, "
                    "over the E %.1f %%, over an E corner %.1f %%\n",
                    occlusion_scenario.c_str(), occlusion_seeds, name, v->views,
                    100.0 * v->over_disc / n, 100.0 * v->over_e / n, 100.0 * v->over_corner / n);
      }
    }
    bench::runDefectRows(*det, spec.spec, cam, test_photos, seed, defect_frames,
                         distractor_frames, defect_rows, detections_csv,
                         occlusion_scenario.empty() ? nullptr : &views, show_pose_failures);
    return 0;
  }
  // Stage timers (thread CPU time): a second detector's perf counters, reported per frame below.
  auto perf = std::make_unique<PerfRegistry>(&threadCpuClock);
  auto prof = std::make_unique<Detector>();
  if (!prof->configure(spec.spec, dc, config, w.perceptron, perf.get())) return 1;
  auto prof_found = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
  std::vector<double> prof_times_ms;
  const auto profile = [&](const GrayView& view) {
    if (!stage_times) return;
    const std::int64_t t0 = threadCpuNs();
    (void)prof->detect(view, *prof_found);
    prof_times_ms.push_back(static_cast<double>(threadCpuNs() - t0) * 1e-6);
  };
  auto diag = std::make_unique<SignVerifier>();  // miss diagnosis, outside the stage timers
  if (!diag->configure(spec.spec, dc, config.verifier, nullptr)) return 1;
  auto found = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
  auto diag_sift = std::make_unique<SiftDetector>(config.sift);  // no keypoint filter
  auto diag_kps = std::make_unique<KeypointVector>();

  sim::SceneRanges ranges;
  ranges.e_height_min_px = 8.0;
  ranges.e_height_max_px = 120.0;
  sim::SceneSampler sampler(cam, ranges, test_photos, seed);
  Bucket buckets[] = {
      {"8-10", 8, 10}, {"10-16", 10, 16}, {"16-32", 16, 32}, {"32-64", 32, 64}, {"64+", 64, 1e9}};
  int total10 = 0, found10 = 0, total16 = 0, found16 = 0, wide_total = 0, wide_found = 0;
  double se = 0.0;
  int ncorners = 0, true_det = 0, pose_ok = 0, false_in_sign_frames = 0;
  std::vector<double> times_ms;
  double kp_total = 0.0, kp_dropped = 0.0,
         cand_capped = 0.0;                 // SIFT keypoints out / dropped by the prefilter
  std::map<std::string, int> miss_reasons;  // missed signs >= 10 px, <= 50 deg
  std::vector<double> pose_disp2;
  std::vector<double> other_disp2;  // the other solutions of each true detection, px^2  // per true
                                    // detection: 0 when strictly correct, else px^2
  const auto sign_corners = spec.spec.corners();
  for (int f = 0; f < frames; ++f) {
    sim::Scene s = sampler.next();
    sim::Gray8Image img;
    const sim::GroundTruth gt = sim::renderSign(spec.spec, s.params, s.background, img);
    const std::int64_t t0 = threadCpuNs();
    const Status st = det->detect(img.view(), *found);
    times_ms.push_back(static_cast<double>(threadCpuNs() - t0) * 1e-6);
    profile(img.view());
    kp_total += det->stats().keypoints;
    kp_dropped += det->stats().prefiltered;
    cand_capped += det->stats().candidates_dropped;
    if (!st) continue;
    bool hit = false;
    for (const Detection& d : *found) {
      double e2 = 0.0;
      for (int k = 0; k < 4; ++k)
        e2 += (d.corners[k].cast<double>() - gt.corners_px[k]).squaredNorm();
      const double rms = std::sqrt(e2 / 4.0);
      if (rms > 0.15 * gt.e_height_px || hit) {
        ++false_in_sign_frames;
        continue;
      }
      hit = true;
      ++true_det;
      se += e2;
      ncorners += 4;
      // Correct pose among the solutions: rotation within 5 deg, translation within 5 % of range.
      // Also (docs/detector.md, "Pose"): the smallest displacement, over the solutions, of the
      // four true corners' projections between the solution and the true pose (px^2); judged
      // against the measured corner noise after the loop.
      bool ok = false;
      double best_disp2 = 1e300;
      for (int k = 0; k < d.pose.count; ++k) {
        const PoseSolution& p = d.pose.solutions[static_cast<std::size_t>(k)];
        const double ang = Eigen::AngleAxisd(p.R * gt.R.transpose()).angle() * 180.0 / M_PI;
        const double dt = (p.t - gt.t).norm() / gt.t.norm();
        if (ang < 5.0 && dt < 0.05) ok = true;
        double disp2 = 0.0;
        for (int c = 0; c < 4; ++c) {
          const Eigen::Vector3d Xs = p.R * sign_corners[static_cast<std::size_t>(c)] + p.t;
          const Eigen::Vector3d Xt = gt.R * sign_corners[static_cast<std::size_t>(c)] + gt.t;
          disp2 += Xs.z() > 0.0 ? (cam.project(Xs) - cam.project(Xt)).squaredNorm() : 1e300;
        }
        best_disp2 = std::min(best_disp2, disp2);
      }
      if (ok) ++pose_ok;
      pose_disp2.push_back(ok ? 0.0 : best_disp2);
      // Information: the other (not the nearest) solutions, to show how often the
      // noise-consistent test below would accept a wrong hypothesis too.
      for (int k = 0; k < d.pose.count; ++k) {
        const PoseSolution& p = d.pose.solutions[static_cast<std::size_t>(k)];
        double disp2 = 0.0;
        for (int c = 0; c < 4; ++c) {
          const Eigen::Vector3d Xs = p.R * sign_corners[static_cast<std::size_t>(c)] + p.t;
          const Eigen::Vector3d Xt = gt.R * sign_corners[static_cast<std::size_t>(c)] + gt.t;
          disp2 += Xs.z() > 0.0 ? (cam.project(Xs) - cam.project(Xt)).squaredNorm() : 1e300;
        }
        if (disp2 > best_disp2) other_disp2.push_back(disp2);
      }
      if (!ok && show_pose_failures > 0) {
        --show_pose_failures;
        std::printf("pose failure frame %d: E %.1f px, view %.1f deg, range %.2f m, %d sols\n", f,
                    gt.e_height_px, gt.view_angle_deg, gt.t.norm(), d.pose.count);
        for (int k = 0; k < 4; ++k)
          std::printf("  corner %d err (%.3f, %.3f) px\n", k,
                      static_cast<double>(d.corners[k].x()) - gt.corners_px[k].x(),
                      static_cast<double>(d.corners[k].y()) - gt.corners_px[k].y());
        for (int k = 0; k < d.pose.count; ++k) {
          const PoseSolution& p = d.pose.solutions[static_cast<std::size_t>(k)];
          std::printf("  sol %d: rot err %.2f deg, dt %.2f %%, p3 reproj %.3f px\n", k,
                      Eigen::AngleAxisd(p.R * gt.R.transpose()).angle() * 180.0 / M_PI,
                      100.0 * (p.t - gt.t).norm() / gt.t.norm(), p.p3_reprojection_px);
        }
      }
    }
    const bool frontal = gt.view_angle_deg <= 50.0;
    if (!hit && frontal && gt.e_height_px >= 10.0) {
      // Why was it missed? The best-scoring perceptron candidate on the E (if any) is verified
      // again (same ROI rule as the detector) and the verifier's reason counted.
      // All of SIFT's keypoints (the detector's own list lacks those its prefilter dropped).
      if (!diag_sift->detect(img.view(), *diag_kps)) diag_kps->clear();
      const auto& kps = *diag_kps;
      int near = 0;
      float best_score = -1e30f;
      const Keypoint* best = nullptr;
      for (const Keypoint& kp : kps) {
        if ((Eigen::Vector2d(kp.u, kp.v) - gt.centre_px).norm() > 0.3 * gt.e_height_px) continue;
        ++near;
        const float sc = w.perceptron.score(kp.descriptor);
        if (sc > best_score) {
          best_score = sc;
          best = &kp;
        }
      }
      std::string reason;
      if (near == 0) {
        double nearest = 1e9;
        for (const Keypoint& kp : kps)
          nearest = std::min(nearest, (Eigen::Vector2d(kp.u, kp.v) - gt.centre_px).norm());
        const double rel = nearest / gt.e_height_px;
        if (show_misses > 0) {
          --show_misses;
          std::printf("miss f%d E %.1f px view %.0f:", f, gt.e_height_px, gt.view_angle_deg);
          for (const Keypoint& kp : kps) {
            const Eigen::Vector2d dd = Eigen::Vector2d(kp.u, kp.v) - gt.centre_px;
            if (dd.norm() > gt.e_height_px) continue;
            std::printf(" [%.2f,%.2f s%.2f o%d sc%.1f]", dd.x() / gt.e_height_px,
                        dd.y() / gt.e_height_px, static_cast<double>(kp.scale) / gt.e_height_px,
                        kp.octave, static_cast<double>(w.perceptron.score(kp.descriptor)));
          }
          std::printf("\n");
        }
        reason = rel < 1.0 ? "no keypoint on the E (nearest within 1 E height)"
                           : "no keypoint on the E (none within 1 E height)";
      } else if (!(best_score > config.perceptron_threshold)) {
        reason = "perceptron rejects every keypoint on the E";
      } else {
        Detection d;
        const int roi = det->roiHalfFor(best->scale);
        Status vs = diag->verify(img.view(), best->u, best->v, roi, d);
        if (!vs && roi < config.roi_max_half_px && vs.code() == StatusCode::kNotFound &&
            diag->lastBlobTouchedRoiEdge())
          vs = diag->verify(img.view(), best->u, best->v, config.roi_max_half_px, d);
        reason = vs ? std::string("verified alone (lost to candidate cap / duplicate / corners)")
                    : std::string("verifier: ") + vs.message();
      }
      ++miss_reasons[reason];
    }
    if (!frontal) {
      ++wide_total;
      wide_found += hit;
      continue;
    }
    for (Bucket& b : buckets)
      if (gt.e_height_px >= b.lo && gt.e_height_px < b.hi) {
        ++b.total;
        b.found += hit;
      }
    if (gt.e_height_px >= 10.0) {
      ++total10;
      found10 += hit;
    }
    if (gt.e_height_px >= 16.0) {
      ++total16;
      found16 += hit;
    }
  }
  // Sign-free real photos (random crops / rescales / flips of the held-out opencv-doc photos).
  int false_photo = 0, photo_n = 0;
  if (!test_photos.empty()) {
    sim::SceneRanges pr;
    pr.photo_probability = 1.0;
    sim::SceneSampler bg(cam, pr, test_photos, seed + 1);
    for (int f = 0; f < photo_frames; ++f) {
      sim::Scene s = bg.nextBackground();
      const std::int64_t t0 = threadCpuNs();
      const Status st = det->detect(s.background.view(), *found);
      times_ms.push_back(static_cast<double>(threadCpuNs() - t0) * 1e-6);
      profile(s.background.view());
      kp_total += det->stats().keypoints;
      kp_dropped += det->stats().prefiltered;
      cand_capped += det->stats().candidates_dropped;
      if (!st) continue;
      ++photo_n;
      false_photo += static_cast<int>(found->size());
    }
  }
  std::sort(times_ms.begin(), times_ms.end());
  std::sort(prof_times_ms.begin(), prof_times_ms.end());
  auto pct = [&](int a, int b) { return b ? 100.0 * a / b : 0.0; };
  std::printf(
      "bench_detector: %d rendered frames (seed %llu), %d sign-free photo frames from %zu "
      "held-out photos, weights %s\n",
      frames, static_cast<unsigned long long>(seed), photo_n, test_photos.size(), weights.c_str());
  std::printf("recall by E height (view within 50 deg of frontal):\n");
  for (const Bucket& b : buckets)
    std::printf("  %-6s px  %4d / %4d  %6.2f %%\n", b.name, b.found, b.total,
                pct(b.found, b.total));
  std::printf("recall E >= 16 px, <= 50 deg : %6.2f %%  (%d / %d)   target >= 95 %%\n",
              pct(found16, total16), found16, total16);
  std::printf("recall E >= 10 px, <= 50 deg : %6.2f %%  (%d / %d)   target >= 80 %%\n",
              pct(found10, total10), found10, total10);
  std::printf("missed signs E >= 10 px, <= 50 deg, by reason (best candidate on the E):\n");
  for (const auto& m : miss_reasons) std::printf("  %4d  %s\n", m.second, m.first.c_str());
  std::printf("recall beyond 50 deg (info) : %6.2f %%  (%d / %d)\n", pct(wide_found, wide_total),
              wide_found, wide_total);
  std::printf("corner RMS (true detections): %.3f px  target <= 0.7 px\n",
              ncorners ? std::sqrt(se / ncorners) : 0.0);
  std::printf(
      "correct pose among P3P sols : %6.2f %%  (%d / %d; rot < 5 deg, |dt| < 5 %% of range)"
      "   target >= 99 %%\n",
      pct(pose_ok, true_det), pose_ok, true_det);
  {
    // Noise-consistent: a solution whose pose error moves the four corners' projections by no
    // more than the measured corner noise explains (sum of squared displacements <= sigma^2 *
    // chi2(6 dof, 99.9 %) = 22.46 sigma^2, sigma = the corner RMS above). See docs/detector.md.
    const double sigma2 = ncorners ? se / ncorners : 0.0;
    int consistent = 0;
    for (double d2 : pose_disp2) consistent += d2 <= 22.46 * sigma2 ? 1 : 0;
    std::printf(
        "correct pose, noise-consistent: %6.2f %%  (%d / %d; strict above, or corner "
        "displacement^2 <= chi2_6(99.9%%) x RMS^2)   target >= 99 %%\n",
        pct(consistent, true_det), consistent, true_det);
    int other_pass = 0;
    for (double d2 : other_disp2) other_pass += d2 <= 22.46 * sigma2 ? 1 : 0;
    std::printf(
        "  (info: %d of the %zu other solutions pass that test as well: near frontal the image "
        "cannot tell the mirror poses apart)\n",
        other_pass, other_disp2.size());
  }
  std::printf("false detections, sign frames: %d (wrong place)\n", false_in_sign_frames);
  std::printf("false detections per 1000 sign-free photo frames: %.2f  (%d in %d)   target <= 1\n",
              photo_n ? 1000.0 * false_photo / photo_n : 0.0, false_photo, photo_n);
  std::printf(
      "whole-frame thread CPU time (SIFT + classify + verify + P3P): median %.3f ms, p90 %.3f ms"
      "   target <= 5 ms\n",
      times_ms.empty() ? 0.0 : times_ms[times_ms.size() / 2],
      times_ms.empty() ? 0.0 : times_ms[times_ms.size() * 9 / 10]);
  std::printf(
      "SIFT keypoints per frame: %.1f described, %.1f dropped before description by the "
      "prefilter\n",
      times_ms.empty() ? 0.0 : kp_total / static_cast<double>(times_ms.size()),
      times_ms.empty() ? 0.0 : kp_dropped / static_cast<double>(times_ms.size()));
  std::printf("perceptron candidates beyond the per-frame cap (%zu), per frame: %.2f\n",
              limits::kMaxCandidatesPerFrame,
              times_ms.empty() ? 0.0 : cand_capped / static_cast<double>(times_ms.size()));
  if (!prof_times_ms.empty())
    std::printf(
        "  (info: the instrumented detector of the table below: median %.3f ms, p90 %.3f ms)\n",
        prof_times_ms[prof_times_ms.size() / 2], prof_times_ms[prof_times_ms.size() * 9 / 10]);
  {
    const double n_frames = static_cast<double>(prof_times_ms.size());
    auto scratch = std::make_unique<std::array<std::int64_t, PerfCounter::kWindow>>();
    std::printf(
        "stage thread CPU time per frame, instrumented detector (mean over %zu frames; calls per "
        "frame):\n",
        prof_times_ms.size());
    for (std::size_t i = 0; i < perf->size() && n_frames > 0.0; ++i) {
      const PerfCounter& c = (*perf)[i];
      const PerfStats st = c.stats(*scratch);
      std::printf("  %-20s %8.3f ms  (%.2f calls)\n", c.name(),
                  st.mean_ns * static_cast<double>(st.count) / n_frames * 1e-6,
                  static_cast<double>(st.count) / n_frames);
    }
  }
  return 0;
}
