#include "signloc/sim/sign_frame_renderer.hpp"

#include <algorithm>
#include <vector>

#include "signloc/sim/renderer.hpp"

namespace signloc::sim {

bool SignFrameRenderer::render(const FrameRequest& request, MutableGrayView out,
                               std::string* error) {
  const CameraIntrinsics& c = request.camera;
  if (out.width != c.width || out.height != c.height) {
    if (error) *error = "output image size differs from the camera's";
    return false;
  }
  Gray8Image a(c.width, c.height, level_);
  Gray8Image b;
  std::vector<const SignInCamera*> order;
  for (const SignInCamera& s : request.signs) order.push_back(&s);
  std::sort(order.begin(), order.end(), [](const SignInCamera* x, const SignInCamera* y) {
    return x->distance_m > y->distance_m;
  });
  RenderParams p;
  p.camera.width = c.width;
  p.camera.height = c.height;
  p.camera.fx = c.fx;
  p.camera.fy = c.fy;
  p.camera.cx = c.cx;
  p.camera.cy = c.cy;
  p.camera.k1 = c.distortion[0];
  p.camera.k2 = c.distortion[1];
  p.camera.p1 = c.distortion[2];
  p.camera.p2 = c.distortion[3];
  p.camera.k3 = c.distortion[4];
  p.supersample = 3;
  for (std::size_t i = 0; i < order.size(); ++i) {
    p.R = order[i]->R_cam_sign;
    p.t = order[i]->t_cam_sign_m;
    // Noise only on the last pass (once per frame).
    p.noise_sigma = (i + 1 == order.size()) ? noise_sigma_ : 0.0;
    p.seed = request.noise_seed + 1;
    renderSign(spec_, p, a, b);
    std::swap(a, b);
  }
  if (order.empty() && noise_sigma_ > 0.0) {
    // No sign: still a noisy frame (renderSign adds the noise; an off-screen sign draws nothing).
    p.R = Eigen::Matrix3d::Identity();
    p.t = Eigen::Vector3d(0.0, 0.0, -10.0);  // behind the camera: nothing drawn
    p.noise_sigma = noise_sigma_;
    p.seed = request.noise_seed + 1;
    renderSign(spec_, p, a, b);
    std::swap(a, b);
  }
  for (int v = 0; v < c.height; ++v)
    std::copy(a.pixels.begin() + static_cast<std::ptrdiff_t>(v) * c.width,
              a.pixels.begin() + static_cast<std::ptrdiff_t>(v + 1) * c.width, out.row(v));
  return true;
}

}  // namespace signloc::sim
