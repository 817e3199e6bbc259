// `signloc simulate SCENARIO.yaml [--seed S] -o DIR` — runs a scenario (data/scenarios/) and
// writes what a real run would give localize, plus the ground truth:
//   DIR/log.mcap             camera frames, wheel ticks, visual odometry, control-point presses,
//                            ground-truth poses (docs/recording.md)
//   DIR/groundtruth.tum      true robot poses (TUM)
//   DIR/control_points.csv   name,t,x,y of every button press (x, y = the surveyed point)
//   DIR/map.yaml, DIR/calib.yaml, DIR/robot.yaml   inputs of `signloc localize`
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "signloc/platform/clock.hpp"
#include "signloc/platform/recording.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/platform/sign_spec_file.hpp"
#include "signloc/sim/camera_defects.hpp"
#include "signloc/sim/frame_renderer.hpp"
#include "signloc/sim/ground_camera.hpp"
#include "signloc/sim/occlusion_stats.hpp"
#include "signloc/sim/scenario.hpp"
#include "signloc/sim/sign_frame_renderer.hpp"
#include "signloc/sim/simulator.hpp"
#include "tool.hpp"

namespace signloc::tool {

namespace {

struct SimulateOptions {
  std::string scenario;
  std::string out_dir;
  long long seed = -1;  ///< < 0: the scenario's seed
  std::string compression = "zstd";
  std::string renderer = "sign";
  std::string sign_spec = kSourceDirSignSpec;
  bool quiet = false;
};

std::uint64_t frameSeed(std::uint64_t seed, std::uint64_t frame) {
  std::uint64_t x = seed * 0x9E3779B97F4A7C15ull + frame + 1;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

std::unique_ptr<sim::FrameRenderer> makeRenderer(const std::string& name,
                                                 const std::string& sign_spec,
                                                 const sim::Scenario& sc,
                                                 const sim::SimulationResult& run, bool* bad_spec) {
  *bad_spec = false;
  if (name == "flat") return std::make_unique<sim::FlatGrayRenderer>(128);
  if (name == "sign") {
    const auto spec = platform::readSignSpecFile(sign_spec);
    if (!spec.ok) {
      std::fprintf(stderr, "simulate: %s\n", spec.error.c_str());
      *bad_spec = true;
      return nullptr;
    }
    // With camera_defects / scene: the real camera (docs/camera-defects.md); without, the signs
    // drawn by sim/renderer.hpp on a gray background with sensor noise (2 levels).
    if (sim::hasCameraModel(sc))
      return std::make_unique<sim::DefectCameraRenderer>(spec.spec, sc, run, 128.0);
    return std::make_unique<sim::SignFrameRenderer>(spec.spec, 128, 2.0);
  }
  return nullptr;
}

int runSimulate(ToolContext& ctx, const SimulateOptions& o) {
  const std::int64_t t_start = platform::monotonicNowNs();
  const sim::ScenarioResult loaded = sim::loadScenario(o.scenario);
  if (!loaded.ok()) {
    std::fprintf(stderr, "simulate: %s\n", loaded.error.c_str());
    return kExitBadInput;
  }
  const sim::Scenario& sc = loaded.scenario;
  const std::uint64_t seed = o.seed >= 0 ? static_cast<std::uint64_t>(o.seed) : sc.seed;
  if (o.renderer != "flat" && o.renderer != "sign") {
    std::fprintf(stderr, "simulate: unknown renderer '%s' (available: flat, sign)\n",
                 o.renderer.c_str());
    return kExitUsage;
  }
  platform::McapWriterOptions wopt;
  if (o.compression == "zstd") {
    wopt.compression = platform::McapCompression::kZstd;
  } else if (o.compression == "lz4") {
    wopt.compression = platform::McapCompression::kLz4;
  } else if (o.compression == "none") {
    wopt.compression = platform::McapCompression::kNone;
  } else {
    std::fprintf(stderr, "simulate: --compression must be zstd, lz4 or none, not '%s'\n",
                 o.compression.c_str());
    return kExitUsage;
  }
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "simulate: %s: cannot create the output directory: %s\n",
                 o.out_dir.c_str(), ec.message().c_str());
    return kExitFailure;
  }

  PerfCounter* c_sim = ctx.perf->add("simulate.kinematics", PerfKind::kElapsed);
  PerfCounter* c_render = ctx.perf->add("simulate.render", PerfKind::kElapsed);
  PerfCounter* c_write = ctx.perf->add("simulate.write_frame", PerfKind::kElapsed);
  sim::SimulationResult r;
  {
    PerfScope scope(c_sim);
    r = sim::simulate(sc, seed);
  }
  bool bad_spec = false;
  std::unique_ptr<sim::FrameRenderer> renderer =
      makeRenderer(o.renderer, o.sign_spec, sc, r, &bad_spec);
  if (bad_spec || !renderer) return kExitBadInput;
  double exposure_sum_s = 0.0, exposure_max_s = 0.0, gain_max = 0.0;
  std::size_t rendered = 0;
  // makeRenderer made a DefectCameraRenderer exactly in this case.
  auto* defect_renderer = o.renderer == "sign" && sim::hasCameraModel(sc)
                              ? static_cast<sim::DefectCameraRenderer*>(renderer.get())
                              : nullptr;

  // ---- log.mcap: every message in time order --------------------------------------------------
  const std::string log_path = o.out_dir + "/log.mcap";
  platform::RecordingWriter writer;
  platform::McapResult res = writer.open(log_path, wopt);
  struct Item {
    std::uint64_t t_ns;
    int kind;  ///< ties: ground truth, ticks, visual odometry, control point, frame, ground frame
    std::size_t index;
  };
  std::vector<Item> items;
  for (std::size_t i = 0; i < r.groundtruth.size(); ++i)
    items.push_back({r.groundtruth[i].stamp_ns, 0, i});
  for (std::size_t i = 0; i < r.ticks.size(); ++i) items.push_back({r.ticks[i].stamp_ns, 1, i});
  for (std::size_t i = 0; i < r.visual_odometry.size(); ++i)
    items.push_back({r.visual_odometry[i].stamp_ns, 2, i});
  for (std::size_t i = 0; i < r.control_points.size(); ++i)
    items.push_back({r.control_points[i].stamp_ns, 3, i});
  for (std::size_t i = 0; i < r.frames.size(); ++i) items.push_back({r.frames[i].stamp_ns, 4, i});
  // The ground camera (scenario section ground_camera): its own channel and texture.
  sim::GroundTexture ground_texture;
  std::vector<std::uint8_t> ground_pixels;
  if (!r.ground_frames.empty()) {
    std::string why;
    if (!ground_texture.build(sc.ground_camera.surface, seed, &why)) {
      std::fprintf(stderr, "simulate: %s: %s\n", o.scenario.c_str(), why.c_str());
      return kExitBadInput;
    }
    if (res.ok()) res = writer.addGroundCamera();
    ground_pixels.resize(static_cast<std::size_t>(sc.ground_camera.width) *
                         static_cast<std::size_t>(sc.ground_camera.height));
    for (std::size_t i = 0; i < r.ground_frames.size(); ++i)
      items.push_back({r.ground_frames[i].stamp_ns, 5, i});
  }
  std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
    return a.t_ns != b.t_ns ? a.t_ns < b.t_ns : a.kind < b.kind;
  });
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(sc.camera.width) *
                                   static_cast<std::size_t>(sc.camera.height));
  std::size_t frames_with_signs = 0;
  for (const Item& it : items) {
    if (!res.ok()) break;
    switch (it.kind) {
      case 0:
        res = writer.write(r.groundtruth[it.index]);
        break;
      case 1:
        res = writer.write(r.ticks[it.index]);
        break;
      case 2:
        res = writer.write(r.visual_odometry[it.index]);
        break;
      case 3: {
        const sim::ControlPointHit& h = r.control_points[it.index];
        res = writer.write(platform::ControlPointEvent{h.stamp_ns, h.name});
        break;
      }
      case 5: {
        MutableGrayView view(ground_pixels.data(), sc.ground_camera.width,
                             sc.ground_camera.height);
        {
          PerfScope scope(c_render);
          sim::renderGroundFrame(sc.ground_camera, ground_texture, r.ground_frames[it.index],
                                 frameSeed(seed ^ 0x6772ull, it.index), view);
        }
        PerfScope scope(c_write);
        res = writer.writeGroundFrame(r.ground_frames[it.index].stamp_ns, view);
        break;
      }
      default: {
        const sim::FrameSample& f = r.frames[it.index];
        sim::FrameRequest req;
        req.stamp_ns = f.stamp_ns;
        req.frame_index = it.index;
        req.camera = sim::intrinsicsOf(sc.camera);
        req.signs = f.signs;
        req.noise_seed = frameSeed(seed, it.index);
        req.exposure_start_s = f.exposure_start_s;
        if (!f.signs.empty()) ++frames_with_signs;
        MutableGrayView view(pixels.data(), sc.camera.width, sc.camera.height);
        std::string why;
        bool ok;
        {
          PerfScope scope(c_render);
          ok = renderer->render(req, view, &why);
        }
        if (!ok) {
          std::fprintf(stderr, "simulate: frame %zu: renderer '%s' failed: %s\n", it.index,
                       renderer->name(), why.c_str());
          return kExitFailure;
        }
        if (defect_renderer != nullptr) {
          const auto& info = defect_renderer->lastFrame();
          exposure_sum_s += info.exposure_s;
          exposure_max_s = std::max(exposure_max_s, info.exposure_s);
          gain_max = std::max(gain_max, info.gain);
          ++rendered;
        }
        PerfScope scope(c_write);
        res = writer.writeFrame(f.stamp_ns, view, "camera");
        break;
      }
    }
  }
  const platform::McapResult closed = writer.close();
  if (!res.ok() || !closed.ok()) {
    std::fprintf(stderr, "simulate: %s\n", (!res.ok() ? res : closed).error.c_str());
    return kExitFailure;
  }

  // ---- side files -------------------------------------------------------------------------------
  std::vector<platform::StampedPose> gt;
  for (const platform::GroundTruthPose& p : r.groundtruth)
    gt.push_back({static_cast<double>(p.stamp_ns) * 1e-9, Pose2{p.x_m, p.y_m, p.yaw_rad}});
  std::vector<platform::ControlPointRecord> cps;
  for (const sim::ControlPointHit& h : r.control_points)
    cps.push_back({h.name, static_cast<double>(h.stamp_ns) * 1e-9, h.x_m, h.y_m});
  const sim::RunDescription run = sim::runDescriptionOf(sc, r.truth.front().pose);
  const std::string errors[] = {
      platform::writeTum(o.out_dir + "/groundtruth.tum", gt),
      platform::writeControlPoints(o.out_dir + "/control_points.csv", cps),
      platform::writeSignMap(o.out_dir + "/map.yaml", run.map),
      platform::writeCameraCalibration(o.out_dir + "/calib.yaml", run.calib),
      platform::writeRobotDescription(o.out_dir + "/robot.yaml", run.robot),
  };
  for (const std::string& e : errors) {
    if (!e.empty()) {
      std::fprintf(stderr, "simulate: %s\n", e.c_str());
      return kExitFailure;
    }
  }
  const double elapsed_s = static_cast<double>(platform::monotonicNowNs() - t_start) * 1e-9;
  if (!o.quiet) {
    std::printf("simulate: scenario %s (%s), seed %llu, renderer: %s\n", sc.name.c_str(),
                o.scenario.c_str(), static_cast<unsigned long long>(seed), renderer->name());
    std::printf("  run            %.1f s, %.1f m, %zu control points, %zu slip episodes\n",
                r.duration_s, r.distance_m, r.control_points.size(), r.slip_episodes.size());
    std::printf(
        "  log.mcap       %zu frames (%zu with a sign in view), %zu wheel ticks, %zu visual "
        "odometry, %zu ground truth, %zu ground-camera frames; %u chunks, %.1f MB\n",
        r.frames.size(), frames_with_signs, r.ticks.size(), r.visual_odometry.size(),
        r.groundtruth.size(), r.ground_frames.size(), writer.mcap().chunkCount(),
        static_cast<double>(writer.mcap().bytesWritten()) / 1e6);
    if (rendered > 0) {
      const sim::CameraDefectsSpec& d = sc.camera_defects;
      std::printf(
          "  camera         exposure mean %.1f ms / max %.1f ms (auto %s), gain max %.2f, "
          "rolling shutter %.1f us/line, read noise %.1f e-, full well %.0f e-, vignetting %.0f %%\n",
          1e3 * exposure_sum_s / static_cast<double>(rendered), 1e3 * exposure_max_s,
          d.exposure.auto_exposure ? "on" : "off", gain_max, 1e6 * d.sensor.line_readout_s,
          d.sensor.read_noise_e, d.sensor.full_well_e, 100.0 * d.sensor.vignetting_corner);
      std::printf(
          "  timing         latency %.1f ms, jitter %.1f ms, drop probability %.3f; scene: %zu "
          "shade regions, dusk to x%.2f, %zu occluders, %zu distractors\n",
          1e3 * d.timing.latency_s, 1e3 * d.timing.jitter_s, d.timing.drop_probability,
          sc.scene.illumination.shade_regions.size(), sc.scene.illumination.dusk_factor,
          sc.scene.occluders.size(), sc.scene.distractors.size());
      const auto spec = platform::readSignSpecFile(o.sign_spec);
      if (!sc.scene.occluders.empty() && spec.ok) {
        const sim::SignViewOcclusionStats v =
            sim::countSignViewOcclusion(spec.spec, sc, r, 50.0 * M_PI / 180.0);
        for (auto [name, c] : {std::pair{"E >= 16 px", &v.e_ge_16},
                               std::pair{"E 10-16 px", &v.e_10_16}}) {
          const double n = c->views > 0 ? c->views : 1;
          std::printf("  occlusion      %s: %d sign views (<= 50 deg), an occluder over the disc "
                      "%.1f %%, over the E %.1f %%, over an E corner %.1f %%\n",
                      name, c->views, 100.0 * c->over_disc / n, 100.0 * c->over_e / n,
                      100.0 * c->over_corner / n);
        }
      }
    }
    std::printf(
        "  wrote          %s/{log.mcap,groundtruth.tum,control_points.csv,map.yaml,"
        "calib.yaml,robot.yaml} in %.2f s\n",
        o.out_dir.c_str(), elapsed_s);
  }
  return kExitOk;
}

}  // namespace

void registerSimulateCommand(CLI::App& app, ToolContext& ctx) {
  auto* cmd = app.add_subcommand(
      "simulate", "Simulate a scenario: write a recording, its ground truth and localize's inputs");
  static SimulateOptions o;
  cmd->add_option("scenario", o.scenario, "Scenario YAML (e.g. data/scenarios/paper-5.yaml)")
      ->required();
  cmd->add_option("-o,--out", o.out_dir, "Output directory (created if missing)")->required();
  cmd->add_option("--seed", o.seed, "Random seed (default: the scenario's)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--compression", o.compression, "Chunk compression: zstd, lz4 or none");
  cmd->add_option("--renderer", o.renderer,
                  "Frame renderer: sign (default: the signs, with the scenario's camera defects) or "
                  "flat (no signs drawn)")
      ->capture_default_str();
  cmd->add_option("--sign", o.sign_spec, "Sign spec YAML (renderer sign)");
  cmd->add_flag("-q,--quiet", o.quiet, "Print nothing on success");
  cmd->callback([&ctx] { ctx.exit_code = runSimulate(ctx, o); });
}

}  // namespace signloc::tool
