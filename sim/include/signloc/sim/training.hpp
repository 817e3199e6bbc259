// Training set and training of the "centre of the E" perceptron (paper §3.1) from rendered
// scenes. Deterministic for a seed (one thread, fixed operation order).
//
// Labels: a SIFT keypoint is POSITIVE when, mapped into the sign frame with the true pose, it
// lies on the E's middle arm (x in [-w/2, -w/2 + middle arm], |y| <= 0.75 stroke) at the scale of
// the arm (keypoint sigma within [h/24, h/8], h = E height in pixels): on renders that is the
// stable "centre of the E" keypoint (sigma ~ h/14, 0.06 h from the box centre, on the ink).
// Also POSITIVE: the keypoint of the whole E as one blob (within a quarter of the box around its
// centre, sigma within [h/3, h]; sigma ~ h/1.5) - for E below ~20 px it is the only one.
// Other keypoints inside the E's bounding box are ignored (not used either way: the verifier
// works from any seed on the ink); all keypoints outside it, and every keypoint of sign-free
// frames, are NEGATIVE (a random subset per frame).
#pragma once

#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "signloc/detector/perceptron.hpp"
#include "signloc/detector/sign_spec.hpp"
#include "signloc/features/sift.hpp"
#include "signloc/sim/scenes.hpp"

namespace signloc::sim {

struct TrainingSample {
  std::array<std::uint8_t, limits::kDescriptorLength> descriptor{};
  bool positive = false;
};

enum class KeypointLabel { kPositive, kNegative, kIgnore };
KeypointLabel labelKeypoint(const SignSpec& spec, const GroundTruth& gt, const SimCamera& camera,
                            const Keypoint& kp);

/// Camera defects drawn for the degraded sign frames of a training set (its own RNG stream):
/// motion blur of a turning or driving robot (mostly horizontal or vertical), under-exposure,
/// defocus. The E-centre keypoint's descriptor changes with each (docs/camera-defects.md).
struct TrainingDegradations {
  int frames = 0;                   ///< degraded sign frames, after the sharp ones
  double motion_min_px = 2.0;       ///< blur length, uniform in [min, max] px
  double motion_max_px = 11.0;
  double axis_probability = 0.7;    ///< blur along the image rows or columns (half each)
  double gain_probability = 0.4;    ///< under-exposed: gain uniform in [gain_min, 0.7]
  double gain_min = 0.3;
  double defocus_probability = 0.3; ///< defocus disc radius uniform in [0, defocus_max_px]
  double defocus_max_px = 1.5;
};

struct TrainingOptions {
  int sign_frames = 1500;       ///< rendered frames with a sign
  /// Degraded sign frames (motion blur, gain, defocus), added to the sharp ones (none in the
  /// shipped weights: docs/camera-defects.md, "Tried").
  TrainingDegradations degraded{};
  int background_frames = 300;  ///< sign-free frames (negatives only)
  int negatives_per_frame = 40;
  int epochs = 40;
  double learning_rate = 0.05;
  double l2 = 1e-4;
  std::uint64_t seed = 1;
};

/// Renders scenes and collects labelled descriptors: `sign_frames` as sampled, then
/// `degraded.frames` sign frames with the defects of `degraded`, then `background_frames`.
std::vector<TrainingSample> collectSamples(const SignSpec& spec, SceneSampler& sampler,
                                           SiftDetector& sift, KeypointVector& scratch,
                                           int sign_frames, int background_frames,
                                           int negatives_per_frame, std::uint64_t seed,
                                           const TrainingDegradations& degraded = {});

/// Applies one draw of `d`'s defects to `p` (motion blur always; gain, defocus by chance).
void degradeRenderParams(const TrainingDegradations& d, std::mt19937_64& rng, RenderParams& p);

/// Class-balanced logistic-loss SGD on the perceptron (score = w . d/255 + b, decision > 0).
Perceptron trainPerceptron(const std::vector<TrainingSample>& samples, int epochs,
                           double learning_rate, double l2, std::uint64_t seed);

struct ClassifierFigures {
  std::uint64_t tp = 0, fp = 0, tn = 0, fn = 0;
  double precision() const {
    return tp + fp ? static_cast<double>(tp) / static_cast<double>(tp + fp) : 0.0;
  }
  double recall() const {
    return tp + fn ? static_cast<double>(tp) / static_cast<double>(tp + fn) : 0.0;
  }
};
ClassifierFigures evaluateClassifier(const Perceptron& p,
                                     const std::vector<TrainingSample>& samples);

}  // namespace signloc::sim
