// The ground camera's channel of a recording (/camera/ground/image): declared on demand,
// written and read back as kGroundFrame events; a frame before the declaration is an error.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <vector>

#include "signloc/platform/recording.hpp"
#include "temp_path.hpp"

namespace signloc::platform {
namespace {

TEST(GroundCameraChannel, RoundTripsBesideTheSignCamera) {
  const std::string path = test::tempPath("ground_channel", "log.mcap");
  std::vector<std::uint8_t> ground(160 * 120), signs(64 * 48);
  for (std::size_t i = 0; i < ground.size(); ++i) ground[i] = static_cast<std::uint8_t>(i * 7);
  {
    RecordingWriter w;
    ASSERT_TRUE(w.open(path).ok());
    const McapResult early = w.writeGroundFrame(5, GrayView(ground.data(), 160, 120));
    EXPECT_FALSE(early.ok());
    EXPECT_NE(early.error.find("addGroundCamera"), std::string::npos) << early.error;
    ASSERT_TRUE(w.addGroundCamera().ok());
    ASSERT_TRUE(w.addGroundCamera().ok());  // once only; a second call is a no-op
    ASSERT_TRUE(w.writeFrame(10, GrayView(signs.data(), 64, 48)).ok());
    ASSERT_TRUE(w.writeGroundFrame(20, GrayView(ground.data(), 160, 120)).ok());
    ASSERT_TRUE(w.close().ok());
  }
  RecordingReader r;
  ASSERT_TRUE(r.open(path).ok());
  EXPECT_NE(r.mcap().channelByTopic(kTopicGroundImage), nullptr);
  RecordingEvent ev;
  ASSERT_TRUE(r.next(&ev));
  EXPECT_EQ(ev.kind, RecordingEvent::Kind::kFrame);
  ASSERT_TRUE(r.next(&ev));
  EXPECT_EQ(ev.kind, RecordingEvent::Kind::kGroundFrame);
  EXPECT_EQ(ev.stamp_ns, 20u);
  ASSERT_EQ(ev.frame.width, 160);
  ASSERT_EQ(ev.frame.height, 120);
  EXPECT_EQ(ev.frame.pixels, ground);
  EXPECT_FALSE(r.next(&ev));
  EXPECT_TRUE(r.issues().empty());
  std::remove(path.c_str());
}

}  // namespace
}  // namespace signloc::platform
