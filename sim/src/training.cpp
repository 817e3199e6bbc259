#include "signloc/sim/training.hpp"

#include <algorithm>
#include <cmath>

namespace signloc::sim {

KeypointLabel labelKeypoint(const SignSpec& spec, const GroundTruth& gt, const SimCamera& camera,
                            const Keypoint& kp) {
  const Eigen::Vector2d xn =
      camera.undistortPixel(Eigen::Vector2d(static_cast<double>(kp.u), static_cast<double>(kp.v)));
  const Eigen::Vector3d d(xn.x(), xn.y(), 1.0);
  const Eigen::Vector3d n = gt.R.col(2);
  const double denom = n.dot(d);
  if (std::fabs(denom) < 1e-12) return KeypointLabel::kNegative;
  const double lambda = n.dot(gt.t) / denom;
  if (lambda <= 0.0) return KeypointLabel::kNegative;
  const Eigen::Vector3d X = gt.R.transpose() * (lambda * d - gt.t);
  const double hw = 0.5 * spec.e_width_m, hh = 0.5 * spec.e_height_m;
  const double margin = 0.25 * spec.stroke_m;
  if (X.x() < -hw - margin || X.x() > hw + margin || X.y() < -hh - margin || X.y() > hh + margin)
    return KeypointLabel::kNegative;
  const double h = gt.e_height_px;
  const double s = static_cast<double>(kp.scale);
  const bool on_arm = X.x() >= -hw && X.x() <= -hw + spec.middle_arm_length_m &&
                      std::fabs(X.y()) <= 0.75 * spec.stroke_m;
  if (on_arm && s >= h / 24.0 && s <= h / 8.0) return KeypointLabel::kPositive;
  // The whole E as one blob (the only "centre" keypoint of small signs, whose arms are below
  // SIFT's finest scale): near the box centre, sigma within [h/3, h].
  const bool near_centre =
      std::fabs(X.x()) <= 0.25 * spec.e_width_m && std::fabs(X.y()) <= 0.25 * spec.e_height_m;
  if (near_centre && s >= h / 3.0 && s <= h) return KeypointLabel::kPositive;
  return KeypointLabel::kIgnore;
}

void degradeRenderParams(const TrainingDegradations& d, std::mt19937_64& rng, RenderParams& p) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  p.motion_length_px = d.motion_min_px + (d.motion_max_px - d.motion_min_px) * U(rng);
  const double axis = U(rng);
  p.motion_angle_rad = axis < 0.5 * d.axis_probability ? 0.0
                       : axis < d.axis_probability     ? 0.5 * M_PI
                                                       : M_PI * U(rng);
  if (U(rng) < d.gain_probability) {
    p.gain = d.gain_min + (0.7 - d.gain_min) * U(rng);
    p.offset = 0.0;
  }
  if (U(rng) < d.defocus_probability) p.defocus_radius_px = d.defocus_max_px * U(rng);
}

std::vector<TrainingSample> collectSamples(const SignSpec& spec, SceneSampler& sampler,
                                           SiftDetector& sift, KeypointVector& kps, int sign_frames,
                                           int background_frames, int negatives_per_frame,
                                           std::uint64_t seed, const TrainingDegradations& degraded) {
  std::vector<TrainingSample> out;
  std::mt19937_64 rng(seed);
  std::mt19937_64 defect_rng(seed ^ 0xDEFEC7ull);
  auto addNegatives = [&](const std::vector<std::size_t>& idx) {
    const std::size_t n = idx.size();
    const std::size_t k = std::min<std::size_t>(n, static_cast<std::size_t>(negatives_per_frame));
    std::vector<std::size_t> pool = idx;
    for (std::size_t i = 0; i < k; ++i) {  // partial Fisher-Yates, own (portable) draw
      const std::size_t j = i + static_cast<std::size_t>(rng() % (n - i));
      std::swap(pool[i], pool[j]);
      TrainingSample s;
      s.descriptor = kps[pool[i]].descriptor;
      s.positive = false;
      out.push_back(s);
    }
  };
  const int with_sign_frames = sign_frames + std::max(0, degraded.frames);
  for (int f = 0; f < with_sign_frames + background_frames; ++f) {
    const bool with_sign = f < with_sign_frames;
    Scene scene = with_sign ? sampler.next() : sampler.nextBackground();
    if (with_sign && f >= sign_frames) degradeRenderParams(degraded, defect_rng, scene.params);
    Gray8Image img;
    const GroundTruth gt = renderSign(spec, scene.params, scene.background, img);
    if (!sift.detect(img.view(), kps)) continue;
    std::vector<std::size_t> negatives;
    for (std::size_t i = 0; i < kps.size(); ++i) {
      const KeypointLabel l = with_sign ? labelKeypoint(spec, gt, scene.params.camera, kps[i])
                                        : KeypointLabel::kNegative;
      if (l == KeypointLabel::kPositive) {
        TrainingSample s;
        s.descriptor = kps[i].descriptor;
        s.positive = true;
        out.push_back(s);
      } else if (l == KeypointLabel::kNegative) {
        negatives.push_back(i);
      }
    }
    addNegatives(negatives);
  }
  return out;
}

Perceptron trainPerceptron(const std::vector<TrainingSample>& samples, int epochs,
                           double learning_rate, double l2, std::uint64_t seed) {
  std::array<double, Perceptron::kDim> w{};
  double b = 0.0;
  std::size_t n_pos = 0;
  for (const TrainingSample& s : samples) n_pos += s.positive ? 1 : 0;
  const std::size_t n_neg = samples.size() - n_pos;
  if (n_pos == 0 || n_neg == 0) return Perceptron{};
  // Class weights: each class contributes half of the loss.
  const double w_pos = 0.5 * static_cast<double>(samples.size()) / static_cast<double>(n_pos);
  const double w_neg = 0.5 * static_cast<double>(samples.size()) / static_cast<double>(n_neg);
  std::vector<std::size_t> order(samples.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::mt19937_64 rng(seed);
  for (int e = 0; e < epochs; ++e) {
    for (std::size_t i = order.size(); i > 1; --i) {
      const std::size_t j = static_cast<std::size_t>(rng() % i);
      std::swap(order[i - 1], order[j]);
    }
    const double lr = learning_rate / (1.0 + 0.2 * e);
    for (std::size_t idx : order) {
      const TrainingSample& s = samples[idx];
      double z = b;
      for (std::size_t k = 0; k < Perceptron::kDim; ++k) z += w[k] * (s.descriptor[k] / 255.0);
      const double y = s.positive ? 1.0 : 0.0;
      const double p = 1.0 / (1.0 + std::exp(-z));
      const double g = (p - y) * (s.positive ? w_pos : w_neg);
      for (std::size_t k = 0; k < Perceptron::kDim; ++k)
        w[k] -= lr * (g * (s.descriptor[k] / 255.0) + l2 * w[k]);
      b -= lr * g;
    }
  }
  Perceptron out;
  for (std::size_t k = 0; k < Perceptron::kDim; ++k) out.weights[k] = static_cast<float>(w[k]);
  out.bias = static_cast<float>(b);
  return out;
}

ClassifierFigures evaluateClassifier(const Perceptron& p,
                                     const std::vector<TrainingSample>& samples) {
  ClassifierFigures f;
  for (const TrainingSample& s : samples) {
    const bool yes = p.score(s.descriptor) > 0.0f;
    if (s.positive) {
      yes ? ++f.tp : ++f.fn;
    } else {
      yes ? ++f.fp : ++f.tn;
    }
  }
  return f;
}

}  // namespace signloc::sim
