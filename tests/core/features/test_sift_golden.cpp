// Cross-target golden test: the same deterministic integer-only scene must give the same
// keypoints on x86-64, aarch64 and armhf (the cross presets run this under qemu-user).
// The golden file was generated on the host with
//   SIGNLOC_UPDATE_GOLDEN=1 build/host-release/tests/signloc_core_tests
//   --gtest_filter='SiftGolden.*'
// Tolerances (issue #4): count within 1 %, positions within 0.01 px. BitIdenticalPyramidHashes
// asserts the bits of what the scale space, the DoG scan and the refinement produce.
#include <gtest/gtest.h>

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

#include "sift_test_images.hpp"
#include "signloc/detector/detector.hpp"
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

// FNV-1a over the bits of each keypoint's position, |D|, octave and layer: the fields computed
// from the pyramid, the DoG scan and the refinement alone (no libm call but exp2f of the scale,
// left out), so any difference of one bit in a blurred level or a DoG value changes the hash.
std::uint64_t pyramidHash(const SiftParams& params, int width, int height, std::uint32_t seed) {
  const test::TestImage img = test::integerScene(width, height, seed);
  auto sift = std::make_unique<SiftDetector>(params);
  auto kps = std::make_unique<KeypointVector>();
  EXPECT_TRUE(sift->detect(img.view(), *kps).isOk());
  EXPECT_GT(kps->size(), 20u) << width << " x " << height;
  std::uint64_t h = 0xcbf29ce484222325ULL;
  const auto mix = [&h](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001b3ULL;
  };
  for (const Keypoint& k : *kps) {
    mix(&k.u, sizeof k.u);
    mix(&k.v, sizeof k.v);
    mix(&k.response, sizeof k.response);
    mix(&k.octave, sizeof k.octave);
    mix(&k.layer, sizeof k.layer);
  }
  const std::uint64_t count = kps->size();
  mix(&count, sizeof count);
  return h;
}

// Widths that are no multiple of any vector width (the kernels' last blocks overlap), octaves
// down to 12 px, and radii above the unrolled ones (kernel_radius_sigmas 6).
TEST(SiftGolden, BitIdenticalPyramidHashes) {
  SiftParams wide;
  wide.kernel_radius_sigmas = 6.0f;
  const std::uint64_t h[3] = {pyramidHash(SiftParams{}, 203, 157, 7u),
                              pyramidHash(trainedDetectorSiftParams(), 203, 157, 7u),
                              pyramidHash(wide, 131, 97, 11u)};
  std::printf("golden sift pyramid hashes: 0x%016" PRIx64 "ULL 0x%016" PRIx64 "ULL 0x%016" PRIx64
              "ULL\n",
              h[0], h[1], h[2]);
  EXPECT_EQ(h[0], 0x6e316962bede6f88ULL);
  EXPECT_EQ(h[1], 0x2758adb2639bb884ULL);
  EXPECT_EQ(h[2], 0x8159d90c180f8e9bULL);
}

}  // namespace
}  // namespace signloc
