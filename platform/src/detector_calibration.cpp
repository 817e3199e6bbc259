#include "signloc/platform/detector_calibration.hpp"

#include "signloc/limits.hpp"
#include "signloc/platform/calibration.hpp"

namespace signloc::platform {

DetectorCamera detectorCameraFrom(const CameraModel& model) {
  DetectorCamera c;
  c.width = model.width();
  c.height = model.height();
  c.fx = model.intrinsics().fx_px;
  c.fy = model.intrinsics().fy_px;
  c.cx = model.intrinsics().cx_px;
  c.cy = model.intrinsics().cy_px;
  c.k1 = model.distortion().k1;
  c.k2 = model.distortion().k2;
  c.p1 = model.distortion().p1;
  c.p2 = model.distortion().p2;
  c.k3 = model.distortion().k3;
  return c;
}

namespace {
DetectorCalibrationResult toDetector(const CalibrationResult& cal, const std::string& name) {
  DetectorCalibrationResult r;
  if (!cal.ok) {
    r.error = cal.error;
    return r;
  }
  // The detector's buffers hold the build's maximum frame; a larger calibration cannot match
  // any frame it will be given.
  const int w = cal.calibration.camera.width(), h = cal.calibration.camera.height();
  if (w > limits::kMaxImageWidth || h > limits::kMaxImageHeight) {
    r.error = name + ": image_width/image_height: " + std::to_string(w) + "x" + std::to_string(h) +
              " exceeds the build's maximum frame " + std::to_string(limits::kMaxImageWidth) + "x" +
              std::to_string(limits::kMaxImageHeight) + " (SIGNLOC_MAX_IMAGE_WIDTH/HEIGHT)";
    return r;
  }
  r.camera = detectorCameraFrom(cal.calibration.camera);
  const Status s = r.camera.validate();  // CameraModel::create checked the same fields
  if (!s) {
    r.error = s.message();
    return r;
  }
  r.ok = true;
  return r;
}
}  // namespace

DetectorCalibrationResult parseDetectorCalibration(const std::string& text,
                                                   const std::string& name) {
  return toDetector(parseCalibration(text, name), name);
}

DetectorCalibrationResult readDetectorCalibration(const std::string& path) {
  return toDetector(loadCalibration(path), path);
}

}  // namespace signloc::platform
