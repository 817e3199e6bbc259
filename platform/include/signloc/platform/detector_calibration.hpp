// Camera calibration for the detector (`signloc detect --calib`): ROS camera_info YAML
// (image_width, image_height, camera_matrix.data, distortion_model plumb_bob,
// distortion_coefficients.data) or OpenCV FileStorage YAML (camera_matrix and
// distortion_coefficients as !!opencv-matrix, image_width, image_height). Every malformed field
// gives an error naming the file and the field. (Kept small and local to the detector; the
// geometry module's calibration reader can replace it.)
#pragma once

#include <string>

#include "signloc/detector/pose.hpp"

namespace signloc::platform {

struct DetectorCalibrationResult {
  bool ok = false;
  DetectorCamera camera;
  std::string error;
};

DetectorCalibrationResult readDetectorCalibration(const std::string& path);
DetectorCalibrationResult parseDetectorCalibration(const std::string& text,
                                                   const std::string& name);

}  // namespace signloc::platform
