// Camera calibration for the detector (`signloc detect --calib`, `signloc localize --calib`):
// the ONE calibration reader, platform/calibration.hpp (ROS camera_info YAML or OpenCV
// FileStorage YAML, every malformed field named), converted to the detector's DetectorCamera.
// (DetectorCamera itself is still a separate struct in core/detector/sign_pose.hpp; folding it into
// geometry's CameraModel changes Detector::configure and its callers, left for a later step.)
#pragma once

#include <string>

#include "signloc/detector/sign_pose.hpp"
#include "signloc/geometry/camera_model.hpp"

namespace signloc::platform {

struct DetectorCalibrationResult {
  bool ok = false;
  DetectorCamera camera;
  std::string error;
};

/// The detector's copy of a validated camera model (same intrinsics and plumb_bob terms).
DetectorCamera detectorCameraFrom(const CameraModel& model);

/// loadCalibration(path) (format picked from the content), as a DetectorCamera.
DetectorCalibrationResult readDetectorCalibration(const std::string& path);
/// parseCalibration(text, name), as a DetectorCamera; `name` names the source in errors.
DetectorCalibrationResult parseDetectorCalibration(const std::string& text,
                                                   const std::string& name);

}  // namespace signloc::platform
