// The detector's frame budget (DetectorConfig::frame_budget_ms) on the worst-case clutter frame:
// bounded work per stage, counted (not timed), with what was skipped reported; unchanged
// detections on a normal frame; the configuration's checks.
#include <gtest/gtest.h>

#include <array>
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
// A clock that advances 1 us per reading: every reading is a unit of work, so the detector's
// time is deterministic and a step's cost is its readings (the stages' PerfScopes, the gate's).
std::int64_t g_tick_ns = 0;
std::int64_t tickClock() noexcept { return g_tick_ns += 1000; }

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

// A normal frame: one sign at 4 m on a noise background.
sim::Gray8Image normalFrame(const SignSpec& spec) {
  sim::RenderParams p;
  p.t = Eigen::Vector3d(0.3, 0.1, 4.0);
  p.R = sim::signRotation(0.4, 0.1, 0.05);
  p.noise_sigma = 2.0;
  std::mt19937_64 rng(3);
  const sim::Gray8Image bg = sim::proceduralBackground(sim::BackgroundKind::kNoise, 640, 480, rng);
  sim::Gray8Image img;
  sim::renderSign(spec, p, bg, img);
  return img;
}

TEST(FrameBudget, NormalFrameDetectionsUnchanged) {
  Inputs in;
  const sim::Gray8Image img = normalFrame(in.spec);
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

TEST(FrameBudget, VerificationStepsEndBeforeTheDeadlineAtTheirMeasuredCost) {
  Inputs in;
  auto perf_free = std::make_unique<PerfRegistry>(&tickClock);
  auto perf = std::make_unique<PerfRegistry>(&tickClock);
  auto free_det = std::make_unique<Detector>();
  auto det = std::make_unique<Detector>();
  auto found = std::make_unique<Found>();
  DetectorConfig cfg;
  cfg.budget_max_verified = static_cast<int>(limits::kMaxCandidatesPerFrame);  // time binds
  cfg.budget_sift_share = 1.0f;
  cfg.frame_budget_ms = 1e6f;  // never reached: every candidate verified
  ASSERT_TRUE(free_det->configure(in.spec, DetectorCamera{}, cfg, in.perceptron, perf_free.get())
                  .isOk());
  const auto elapsed_ns = [&](Detector& d) {
    const std::int64_t t0 = tickClock();
    EXPECT_TRUE(d.detect(clutter().view(), *found).isOk());
    return tickClock() - t0;
  };
  const std::int64_t full_ns = elapsed_ns(*free_det);
  const std::uint32_t all_verified = free_det->stats().verified;
  ASSERT_GT(all_verified, 10u);
  const PerfCounter* sift = perf_free->find("detector.sift");
  ASSERT_NE(sift, nullptr);
  std::array<std::int64_t, PerfCounter::kWindow> scratch;
  const std::int64_t sift_ns = sift->stats(scratch).max_ns;  // the same readings in each frame
  ASSERT_LT(sift_ns, full_ns);

  // A deadline halfway through the verifications: the steps stop before it, less the reserve.
  const std::int64_t budget_ns = sift_ns + (full_ns - sift_ns) / 2;
  cfg.frame_budget_ms = static_cast<float>(1e-6 * static_cast<double>(budget_ns));
  cfg.budget_reserve_ms = 0.01f;  // 10 readings: the tail of detect() after the last step
  ASSERT_TRUE(det->configure(in.spec, DetectorCamera{}, cfg, in.perceptron, perf.get()).isOk());
  for (int frame = 0; frame < 2; ++frame) {  // the first frame measures the steps' cost
    const std::int64_t ns = elapsed_ns(*det);
    const DetectorStats& st = det->stats();
    EXPECT_GT(st.verified, 0u);
    EXPECT_LT(st.verified, all_verified);
    EXPECT_EQ(st.candidates, free_det->stats().candidates);  // the same keypoints
    EXPECT_GT(st.budget_skipped_candidates, 0u);
    EXPECT_EQ(st.budget_skipped_octaves, 0u);
    if (frame > 0) {
      EXPECT_LE(ns, budget_ns) << "frame " << frame;
    }
  }
  // A reserve as long as what SIFT leaves: no verification starts.
  cfg.budget_reserve_ms = static_cast<float>(1e-6 * static_cast<double>(budget_ns - sift_ns));
  ASSERT_TRUE(det->configure(in.spec, DetectorCamera{}, cfg, in.perceptron, perf.get()).isOk());
  elapsed_ns(*det);
  EXPECT_EQ(det->stats().verified, 0u);
  EXPECT_GT(det->stats().budget_skipped_candidates, 0u);
}

TEST(FrameBudget, AClosedStepGateStopsAVerificationAtOnce) {
  Inputs in;
  sim::RenderParams p;
  p.t = Eigen::Vector3d(0.0, 0.0, 3.0);
  p.R = sim::signRotation(0.2, 0.0, 0.0);
  std::mt19937_64 rng(5);
  const sim::Gray8Image bg = sim::proceduralBackground(sim::BackgroundKind::kNoise, 640, 480, rng);
  sim::Gray8Image img;
  sim::renderSign(in.spec, p, bg, img);
  auto v = std::make_unique<SignVerifier>();
  ASSERT_TRUE(v->configure(in.spec, DetectorCamera{}, VerifierConfig{}, nullptr).isOk());
  // The E's centre: the principal point (the sign on the optical axis).
  const DetectorCamera cam;
  const float u = static_cast<float>(cam.cx), vv = static_cast<float>(cam.cy);
  Detection ungated, gated;
  ASSERT_TRUE(v->verify(img.view(), u, vv, 64, ungated).isOk());
  VerifyStepGate gate;
  gate.clock = &tickClock;
  gate.deadline_ns = g_tick_ns + 1000000000;  // open
  v->setStepGate(&gate);
  ASSERT_TRUE(v->verify(img.view(), u, vv, 64, gated).isOk());
  for (int k = 0; k < 4; ++k) EXPECT_EQ(gated.corners[k], ungated.corners[k]);
  EXPECT_GE(gate.cost_ns, 1000);  // measured: at least one reading after the start
  EXPECT_FALSE(gate.closed);
  gate.deadline_ns = g_tick_ns + gate.cost_ns / 2;  // a step would end after it
  const Status s = v->verify(img.view(), u, vv, 64, gated);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(s.message()).find("frame budget"), std::string::npos) << s.message();
  EXPECT_TRUE(gate.closed);
  const std::int64_t before = g_tick_ns;
  EXPECT_FALSE(v->verify(img.view(), u, vv, 64, gated).isOk());  // closed: not even a reading
  EXPECT_EQ(g_tick_ns, before);
  v->setStepGate(nullptr);
}

TEST(FrameBudget, ARepeatedKeypointPlaceIsRejectedOnceWithTheSameDetections) {
  Inputs in;
  auto det = std::make_unique<Detector>();
  auto found = std::make_unique<Found>();
  auto found2 = std::make_unique<Found>();
  ASSERT_TRUE(
      det->configure(in.spec, DetectorCamera{}, DetectorConfig{}, in.perceptron, nullptr).isOk());
  const sim::Gray8Image img = normalFrame(in.spec);
  ASSERT_TRUE(det->detect(img.view(), *found).isOk());
  const DetectorStats once = det->stats();
  ASSERT_EQ(once.candidates_dropped, 0u);
  // The same keypoints with copies of the first candidates appended (as SIFT's further
  // orientations of one place are, though with their own descriptors).
  auto kps = std::make_unique<KeypointVector>(det->keypoints());
  const std::size_t n = kps->size();
  std::uint32_t copies = 0;
  for (std::size_t i = 0; i < n && once.candidates + copies < limits::kMaxCandidatesPerFrame; ++i)
    if (det->perceptron().score((*kps)[i].descriptor) > det->config().perceptron_threshold) {
      const Keypoint copy = (*kps)[i];
      ASSERT_TRUE(kps->push_back(copy));
      ++copies;
    }
  ASSERT_GT(copies, 0u);
  ASSERT_TRUE(det->detectFromKeypoints(img.view(), kps->span(), *found2).isOk());
  const DetectorStats& st = det->stats();
  EXPECT_EQ(st.verified, once.verified);  // a rejected place is not verified again
  EXPECT_GT(st.repeats, once.repeats);
  EXPECT_EQ(st.rejected - once.rejected + st.duplicates - once.duplicates, copies);
  ASSERT_EQ(found2->size(), found->size());
  for (std::size_t i = 0; i < found->size(); ++i) {
    EXPECT_EQ((*found2)[i].score, (*found)[i].score);
    for (int k = 0; k < 4; ++k) EXPECT_EQ((*found2)[i].corners[k], (*found)[i].corners[k]);
  }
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
  c = DetectorConfig{};
  c.budget_reserve_ms = -0.1f;
  fails(c, "budget_reserve_ms");
  c.budget_reserve_ms = std::nanf("");
  fails(c, "budget_reserve_ms");
  c.frame_budget_ms = 2.0f;
  c.budget_reserve_ms = 2.0f;  // nothing left to verify in
  fails(c, "budget_reserve_ms");
}
