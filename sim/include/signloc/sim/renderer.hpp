// Renders the sign (../shared/spec/sign.md) into a gray image at a known camera pose, with
// pinhole + plumb_bob distortion, supersampled anti-aliasing, blur, illumination and noise, and
// returns the ground truth. Deterministic for a given seed. Outside core: may allocate.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "signloc/detector/sign_spec.hpp"
#include "signloc/sim/image.hpp"

namespace signloc::sim {

/// Pinhole + plumb_bob (OpenCV / ROS) camera. Pixels in the sign.md convention (centre of the
/// top-left pixel is (0, 0)).
struct SimCamera {
  int width = 640;
  int height = 480;
  double fx = 500.0, fy = 500.0, cx = 319.5, cy = 239.5;
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0, k3 = 0.0;

  /// Normalised undistorted (x, y) -> distorted pixel.
  Eigen::Vector2d distortToPixel(const Eigen::Vector2d& xn) const;
  /// Camera-frame point (z > 0) -> distorted pixel.
  Eigen::Vector2d project(const Eigen::Vector3d& X_cam) const;
  /// Distorted pixel -> normalised undistorted (x, y), fixed-point iterations.
  Eigen::Vector2d undistortPixel(const Eigen::Vector2d& px) const;
};

struct RenderParams {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< X_cam = R X_E + t
  Eigen::Vector3d t = Eigen::Vector3d(0.0, 0.0, 5.0);
  SimCamera camera;
  int supersample = 4;  ///< s x s samples per pixel over the sign's footprint
  double gain = 1.0;    ///< illumination: I' = gain * I + offset (gray levels)
  double offset = 0.0;
  double noise_sigma = 0.0;       ///< Gaussian noise, gray levels
  double motion_length_px = 0.0;  ///< linear motion blur length
  double motion_angle_rad = 0.0;
  double defocus_radius_px = 0.0;  ///< disc (pillbox) blur radius
  std::uint64_t seed = 1;          ///< for the noise
};

struct GroundTruth {
  std::array<Eigen::Vector2d, 4> corners_px;  ///< p0..p3 (distorted pixels)
  Eigen::Vector2d centre_px;                  ///< projection of the {E} origin
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  double e_height_px = 0.0;     ///< mean of |p0p2| and |p1p3| in pixels
  double view_angle_deg = 0.0;  ///< angle between the sign normal and the direction to the camera
  bool fully_visible = false;   ///< the whole disc projects inside the image (1 px margin)
};

/// Where a planar surface (X_cam = R X_S + t, everything within bound_radius_m of its origin in
/// its z = 0 plane) lands in the image: the pixel box [u0, u1] x [v0, v1] (2 px margin, clamped).
struct SurfaceFootprint {
  bool drawable = false;  ///< all in front of the camera, the camera faces its +z side, and
                          ///< some of its box [u0, u1] x [v0, v1] lies in the image
  bool fully_visible = false;  ///< the bounding circle projects inside the image (1 px margin)
  int u0 = 0, v0 = 0, u1 = -1, v1 = -1;
};
SurfaceFootprint surfaceFootprint(const SimCamera& camera, const Eigen::Matrix3d& R,
                                  const Eigen::Vector3d& t, double bound_radius_m);
/// The same for a surface that lies within the rectangle |x| <= half_w_m, |y| <= half_h_m.
SurfaceFootprint rectangleFootprint(const SimCamera& camera, const Eigen::Matrix3d& R,
                                    const Eigen::Vector3d& t, double half_w_m, double half_h_m);

/// Undistorted normalised rays of every supersample of every pixel of a camera (what
/// drawSurface would compute with SimCamera::undistortPixel), computed once per camera.
struct RayTable {
  int supersample = 0;
  int width = 0;
  std::vector<float> xy;  ///< (x, y) per sample, row-major over (v, a, u, b)
  RayTable() = default;
  RayTable(const SimCamera& camera, int supersample);
};

/// Draws a planar surface whose reflectance at (x_m, y_m) of its own frame is gray(x_m, y_m)
/// (< 0: not part of it) over `img`, supersample x supersample samples per pixel (area
/// coverage). Returns SurfaceFootprint::fully_visible.
bool drawSurface(const SimCamera& camera, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                 double bound_radius_m, int supersample,
                 const std::function<float(double, double)>& gray, GrayFImage& img);
/// drawSurface over a given footprint, with the rays of `rays` (its supersample is used).
void drawSurfaceIn(const SurfaceFootprint& footprint, const RayTable& rays,
                   const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                   const std::function<float(double, double)>& gray, GrayFImage& img);

/// Disc (pillbox) blur of radius_px applied to the pixels of the box [u0, u1] x [v0, v1] only
/// (reading its neighbours, clamped at the borders). No-op below 0.3 px.
void blurDiscInBox(GrayFImage& img, double radius_px, int u0, int v0, int u1, int v1);

/// Draws the sign over `background` (same size as the camera; converted to float internally)
/// and applies blur, illumination and noise to the whole frame. Returns the ground truth.
/// Precondition: the camera sees the sign's front (camera on the +z side of {E}).
GroundTruth renderSign(const SignSpec& spec, const RenderParams& params,
                       const Gray8Image& background, Gray8Image& out);

/// Backgrounds: procedural textures, and real photos (cropped / rescaled to the frame size).
enum class BackgroundKind { kFlat, kNoise, kStripes, kPhoto };
/// Procedural background of the given kind (not kPhoto), deterministic for `rng`.
Gray8Image proceduralBackground(BackgroundKind kind, int width, int height, std::mt19937_64& rng);
/// Random crop of `photo` rescaled (bilinear) to width x height, random flip; deterministic.
Gray8Image photoBackground(const Gray8Image& photo, int width, int height, std::mt19937_64& rng);

/// Lists the sample photos of Debian's opencv-doc (sorted, *.jpg and *.png); empty if missing.
std::vector<std::string> opencvDocPhotos(
    const std::string& dir = "/usr/share/doc/opencv-doc/examples/data");

/// Rotation for a sign seen with the given yaw (about the sign's vertical), pitch and in-plane
/// roll, from a camera looking along +z: yaw = 0, pitch = 0, roll = 0 gives the frontal view
/// (sign x -> image right, sign y -> image up).
Eigen::Matrix3d signRotation(double yaw_rad, double pitch_rad, double roll_rad);

}  // namespace signloc::sim
