// Camera calibration files -> signloc::CameraModel (pinhole + plumb_bob).
//
// Two formats, parsed with yaml-cpp:
// - ROS camera_info YAML (camera_calibration_parsers): image_width, image_height, camera_name,
//   camera_matrix {rows: 3, cols: 3, data: [9]}, distortion_model: plumb_bob,
//   distortion_coefficients {rows: 1, cols: 5, data: [k1, k2, p1, p2, k3]}, and optionally
//   rectification_matrix (3x3) and projection_matrix (3x4), which are checked but not used.
// - OpenCV FileStorage YAML as OpenCV's calibration sample (samples/cpp/calibration.cpp) writes
//   it: a "%YAML:1.0" first line (not YAML 1.2 syntax; it is removed before parsing), image_width,
//   image_height, camera_matrix and distortion_coefficients as "!!opencv-matrix" maps
//   {rows, cols, dt, data}. Distortion may be 4 or 5 coefficients (k3 = 0 when absent) as a
//   column or a row; 8, 12 or 14 coefficients are accepted only when the extra (rational, thin
//   prism, tilt) terms are all zero, since signloc implements plumb_bob only.
// Both: the camera matrix must be [fx 0 cx; 0 fy cy; 0 0 1] with fx, fy > 0 (no skew); every
// number finite. Pixel convention of both formats = signloc's (top-left pixel centre = (0, 0)).
//
// Errors are values: the message names the file (or source name), the field and the problem,
// e.g. "cam.yaml: camera_matrix.data[4]: focal length fy must be > 0 (got -3)".
#pragma once

#include <string>

#include "signloc/geometry/camera_model.hpp"

namespace signloc::platform {

enum class CalibrationFormat { kRosCameraInfo, kOpenCvFileStorage };

struct Calibration {
  CameraModel camera;
  std::string camera_name;  ///< ROS camera_name ("" when absent or for OpenCV files)
  CalibrationFormat format = CalibrationFormat::kRosCameraInfo;
};

struct CalibrationResult {
  bool ok = false;
  std::string error;  ///< "<source>: <field>: <problem>" when !ok
  Calibration calibration;
};

/// Parses ROS camera_info YAML text; `source` names it in error messages.
CalibrationResult parseRosCameraInfo(const std::string& text, const std::string& source);
/// Parses OpenCV FileStorage YAML text (with or without the "%YAML:1.0" line).
CalibrationResult parseOpenCvCalibration(const std::string& text, const std::string& source);

/// Parses text in either format, picked as loadCalibration(path) does (OpenCV when it starts
/// with "%YAML:" or contains "!!opencv-matrix", ROS camera_info otherwise).
CalibrationResult parseCalibration(const std::string& text, const std::string& source);

/// Reads and parses a file in the given format.
CalibrationResult loadCalibration(const std::string& path, CalibrationFormat format);
/// Reads a file and picks the format: OpenCV when it starts with "%YAML:" or contains
/// "!!opencv-matrix", ROS camera_info otherwise.
CalibrationResult loadCalibration(const std::string& path);

}  // namespace signloc::platform
