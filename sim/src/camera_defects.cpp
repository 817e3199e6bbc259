// Real-camera defects and a real scene (camera_defects.hpp, docs/camera-defects.md).
#include "signloc/sim/camera_defects.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "signloc/math/rng.hpp"
#include "signloc/sim/renderer.hpp"
#include "signloc/sim/scenario.hpp"
#include "signloc/sim/simulator.hpp"

namespace signloc::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

/// A 64-bit hash of x: one splitmix64 step from state x (core's generator seeding).
std::uint64_t mix(std::uint64_t x) { return splitmix64(x); }

/// Portable draws (the standard fixes mt19937_64's sequence, not the distributions').
class Draws {
 public:
  explicit Draws(std::uint64_t seed) : engine_(mix(seed)) {}
  double uniform() { return static_cast<double>(engine_() >> 11) * (1.0 / 9007199254740992.0); }
  /// Two independent standard normals (Box-Muller).
  void gaussianPair(double* a, double* b) {
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double phi = 2.0 * kPi * uniform();
    *a = r * std::cos(phi);
    *b = r * std::sin(phi);
  }
  double gaussian() {
    double a = 0.0, b = 0.0;
    gaussianPair(&a, &b);
    return a;
  }

 private:
  std::mt19937_64 engine_;
};

float grayOfColour(const Rgb8& c) { return grayOf(c); }

/// True when (x, y) is within half_width_m of the line through the origin at angle a_rad.
bool onBar(double x, double y, double a_rad, double half_width_m) {
  return std::fabs(-std::sin(a_rad) * x + std::cos(a_rad) * y) <= half_width_m;
}

/// Letters of the "EXIT" plate: E uses the sign's own E (same size and strokes).
struct Plate {
  double letter_w, letter_h, stroke, gap, margin;
  double halfWidth() const { return 2.0 * letter_w + 1.5 * gap + margin; }
  double halfHeight() const { return 0.5 * letter_h + margin; }
};
Plate plateOf(const SignSpec& s) {
  return Plate{s.e_width_m, s.e_height_m, s.stroke_m, 0.5 * s.e_width_m, 0.5 * s.e_width_m};
}

bool onLetter(const SignSpec& spec, const Plate& p, int letter, double x, double y) {
  // x, y relative to the letter's box centre.
  const double hw = 0.5 * p.letter_w, hh = 0.5 * p.letter_h, hs = 0.5 * p.stroke;
  if (std::fabs(x) > hw || std::fabs(y) > hh) return false;
  switch (letter) {
    case 0:
      return spec.insideE(x, y);
    case 1: {  // X: two diagonals of the box
      const double a = std::atan2(p.letter_h, p.letter_w);
      return onBar(x, y, a, hs) || onBar(x, y, -a, hs);
    }
    case 2:  // I
      return std::fabs(x) <= hs;
    default:  // T
      return y >= hh - p.stroke || std::fabs(x) <= hs;
  }
}

}  // namespace

bool distractorKindFromName(const std::string& name, DistractorKind* kind) {
  if (name == "no_parking") {
    *kind = DistractorKind::kNoParking;
  } else if (name == "no_stopping") {
    *kind = DistractorKind::kNoStopping;
  } else if (name == "text_e") {
    *kind = DistractorKind::kTextE;
  } else {
    return false;
  }
  return true;
}

double distractorRadius(const SignSpec& spec, DistractorKind kind) {
  if (kind != DistractorKind::kTextE) return spec.disc_radius_m;
  const Plate p = plateOf(spec);
  return std::hypot(p.halfWidth(), p.halfHeight());
}

float distractorGrayAt(const SignSpec& spec, DistractorKind kind, double x, double y) {
  const float ring = grayOfColour(spec.ring);
  const double bar_half_m = 0.5 * (spec.disc_radius_m - spec.white_radius_m);
  if (kind == DistractorKind::kTextE) {
    const Plate p = plateOf(spec);
    if (std::fabs(x) > p.halfWidth() || std::fabs(y) > p.halfHeight()) return -1.0f;
    for (int letter = 0; letter < 4; ++letter) {
      const double centre = -p.halfWidth() + p.margin + (letter + 0.5) * p.letter_w + letter * p.gap;
      if (onLetter(spec, p, letter, x - centre, y)) return grayOfColour(spec.black);
    }
    return grayOfColour(spec.white);
  }
  const double r = std::hypot(x, y);
  if (r > spec.disc_radius_m) return -1.0f;
  if (r > spec.white_radius_m) return ring;
  if (kind == DistractorKind::kNoParking) {
    // R-6a: the sign with a red bar from upper left to lower right, over the E.
    if (onBar(x, y, -kPi / 4.0, bar_half_m)) return ring;
    return spec.grayAt(x, y);
  }
  // No stopping: blue field with a red X.
  if (onBar(x, y, kPi / 4.0, bar_half_m) || onBar(x, y, -kPi / 4.0, bar_half_m)) return ring;
  return grayOfColour(Rgb8{0, 80, 170});
}

double sceneLight(const IlluminationSpec& il, double t_s, double x_m, double y_m) {
  double light = 1.0;
  if (il.dusk_duration_s > 0.0 && t_s > il.dusk_start_s) {
    const double f = std::min(1.0, (t_s - il.dusk_start_s) / il.dusk_duration_s);
    light *= 1.0 + f * (il.dusk_factor - 1.0);
  }
  for (const ShadeRegion& r : il.shade_regions)
    if (std::hypot(x_m - r.x_m, y_m - r.y_m) <= r.radius_m) light *= r.factor;
  return light;
}

double defocusDiameterPx(const OpticsSpec& optics, double fx, double distance_m) {
  if (optics.aperture_mm <= 0.0 || distance_m <= 0.0) return 0.0;
  return optics.aperture_mm * 1e-3 * fx *
         std::fabs(1.0 / optics.focus_distance_m - 1.0 / distance_m);
}

void applyFrameTiming(const CameraDefectsSpec& d, double period_s, std::uint64_t seed,
                      std::vector<FrameSample>* frames) {
  Draws draws(seed ^ 0x5EEDF4A3E7ull);
  std::vector<FrameSample> kept;
  kept.reserve(frames->size());
  double last_stamp_s = -1e9;
  for (FrameSample& f : *frames) {
    const double jitter = d.timing.jitter_s * draws.gaussian();
    const bool dropped = draws.uniform() < d.timing.drop_probability;
    // Stamps stay increasing: the driver hands buffers over in order.
    double stamp_s = f.exposure_start_s + d.timing.latency_s + jitter;
    stamp_s = std::max(stamp_s, last_stamp_s + 0.05 * period_s);
    last_stamp_s = stamp_s;
    if (dropped) continue;
    f.stamp_ns = static_cast<std::uint64_t>(std::llround(std::max(0.0, stamp_s) * 1e9));
    kept.push_back(std::move(f));
  }
  *frames = std::move(kept);
}

bool hasCameraModel(const Scenario& sc) {
  const IlluminationSpec& il = sc.scene.illumination;
  return sc.camera_defects.enabled || !sc.scene.occluders.empty() ||
         !sc.scene.distractors.empty() || !il.shade_regions.empty() || il.dusk_duration_s > 0.0 ||
         il.horizontal_gradient != 0.0;
}

bool occluderPoseAt(const Occluder& occluder, double t_s, const Eigen::Vector3d& camera_in_map,
                    Eigen::Isometry3d* T_map_occluder) {
  if (t_s < occluder.start_s || t_s >= occluder.end_s) return false;
  const double x = occluder.x_m + occluder.vx_mps * (t_s - occluder.start_s);
  const double y = occluder.y_m + occluder.vy_mps * (t_s - occluder.start_s);
  // Billboard: faces the camera horizontally (the yaw of SignPlacement points the face).
  const double yaw = std::atan2(camera_in_map.y() - y, camera_in_map.x() - x);
  *T_map_occluder = signToMap(SignPlacement{x, y, 0.5 * occluder.height_m, yaw});
  return true;
}

// ---- the renderer ---------------------------------------------------------------------------

/// A planar surface in view at one instant: a sign, a distractor or an occluder.
struct DefectCameraRenderer::Object {
  Eigen::Isometry3d T_cam_obj = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_map_obj = Eigen::Isometry3d::Identity();
  double bound_radius_m = 0.0;
  double distance_m = 0.0;
  enum class Kind { kSign, kDistractor, kOccluder } kind = Kind::kSign;
  DistractorKind distractor = DistractorKind::kNoParking;
  double occluder_half_w_m = 0.0, occluder_half_h_m = 0.0, occluder_gray = 0.0;
  SurfaceFootprint footprint;  ///< in the image, set by render()
};

namespace {

template <typename O>
SurfaceFootprint footprintOf(const SimCamera& cam, const O& o) {
  if (o.occluder_half_w_m > 0.0)
    return rectangleFootprint(cam, o.T_cam_obj.linear(), o.T_cam_obj.translation(),
                              o.occluder_half_w_m, o.occluder_half_h_m);
  return surfaceFootprint(cam, o.T_cam_obj.linear(), o.T_cam_obj.translation(), o.bound_radius_m);
}

}  // namespace

DefectCameraRenderer::~DefectCameraRenderer() = default;

DefectCameraRenderer::DefectCameraRenderer(const SignSpec& spec, const Scenario& scenario,
                                           const SimulationResult& run, double background_level)
    : spec_(spec), scenario_(scenario), run_(run), background_level_(background_level) {}

std::vector<DefectCameraRenderer::Object> DefectCameraRenderer::objectsAt(
    double t_s, const Eigen::Isometry3d& T_map_cam) const {
  std::vector<Object> out;
  const Eigen::Isometry3d T_cam_map = T_map_cam.inverse();
  const double range = scenario_.camera.max_range_m;
  for (const SignPlacement& s : scenario_.signs) {
    Object o;
    o.T_map_obj = signToMap(s);
    o.T_cam_obj = T_cam_map * o.T_map_obj;
    o.bound_radius_m = spec_.disc_radius_m;
    o.distance_m = o.T_cam_obj.translation().norm();
    if (o.T_cam_obj.translation().z() > 0.0 && o.distance_m <= range) out.push_back(o);
  }
  for (const Distractor& d : scenario_.scene.distractors) {
    Object o;
    o.kind = Object::Kind::kDistractor;
    o.distractor = d.kind;
    o.T_map_obj = signToMap(SignPlacement{d.x_m, d.y_m, d.z_m, d.yaw_rad});
    o.T_cam_obj = T_cam_map * o.T_map_obj;
    o.bound_radius_m = distractorRadius(spec_, d.kind);
    o.distance_m = o.T_cam_obj.translation().norm();
    if (o.T_cam_obj.translation().z() > 0.0 && o.distance_m <= range) out.push_back(o);
  }
  const Eigen::Vector3d cam = T_map_cam.translation();
  for (const Occluder& c : scenario_.scene.occluders) {
    Object o;
    if (!occluderPoseAt(c, t_s, cam, &o.T_map_obj)) continue;
    o.kind = Object::Kind::kOccluder;
    o.T_cam_obj = T_cam_map * o.T_map_obj;
    o.occluder_half_w_m = 0.5 * c.width_m;
    o.occluder_half_h_m = 0.5 * c.height_m;
    o.occluder_gray = c.gray;
    o.bound_radius_m = std::hypot(o.occluder_half_w_m, o.occluder_half_h_m);
    o.distance_m = o.T_cam_obj.translation().norm();
    if (o.T_cam_obj.translation().z() > 0.0 && o.distance_m <= range) out.push_back(o);
  }
  std::sort(out.begin(), out.end(),
            [](const Object& a, const Object& b) { return a.distance_m > b.distance_m; });
  return out;
}

bool DefectCameraRenderer::render(const FrameRequest& request, MutableGrayView out,
                                  std::string* error) {
  const CameraIntrinsics& c = request.camera;
  if (out.width != c.width || out.height != c.height) {
    if (error) *error = "output image size differs from the camera's";
    return false;
  }
  const CameraDefectsSpec& d = scenario_.camera_defects;
  const IlluminationSpec& il = scenario_.scene.illumination;
  const int W = c.width, H = c.height;
  const double t0 = request.exposure_start_s >= 0.0
                        ? request.exposure_start_s
                        : static_cast<double>(request.stamp_ns) * 1e-9;

  // ---- exposure of this frame --------------------------------------------------------------
  const ExposureSpec& X = d.exposure;
  double exposure_s = X.exposure_s, gain = X.gain;
  double ev_state = 0.0;
  if (X.auto_exposure) {
    // Settled on the first frame's surroundings.
    const Eigen::Vector3d cam0 = cameraPoseAt(scenario_, run_, t0).translation();
    const double ev0 = d.sensor.white_exposure_s * X.target_gray /
                       std::max(1.0, background_level_ * sceneLight(il, t0, cam0.x(), cam0.y()));
    const int n = static_cast<int>(ev_history_.size());
    const int src = n - 1 - X.delay_frames;
    const double ev_used = src >= 0 ? ev_history_[static_cast<std::size_t>(src)] : ev0;
    ev_state = n > 0 ? ev_history_.back() : ev0;
    exposure_s = std::min(ev_used, X.max_exposure_s);
    gain = std::clamp(ev_used / exposure_s, 1.0, X.max_gain);
  }
  const double photometric_scale = exposure_s > 0.0 ? exposure_s / d.sensor.white_exposure_s : 1.0;

  // ---- sub-exposure instants (motion blur + rolling shutter) ---------------------------------
  const double line_s = d.sensor.line_readout_s;
  const double span_s = (H - 1) * line_s + exposure_s;
  const Eigen::Isometry3d T_map_cam_mid = cameraPoseAt(scenario_, run_, t0 + 0.5 * span_s);
  const std::vector<Object> mid_objects = objectsAt(t0 + 0.5 * span_s, T_map_cam_mid);
  int subframes = 1;
  if (span_s > 0.0) {
    const TruthSample s = truthAtTime(scenario_, run_, t0 + 0.5 * span_s);
    double nearest_m = 1e9;
    for (const Object& o : mid_objects) nearest_m = std::min(nearest_m, o.distance_m);
    const double speed_pxps = std::fabs(s.omega_radps) * c.fx +
                              std::fabs(s.v_mps) * c.fx / std::max(0.5, nearest_m);
    subframes = std::clamp(
        static_cast<int>(std::ceil(span_s * speed_pxps / d.max_subframe_motion_px)), 1, 256);
  }
  const double step_s = span_s / subframes;

  SimCamera cam;
  cam.width = W;
  cam.height = H;
  cam.fx = c.fx;
  cam.fy = c.fy;
  cam.cx = c.cx;
  cam.cy = c.cy;
  cam.k1 = c.distortion[0];
  cam.k2 = c.distortion[1];
  cam.p1 = c.distortion[2];
  cam.p2 = c.distortion[3];
  cam.k3 = c.distortion[4];

  if (!rays_ || rays_->width != W) rays_ = std::make_unique<RayTable>(cam, 3);

  // Background: the surroundings, lit as the ground under the camera.
  const Eigen::Vector3d cam_mid = T_map_cam_mid.translation();
  const float bg = static_cast<float>(background_level_ *
                                      sceneLight(il, t0 + 0.5 * span_s, cam_mid.x(), cam_mid.y()));
  GrayFImage radiance(W, H, bg);

  std::vector<std::vector<Object>> objects(static_cast<std::size_t>(subframes));
  int u0 = W, v0 = H, u1 = -1, v1 = -1;  // union of every footprint
  for (int j = 0; j < subframes; ++j) {
    const double tj = subframes == 1 ? t0 + 0.5 * span_s : t0 + (j + 0.5) * step_s;
    objects[static_cast<std::size_t>(j)] = objectsAt(tj, cameraPoseAt(scenario_, run_, tj));
    for (Object& o : objects[static_cast<std::size_t>(j)]) {
      o.footprint = footprintOf(cam, o);
      const SurfaceFootprint& f = o.footprint;
      if (!f.drawable) continue;
      u0 = std::min(u0, f.u0);
      v0 = std::min(v0, f.v0);
      u1 = std::max(u1, f.u1);
      v1 = std::max(v1, f.v1);
    }
  }
  if (u1 >= u0 && v1 >= v0) {
    GrayFImage scratch(W, H, bg);
    GrayFImage acc(W, H, 0.0f);
    std::vector<double> row_weight(static_cast<std::size_t>(H), 0.0);
    for (int j = 0; j < subframes; ++j) {
      const double tj = subframes == 1 ? t0 + 0.5 * span_s : t0 + (j + 0.5) * step_s;
      for (int v = v0; v <= v1; ++v)
        std::fill(&scratch.at(u0, v), &scratch.at(u0, v) + (u1 - u0 + 1), bg);
      for (const Object& o : objects[static_cast<std::size_t>(j)]) {
        const Eigen::Isometry3d T_map_obj = o.T_map_obj;
        const auto lit = [&](double x_m, double y_m, float reflectance) {
          if (reflectance < 0.0f) return reflectance;
          const Eigen::Vector3d P = T_map_obj * Eigen::Vector3d(x_m, y_m, 0.0);
          return static_cast<float>(static_cast<double>(reflectance) *
                                    sceneLight(il, tj, P.x(), P.y()));
        };
        std::function<float(double, double)> gray;
        if (o.kind == Object::Kind::kSign) {
          gray = [&](double x, double y) { return lit(x, y, spec_.grayAt(x, y)); };
        } else if (o.kind == Object::Kind::kDistractor) {
          gray = [&](double x, double y) {
            return lit(x, y, distractorGrayAt(spec_, o.distractor, x, y));
          };
        } else {
          gray = [&](double x, double y) {
            const bool in = std::fabs(x) <= o.occluder_half_w_m && std::fabs(y) <= o.occluder_half_h_m;
            return lit(x, y, in ? static_cast<float>(o.occluder_gray) : -1.0f);
          };
        }
        drawSurfaceIn(o.footprint, *rays_, o.T_cam_obj.linear(), o.T_cam_obj.translation(), gray,
                      scratch);
      }
      // Each row integrates the sub-exposures that overlap its own exposure window (at least
      // one step wide, so that a short exposure blends the two nearest renders).
      const double a_j = t0 + j * step_s, b_j = a_j + step_s;
      const double window_s = std::max(exposure_s, step_s);
      for (int v = v0; v <= v1; ++v) {
        const double row_mid = t0 + v * line_s + 0.5 * exposure_s;
        const double w = subframes == 1 ? 1.0
                                        : std::max(0.0, std::min(b_j, row_mid + 0.5 * window_s) -
                                                            std::max(a_j, row_mid - 0.5 * window_s));
        if (w <= 0.0) continue;
        row_weight[static_cast<std::size_t>(v)] += w;
        const float wf = static_cast<float>(w);
        for (int u = u0; u <= u1; ++u) acc.at(u, v) += wf * scratch.at(u, v);
      }
    }
    for (int v = v0; v <= v1; ++v) {
      const float norm = static_cast<float>(1.0 / row_weight[static_cast<std::size_t>(v)]);
      for (int u = u0; u <= u1; ++u) radiance.at(u, v) = acc.at(u, v) * norm;
    }
    // Defocus: each object's disc, far to near, over its footprint (plus the smear).
    const int margin = 2;
    for (const Object& o : mid_objects) {
      const double diameter = defocusDiameterPx(d.optics, c.fx, o.distance_m);
      if (diameter <= 0.6) continue;
      const SurfaceFootprint f = footprintOf(cam, o);
      if (!f.drawable) continue;
      const int m = margin + static_cast<int>(std::ceil(diameter));
      blurDiscInBox(radiance, 0.5 * diameter, std::max(u0, f.u0 - m), std::max(v0, f.v0 - m),
                    std::min(u1, f.u1 + m), std::min(v1, f.v1 + m));
    }
  }

  // ---- optics and sensor: vignetting, gradient, electrons, noise, gain, 8 bits ---------------
  const SensorSpec& S = d.sensor;
  const double r_corner2 = std::max({c.cx * c.cx + c.cy * c.cy,
                                     (W - 1 - c.cx) * (W - 1 - c.cx) + c.cy * c.cy,
                                     c.cx * c.cx + (H - 1 - c.cy) * (H - 1 - c.cy),
                                     (W - 1 - c.cx) * (W - 1 - c.cx) +
                                         (H - 1 - c.cy) * (H - 1 - c.cy)});
  Draws draws(request.noise_seed);
  double sum = 0.0;
  for (int v = 0; v < H; ++v) {
    std::uint8_t* row = out.row(v);
    for (int u = 0; u < W; ++u) {
      const double r2 = ((u - c.cx) * (u - c.cx) + (v - c.cy) * (v - c.cy)) / r_corner2;
      const double optics = (1.0 - S.vignetting_corner * r2) *
                            (1.0 + il.horizontal_gradient * (u / std::max(1.0, W - 1.0) - 0.5));
      const double fill = std::clamp(static_cast<double>(radiance.at(u, v)) * optics * photometric_scale / 255.0, 0.0,
                                     1.0);  // fraction of the full well
      double dn = 0.0;
      if (S.full_well_e > 0.0) {
        double shot = 0.0, read = 0.0;
        draws.gaussianPair(&shot, &read);
        const double e = fill * S.full_well_e;
        dn = (e + std::sqrt(e) * shot + S.read_noise_e * read) * gain * 255.0 / S.full_well_e;
      } else {
        dn = fill * 255.0 * gain;
      }
      const auto q = static_cast<std::uint8_t>(std::clamp(std::lround(dn), 0L, 255L));
      row[u] = q;
      sum += q;
    }
  }
  const double mean = sum / (static_cast<double>(W) * H);

  if (X.auto_exposure) {
    const double ev_used = exposure_s * gain;
    const double ev_wanted = ev_used * X.target_gray / std::max(0.5, mean);
    const double dt_s = last_t_s_ >= 0.0 ? std::max(0.0, t0 - last_t_s_) : 0.0;
    const double alpha = X.time_constant_s > 0.0 ? 1.0 - std::exp(-dt_s / X.time_constant_s) : 1.0;
    const double ev_next = ev_state * std::pow(ev_wanted / ev_state, alpha);
    ev_history_.push_back(std::clamp(ev_next, 1e-7, X.max_exposure_s * X.max_gain));
  }
  last_t_s_ = t0;
  last_.exposure_s = exposure_s;
  last_.gain = gain;
  last_.mean_gray = mean;
  last_.subframes = subframes;
  return true;
}

}  // namespace signloc::sim
