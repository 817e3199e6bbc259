// `signloc train` — builds a training set from rendered scenes and trains the "centre of the E"
// perceptron (paper §3.1); writes a versioned, checksummed weights file and prints precision /
// recall on a held-out rendered set (different seed). The shipped data/detector/perceptron.txt
// is reproduced exactly by:
//   signloc train -o data/detector/perceptron.txt        (defaults: --seed 1 --frames 1500 ...)
#include <cstdio>
#include <memory>
#include <string>

#include "signloc/detector/detector.hpp"
#include "signloc/features/sift.hpp"
#include "signloc/platform/perceptron_file.hpp"
#include "signloc/platform/sign_spec_file.hpp"
#include "signloc/sim/training.hpp"
#include "tool.hpp"

namespace signloc::tool {

namespace {

struct TrainArgs {
  std::string output = "perceptron.txt";
  std::string spec = kSourceDirSignSpec;
  std::string photos_dir = "/usr/share/doc/opencv-doc/examples/data";
  sim::TrainingOptions opt;
  int test_frames = 300;
};

int runTrain(const TrainArgs& a) {
  const auto spec = platform::readSignSpecFile(a.spec);
  if (!spec.ok) {
    std::fprintf(stderr, "signloc train: %s\n", spec.error.c_str());
    return kExitBadInput;
  }
  const auto photos = sim::opencvDocPhotos(a.photos_dir);
  // Held-out split by photo: even-indexed photos train, odd-indexed test (plus procedural).
  std::vector<std::string> train_photos, test_photos;
  for (std::size_t i = 0; i < photos.size(); ++i)
    (i % 2 == 0 ? train_photos : test_photos).push_back(photos[i]);
  std::fprintf(stderr, "signloc train: %zu train photos, %zu test photos from %s\n",
               train_photos.size(), test_photos.size(), a.photos_dir.c_str());
  sim::SimCamera cam;
  sim::SceneRanges ranges;
  // The detector's SIFT settings: train on the keypoints the detector will classify.
  auto sift = std::make_unique<SiftDetector>(DetectorConfig{}.sift);
  auto kps = std::make_unique<KeypointVector>();
  sim::SceneSampler train_sampler(cam, ranges, train_photos, a.opt.seed);
  const auto train =
      sim::collectSamples(spec.spec, train_sampler, *sift, *kps, a.opt.sign_frames,
                          a.opt.background_frames, a.opt.negatives_per_frame, a.opt.seed + 1,
                          a.opt.degraded);
  std::size_t pos = 0;
  for (const auto& s : train) pos += s.positive ? 1 : 0;
  std::fprintf(stderr, "signloc train: %zu samples (%zu positive)\n", train.size(), pos);
  const Perceptron p =
      sim::trainPerceptron(train, a.opt.epochs, a.opt.learning_rate, a.opt.l2, a.opt.seed + 2);
  const auto ftrain = sim::evaluateClassifier(p, train);
  sim::SceneSampler test_sampler(cam, ranges, test_photos, a.opt.seed + 1000);
  // The held-out set degrades the same share of its sign frames.
  sim::TrainingDegradations test_degraded = a.opt.degraded;
  test_degraded.frames = static_cast<int>(static_cast<long long>(a.test_frames) *
                                          a.opt.degraded.frames / a.opt.sign_frames);
  const auto test =
      sim::collectSamples(spec.spec, test_sampler, *sift, *kps, a.test_frames, a.test_frames / 5,
                          a.opt.negatives_per_frame, a.opt.seed + 1001, test_degraded);
  const auto ftest = sim::evaluateClassifier(p, test);
  char degraded_arg[48] = "";  // named only when used: the shipped file's command stays as is
  if (a.opt.degraded.frames > 0)
    std::snprintf(degraded_arg, sizeof degraded_arg, " --degraded-frames %d", a.opt.degraded.frames);
  char comment[512];
  std::snprintf(comment, sizeof comment,
                "signloc train --seed %llu --frames %d%s --background-frames %d --negatives %d "
                "--epochs %d\ntrain: %zu samples, precision %.4f recall %.4f\n"
                "held-out: precision %.4f recall %.4f",
                static_cast<unsigned long long>(a.opt.seed), a.opt.sign_frames, degraded_arg,
                a.opt.background_frames, a.opt.negatives_per_frame, a.opt.epochs, train.size(),
                ftrain.precision(), ftrain.recall(), ftest.precision(), ftest.recall());
  std::string error;
  if (!platform::writePerceptronFile(a.output, p, comment, error)) {
    std::fprintf(stderr, "signloc train: %s\n", error.c_str());
    return kExitFailure;
  }
  std::printf("train    precision %.4f recall %.4f (tp %llu fp %llu fn %llu tn %llu)\n",
              ftrain.precision(), ftrain.recall(), static_cast<unsigned long long>(ftrain.tp),
              static_cast<unsigned long long>(ftrain.fp),
              static_cast<unsigned long long>(ftrain.fn),
              static_cast<unsigned long long>(ftrain.tn));
  std::printf("held-out precision %.4f recall %.4f (tp %llu fp %llu fn %llu tn %llu)\n",
              ftest.precision(), ftest.recall(), static_cast<unsigned long long>(ftest.tp),
              static_cast<unsigned long long>(ftest.fp), static_cast<unsigned long long>(ftest.fn),
              static_cast<unsigned long long>(ftest.tn));
  std::printf("wrote %s\n", a.output.c_str());
  return kExitOk;
}

}  // namespace

void registerTrainCommand(CLI::App& app, ToolContext& ctx) {
  auto* cmd = app.add_subcommand("train", "Train the E-centre perceptron on rendered scenes");
  static TrainArgs a;
  cmd->add_option("-o,--output", a.output, "Weights file to write");
  cmd->add_option("--sign", a.spec, "Sign spec YAML");
  cmd->add_option("--photos", a.photos_dir, "Directory of background photos (opencv-doc)");
  cmd->add_option("--seed", a.opt.seed, "Seed");
  cmd->add_option("--frames", a.opt.sign_frames, "Rendered frames with a sign")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--degraded-frames", a.opt.degraded.frames,
                  "Extra sign frames with motion blur, under-exposure, defocus")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--background-frames", a.opt.background_frames, "Sign-free frames")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--negatives", a.opt.negatives_per_frame, "Negatives kept per frame")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--epochs", a.opt.epochs, "SGD epochs")->check(CLI::PositiveNumber);
  cmd->add_option("--test-frames", a.test_frames, "Held-out frames for the report")
      ->check(CLI::PositiveNumber);
  cmd->callback([&ctx] { ctx.exit_code = runTrain(a); });
}

}  // namespace signloc::tool
