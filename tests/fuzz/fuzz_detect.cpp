// `signloc detect`'s whole image path: image file bytes -> decodeGrayImage (build limits) ->
// Detector::detect (SIFT, perceptron, blob colouring, NCC verification, P3P) configured once
// with the shipped sign spec and weights and a 640x480 calibration. The image may be any size
// up to the build's maximum, so it need not match the calibration (as in the tool, which only
// warns).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "signloc/detector/detector.hpp"
#include "signloc/platform/detector_calibration.hpp"
#include "signloc/platform/image_io.hpp"
#include "signloc/platform/perceptron_file.hpp"
#include "signloc/platform/sign_spec_file.hpp"

namespace {

constexpr const char* kCalibration =
    "image_width: 640\nimage_height: 480\ncamera_name: fuzz\n"
    "camera_matrix: {rows: 3, cols: 3, data: [520, 0, 319.5, 0, 520, 239.5, 0, 0, 1]}\n"
    "distortion_model: plumb_bob\n"
    "distortion_coefficients: {rows: 1, cols: 5, data: [-0.12, 0.05, 0.0005, -0.0003, 0]}\n"
    "rectification_matrix: {rows: 3, cols: 3, data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}\n"
    "projection_matrix: {rows: 3, cols: 4, data: [520, 0, 319.5, 0, 0, 520, 239.5, 0, 0, 0, 1, "
    "0]}\n";

struct Setup {
  std::unique_ptr<signloc::Detector> detector = std::make_unique<signloc::Detector>();
  std::unique_ptr<signloc::FixedVector<signloc::Detection, signloc::limits::kMaxDetectionsPerFrame>>
      found = std::make_unique<
          signloc::FixedVector<signloc::Detection, signloc::limits::kMaxDetectionsPerFrame>>();
  Setup() {
    namespace p = signloc::platform;
    const auto spec = p::readSignSpecFile(SIGNLOC_SOURCE_DIR "/data/signs/parking-e.yaml");
    const auto weights = p::readPerceptronFile(SIGNLOC_SOURCE_DIR "/data/detector/perceptron.txt");
    const auto cal = p::parseDetectorCalibration(kCalibration, "fuzz-calib.yaml");
    if (!spec.ok || !weights.ok || !cal.ok) {
      std::fprintf(stderr, "fuzz_detect: setup: %s%s%s\n", spec.error.c_str(),
                   weights.error.c_str(), cal.error.c_str());
      std::abort();
    }
    const signloc::Status s = detector->configure(spec.spec, cal.camera, signloc::DetectorConfig{},
                                                  weights.perceptron, nullptr);
    if (!s) {
      std::fprintf(stderr, "fuzz_detect: configure: %s\n", s.message());
      std::abort();
    }
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Setup setup;
  signloc::platform::GrayImage image;
  std::string error;
  if (!signloc::platform::decodeGrayImage(data, size, "fuzz", image, error)) return 0;
  (void)setup.detector->detect(image.view(), *setup.found);
  return 0;
}
