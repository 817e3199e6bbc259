// `signloc detect IMAGE... --calib CALIB.yaml [--sign SPEC] [--weights W] --json [--debug-dir D]`
// Runs the §3.1 detector on each image and prints exactly one JSON object per image per line:
//   {"image": PATH, "width": W, "height": H, "detections": [{"center": [u, v],
//    "corners": [[u0, v0], [u1, v1], [u2, v2], [u3, v3]], "ncc": S,
//    "solutions": [{"R": [r00, ..., r22], "t": [tx, ty, tz], "p3_error_px": e}, ...]}]}
// Corners p0..p3 (sign.md), pixels with the top-left pixel centre at (0, 0); each solution maps
// sign-frame points into the camera frame, X_cam = R X_E + t (best p3 agreement first).
// --debug-dir writes <stem>_keypoints.png (every SIFT keypoint: the keypoint prefilter is off
// then; red crosses = above the perceptron threshold), <stem>_blob.png, <stem>_corners.png and
// <stem>_patch<N>.png for a person to look at, and prints the keypoint counts on stderr.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "signloc/detector/detector.hpp"
#include "signloc/platform/detector_calibration.hpp"
#include "signloc/platform/image_io.hpp"
#include "signloc/platform/perceptron_file.hpp"
#include "signloc/platform/sign_spec_file.hpp"
#include "signloc/sim/image.hpp"
#include "tool.hpp"

namespace signloc::tool {

namespace {

struct DetectArgs {
  std::vector<std::string> images;
  std::string calib;
  std::string spec = kSourceDirSignSpec;
  std::string weights = kSourceDirPerceptron;
  bool json = false;
  std::string debug_dir;
  float ncc_threshold = DetectorConfig{}.verifier.ncc_threshold;
  float alpha = DetectorConfig{}.verifier.blob.alpha;
};

std::string jsonEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
    } else {
      o += c;
    }
  }
  return o;
}

std::string stemOf(const std::string& path) {
  std::string s =
      path.substr(path.find_last_of('/') == std::string::npos ? 0 : path.find_last_of('/') + 1);
  const auto dot = s.find_last_of('.');
  return dot == std::string::npos ? s : s.substr(0, dot);
}

struct Rgb {
  std::vector<std::uint8_t> px;
  int w, h;
  explicit Rgb(const GrayView& g)
      : px(static_cast<std::size_t>(g.width) * g.height * 3), w(g.width), h(g.height) {
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u)
        for (int k = 0; k < 3; ++k) px[(static_cast<std::size_t>(v) * w + u) * 3 + k] = g.at(u, v);
  }
  void set(int u, int v, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    if (u < 0 || v < 0 || u >= w || v >= h) return;
    std::uint8_t* p = &px[(static_cast<std::size_t>(v) * w + u) * 3];
    p[0] = r;
    p[1] = g;
    p[2] = b;
  }
  void cross(float u, float v, int r, std::uint8_t R, std::uint8_t G, std::uint8_t B) {
    const int iu = static_cast<int>(std::lround(u)), iv = static_cast<int>(std::lround(v));
    for (int d = -r; d <= r; ++d) {
      set(iu + d, iv, R, G, B);
      set(iu, iv + d, R, G, B);
    }
  }
};

void writeDebug(const DetectArgs& a, const std::string& image_path, const GrayView& img,
                Detector& det, const IVector<Detection>& found) {
  const std::string base = a.debug_dir + "/" + stemOf(image_path);
  std::string error;
  Rgb kp(img);
  std::size_t n_above = 0;
  for (const Keypoint& k : det.keypoints()) {
    const float s = det.perceptron().score(k.descriptor);
    if (s > det.config().perceptron_threshold) {
      kp.cross(k.u, k.v, 3, 255, 0, 0);
      ++n_above;
    } else
      kp.set(static_cast<int>(std::lround(k.u)), static_cast<int>(std::lround(k.v)), 0, 255, 0);
  }
  if (!sim::writeRgbPng(base + "_keypoints.png", kp.w, kp.h, kp.px, error))
    std::fprintf(stderr, "signloc detect: %s\n", error.c_str());
  std::fprintf(stderr,
               "signloc detect: %s: debug: %zu keypoints, %zu above the perceptron "
               "threshold\n",
               image_path.c_str(), det.keypoints().size(), n_above);
  Rgb corners(img);
  Rgb blob(img);
  for (std::size_t i = 0; i < found.size(); ++i) {
    const Detection& d = found[i];
    // Re-run verification to get this detection's blob (the verifier keeps the last one).
    Detection tmp;
    if (det.verifier().verify(img, d.centre.x(), d.centre.y(), det.config().roi_max_half_px, tmp)) {
      for (const auto& p : det.verifier().blob().pixels()) blob.set(p.u, p.v, 255, 0, 255);
    }
    static const std::uint8_t colours[4][3] = {
        {255, 0, 0}, {0, 255, 0}, {0, 128, 255}, {255, 255, 0}};
    for (int k = 0; k < 4; ++k)
      corners.cross(d.corners[k].x(), d.corners[k].y(), 4, colours[k][0], colours[k][1],
                    colours[k][2]);
    corners.cross(d.centre.x(), d.centre.y(), 2, 255, 255, 255);
    sim::Gray8Image patch(kPatchSide, kPatchSide);
    const Patch& pp = det.verifier().lastPatch();
    for (std::size_t j = 0; j < pp.size(); ++j)
      patch.pixels[j] =
          static_cast<std::uint8_t>(std::lround(std::fmin(255.0f, std::fmax(0.0f, pp[j]))));
    if (!sim::writeGrayImage(base + "_patch" + std::to_string(i) + ".png", patch, error))
      std::fprintf(stderr, "signloc detect: %s\n", error.c_str());
  }
  if (!sim::writeRgbPng(base + "_blob.png", blob.w, blob.h, blob.px, error) ||
      !sim::writeRgbPng(base + "_corners.png", corners.w, corners.h, corners.px, error))
    std::fprintf(stderr, "signloc detect: %s\n", error.c_str());
}

int runDetect(ToolContext& ctx, const DetectArgs& a) {
  if (a.calib.empty()) {
    std::fprintf(stderr, "signloc detect: --calib CALIB.yaml is required (camera calibration)\n");
    return kExitBadInput;
  }
  const auto cal = platform::readDetectorCalibration(a.calib);
  if (!cal.ok) {
    std::fprintf(stderr, "signloc detect: %s\n", cal.error.c_str());
    return kExitBadInput;
  }
  const auto spec = platform::readSignSpecFile(a.spec);
  if (!spec.ok) {
    std::fprintf(stderr, "signloc detect: %s\n", spec.error.c_str());
    return kExitBadInput;
  }
  const auto w = platform::readPerceptronFile(a.weights);
  if (!w.ok) {
    std::fprintf(stderr, "signloc detect: %s\n", w.error.c_str());
    return kExitBadInput;
  }
  auto det = std::make_unique<Detector>();
  DetectorConfig cfg;
  cfg.verifier.ncc_threshold = a.ncc_threshold;
  cfg.verifier.blob.alpha = a.alpha;
  // The keypoints image is for a person judging the perceptron: it must show every SIFT
  // keypoint, not only the prefilter's survivors. The prefilter is exact (it drops only
  // keypoints the verifier would reject), so the detections are the same either way.
  cfg.prefilter_keypoints = a.debug_dir.empty();
  const Status s = det->configure(spec.spec, cal.camera, cfg, w.perceptron, ctx.perf);
  if (!s) {
    std::fprintf(stderr, "signloc detect: %s\n", s.message());
    return kExitBadInput;
  }
  if (!a.debug_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(a.debug_dir, ec);
    if (ec || !std::filesystem::is_directory(a.debug_dir)) {
      std::fprintf(stderr, "signloc detect: --debug-dir %s: cannot create the directory: %s\n",
                   a.debug_dir.c_str(), ec ? ec.message().c_str() : "not a directory");
      return kExitBadInput;
    }
  }
  auto found = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
  int rc = kExitOk;
  for (const std::string& path : a.images) {
    platform::GrayImage img;
    std::string error;
    if (!platform::loadGrayImage(path, img, error)) {
      std::fprintf(stderr, "signloc detect: %s\n", error.c_str());
      rc = kExitBadInput;
      continue;
    }
    // P3P with intrinsics of another image size gives wrong poses: refused, not guessed.
    if (img.width != cal.camera.width || img.height != cal.camera.height) {
      std::fprintf(stderr, "signloc detect: %s: image is %dx%d, the calibration %s is for %dx%d\n",
                   path.c_str(), img.width, img.height, a.calib.c_str(), cal.camera.width,
                   cal.camera.height);
      rc = kExitBadInput;
      continue;
    }
    const Status ds = det->detect(img.view(), *found);
    if (!ds) {
      std::fprintf(stderr, "signloc detect: %s: %s\n", path.c_str(), ds.message());
      rc = kExitBadInput;
      continue;
    }
    std::string line = "{\"image\": \"" + jsonEscape(path) +
                       "\", \"width\": " + std::to_string(img.width) +
                       ", \"height\": " + std::to_string(img.height) + ", \"detections\": [";
    char buf[256];
    for (std::size_t i = 0; i < found->size(); ++i) {
      const Detection& d = (*found)[i];
      std::snprintf(buf, sizeof buf, "%s{\"center\": [%.3f, %.3f], \"corners\": [", i ? ", " : "",
                    static_cast<double>(d.centre.x()), static_cast<double>(d.centre.y()));
      line += buf;
      for (int k = 0; k < 4; ++k) {
        std::snprintf(buf, sizeof buf, "%s[%.3f, %.3f]", k ? ", " : "",
                      static_cast<double>(d.corners[k].x()), static_cast<double>(d.corners[k].y()));
        line += buf;
      }
      std::snprintf(buf, sizeof buf, "], \"ncc\": %.4f, \"solutions\": [",
                    static_cast<double>(d.ncc));
      line += buf;
      for (int k = 0; k < d.pose.count; ++k) {
        const PoseSolution& p = d.pose.solutions[static_cast<std::size_t>(k)];
        line += k ? ", {\"R\": [" : "{\"R\": [";
        for (int e = 0; e < 9; ++e) {
          std::snprintf(buf, sizeof buf, "%s%.9f", e ? ", " : "", p.R(e / 3, e % 3));
          line += buf;
        }
        std::snprintf(buf, sizeof buf, "], \"t\": [%.9f, %.9f, %.9f], \"p3_error_px\": %.4f}",
                      p.t.x(), p.t.y(), p.t.z(), p.p3_reprojection_px);
        line += buf;
      }
      line += "]}";
    }
    line += "]}";
    if (a.json) {
      std::printf("%s\n", line.c_str());
    } else {
      std::printf("%s: %zu sign(s)\n", path.c_str(), found->size());
    }
    if (!a.debug_dir.empty()) writeDebug(a, path, img.view(), *det, *found);
  }
  return rc;
}

}  // namespace

void registerDetectCommand(CLI::App& app, ToolContext& ctx) {
  auto* cmd = app.add_subcommand("detect", "Detect signs and their P3P poses in images");
  static DetectArgs a;
  cmd->add_option("images", a.images, "Images (PNG/JPEG/PGM)")->required();
  cmd->add_option("--calib", a.calib, "Camera calibration (ROS camera_info or OpenCV YAML)");
  cmd->add_option("--sign", a.spec, "Sign spec YAML");
  cmd->add_option("--weights", a.weights, "Perceptron weights file");
  cmd->add_flag("--json", a.json, "One JSON object per image per line");
  cmd->add_option("--debug-dir", a.debug_dir, "Write debug PNGs here");
  cmd->add_option("--ncc-threshold", a.ncc_threshold, "NCC needed to accept a sign");
  cmd->add_option("--alpha", a.alpha, "Blob threshold factor: th = alpha * g_L");
  cmd->callback([&ctx] { ctx.exit_code = runDetect(ctx, a); });
}

}  // namespace signloc::tool
