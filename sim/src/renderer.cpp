#include "signloc/sim/renderer.hpp"

#include <dirent.h>
#include <algorithm>
#include <cmath>
#include <functional>

#include <Eigen/Geometry>

namespace signloc::sim {

Eigen::Vector2d SimCamera::distortToPixel(const Eigen::Vector2d& xn) const {
  const double x = xn.x(), y = xn.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  return Eigen::Vector2d(fx * xd + cx, fy * yd + cy);
}

Eigen::Vector2d SimCamera::project(const Eigen::Vector3d& X) const {
  return distortToPixel(Eigen::Vector2d(X.x() / X.z(), X.y() / X.z()));
}

Eigen::Vector2d SimCamera::undistortPixel(const Eigen::Vector2d& px) const {
  const double xd = (px.x() - cx) / fx, yd = (px.y() - cy) / fy;
  double x = xd, y = yd;
  if (k1 == 0.0 && k2 == 0.0 && p1 == 0.0 && p2 == 0.0 && k3 == 0.0) return Eigen::Vector2d(x, y);
  for (int i = 0; i < 20; ++i) {
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    const double dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    x = (xd - dx) / radial;
    y = (yd - dy) / radial;
  }
  return Eigen::Vector2d(x, y);
}

Eigen::Matrix3d signRotation(double yaw_rad, double pitch_rad, double roll_rad) {
  // Frontal: sign x -> camera x, sign y -> camera -y, sign z -> camera -z (faces the camera).
  Eigen::Matrix3d frontal;
  frontal << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  const Eigen::Matrix3d yaw =
      Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d pitch =
      Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d roll =
      Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return roll * frontal * yaw * pitch;
}

namespace {

GrayFImage toFloat(const Gray8Image& img) {
  GrayFImage f(img.width, img.height);
  for (std::size_t i = 0; i < img.pixels.size(); ++i) f.pixels[i] = img.pixels[i];
  return f;
}

/// Convolution with a normalised kernel given as (du, dv, weight) taps, clamped borders.
struct Tap {
  int du, dv;
  float w;
};

GrayFImage convolve(const GrayFImage& in, const std::vector<Tap>& taps) {
  GrayFImage out(in.width, in.height);
  for (int v = 0; v < in.height; ++v) {
    for (int u = 0; u < in.width; ++u) {
      float acc = 0.0f;
      for (const Tap& t : taps) {
        const int uu = std::clamp(u + t.du, 0, in.width - 1);
        const int vv = std::clamp(v + t.dv, 0, in.height - 1);
        acc += t.w * in.at(uu, vv);
      }
      out.at(u, v) = acc;
    }
  }
  return out;
}

std::vector<Tap> defocusKernel(double radius) {
  std::vector<Tap> taps;
  const int r = static_cast<int>(std::ceil(radius));
  double sum = 0.0;
  std::vector<double> w;
  for (int dv = -r; dv <= r; ++dv)
    for (int du = -r; du <= r; ++du) {
      // Area of the pixel inside the disc, approximated by 4x4 sub-samples.
      int inside = 0;
      for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) {
          const double x = du - 0.375 + 0.25 * a, y = dv - 0.375 + 0.25 * b;
          if (x * x + y * y <= radius * radius) ++inside;
        }
      if (inside > 0) {
        taps.push_back({du, dv, 0.0f});
        w.push_back(inside);
        sum += inside;
      }
    }
  for (std::size_t i = 0; i < taps.size(); ++i) taps[i].w = static_cast<float>(w[i] / sum);
  return taps;
}

// A box of `length` px along `angle`: n evenly spaced samples over [-length / 2, length / 2],
// each shared bilinearly among the 4 pixels around it (not rounded to one: rounding the
// half-pixel samples breaks the box's symmetry and shifts the image by up to 0.15 px).
std::vector<Tap> motionKernel(double length, double angle) {
  const int n = std::max(2, static_cast<int>(std::ceil(length * 4.0)) + 1);
  std::vector<Tap> taps;
  auto add = [&taps](int du, int dv, double w) {
    if (w <= 0.0) return;
    for (Tap& t : taps)
      if (t.du == du && t.dv == dv) {
        t.w += static_cast<float>(w);
        return;
      }
    taps.push_back({du, dv, static_cast<float>(w)});
  };
  for (int i = 0; i < n; ++i) {
    const double s = (static_cast<double>(i) / (n - 1) - 0.5) * length;
    double x = s * std::cos(angle), y = s * std::sin(angle);
    if (std::fabs(x - std::round(x)) < 1e-9) x = std::round(x);  // cos(pi / 2) is 6e-17
    if (std::fabs(y - std::round(y)) < 1e-9) y = std::round(y);
    const double fx = std::floor(x), fy = std::floor(y), ax = x - fx, ay = y - fy;
    const int u = static_cast<int>(fx), v = static_cast<int>(fy);
    const double w = 1.0 / n;
    add(u, v, w * (1.0 - ax) * (1.0 - ay));
    add(u + 1, v, w * ax * (1.0 - ay));
    add(u, v + 1, w * (1.0 - ax) * ay);
    add(u + 1, v + 1, w * ax * ay);
  }
  return taps;
}

}  // namespace

void blurDiscInBox(GrayFImage& img, double radius_px, int u0, int v0, int u1, int v1) {
  if (radius_px <= 0.3) return;
  const std::vector<Tap> taps = defocusKernel(radius_px);
  u0 = std::max(u0, 0);
  v0 = std::max(v0, 0);
  u1 = std::min(u1, img.width - 1);
  v1 = std::min(v1, img.height - 1);
  if (u1 < u0 || v1 < v0) return;
  std::vector<float> box(static_cast<std::size_t>(u1 - u0 + 1) * (v1 - v0 + 1));
  std::size_t i = 0;
  for (int v = v0; v <= v1; ++v)
    for (int u = u0; u <= u1; ++u) {
      float acc = 0.0f;
      for (const Tap& t : taps)
        acc += t.w * img.at(std::clamp(u + t.du, 0, img.width - 1),
                            std::clamp(v + t.dv, 0, img.height - 1));
      box[i++] = acc;
    }
  i = 0;
  for (int v = v0; v <= v1; ++v)
    for (int u = u0; u <= u1; ++u) img.at(u, v) = box[i++];
}

namespace {

/// Footprint of the outline point(k) for k in [0, n).
template <typename Outline>
SurfaceFootprint footprintOf(const SimCamera& cam, const Eigen::Matrix3d& R,
                             const Eigen::Vector3d& t, int n, Outline point) {
  SurfaceFootprint f;
  double umin = 1e30, umax = -1e30, vmin = 1e30, vmax = -1e30;
  bool all_in_front = true;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d X = R * point(k) + t;
    if (X.z() <= 0.05) {
      all_in_front = false;
      continue;
    }
    const Eigen::Vector2d px = cam.project(X);
    umin = std::min(umin, px.x());
    umax = std::max(umax, px.x());
    vmin = std::min(vmin, px.y());
    vmax = std::max(vmax, px.y());
  }
  f.fully_visible = all_in_front && umin >= 1.0 && vmin >= 1.0 && umax <= cam.width - 2.0 &&
                    vmax <= cam.height - 2.0;
  // The camera must be in front of the face (on the +z side of the surface frame).
  f.drawable = all_in_front && R.col(2).dot(t) < 0.0;
  if (f.drawable) {
    // A point just in front of the lens projects arbitrarily far out: bound before the casts.
    const auto within = [](double x, int size) { return std::clamp(x, -4.0, size + 4.0); };
    f.u0 = std::max(0, static_cast<int>(std::floor(within(umin, cam.width))) - 2);
    f.u1 = std::min(cam.width - 1, static_cast<int>(std::ceil(within(umax, cam.width))) + 2);
    f.v0 = std::max(0, static_cast<int>(std::floor(within(vmin, cam.height))) - 2);
    f.v1 = std::min(cam.height - 1, static_cast<int>(std::ceil(within(vmax, cam.height))) + 2);
    f.drawable = f.u0 <= f.u1 && f.v0 <= f.v1;  // nothing of it in the image otherwise
  }
  return f;
}

}  // namespace

SurfaceFootprint surfaceFootprint(const SimCamera& cam, const Eigen::Matrix3d& R,
                                  const Eigen::Vector3d& t, double bound_radius_m) {
  // The bounding circle's rim.
  return footprintOf(cam, R, t, 64, [bound_radius_m](int k) {
    const double a = 2.0 * M_PI * k / 64.0;
    return Eigen::Vector3d(bound_radius_m * std::cos(a), bound_radius_m * std::sin(a), 0.0);
  });
}

SurfaceFootprint rectangleFootprint(const SimCamera& cam, const Eigen::Matrix3d& R,
                                    const Eigen::Vector3d& t, double half_w_m, double half_h_m) {
  // 16 points along each side (distortion bends the edges).
  return footprintOf(cam, R, t, 64, [half_w_m, half_h_m](int k) {
    const double f = -1.0 + 2.0 * (k % 16) / 15.0;
    switch (k / 16) {
      case 0:
        return Eigen::Vector3d(f * half_w_m, -half_h_m, 0.0);
      case 1:
        return Eigen::Vector3d(f * half_w_m, half_h_m, 0.0);
      case 2:
        return Eigen::Vector3d(-half_w_m, f * half_h_m, 0.0);
      default:
        return Eigen::Vector3d(half_w_m, f * half_h_m, 0.0);
    }
  });
}

RayTable::RayTable(const SimCamera& cam, int s) : supersample(s), width(cam.width) {
  xy.resize(static_cast<std::size_t>(cam.width) * cam.height * s * s * 2);
  std::size_t i = 0;
  for (int v = 0; v < cam.height; ++v)
    for (int a = 0; a < s; ++a)
      for (int u = 0; u < cam.width; ++u)
        for (int b = 0; b < s; ++b) {
          const Eigen::Vector2d xn =
              cam.undistortPixel(Eigen::Vector2d(u - 0.5 + (b + 0.5) / s, v - 0.5 + (a + 0.5) / s));
          xy[i++] = static_cast<float>(xn.x());
          xy[i++] = static_cast<float>(xn.y());
        }
}

namespace {

/// Area-samples gray over the footprint; ray(u, v, a, b) = the undistorted normalised ray of
/// sample (a, b) of pixel (u, v).
template <typename Ray>
void fillSurface(const SurfaceFootprint& f, int s, const Eigen::Matrix3d& R,
                 const Eigen::Vector3d& t, const std::function<float(double, double)>& gray,
                 GrayFImage& img, Ray ray) {
  if (!f.drawable) return;
  const Eigen::Vector3d n_cam = R.col(2);  // surface normal in the camera frame
  const double n_dot_t = n_cam.dot(t);
  const Eigen::Matrix3d Rt = R.transpose();
  for (int v = f.v0; v <= f.v1; ++v) {
    for (int u = f.u0; u <= f.u1; ++u) {
      double acc = 0.0;
      int hits = 0;
      for (int a = 0; a < s; ++a) {
        for (int b = 0; b < s; ++b) {
          const Eigen::Vector2d xn = ray(u, v, a, b);
          const Eigen::Vector3d d(xn.x(), xn.y(), 1.0);
          const double denom = n_cam.dot(d);
          if (std::fabs(denom) < 1e-12) continue;
          const double lambda = n_dot_t / denom;
          if (lambda <= 0.0) continue;
          const Eigen::Vector3d XE = Rt * (lambda * d - t);
          const float g = gray(XE.x(), XE.y());
          if (g < 0.0f) continue;
          acc += static_cast<double>(g);
          ++hits;
        }
      }
      if (hits > 0) {
        const double bg = static_cast<double>(img.at(u, v));
        const double n_samples = static_cast<double>(s) * s;
        img.at(u, v) = static_cast<float>((acc + bg * (n_samples - hits)) / n_samples);
      }
    }
  }
}

}  // namespace

void drawSurfaceIn(const SurfaceFootprint& f, const RayTable& rays, const Eigen::Matrix3d& R,
                   const Eigen::Vector3d& t, const std::function<float(double, double)>& gray,
                   GrayFImage& img) {
  const int s = rays.supersample;
  fillSurface(f, s, R, t, gray, img, [&rays, s](int u, int v, int a, int b) {
    const float* r =
        &rays.xy[(((static_cast<std::size_t>(v) * s + a) * rays.width + u) * s + b) * 2];
    return Eigen::Vector2d(static_cast<double>(r[0]), static_cast<double>(r[1]));
  });
}

bool drawSurface(const SimCamera& cam, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                 double bound_radius_m, int supersample,
                 const std::function<float(double, double)>& gray, GrayFImage& img) {
  const SurfaceFootprint f = surfaceFootprint(cam, R, t, bound_radius_m);
  const int s = std::max(1, supersample);
  fillSurface(f, s, R, t, gray, img, [&cam, s](int u, int v, int a, int b) {
    // Pixel (u, v) covers [u - 0.5, u + 0.5] x [v - 0.5, v + 0.5].
    return cam.undistortPixel(Eigen::Vector2d(u - 0.5 + (b + 0.5) / s, v - 0.5 + (a + 0.5) / s));
  });
  return f.fully_visible;
}

GroundTruth renderSign(const SignSpec& spec, const RenderParams& p, const Gray8Image& background,
                       Gray8Image& out) {
  const SimCamera& cam = p.camera;
  GroundTruth gt;
  gt.R = p.R;
  gt.t = p.t;
  const auto corners = spec.corners();
  for (int i = 0; i < 4; ++i) gt.corners_px[i] = cam.project(p.R * corners[i] + p.t);
  gt.centre_px = cam.project(p.t);
  gt.e_height_px = 0.5 * ((gt.corners_px[0] - gt.corners_px[2]).norm() +
                          (gt.corners_px[1] - gt.corners_px[3]).norm());
  const Eigen::Vector3d cam_in_sign = -p.R.transpose() * p.t;
  gt.view_angle_deg = std::acos(std::clamp(cam_in_sign.normalized().z(), -1.0, 1.0)) * 180.0 / M_PI;

  GrayFImage img = toFloat(background);
  if (img.width != cam.width || img.height != cam.height)
    img = GrayFImage(cam.width, cam.height, 128.0f);

  gt.fully_visible = drawSurface(
      cam, p.R, p.t, spec.disc_radius_m, p.supersample,
      [&spec](double x_m, double y_m) { return spec.grayAt(x_m, y_m); }, img);

  if (p.defocus_radius_px > 0.3) img = convolve(img, defocusKernel(p.defocus_radius_px));
  if (p.motion_length_px > 0.5)
    img = convolve(img, motionKernel(p.motion_length_px, p.motion_angle_rad));

  std::mt19937_64 rng(p.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  out = Gray8Image(cam.width, cam.height);
  for (std::size_t i = 0; i < img.pixels.size(); ++i) {
    double g = p.gain * static_cast<double>(img.pixels[i]) + p.offset;
    if (p.noise_sigma > 0.0) g += p.noise_sigma * noise(rng);
    out.pixels[i] = static_cast<std::uint8_t>(std::clamp(std::lround(g), 0L, 255L));
  }
  return gt;
}

Gray8Image proceduralBackground(BackgroundKind kind, int width, int height, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  Gray8Image img(width, height);
  if (kind == BackgroundKind::kFlat) {
    const double g0 = 40 + 180 * U(rng), gu = (U(rng) - 0.5) * 0.2, gv = (U(rng) - 0.5) * 0.2;
    for (int v = 0; v < height; ++v)
      for (int u = 0; u < width; ++u)
        img.at(u, v) = static_cast<std::uint8_t>(std::clamp(g0 + gu * u + gv * v, 0.0, 255.0));
    return img;
  }
  if (kind == BackgroundKind::kStripes) {
    const double period = 6 + 60 * U(rng), angle = M_PI * U(rng), lo = 30 + 100 * U(rng),
                 hi = lo + 40 + 80 * U(rng);
    const double c = std::cos(angle), s = std::sin(angle);
    for (int v = 0; v < height; ++v)
      for (int u = 0; u < width; ++u) {
        const double ph = std::fmod((c * u + s * v) / period + 1000.0, 1.0);
        img.at(u, v) = static_cast<std::uint8_t>(std::clamp(ph < 0.5 ? lo : hi, 0.0, 255.0));
      }
    return img;
  }
  // kNoise / default: value-noise fBm (4 octaves of bilinearly interpolated lattice noise).
  GrayFImage acc(width, height, 0.0f);
  double amp = 1.0, total = 0.0;
  int cell = 8 << (rng() % 4);
  for (int oct = 0; oct < 4 && cell >= 2; ++oct, cell /= 2, amp *= 0.5) {
    const int gw = width / cell + 2, gh = height / cell + 2;
    std::vector<double> lattice(static_cast<std::size_t>(gw) * gh);
    for (double& x : lattice) x = U(rng);
    for (int v = 0; v < height; ++v)
      for (int u = 0; u < width; ++u) {
        const double fx = static_cast<double>(u) / cell, fy = static_cast<double>(v) / cell;
        const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
        const double ax = fx - ix, ay = fy - iy;
        auto L = [&](int x, int y) { return lattice[static_cast<std::size_t>(y) * gw + x]; };
        const double val = (1 - ay) * ((1 - ax) * L(ix, iy) + ax * L(ix + 1, iy)) +
                           ay * ((1 - ax) * L(ix, iy + 1) + ax * L(ix + 1, iy + 1));
        acc.at(u, v) += static_cast<float>(amp * val);
      }
    total += amp;
  }
  const double lo = 20 + 80 * U(rng), range = 60 + 150 * U(rng);
  for (std::size_t i = 0; i < acc.pixels.size(); ++i)
    img.pixels[i] = static_cast<std::uint8_t>(
        std::clamp(lo + range * static_cast<double>(acc.pixels[i]) / total, 0.0, 255.0));
  return img;
}

Gray8Image photoBackground(const Gray8Image& photo, int width, int height, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  Gray8Image img(width, height);
  // Scale so that the crop covers the frame: 0.5..1.0 of the largest possible crop.
  const double max_scale = std::min(static_cast<double>(photo.width) / width,
                                    static_cast<double>(photo.height) / height);
  const double scale = max_scale * (0.5 + 0.5 * U(rng));
  const double cw = width * scale, ch = height * scale;
  const double ox = U(rng) * (photo.width - cw), oy = U(rng) * (photo.height - ch);
  const bool flip = U(rng) < 0.5;
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      const int uu = flip ? width - 1 - u : u;
      const double x = std::clamp(ox + (uu + 0.5) * scale - 0.5, 0.0, photo.width - 1.0);
      const double y = std::clamp(oy + (v + 0.5) * scale - 0.5, 0.0, photo.height - 1.0);
      const int ix = std::min(static_cast<int>(x), photo.width - 2 < 0 ? 0 : photo.width - 2);
      const int iy = std::min(static_cast<int>(y), photo.height - 2 < 0 ? 0 : photo.height - 2);
      const double ax = x - ix, ay = y - iy;
      const int ix1 = std::min(ix + 1, photo.width - 1), iy1 = std::min(iy + 1, photo.height - 1);
      const double val = (1 - ay) * ((1 - ax) * photo.at(ix, iy) + ax * photo.at(ix1, iy)) +
                         ay * ((1 - ax) * photo.at(ix, iy1) + ax * photo.at(ix1, iy1));
      img.at(u, v) = static_cast<std::uint8_t>(std::clamp(std::lround(val), 0L, 255L));
    }
  return img;
}

std::vector<std::string> opencvDocPhotos(const std::string& dir) {
  std::vector<std::string> out;
  DIR* d = opendir(dir.c_str());
  if (d == nullptr) return out;
  while (dirent* e = readdir(d)) {
    const std::string name = e->d_name;
    if (name.size() > 4 && (name.compare(name.size() - 4, 4, ".jpg") == 0 ||
                            name.compare(name.size() - 4, 4, ".png") == 0))
      out.push_back(dir + "/" + name);
  }
  closedir(d);
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace signloc::sim
