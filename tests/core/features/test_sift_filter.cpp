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

}  // namespace
}  // namespace signloc
