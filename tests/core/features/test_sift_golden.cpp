// Cross-target golden test: the same deterministic integer-only scene must give the same
// keypoints on x86-64, aarch64 and armhf (the cross presets run this under qemu-user).
// The golden file was generated on the host with
//   SIGNLOC_UPDATE_GOLDEN=1 build/host-release/tests/signloc_core_tests
//   --gtest_filter='SiftGolden.*'
// Tolerances (issue #4): count within 1 %, positions within 0.01 px.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "sift_test_images.hpp"
#include "signloc/features/sift.hpp"

namespace signloc {
namespace {

constexpr const char* kGoldenPath = SIGNLOC_TEST_DATA_DIR "/features/sift_golden.txt";

struct GoldenKp {
  double u, v, scale;
};

TEST(SiftGolden, SameKeypointsOnEveryTarget) {
  const test::TestImage img = test::integerScene(320, 240, 2024u);
  auto sift = std::make_unique<SiftDetector>();
  auto kps = std::make_unique<KeypointVector>();
  ASSERT_TRUE(sift->detect(img.view(), *kps).isOk());
  ASSERT_GT(kps->size(), 100u);

  const char* update = std::getenv("SIGNLOC_UPDATE_GOLDEN");
  if (update != nullptr && update[0] == '1') {
    std::FILE* f = std::fopen(kGoldenPath, "w");
    ASSERT_NE(f, nullptr) << kGoldenPath;
    std::fprintf(f, "# integerScene(320, 240, 2024): u v scale per keypoint\n%zu\n", kps->size());
    for (const Keypoint& k : *kps)
      std::fprintf(f, "%.5f %.5f %.5f\n", static_cast<double>(k.u), static_cast<double>(k.v),
                   static_cast<double>(k.scale));
    std::fclose(f);
    GTEST_SKIP() << "golden file written: " << kGoldenPath;
  }

  std::FILE* f = std::fopen(kGoldenPath, "r");
  ASSERT_NE(f, nullptr) << "missing golden file " << kGoldenPath;
  char line[256];
  ASSERT_NE(std::fgets(line, sizeof line, f), nullptr);  // comment
  std::size_t count = 0;
  ASSERT_EQ(std::fscanf(f, "%zu", &count), 1);
  std::vector<GoldenKp> golden;
  GoldenKp g{};
  while (std::fscanf(f, "%lf %lf %lf", &g.u, &g.v, &g.scale) == 3) golden.push_back(g);
  std::fclose(f);
  ASSERT_EQ(golden.size(), count);

  const double count_diff =
      std::fabs(static_cast<double>(kps->size()) - static_cast<double>(count));
  EXPECT_LE(count_diff, 0.01 * static_cast<double>(count))
      << "found " << kps->size() << ", golden " << count;
  std::size_t matched = 0;
  for (const GoldenKp& gk : golden) {
    for (const Keypoint& k : *kps) {
      if (std::fabs(static_cast<double>(k.u) - gk.u) <= 0.01 &&
          std::fabs(static_cast<double>(k.v) - gk.v) <= 0.01 &&
          std::fabs(static_cast<double>(k.scale) - gk.scale) <= 0.01) {
        ++matched;
        break;
      }
    }
  }
  EXPECT_GE(static_cast<double>(matched), 0.99 * static_cast<double>(count))
      << matched << " of " << count << " golden keypoints found within 0.01 px";
}

}  // namespace
}  // namespace signloc
