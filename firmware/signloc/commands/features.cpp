// `signloc features IMAGE [-o FILE.key] [--repeat N] [--upsample] [--extra-layers N]
//                  [--contrast-threshold T] [--edge-threshold R] [--polarity P]
//                  [--decimation centred|every-second] [--descriptor-samples N]
//                  [--orientation-radius R] [--detector-params]`
// — SIFT keypoints of one image file. The options set the SiftParams fields of the same names
// (signloc/features/sift.hpp; defaults: SiftParams{}), e.g. the operating points that
// docs/sift.md measures; a value out of range is rejected with the parameter's name.
// --detector-params uses the sign detector's SIFT parameters instead (DetectorConfig::sift,
// the ones its perceptron was trained on); it excludes the other SIFT options.
//
// Output: Lowe's keypoint text format (as his `sift` binary writes): a first line "<count> 128",
// then per keypoint a line "<row> <column> <scale> <orientation>" (input pixels, centre of the
// top-left pixel = (0, 0); scale = sigma; orientation in radians, image frame, see
// signloc/features/sift.hpp) followed by the 128 descriptor integers (0..255), 20 per line.
// Without -o nothing is written; a summary goes to stdout. --repeat N runs the detector N times
// on the same image (whole-process timing) and writes the last result.
#include <malloc.h>

#include <cstdio>
#include <memory>
#include <string>

#include "signloc/detector/detector.hpp"
#include "signloc/features/sift.hpp"
#include "signloc/platform/image_io.hpp"
#include "tool.hpp"

namespace signloc::tool {

namespace {

bool writeLoweKeys(const std::string& path, const IVector<Keypoint>& kps, std::string& error) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) {
    error = path + ": cannot create the keypoint file";
    return false;
  }
  bool ok = std::fprintf(f, "%zu %zu\n", kps.size(), limits::kDescriptorLength) > 0;
  for (const Keypoint& k : kps) {
    if (!ok) break;
    ok = std::fprintf(f, "%.3f %.3f %.3f %.4f", static_cast<double>(k.v), static_cast<double>(k.u),
                      static_cast<double>(k.scale), static_cast<double>(k.orientation_rad)) > 0;
    for (std::size_t i = 0; ok && i < k.descriptor.size(); ++i)
      ok = std::fprintf(f, "%s%u", i % 20 == 0 ? "\n " : " ",
                        static_cast<unsigned>(k.descriptor[i])) > 0;
    ok = ok && std::fputc('\n', f) != EOF;
  }
  if (std::fclose(f) != 0) ok = false;
  if (!ok) error = path + ": write failed";
  return ok;
}

int runFeatures(ToolContext& ctx, const std::string& image_path, const std::string& out_path,
                int repeat, const SiftParams& params) {
  const Status ps = SiftDetector::checkParams(params);
  if (!ps.isOk()) {
    std::fprintf(stderr, "signloc features: %s\n", ps.message());
    return kExitBadInput;
  }
  platform::GrayImage image;
  std::string error;
  if (!platform::loadGrayImage(image_path, image, error)) {
    std::fprintf(stderr, "signloc features: %s\n", error.c_str());
    return kExitBadInput;
  }
  // Give the decoder's freed scratch back to the OS before the detector's buffers are touched,
  // so the peak resident size is the detector's, not the sum of both (glibc).
  malloc_trim(0);
  // Fixed-size state, created once (pyramid ring ~4.9 MB, keypoints ~0.65 MB).
  auto sift = std::make_unique<SiftDetector>(params, ctx.perf);
  auto keypoints = std::make_unique<KeypointVector>();
  for (int i = 0; i < repeat; ++i) {
    const Status s = sift->detect(image.view(), *keypoints);
    if (!s.isOk()) {
      std::fprintf(stderr, "signloc features: %s: %s\n", image_path.c_str(), s.message());
      return kExitBadInput;
    }
  }
  const SiftStats& st = sift->stats();
  std::printf(
      "%s: %dx%d px, %u keypoints (%u extrema, %u low contrast, %u edges, %u unstable, "
      "%u over capacity), %d octaves\n",
      image_path.c_str(), image.width, image.height, st.keypoints, st.extrema, st.rejected_contrast,
      st.rejected_edge, st.rejected_unstable, st.overflow, st.octaves);
  if (!out_path.empty()) {
    if (!writeLoweKeys(out_path, *keypoints, error)) {
      std::fprintf(stderr, "signloc features: %s\n", error.c_str());
      return kExitFailure;
    }
    std::printf("wrote %s\n", out_path.c_str());
  }
  return kExitOk;
}

}  // namespace

void registerFeaturesCommand(CLI::App& app, ToolContext& ctx) {
  auto* cmd = app.add_subcommand(
      "features", "SIFT keypoints of an image (PGM/PPM/PNG/JPEG) in Lowe's .key format");
  static std::string image_path;
  static std::string out_path;
  static int repeat = 1;
  static SiftParams params;
  static std::string decimation;
  static bool detector_params = false;
  cmd->add_option("IMAGE", image_path, "Image file (colour is converted to gray)")->required();
  cmd->add_option("-o,--output", out_path, "Write keypoints to this file (Lowe's .key format)");
  cmd->add_option("--repeat", repeat, "Process the image N times, write the last result")
      ->check(CLI::Range(1, 1000000));
  CLI::Option* sift_options[] = {
      cmd->add_flag("--upsample", params.upsample,
                    "Double the image first (octave -1; input at most half the maximum size)"),
      cmd->add_option("--extra-layers", params.first_octave_extra_layers,
                      "Extra DoG layers below the first octave's first (finer keypoints) [0, 2] "
                      "(1)"),
      cmd->add_option("--contrast-threshold", params.contrast_threshold,
                      "Minimum |DoG| at the extremum, [0, 1] scale, divided by the intervals "
                      "(0.03)"),
      cmd->add_option("--edge-threshold", params.edge_threshold,
                      "Edge rejection ratio r of the DoG Hessian (10)"),
      cmd->add_option("--polarity", params.polarity,
                      "1 = DoG maxima only (dark blobs), -1 = minima only, 0 = both"),
      cmd->add_option("--decimation", decimation,
                      "Next octave's base: 'centred' (2x2 means, default) or 'every-second' "
                      "(Lowe's every second pixel)"),
      cmd->add_option("--descriptor-samples", params.descriptor_samples_per_cell,
                      "Descriptor samples per cell and axis, 2 or 3 (2)"),
      cmd->add_option("--orientation-radius", params.orientation_radius_sigmas,
                      "Orientation window radius in window sigmas [1, 4] (2.5)"),
  };
  CLI::Option* preset = cmd->add_flag(
      "--detector-params", detector_params,
      "Use the sign detector's SIFT parameters (the ones its perceptron was trained on)");
  for (CLI::Option* o : sift_options) preset->excludes(o);
  cmd->callback([&ctx] {
    SiftParams p = detector_params ? trainedDetectorSiftParams() : params;
    if (!decimation.empty()) {
      if (decimation != "centred" && decimation != "every-second") {
        std::fprintf(stderr,
                     "signloc features: --decimation '%s': centred_decimation is 'centred' or "
                     "'every-second'\n",
                     decimation.c_str());
        ctx.exit_code = kExitBadInput;
        return;
      }
      p.centred_decimation = decimation == "centred";
    }
    ctx.exit_code = runFeatures(ctx, image_path, out_path, repeat, p);
  });
}

}  // namespace signloc::tool
