// The libcamera backend (only when built with SIGNLOC_WITH_LIBCAMERA).
#ifdef SIGNLOC_HAVE_LIBCAMERA
#include "signloc/platform/libcamera_camera.hpp"

#include <gtest/gtest.h>

#include <cerrno>

namespace signloc::platform {
namespace {

TEST(LibcameraCamera, UnknownCameraIdIsENODEVNamingIt) {
  auto cam = makeLibcameraCamera();
  CameraConfig c;
  c.device = "/base/no-such-camera";
  const DeviceStatus s = cam->open(c);
  EXPECT_EQ(s.code, -ENODEV) << s.message;
  EXPECT_NE(s.message.find("/base/no-such-camera"), std::string::npos) << s.message;
  CameraFrame f;
  EXPECT_EQ(cam->start().code, -EBADF);
  EXPECT_EQ(cam->next(1, f).code, -EINVAL);
  cam->close();
}

TEST(LibcameraCamera, RejectsOversizedRequest) {
  auto cam = makeLibcameraCamera();
  CameraConfig c;
  c.device = "";
  c.width = 100000;
  EXPECT_EQ(cam->open(c).code, -EINVAL);
}

TEST(LibcameraCamera, StallTimeoutMustExceedTheFrameTime) {
  auto cam = makeLibcameraCamera();
  CameraConfig c;
  c.device = "";
  c.fps = 10;             // 100 ms
  c.exposure_us = 50000;  // + 50 ms
  c.stall_timeout_ms = 150;
  const DeviceStatus s = cam->open(c);
  EXPECT_EQ(s.code, -EINVAL) << s.message;
  EXPECT_NE(s.message.find("stall_timeout_ms 150 must exceed the frame time (150 ms)"),
            std::string::npos)
      << s.message;
}

TEST(LibcameraCamera, StreamsFromTheFirstCameraWhenPresent) {
  auto cam = makeLibcameraCamera();
  CameraConfig c;
  c.device = "";
  const DeviceStatus s = cam->open(c);
  if (s.code == -ENODEV) GTEST_SKIP() << "no libcamera camera on this machine: " << s.message;
  ASSERT_TRUE(s) << s.message;
  ASSERT_TRUE(cam->start());
  CameraFrame f;
  DeviceStatus n;
  for (int i = 0; i < 5 && !(n = cam->next(2000, f)); ++i) {
  }
  ASSERT_TRUE(n) << n.message;
  EXPECT_EQ(f.image.width, 640);
  cam->close();
}

}  // namespace
}  // namespace signloc::platform
#endif
