// Camera calibration YAML: ROS camera_info, OpenCV FileStorage, the format sniffing of
// parseCalibration, the detector's conversion, and the run-file reader of `signloc simulate`'s
// calib.yaml (loadCameraCalibration, which reads a path).
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "signloc/platform/calibration.hpp"
#include "signloc/platform/detector_calibration.hpp"
#include "signloc/platform/run_files.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text = signloc::fuzz::asText(data, size);
  (void)signloc::platform::parseRosCameraInfo(text, "fuzz.yaml");
  (void)signloc::platform::parseOpenCvCalibration(text, "fuzz.yaml");
  (void)signloc::platform::parseDetectorCalibration(text, "fuzz.yaml");
  static signloc::fuzz::InputFile file(".yaml");
  signloc::platform::CameraCalibration calib;
  (void)signloc::platform::loadCameraCalibration(file.write(data, size), &calib);
  return 0;
}
