// SiftDetector::setKeypointFilter: the optional hook that drops keypoints before their
// orientations and descriptors are computed (used by the detector's prefilter).
#include <gtest/gtest.h>

#include <memory>

#include "alloc_counter.hpp"
#include "sift_test_images.hpp"
#include "signloc/features/sift.hpp"

namespace signloc {
namespace {

struct FilterLog {
  int calls = 0;
  int nonzero_descriptors = 0;  ///< the filter must run before the descriptor exists
  float max_u = 0.0f;           ///< keypoints with u < max_u are kept
};

bool keepLeftHalf(void* context, const Keypoint& kp) noexcept {
  FilterLog& log = *static_cast<FilterLog*>(context);
  ++log.calls;
  for (std::uint8_t d : kp.descriptor) log.nonzero_descriptors += d != 0 ? 1 : 0;
  return kp.u < log.max_u;
}

bool same(const Keypoint& a, const Keypoint& b) {
  return a.u == b.u && a.v == b.v && a.scale == b.scale && a.orientation_rad == b.orientation_rad &&
         a.response == b.response && a.octave == b.octave && a.layer == b.layer &&
         a.descriptor == b.descriptor;
}

TEST(SiftFilter, DroppedKeypointsAreMissingAndTheRestIsUnchanged) {
  const test::TestImage img = test::integerScene(320, 240, 3u);
  auto sift = std::make_unique<SiftDetector>();
  auto all = std::make_unique<KeypointVector>();
  auto kept = std::make_unique<KeypointVector>();
  ASSERT_TRUE(sift->detect(img.view(), *all).isOk());  // off by default
  EXPECT_EQ(sift->stats().rejected_filter, 0u);
  ASSERT_GT(all->size(), 50u);
  ASSERT_EQ(sift->stats().overflow, 0u);  // else the kept set could differ by the budget

  FilterLog log;
  log.max_u = 160.0f;
  sift->setKeypointFilter(&keepLeftHalf, &log);
  SIGNLOC_EXPECT_NO_ALLOCATIONS(ASSERT_TRUE(sift->detect(img.view(), *kept).isOk()));
  EXPECT_EQ(log.nonzero_descriptors, 0);
  // The kept keypoints are exactly the unfiltered ones left of u = 160, in the same order
  // (one filter call per refined keypoint, before its extra orientations are added).
  std::size_t j = 0, left = 0;
  for (const Keypoint& k : *all) {
    if (!(k.u < log.max_u)) continue;
    ++left;
    ASSERT_LT(j, kept->size());
    EXPECT_TRUE(same(k, (*kept)[j])) << j;
    ++j;
  }
  EXPECT_EQ(kept->size(), left);
  EXPECT_GT(left, 0u);
  EXPECT_LT(left, all->size());
  EXPECT_GT(sift->stats().rejected_filter, 0u);
  // One call per refined keypoint: the rejected ones plus the kept ones (a keypoint with
  // several orientations is consecutive entries at the same place and scale).
  int places = 0;
  for (std::size_t i = 0; i < kept->size(); ++i)
    if (i == 0 || (*kept)[i].u != (*kept)[i - 1].u || (*kept)[i].v != (*kept)[i - 1].v ||
        (*kept)[i].scale != (*kept)[i - 1].scale)
      ++places;
  EXPECT_EQ(log.calls, places + static_cast<int>(sift->stats().rejected_filter));
  // Every 3x3x3 extremum is counted once: rejected by refinement (unstable, contrast, edge)
  // or handed to the filter.
  const SiftStats& st = sift->stats();
  EXPECT_EQ(st.extrema, st.rejected_unstable + st.rejected_contrast + st.rejected_edge +
                            static_cast<std::uint32_t>(log.calls));

  // Removing the filter restores the full output.
  sift->setKeypointFilter(nullptr, nullptr);
  ASSERT_TRUE(sift->detect(img.view(), *kept).isOk());
  ASSERT_EQ(kept->size(), all->size());
  for (std::size_t i = 0; i < all->size(); ++i) EXPECT_TRUE(same((*all)[i], (*kept)[i])) << i;
  EXPECT_EQ(sift->stats().rejected_filter, 0u);
}

struct PromiseLog {
  int calls = 0;
  float min_response = 1e30f;  ///< smallest |response| the filter saw
  float max_u = 0.0f;
};

bool logPromise(void* context, const Keypoint& kp) noexcept {
  PromiseLog& log = *static_cast<PromiseLog*>(context);
  ++log.calls;
  if (kp.response < log.min_response) log.min_response = kp.response;
  return kp.u < log.max_u;
}

// With a budget the filter runs after each layer's search: every refined keypoint when nothing
// binds (then the output is the unbudgeted one), else at most max_filtered per frame, the
// largest |response| of each layer first.
TEST(SiftFilter, UnderABudgetTheFilterSeesTheMostPromisingAtMostFPerFrame) {
  const test::TestImage img = test::integerScene(320, 240, 3u);
  auto sift = std::make_unique<SiftDetector>();
  auto plain = std::make_unique<KeypointVector>();
  auto out = std::make_unique<KeypointVector>();
  PromiseLog log;
  log.max_u = 160.0f;
  sift->setKeypointFilter(&logPromise, &log);
  ASSERT_TRUE(sift->detect(img.view(), *plain).isOk());
  const int refined = log.calls;
  ASSERT_GT(refined, 40);

  SiftBudget loose;
  loose.max_described = 100000;
  loose.max_filtered = 100000;
  ASSERT_TRUE(sift->setBudget(loose).isOk());
  log = PromiseLog{};
  log.max_u = 160.0f;
  SIGNLOC_EXPECT_NO_ALLOCATIONS(ASSERT_TRUE(sift->detect(img.view(), *out).isOk()));
  EXPECT_EQ(log.calls, refined);
  ASSERT_EQ(out->size(), plain->size());
  for (std::size_t i = 0; i < out->size(); ++i) EXPECT_TRUE(same((*plain)[i], (*out)[i])) << i;
  EXPECT_EQ(sift->stats().budget_skipped_keypoints, 0u);

  SiftBudget tight = loose;
  tight.max_filtered = refined / 4;
  ASSERT_TRUE(sift->setBudget(tight).isOk());
  log = PromiseLog{};
  log.max_u = 1e9f;  // every filtered keypoint passes: the skipped ones were never filtered
  ASSERT_TRUE(sift->detect(img.view(), *out).isOk());
  EXPECT_LE(log.calls, tight.max_filtered);
  EXPECT_GT(log.calls, 0);
  const SiftStats& st = sift->stats();
  EXPECT_EQ(st.described + st.budget_skipped_keypoints, static_cast<std::uint32_t>(refined));
  EXPECT_EQ(st.described, static_cast<std::uint32_t>(log.calls));
  // Within each layer the described keypoints are that layer's largest |response|.
  for (const Keypoint& k : *out)
    for (const Keypoint& p : *plain)
      if (p.octave == k.octave && p.layer == k.layer && p.response > k.response) {
        bool described = false;
        for (const Keypoint& q : *out) described = described || (q.u == p.u && q.v == p.v);
        EXPECT_TRUE(described) << p.u << "," << p.v;
      }

  SiftBudget bad;
  bad.max_filtered = -1;
  EXPECT_FALSE(sift->setBudget(bad).isOk());
  ASSERT_TRUE(sift->setBudget(SiftBudget{}).isOk());
}

}  // namespace
}  // namespace signloc
