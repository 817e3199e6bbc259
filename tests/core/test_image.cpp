#include "signloc/image.hpp"

#include <gtest/gtest.h>

#include <memory>

namespace signloc {
namespace {

TEST(ImageView, StrideAddressesRows) {
  std::uint8_t pixels[4 * 3] = {};
  MutableGrayView view(pixels, 3, 3, 4);  // one padding byte per row
  view.at(2, 1) = 7;
  EXPECT_EQ(pixels[1 * 4 + 2], 7);
  EXPECT_EQ(view.row(2), pixels + 8);
}

TEST(ImageView, CropSharesPixelsAndClips) {
  std::uint8_t pixels[5 * 5] = {};
  MutableGrayView view(pixels, 5, 5);
  MutableGrayView sub = view.crop(3, 3, 10, 10);
  EXPECT_EQ(sub.width, 2);
  EXPECT_EQ(sub.height, 2);
  sub.at(0, 0) = 9;
  EXPECT_EQ(view.at(3, 3), 9);
  EXPECT_TRUE(view.crop(7, 0, 2, 2).empty());
}

TEST(ImageView, CheckImageRejectsEmptyBadStrideAndTooLarge) {
  std::uint8_t px[4] = {};
  EXPECT_EQ(checkImage(GrayView()).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(checkImage(GrayView(px, 2, 2, 1)).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(checkImage(GrayView(px, limits::kMaxImageWidth + 1, 1)).code(),
            StatusCode::kCapacityExceeded);
  EXPECT_TRUE(checkImage(GrayView(px, 2, 2)).isOk());
}

TEST(FixedImage, ReshapeWithinCapacity) {
  auto image = std::make_unique<FixedImage<std::uint8_t, 64, 32>>();
  EXPECT_TRUE(image->reshape(64, 32).isOk());
  EXPECT_EQ(image->reshape(65, 32).code(), StatusCode::kCapacityExceeded);
  EXPECT_EQ(image->width(), 64);  // unchanged after the failed reshape
  image->fill(3);
  EXPECT_EQ(image->view().at(63, 31), 3);
}

TEST(Status, CarriesCodeAndMessage) {
  const Status ok = Status::ok();
  EXPECT_TRUE(ok.isOk());
  const Status bad(StatusCode::kCorruptData, "checksum mismatch");
  EXPECT_FALSE(bad);
  EXPECT_STREQ(bad.message(), "checksum mismatch");
  EXPECT_STREQ(toString(bad.code()), "corrupt data");
  Expected<int> value(5);
  EXPECT_TRUE(value.isOk());
  EXPECT_EQ(value.value(), 5);
  Expected<int> error(bad);
  EXPECT_FALSE(error.isOk());
  EXPECT_EQ(error.status().code(), StatusCode::kCorruptData);
}

}  // namespace
}  // namespace signloc
