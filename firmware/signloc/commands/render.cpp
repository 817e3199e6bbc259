// `signloc render` — draws the sign at a camera pose into a background and writes the image
// (PNG or PGM by extension) and its ground truth as JSON (corners p0..p3, centre, pose).
//   signloc render -o frame.png --gt frame.json --distance 4 --yaw 20 --background noise
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "signloc/platform/sign_spec_file.hpp"
#include "signloc/sim/renderer.hpp"
#include "tool.hpp"

namespace signloc::tool {

namespace {

struct RenderArgs {
  std::string output = "render.png";
  std::string gt = "";
  std::string spec = kSourceDirSignSpec;
  std::string background = "noise";  // flat | noise | stripes | PATH to a photo
  double distance_m = 4.0, u_px = 319.5, v_px = 239.5;
  double yaw_deg = 0.0, pitch_deg = 0.0, roll_deg = 0.0;
  double fx = 500.0, fy = 500.0, cx = 319.5, cy = 239.5;
  std::vector<double> dist{0, 0, 0, 0, 0};
  int width = 640, height = 480, supersample = 4;
  double gain = 1.0, offset = 0.0, noise = 0.0, motion = 0.0, motion_angle_deg = 0.0, defocus = 0.0;
  std::uint64_t seed = 1;
};

int runRender(const RenderArgs& a) {
  const auto spec = platform::readSignSpecFile(a.spec);
  if (!spec.ok) {
    std::fprintf(stderr, "signloc render: %s\n", spec.error.c_str());
    return kExitBadInput;
  }
  sim::RenderParams p;
  sim::SimCamera& c = p.camera;
  c.width = a.width;
  c.height = a.height;
  c.fx = a.fx;
  c.fy = a.fy;
  c.cx = a.cx;
  c.cy = a.cy;
  if (a.dist.size() != 5) {
    std::fprintf(stderr, "signloc render: --dist needs 5 values k1 k2 p1 p2 k3\n");
    return kExitUsage;
  }
  c.k1 = a.dist[0];
  c.k2 = a.dist[1];
  c.p1 = a.dist[2];
  c.p2 = a.dist[3];
  c.k3 = a.dist[4];
  const double d2r = M_PI / 180.0;
  p.R = sim::signRotation(a.yaw_deg * d2r, a.pitch_deg * d2r, a.roll_deg * d2r);
  // The sign centre is placed on the ray through (u, v) at the given distance along z.
  const Eigen::Vector2d xn = c.undistortPixel(Eigen::Vector2d(a.u_px, a.v_px));
  p.t = Eigen::Vector3d(xn.x() * a.distance_m, xn.y() * a.distance_m, a.distance_m);
  p.supersample = a.supersample;
  p.gain = a.gain;
  p.offset = a.offset;
  p.noise_sigma = a.noise;
  p.motion_length_px = a.motion;
  p.motion_angle_rad = a.motion_angle_deg * d2r;
  p.defocus_radius_px = a.defocus;
  p.seed = a.seed;
  std::mt19937_64 rng(a.seed);
  sim::Gray8Image bg;
  if (a.background == "flat" || a.background == "noise" || a.background == "stripes") {
    const sim::BackgroundKind k = a.background == "flat"    ? sim::BackgroundKind::kFlat
                                  : a.background == "noise" ? sim::BackgroundKind::kNoise
                                                            : sim::BackgroundKind::kStripes;
    bg = sim::proceduralBackground(k, a.width, a.height, rng);
  } else {
    sim::Gray8Image photo;
    std::string error;
    if (!sim::loadGrayImage(a.background, photo, error)) {
      std::fprintf(stderr, "signloc render: %s\n", error.c_str());
      return kExitBadInput;
    }
    bg = sim::photoBackground(photo, a.width, a.height, rng);
  }
  sim::Gray8Image img;
  const sim::GroundTruth gt = sim::renderSign(spec.spec, p, bg, img);
  std::string error;
  if (!sim::writeGrayImage(a.output, img, error)) {
    std::fprintf(stderr, "signloc render: %s\n", error.c_str());
    return kExitFailure;
  }
  char json[2048];
  int n =
      std::snprintf(json, sizeof json,
                    "{\"image\": \"%s\", \"width\": %d, \"height\": %d, \"center\": [%.4f, %.4f], "
                    "\"corners\": [",
                    a.output.c_str(), a.width, a.height, gt.centre_px.x(), gt.centre_px.y());
  for (int i = 0; i < 4; ++i)
    n += std::snprintf(json + n, sizeof json - n, "%s[%.4f, %.4f]", i ? ", " : "",
                       gt.corners_px[i].x(), gt.corners_px[i].y());
  n += std::snprintf(json + n, sizeof json - n, "], \"R\": [");
  for (int i = 0; i < 9; ++i)
    n += std::snprintf(json + n, sizeof json - n, "%s%.9f", i ? ", " : "", gt.R(i / 3, i % 3));
  n += std::snprintf(json + n, sizeof json - n,
                     "], \"t\": [%.9f, %.9f, %.9f], \"e_height_px\": %.3f, \"view_angle_deg\": "
                     "%.3f, \"fully_visible\": %s}\n",
                     gt.t.x(), gt.t.y(), gt.t.z(), gt.e_height_px, gt.view_angle_deg,
                     gt.fully_visible ? "true" : "false");
  if (a.gt.empty()) {
    std::fputs(json, stdout);
  } else {
    std::FILE* f = std::fopen(a.gt.c_str(), "w");
    if (f == nullptr || std::fputs(json, f) < 0 || std::fclose(f) != 0) {
      std::fprintf(stderr, "signloc render: %s: cannot write ground truth\n", a.gt.c_str());
      return kExitFailure;
    }
  }
  return kExitOk;
}

}  // namespace

void registerRenderCommand(CLI::App& app, ToolContext& ctx) {
  auto* cmd = app.add_subcommand("render", "Render the sign at a pose; write image + ground truth");
  static RenderArgs a;
  cmd->add_option("-o,--output", a.output, "Image to write (.png or .pgm)");
  cmd->add_option("--gt", a.gt, "Ground-truth JSON to write (default: stdout)");
  cmd->add_option("--sign", a.spec, "Sign spec YAML");
  cmd->add_option("--background", a.background, "flat | noise | stripes | photo path");
  cmd->add_option("--distance", a.distance_m, "Depth of the sign centre, m")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--u", a.u_px, "Column of the sign centre, px");
  cmd->add_option("--v", a.v_px, "Row of the sign centre, px");
  cmd->add_option("--yaw", a.yaw_deg, "Sign yaw about its vertical, deg");
  cmd->add_option("--pitch", a.pitch_deg, "Sign pitch, deg");
  cmd->add_option("--roll", a.roll_deg, "In-plane roll, deg");
  cmd->add_option("--fx", a.fx);
  cmd->add_option("--fy", a.fy);
  cmd->add_option("--cx", a.cx);
  cmd->add_option("--cy", a.cy);
  cmd->add_option("--dist", a.dist, "plumb_bob k1 k2 p1 p2 k3")->expected(5);
  cmd->add_option("--width", a.width)->check(CLI::Range(16, 4096));
  cmd->add_option("--height", a.height)->check(CLI::Range(16, 4096));
  cmd->add_option("--supersample", a.supersample)->check(CLI::Range(1, 16));
  cmd->add_option("--gain", a.gain);
  cmd->add_option("--offset", a.offset);
  cmd->add_option("--noise", a.noise, "Gaussian noise sigma, gray levels");
  cmd->add_option("--motion", a.motion, "Motion blur length, px");
  cmd->add_option("--motion-angle", a.motion_angle_deg, "Motion blur direction, deg");
  cmd->add_option("--defocus", a.defocus, "Defocus blur radius, px");
  cmd->add_option("--seed", a.seed);
  cmd->callback([&ctx] { ctx.exit_code = runRender(a); });
}

}  // namespace signloc::tool
