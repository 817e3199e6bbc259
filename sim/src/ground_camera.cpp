// Procedural ground textures and the ground camera's renderer (see ground_camera.hpp).
//
// Texture statistics (gray levels at 1 mm; the camera's pixel is ~1.7 mm):
//   asphalt  dark (mean ~95), strong mm-scale grain from the aggregate, bright stones 1-3 mm
//   concrete light (mean ~150), weak fine grain, cm-scale cloudiness, small dark pores
//   paving   128 x 64 mm blocks with dark 6 mm joints, a tone per block, fine grain
//   grass    dark (mean ~70), long thin blades of random orientation, high contrast
#include "signloc/sim/ground_camera.hpp"

#include <algorithm>
#include <cmath>

#include "signloc/math/rng.hpp"

namespace signloc::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

/// A 64-bit hash of x: one splitmix64 step from state x (core's generator seeding).
std::uint64_t mix(std::uint64_t x) { return splitmix64(x); }

/// Small deterministic generator (splitmix64): uniform [0, 1) and Gaussian draws.
class Draw {
 public:
  explicit Draw(std::uint64_t seed) : s_(seed) {}
  double uniform() { return static_cast<double>(mix(s_++) >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double gaussian() {
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * uniform());
  }

 private:
  std::uint64_t s_;
};

/// Periodic value noise in [-1, 1] on a side x side tile with lattice cells of `cell` texels.
void addNoise(std::vector<float>* tile, int side, int cell, double amplitude, std::uint64_t seed) {
  const int n = side / cell;
  std::vector<double> lattice(static_cast<std::size_t>(n) * n);
  for (std::size_t i = 0; i < lattice.size(); ++i)
    lattice[i] = 2.0 * (static_cast<double>(mix(seed ^ mix(i)) >> 11) / 9007199254740992.0) - 1.0;
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) {
      const double fx = (x + 0.5) / cell - 0.5, fy = (y + 0.5) / cell - 0.5;
      const int x0 = static_cast<int>(std::floor(fx)), y0 = static_cast<int>(std::floor(fy));
      double tx = fx - x0, ty = fy - y0;
      tx = tx * tx * (3.0 - 2.0 * tx);  // smoothstep: no lattice-aligned creases
      ty = ty * ty * (3.0 - 2.0 * ty);
      const auto at = [&](int i, int j) {
        return lattice[static_cast<std::size_t>(((j % n) + n) % n) * n + ((i % n) + n) % n];
      };
      const double v = (at(x0, y0) * (1 - tx) + at(x0 + 1, y0) * tx) * (1 - ty) +
                       (at(x0, y0 + 1) * (1 - tx) + at(x0 + 1, y0 + 1) * tx) * ty;
      (*tile)[static_cast<std::size_t>(y) * side + x] += static_cast<float>(amplitude * v);
    }
}

/// Adds `delta` to the texels within `radius` of (cx, cy), wrapping around the tile.
void addDisc(std::vector<float>* tile, int side, double cx, double cy, double radius, double delta) {
  const int r = static_cast<int>(std::ceil(radius));
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx) {
      if (dx * dx + dy * dy > radius * radius) continue;
      const int x = ((static_cast<int>(cx) + dx) % side + side) % side;
      const int y = ((static_cast<int>(cy) + dy) % side + side) % side;
      (*tile)[static_cast<std::size_t>(y) * side + x] += static_cast<float>(delta);
    }
}

}  // namespace

bool GroundTexture::build(const std::string& surface, std::uint64_t seed, std::string* error) {
  fine_.assign(static_cast<std::size_t>(kSide) * kSide, 0.0f);
  coarse_.assign(static_cast<std::size_t>(kCoarseSide) * kCoarseSide, 1.0f);
  Draw draw(mix(seed ^ 0x67726F756E64ull));
  const auto fill = [&](float base) { std::fill(fine_.begin(), fine_.end(), base); };
  if (surface == "asphalt") {
    fill(95.0f);
    addNoise(&fine_, kSide, 2, 24.0, draw.uniform() * 1e18);
    addNoise(&fine_, kSide, 4, 14.0, draw.uniform() * 1e18);
    addNoise(&fine_, kSide, 32, 8.0, draw.uniform() * 1e18);
    for (int i = 0; i < 25000; ++i)
      addDisc(&fine_, kSide, draw.uniform(0, kSide), draw.uniform(0, kSide), draw.uniform(1.0, 3.0),
              draw.uniform(35.0, 80.0));
  } else if (surface == "concrete") {
    fill(150.0f);
    addNoise(&fine_, kSide, 2, 7.0, draw.uniform() * 1e18);
    addNoise(&fine_, kSide, 8, 10.0, draw.uniform() * 1e18);
    addNoise(&fine_, kSide, 64, 12.0, draw.uniform() * 1e18);
    for (int i = 0; i < 6000; ++i)
      addDisc(&fine_, kSide, draw.uniform(0, kSide), draw.uniform(0, kSide), draw.uniform(0.5, 1.5),
              -draw.uniform(30.0, 60.0));
  } else if (surface == "paving") {
    fill(0.0f);
    constexpr int kBlockW = 128, kBlockH = 64, kJoint = 6;
    for (int y = 0; y < kSide; ++y) {
      const int row = y / kBlockH;
      for (int x = 0; x < kSide; ++x) {
        const int xs = (x + (row % 2) * kBlockW / 2) % kSide;  // running bond
        const int col = xs / kBlockW;
        const bool joint = xs % kBlockW < kJoint || y % kBlockH < kJoint;
        const double tone = 2.0 * (static_cast<double>(mix(seed + 977 * row + col) >> 11) /
                                   9007199254740992.0) - 1.0;
        fine_[static_cast<std::size_t>(y) * kSide + x] =
            static_cast<float>(joint ? 70.0 : 135.0 + 20.0 * tone);
      }
    }
    addNoise(&fine_, kSide, 2, 9.0, draw.uniform() * 1e18);
    addNoise(&fine_, kSide, 8, 10.0, draw.uniform() * 1e18);
  } else if (surface == "grass") {
    fill(70.0f);
    addNoise(&fine_, kSide, 16, 15.0, draw.uniform() * 1e18);
    for (int i = 0; i < 40000; ++i) {
      const double x = draw.uniform(0, kSide), y = draw.uniform(0, kSide);
      const double a = draw.uniform(0.0, kPi), len = draw.uniform(10.0, 30.0);
      const double tone = draw.uniform(-45.0, 55.0) * 0.25;
      for (double s = 0.0; s < len; s += 0.7)
        addDisc(&fine_, kSide, x + s * std::cos(a), y + s * std::sin(a), 0.6, tone);
    }
  } else {
    *error = "ground_camera.surface: '" + surface +
             "' is not one of asphalt, concrete, paving, grass";
    return false;
  }
  // Coarse albedo modulation (stains, wear): +-15 % over ~0.1-0.5 m.
  std::vector<float> c(coarse_.size(), 0.0f);
  addNoise(&c, kCoarseSide, 4, 0.10, draw.uniform() * 1e18);
  addNoise(&c, kCoarseSide, 16, 0.08, draw.uniform() * 1e18);
  for (std::size_t i = 0; i < c.size(); ++i) coarse_[i] = 1.0f + c[i];
  for (float& v : fine_) v = std::clamp(v, 0.0f, 255.0f);
  return true;
}

double GroundTexture::gray(double x_m, double y_m) const {
  const auto bilinear = [](const std::vector<float>& t, int side, double x, double y) {
    const double fx = std::floor(x), fy = std::floor(y);
    const double tx = x - fx, ty = y - fy;
    const auto wrap = [side](double v) {
      const long long i = static_cast<long long>(v) % side;
      return static_cast<std::size_t>(i < 0 ? i + side : i);
    };
    const std::size_t x0 = wrap(fx), x1 = wrap(fx + 1), y0 = wrap(fy), y1 = wrap(fy + 1);
    const auto s = static_cast<std::size_t>(side);
    const auto at = [&](std::size_t j, std::size_t i) { return static_cast<double>(t[j * s + i]); };
    return (at(y0, x0) * (1 - tx) + at(y0, x1) * tx) * (1 - ty) +
           (at(y1, x0) * (1 - tx) + at(y1, x1) * tx) * ty;
  };
  return bilinear(fine_, kSide, x_m / kTexel_m, y_m / kTexel_m) *
         bilinear(coarse_, kCoarseSide, x_m / kCoarseTexel_m, y_m / kCoarseTexel_m);
}

void renderGroundFrame(const GroundCameraSpec& spec, const GroundTexture& texture,
                       const GroundFrameSample& sample, std::uint64_t noise_seed,
                       MutableGrayView out) {
  Draw noise(noise_seed);
  const double h = sample.height_m;
  const double cy = std::cos(spec.yaw_rad), sy = std::sin(spec.yaw_rad);
  const double n = static_cast<double>(std::max<std::size_t>(1, sample.exposure_poses.size()));
  std::vector<double> pc, ps;  // each exposure pose's heading, as cos / sin
  for (const Pose2& p : sample.exposure_poses) {
    pc.push_back(std::cos(p.yaw_rad));
    ps.push_back(std::sin(p.yaw_rad));
  }
  for (int v = 0; v < out.height; ++v) {
    std::uint8_t* row = out.row(v);
    for (int u = 0; u < out.width; ++u) {
      // Ground point in {R}: forward / left of the optical centre (see the header's frames).
      const double qf = -(v - spec.cy) * h / spec.fy, ql = -(u - spec.cx) * h / spec.fx;
      const double rx = spec.x_m + cy * qf - sy * ql, ry = spec.y_m + sy * qf + cy * ql;
      double sum = 0.0;
      for (std::size_t k = 0; k < sample.exposure_poses.size(); ++k) {
        const Pose2& p = sample.exposure_poses[k];
        sum += texture.gray(p.x_m + pc[k] * rx - ps[k] * ry, p.y_m + ps[k] * rx + pc[k] * ry);
      }
      const double g = sample.gain * sum / n + spec.noise_sigma * noise.gaussian();
      row[u] = static_cast<std::uint8_t>(std::lround(std::clamp(g, 0.0, 255.0)));
    }
  }
}

}  // namespace signloc::sim
