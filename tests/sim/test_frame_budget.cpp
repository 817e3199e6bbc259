// The detector's frame budget (DetectorConfig::frame_budget_ms) on the worst-case clutter frame:
// bounded work per stage, counted (not timed), with what was skipped reported; unchanged
// detections on a normal frame; the configuration's checks.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <string>

#include "alloc_counter.hpp"
#include "shipped_detector_inputs.hpp"
#include "signloc/detector/detector.hpp"
#include "signloc/sim/clutter_frame.hpp"
#include "signloc/sim/renderer.hpp"

using namespace signloc;

namespace {

using Found = FixedVector<Detection, limits::kMaxDetectionsPerFrame>;

using Inputs = test::ShippedDetectorInputs;

const sim::Gray8Image& clutter() {
  static const sim::Gray8Image img = sim::clutterFrame(sim::ClutterFrameParams{});
  return img;
}

// A clock that advances 1 ms per reading: deadlines pass after a known number of readings.
std::int64_t g_fake_ns = 0;
std::int64_t fakeClock() noexcept { return g_fake_ns += 1000000; }

}  // namespace

TEST(FrameBudget, ClutterFrameIsWorstCaseAndTheBudgetBoundsEachStage) {
  Inputs in;
  auto free_det = std::make_unique<Detector>();
  auto det = std::make_unique<Detector>();
  auto found = std::make_unique<Found>();
  DetectorConfig cfg;
  ASSERT_TRUE(free_det->configure(in.spec, DetectorCamera{}, cfg, in.perceptron, nullptr).isOk());
  ASSERT_TRUE(free_det->detect(clutter().view(), *found).isOk());
  const DetectorStats unbounded = free_det->stats();
  // Worst case: far more refined keypoints than K, more candidates than C (before the budget).
  const std::uint32_t refined = unbounded.described + unbounded.prefiltered;
  EXPECT_GT(refined, 2000u);
  EXPECT_GT(unbounded.described, static_cast<std::uint32_t>(cfg.budget_max_described));
  EXPECT_GT(unbounded.verified, static_cast<std::uint32_t>(cfg.budget_max_verified));
  EXPECT_EQ(unbounded.budget_skipped_keypoints + unbounded.budget_skipped_candidates +
                unbounded.budget_skipped_octaves,
            0u);

  cfg.frame_budget_ms = 5.0f;  // no clock (perf == nullptr): the count bounds only
  ASSERT_TRUE(det->configure(in.spec, DetectorCamera{}, cfg, in.perceptron, nullptr).isOk());
  const test::AllocationScope scope;
  ASSERT_TRUE(det->detect(clutter().view(), *found).isOk());
  EXPECT_EQ(scope.allocations(), 0u);
  const DetectorStats& st = det->stats();
  EXPECT_LE(st.described, static_cast<std::uint32_t>(cfg.budget_max_described));
  EXPECT_GT(st.described, static_cast<std::uint32_t>(cfg.budget_max_described) / 2);
  EXPECT_GT(st.budget_skipped_keypoints, 0u);
  // Every refined keypoint is described, rejected by the prefilter or reported as skipped; the
  // prefilter saw at most F of them (the rest were skipped unfiltered, the least promising).
  EXPECT_EQ(st.described + st.budget_skipped_keypoints + st.prefiltered, refined);
  EXPECT_GT(refined, static_cast<std::uint32_t>(cfg.budget_max_filtered));
  EXPECT_LE(st.described + st.prefiltered, static_cast<std::uint32_t>(cfg.budget_max_filtered));
  EXPECT_LE(st.verified, static_cast<std::uint32_t>(cfg.budget_max_verified));
  EXPECT_GT(st.budget_skipped_candidates, 0u);
  EXPECT_EQ(st.budget_skipped_octaves, 0u);
}

TEST(FrameBudget, LateFramesSkipTheCoarsestOctavesAndTheRemainingCandidates) {
  Inputs in;
  auto perf = std::make_unique<PerfRegistry>(&fakeClock);
  auto det = std::make_unique<Detector>();
  auto found = std::make_unique<Found>();
  DetectorConfig cfg;
  cfg.frame_budget_ms = 2.0f;  // the fake clock passes it within the first octave
  ASSERT_TRUE(det->configure(in.spec, DetectorCamera{}, cfg, in.perceptron, perf.get()).isOk());
  ASSERT_TRUE(det->detect(clutter().view(), *found).isOk());
  const DetectorStats& st = det->stats();
  EXPECT_GT(st.budget_skipped_octaves, 0u);
  EXPECT_EQ(st.verified, 0u);  // late before the first verification
  EXPECT_GT(st.budget_skipped_candidates, 0u);
  EXPECT_EQ(found->size(), 0u);
}

TEST(FrameBudget, NormalFrameDetectionsUnchanged) {
  Inputs in;
  sim::RenderParams p;
  p.t = Eigen::Vector3d(0.3, 0.1, 4.0);
  p.R = sim::signRotation(0.4, 0.1, 0.05);
  p.noise_sigma = 2.0;
  std::mt19937_64 rng(3);
  const sim::Gray8Image bg = sim::proceduralBackground(sim::BackgroundKind::kNoise, 640, 480, rng);
  sim::Gray8Image img;
  sim::renderSign(in.spec, p, bg, img);
  auto a = std::make_unique<Detector>();
  auto b = std::make_unique<Detector>();
  auto fa = std::make_unique<Found>();
  auto fb = std::make_unique<Found>();
  DetectorConfig cfg;
  ASSERT_TRUE(a->configure(in.spec, DetectorCamera{}, cfg, in.perceptron, nullptr).isOk());
  cfg.frame_budget_ms = 5.0f;
  ASSERT_TRUE(b->configure(in.spec, DetectorCamera{}, cfg, in.perceptron, nullptr).isOk());
  ASSERT_TRUE(a->detect(img.view(), *fa).isOk());
  ASSERT_TRUE(b->detect(img.view(), *fb).isOk());
  ASSERT_EQ(fa->size(), 1u);
  ASSERT_EQ(fb->size(), 1u);
  for (int k = 0; k < 4; ++k) EXPECT_EQ((*fa)[0].corners[k], (*fb)[0].corners[k]);
  EXPECT_EQ(b->stats().budget_skipped_keypoints + b->stats().budget_skipped_candidates, 0u);
  EXPECT_EQ(a->keypoints().size(), b->keypoints().size());
}

TEST(FrameBudget, BadSettingsAreRejectedByName) {
  Inputs in;
  auto det = std::make_unique<Detector>();
  const auto fails = [&](DetectorConfig c, const char* field) {
    const Status s = det->configure(in.spec, DetectorCamera{}, c, in.perceptron, nullptr);
    EXPECT_FALSE(s.isOk()) << field;
    EXPECT_NE(std::string(s.message()).find(field), std::string::npos) << s.message();
  };
  DetectorConfig c;
  c.frame_budget_ms = -1.0f;
  fails(c, "frame_budget_ms");
  c.frame_budget_ms = std::nanf("");
  fails(c, "frame_budget_ms");
  c = DetectorConfig{};
  c.budget_max_verified = 0;
  fails(c, "budget_max_verified");
  c.budget_max_verified = static_cast<int>(limits::kMaxCandidatesPerFrame) + 1;
  fails(c, "budget_max_verified");
  c = DetectorConfig{};
  c.budget_max_described = 0;
  fails(c, "budget_max_described");
  c = DetectorConfig{};
  c.budget_max_filtered = 0;
  fails(c, "budget_max_filtered");
  c = DetectorConfig{};
  c.budget_sift_share = 0.0f;
  fails(c, "budget_sift_share");
}
