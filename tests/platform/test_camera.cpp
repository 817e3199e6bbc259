#include <fcntl.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cstdlib>
#include <vector>

#include "signloc/platform/camera.hpp"
#include "signloc/platform/v4l2_camera.hpp"

namespace signloc::platform {
namespace {

TEST(PixelFormat, YuyvAndUyvyTakeTheLuma) {
  // 4x2 image, rows padded to 10 bytes.
  const std::vector<std::uint8_t> yuyv = {10, 1, 20, 2, 30, 3, 40, 4, 99, 99,
                                          50, 5, 60, 6, 70, 7, 80, 8, 99, 99};
  std::uint8_t out[8] = {};
  ASSERT_TRUE(
      convertToGray(PixelFormat::kYuyv, yuyv.data(), yuyv.size(), 10, MutableGrayView(out, 4, 2)));
  const std::uint8_t want[8] = {10, 20, 30, 40, 50, 60, 70, 80};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(out[i], want[i]) << i;
  ASSERT_TRUE(
      convertToGray(PixelFormat::kUyvy, yuyv.data(), yuyv.size(), 10, MutableGrayView(out, 4, 2)));
  EXPECT_EQ(out[0], 1);
  EXPECT_EQ(out[1], 2);
  EXPECT_EQ(out[4], 5);
}

TEST(PixelFormat, RgbUsesBt601Weights) {
  const std::uint8_t rgb[6] = {255, 0, 0, 0, 0, 255};  // red, blue
  std::uint8_t out[2] = {};
  ASSERT_TRUE(convertToGray(PixelFormat::kRgb24, rgb, 6, 6, MutableGrayView(out, 2, 1)));
  EXPECT_EQ(out[0], (77 * 255 + 128) >> 8);
  EXPECT_EQ(out[1], (29 * 255 + 128) >> 8);
  ASSERT_TRUE(convertToGray(PixelFormat::kBgr24, rgb, 6, 6, MutableGrayView(out, 2, 1)));
  EXPECT_EQ(out[0], (29 * 255 + 128) >> 8);
  EXPECT_EQ(out[1], (77 * 255 + 128) >> 8);
}

TEST(PixelFormat, PlanarCopiesTheLumaPlaneWithStride) {
  std::vector<std::uint8_t> nv12(8 * 4 + 8 * 2, 0);
  for (int v = 0; v < 4; ++v)
    for (int u = 0; u < 6; ++u)
      nv12[static_cast<std::size_t>(v * 8 + u)] = static_cast<std::uint8_t>(v * 10 + u);
  std::uint8_t out[24] = {};
  ASSERT_TRUE(
      convertToGray(PixelFormat::kNv12, nv12.data(), nv12.size(), 8, MutableGrayView(out, 6, 4)));
  EXPECT_EQ(out[6 * 3 + 5], 35);
}

// GREY, NV12 and YU12 frames are gray views of the capture buffer itself: the view points into
// the buffer (no copy), rows are the stride apart, and the chroma planes after the luma plane
// are never part of it. Each format with a padded stride (8 for a 6-pixel row).
TEST(PixelFormat, LumaPlaneFormatsAreViewsWithoutACopy) {
  struct Case {
    PixelFormat format;
    std::size_t bytes;  // whole buffer: luma plane + the format's chroma planes
  };
  for (const Case c : {Case{PixelFormat::kGrey, 8 * 4}, Case{PixelFormat::kNv12, 8 * 4 + 8 * 2},
                       Case{PixelFormat::kYuv420, 8 * 4 + 2 * (4 * 2)}}) {
    std::vector<std::uint8_t> buf(c.bytes, 0xee);  // chroma and padding: 0xee
    for (int v = 0; v < 4; ++v)
      for (int u = 0; u < 6; ++u)
        buf[static_cast<std::size_t>(v * 8 + u)] = static_cast<std::uint8_t>(v * 10 + u);
    ASSERT_TRUE(hasLumaPlane(c.format)) << toString(c.format);
    GrayView view;
    ASSERT_TRUE(lumaView(c.format, buf.data(), buf.size(), 8, 6, 4, view)) << toString(c.format);
    EXPECT_EQ(view.data, buf.data()) << toString(c.format);  // the buffer itself
    EXPECT_EQ(view.stride, 8);
    EXPECT_EQ(view.width, 6);
    EXPECT_EQ(view.height, 4);
    for (int v = 0; v < 4; ++v)
      for (int u = 0; u < 6; ++u) EXPECT_EQ(view.at(u, v), v * 10 + u) << toString(c.format);
    // The last row needs only `width` bytes, not a full stride.
    EXPECT_TRUE(lumaView(c.format, buf.data(), 8 * 3 + 6, 8, 6, 4, view));
    EXPECT_FALSE(lumaView(c.format, buf.data(), 8 * 3 + 5, 8, 6, 4, view)) << "short buffer";
    EXPECT_FALSE(lumaView(c.format, buf.data(), buf.size(), 5, 6, 4, view)) << "stride < width";
  }
  GrayView untouched;
  std::uint8_t packed[64] = {};
  for (PixelFormat f : {PixelFormat::kYuyv, PixelFormat::kUyvy, PixelFormat::kRgb24,
                        PixelFormat::kBgr24, PixelFormat::kAuto}) {
    EXPECT_FALSE(hasLumaPlane(f)) << toString(f);
    EXPECT_FALSE(lumaView(f, packed, sizeof packed, 12, 4, 2, untouched)) << toString(f);
  }
  EXPECT_EQ(untouched.data, nullptr);
  EXPECT_FALSE(lumaView(PixelFormat::kGrey, nullptr, 64, 8, 4, 2, untouched));
}

TEST(PixelFormat, RejectsShortBuffersAndBadStrides) {
  std::uint8_t src[15] = {};
  std::uint8_t out[8] = {};
  // 4x2 YUYV needs 8 bytes per line: 8 + 8 = 16 > 15.
  EXPECT_FALSE(convertToGray(PixelFormat::kYuyv, src, 15, 8, MutableGrayView(out, 4, 2)));
  EXPECT_FALSE(convertToGray(PixelFormat::kYuyv, src, 15, 6, MutableGrayView(out, 4, 2)));
  EXPECT_FALSE(convertToGray(PixelFormat::kAuto, src, 15, 8, MutableGrayView(out, 4, 2)));
  EXPECT_FALSE(convertToGray(PixelFormat::kGrey, nullptr, 15, 4, MutableGrayView(out, 4, 2)));
}

TEST(PixelFormat, NamesRoundTrip) {
  for (PixelFormat f :
       {PixelFormat::kGrey, PixelFormat::kYuyv, PixelFormat::kUyvy, PixelFormat::kNv12,
        PixelFormat::kYuv420, PixelFormat::kRgb24, PixelFormat::kBgr24}) {
    PixelFormat back = PixelFormat::kAuto;
    ASSERT_TRUE(parsePixelFormat(toString(f), back)) << toString(f);
    EXPECT_EQ(back, f);
    EXPECT_EQ(fromV4l2Fourcc(toV4l2Fourcc(f)), f);
  }
  PixelFormat f{};
  EXPECT_TRUE(parsePixelFormat("grey", f));
  EXPECT_FALSE(parsePixelFormat("MJPG", f));
}

TEST(SequenceTracker, CountsGapsAndWraps) {
  SequenceTracker t;
  EXPECT_EQ(t.onFrame(5), 0u);  // first frame: no gap known
  EXPECT_EQ(t.onFrame(6), 0u);
  EXPECT_EQ(t.onFrame(9), 2u);
  EXPECT_EQ(t.onFrame(0xffffffffu - 1), 0u);  // backwards jump (driver restart): not a gap
  EXPECT_EQ(t.onFrame(1), 2u);                // wraps: 0xffffffff and 0 missing
  EXPECT_EQ(t.dropped(), 4u);
  t.reset();
  EXPECT_EQ(t.onFrame(100), 0u);  // after a reopen the sequence restarts
  EXPECT_EQ(t.dropped(), 4u);
}

TEST(V4l2Camera, MissingDeviceIsENOENTNamingThePath) {
  auto cam = makeV4l2Camera();
  CameraConfig c;
  c.device = "/dev/no-such-video-device";
  const DeviceStatus s = cam->open(c);
  EXPECT_EQ(s.code, -ENOENT);
  EXPECT_NE(s.message.find("/dev/no-such-video-device"), std::string::npos) << s.message;
  CameraFrame f;
  EXPECT_FALSE(cam->start());
  EXPECT_EQ(cam->next(1, f).code, -EINVAL);  // not streaming: reported, no crash
  cam->close();
  cam->close();
}

TEST(V4l2Camera, NonV4l2NodeIsRejected) {
  auto cam = makeV4l2Camera();
  CameraConfig c;
  c.device = "/dev/null";
  const DeviceStatus s = cam->open(c);
  // The kernel answers ENOTTY; qemu-user (cross test runs) does not forward ioctls it does not
  // know on this fd and answers ENOSYS. Either way: an error naming the device and the step.
  EXPECT_TRUE(s.code == -ENOTTY || s.code == -ENOSYS) << s.message;
  EXPECT_NE(s.message.find("/dev/null: VIDIOC_QUERYCAP"), std::string::npos) << s.message;
}

TEST(V4l2Camera, RejectsBadConfiguration) {
  auto cam = makeV4l2Camera();
  CameraConfig c;
  c.width = 100000;
  EXPECT_EQ(cam->open(c).code, -EINVAL);
  c = CameraConfig{};
  c.buffers = 1;
  EXPECT_EQ(cam->open(c).code, -EINVAL);
}

// Streams from a real capture device when there is one (SIGNLOC_TEST_VIDEO overrides the node);
// the kernel-driver VM test (tests/vm) covers vivid on every CI run.
TEST(V4l2Camera, StreamsFromARealDeviceWhenPresent) {
  const char* env = std::getenv("SIGNLOC_TEST_VIDEO");
  const std::string dev = env != nullptr ? env : "/dev/video0";
  if (access(dev.c_str(), R_OK | W_OK) != 0)
    GTEST_SKIP() << dev << " absent: no camera on this machine";
  auto cam = makeV4l2Camera();
  CameraConfig c;
  c.device = dev;
  const DeviceStatus s = cam->open(c);
  if (s.code == -EINVAL || s.code == -ENOTSUP) GTEST_SKIP() << s.message;
  ASSERT_TRUE(s) << s.message;
  ASSERT_TRUE(cam->start());
  CameraFrame f;
  const DeviceStatus n = cam->next(3000, f);
  ASSERT_TRUE(n) << n.message;
  EXPECT_EQ(f.image.width, 640);
  EXPECT_EQ(f.image.height, 480);
  cam->stop();
  cam->close();
}

TEST(NullCamera, OpensButNeverDeliversAFrame) {
  auto cam = makeNullCamera();
  ASSERT_TRUE(cam->open(CameraConfig{}));
  ASSERT_TRUE(cam->start());
  CameraFrame f;
  const DeviceStatus s = cam->next(1, f);
  EXPECT_EQ(s.code, -ETIMEDOUT);
  EXPECT_EQ(cam->stats().timeouts, 1u);
}

}  // namespace
}  // namespace signloc::platform
