// Real-camera defects and a real scene for the simulator (docs/camera-defects.md).
//
// Two scenario sections, both optional; without them `signloc simulate` draws the ideal frames of
// sign_frame_renderer.hpp:
//   camera_defects:  exposure (fixed or auto with lag), rolling shutter, sensor (shot + read noise,
//                    vignetting, 8-bit quantisation), defocus, frame timing (latency, jitter, drops)
//   scene:           illumination (dusk, sun/shade regions, a gradient across the frame),
//                    occluders (posts, people), distractors (other red-ringed signs, text)
// A frame is formed in the order a real sensor forms it:
//   scene radiance at the TRUE camera pose of each instant of each row's exposure (motion blur and
//   rolling shutter from the robot's own motion) -> defocus per object distance -> vignetting ->
//   photo-electrons (exposure time) -> shot + read noise -> analog gain -> 8-bit quantisation;
//   the auto-exposure measures that 8-bit frame and sets a later frame's exposure.
// Host-side: allocates freely.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "signloc/detector/sign_spec.hpp"
#include "signloc/sim/frame_renderer.hpp"
#include "signloc/sim/image.hpp"

namespace signloc::sim {

struct Scenario;
struct SimulationResult;
struct FrameSample;
struct RayTable;

/// Exposure control. With `auto_exposure` the camera drives the mean gray of its frames to
/// `target_gray`: exposure value EV = exposure time x gain follows the measured mean with a
/// first-order lag (`time_constant_s`), and a new EV takes effect `delay_frames` frames after the
/// frame it was measured on (sensor register latency). EV is spent on exposure time first (up to
/// `max_exposure_s`), then on analog gain (up to `max_gain`).
struct ExposureSpec {
  bool auto_exposure = false;
  double exposure_s = 0.0;      ///< fixed exposure time (auto off); 0 = instantaneous shutter
  double gain = 1.0;            ///< fixed analog gain (auto off), >= 1
  double max_exposure_s = 0.033;
  double max_gain = 8.0;
  double target_gray = 110.0;   ///< auto: wanted mean gray level of the 8-bit frame
  double time_constant_s = 0.4; ///< auto: lag of EV behind the scene (log domain)
  int delay_frames = 2;         ///< auto: frames between a measurement and its new EV
};

/// Sensor photometry. A white surface (gray 255 of the renderer's reflectance scale) in full
/// light fills the well (`full_well_e`) in `white_exposure_s` at gain 1; the 8-bit value is
/// 255 * electrons * gain / full_well_e.
struct SensorSpec {
  double full_well_e = 0.0;       ///< 0 = noiseless linear sensor (no shot noise)
  double read_noise_e = 0.0;      ///< Gaussian read noise, electrons (before the gain)
  double white_exposure_s = 0.004;
  double vignetting_corner = 0.0; ///< fraction of light lost at the image corners (cos^4-like)
  double line_readout_s = 0.0;    ///< rolling shutter: row v starts exposing v * this after row 0
};

/// Thin-lens defocus: an object at distance d is blurred by a disc of diameter
/// aperture_mm * 1e-3 * fx * |1/focus_distance_m - 1/d| pixels.
struct OpticsSpec {
  double aperture_mm = 0.0;  ///< 0 = pinhole (no defocus)
  double focus_distance_m = 2.0;
};

/// When the driver stamps a frame and which frames it loses. Stamp = mid-exposure of the middle
/// row + latency_s + N(0, jitter_s) (kept increasing); each frame is lost with drop_probability.
struct FrameTimingSpec {
  double latency_s = 0.0;
  double jitter_s = 0.0;
  double drop_probability = 0.0;
};

struct CameraDefectsSpec {
  bool enabled = false;  ///< the scenario has a camera_defects section
  ExposureSpec exposure;
  SensorSpec sensor;
  OpticsSpec optics;
  FrameTimingSpec timing;
  /// Motion-blur integration step: sub-exposure renders are spaced so that the image moves at
  /// most this far between two of them.
  double max_subframe_motion_px = 0.5;
};

/// A disc on the ground inside which the light is `factor` times the open-sky light (shade < 1).
struct ShadeRegion {
  double x_m = 0.0, y_m = 0.0, radius_m = 1.0;
  double factor = 0.3;
};

/// Scene light: a factor on every surface's reflectance.
///   light(t, x, y) = dusk(t) * prod(shade regions containing (x, y))
/// dusk(t) falls linearly from 1 at dusk_start_s to dusk_factor at dusk_start_s + dusk_duration_s.
/// The background is lit as the ground under the camera; `horizontal_gradient` g multiplies the
/// frame by 1 + g * (u / (width - 1) - 0.5) (low sun from one side).
struct IlluminationSpec {
  double dusk_start_s = 0.0;
  double dusk_duration_s = 0.0;  ///< 0 = no dusk
  double dusk_factor = 1.0;
  double horizontal_gradient = 0.0;
  std::vector<ShadeRegion> shade_regions;
};

/// A person or post: a vertical rectangle (width_m x height_m, bottom on the ground) that turns
/// to face the camera, present over [start_s, end_s), moving at (vx, vy) from (x, y) at start_s.
struct Occluder {
  double x_m = 0.0, y_m = 0.0;
  double width_m = 0.4, height_m = 1.7;
  double gray = 60.0;  ///< reflectance, gray levels
  double vx_mps = 0.0, vy_mps = 0.0;
  double start_s = 0.0, end_s = 1e9;
};

/// The occluder's face at time t_s as a camera at `camera_in_map` sees it: a billboard turned to
/// face the camera horizontally, its frame as a sign's ({E}: x right, y up, z toward the camera;
/// origin at the rectangle's centre, height_m / 2 above the ground) in {M}. False outside
/// [start_s, end_s).
bool occluderPoseAt(const Occluder& occluder, double t_s, const Eigen::Vector3d& camera_in_map,
                    Eigen::Isometry3d* T_map_occluder);

/// A surface that must not be taken for the sign: kNoParking = R-6a (the same E in the red ring,
/// crossed by a red diagonal bar), kNoStopping = red ring on blue with a red X, kTextE = a white
/// plate with black capital letters "EXIT" (E first).
enum class DistractorKind { kNoParking, kNoStopping, kTextE };
struct Distractor {
  DistractorKind kind = DistractorKind::kNoParking;
  double x_m = 0.0, y_m = 0.0, z_m = 0.9, yaw_rad = 0.0;  ///< as SignPlacement
};

struct SceneSpec {
  IlluminationSpec illumination;
  std::vector<Occluder> occluders;
  std::vector<Distractor> distractors;
};

/// Parses a distractor kind name ("no_parking", "no_stopping", "text_e"); false if unknown.
bool distractorKindFromName(const std::string& name, DistractorKind* kind);

/// Gray reflectance of a distractor's face at (x_m, y_m) in its own frame ({E} convention, same
/// disc size as the sign), or -1 outside it. Uses the sign's colours.
float distractorGrayAt(const SignSpec& spec, DistractorKind kind, double x_m, double y_m);
/// Radius of a circle in the face's plane that contains the whole distractor face.
double distractorRadius(const SignSpec& spec, DistractorKind kind);

/// Replaces each frame's stamp by the driver's (latency, jitter) and removes dropped frames;
/// FrameSample::exposure_start_s keeps the true time. Deterministic for the seed.
void applyFrameTiming(const CameraDefectsSpec& defects, double period_s, std::uint64_t seed,
                      std::vector<FrameSample>* frames);

/// True when the scenario asks for any camera defect or scene effect (then `signloc simulate
/// --renderer sign` renders with DefectCameraRenderer).
bool hasCameraModel(const Scenario& scenario);

/// Light on a surface point at map position (x, y) at time t (IlluminationSpec).
double sceneLight(const IlluminationSpec& illumination, double t_s, double x_m, double y_m);

/// Disc-blur diameter (pixels) of an object at `distance_m` (OpticsSpec).
double defocusDiameterPx(const OpticsSpec& optics, double fx, double distance_m);

/// The sign renderer with the scenario's camera defects and scene. Renders frames of one
/// simulated run in time order (the auto-exposure keeps state from frame to frame).
class DefectCameraRenderer final : public FrameRenderer {
 public:
  /// `scenario` and `run` must outlive the renderer. `background_level` is the reflectance of the
  /// surroundings (gray levels) as in SignFrameRenderer.
  DefectCameraRenderer(const SignSpec& spec, const Scenario& scenario, const SimulationResult& run,
                       double background_level);
  ~DefectCameraRenderer() override;
  bool render(const FrameRequest& request, MutableGrayView out, std::string* error) override;
  const char* name() const override { return "sign renderer with camera defects and scene"; }

  /// What the last render used (for tests and the simulate summary).
  struct FrameInfo {
    double exposure_s = 0.0;
    double gain = 1.0;
    double mean_gray = 0.0;  ///< of the 8-bit frame
    int subframes = 1;       ///< sub-exposure renders averaged
  };
  const FrameInfo& lastFrame() const { return last_; }

 private:
  struct Object;
  std::vector<Object> objectsAt(double t_s, const Eigen::Isometry3d& T_map_cam) const;

  SignSpec spec_;
  const Scenario& scenario_;
  const SimulationResult& run_;
  double background_level_;
  std::vector<double> ev_history_;  ///< EV chosen after each rendered frame
  double last_t_s_ = -1.0;
  std::unique_ptr<RayTable> rays_;  ///< undistorted rays, 3 x 3 per pixel
  FrameInfo last_;
};

}  // namespace signloc::sim
