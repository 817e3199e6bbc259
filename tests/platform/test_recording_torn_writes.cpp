// A power cut or SIGKILL can end a live recording at any byte. Truncated at a sample of byte
// offsets (the file's start, every chunk boundary +- 1, a stride of 97), the reader must
// return every message the writer reported durable before the cut, in order and unchanged, at
// most the whole chunk being written besides, and never a part of a chunk or an invented one.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "signloc/platform/recording.hpp"
#include "temp_path.hpp"

namespace signloc::platform {
namespace {

TEST(RecordingTornWrites, ACutAtAnyByteKeepsEveryDurableMessage) {
  const std::string path = signloc::test::tempPath("torn", "full.mcap");
  McapWriterOptions options;  // zstd, as the live recorder
  options.chunk_size_bytes = 400;
  RecordingWriter w;
  ASSERT_TRUE(w.open(path, options).ok());
  // (file size, durable messages) after each chunk reached the file.
  std::vector<std::pair<std::uint64_t, std::uint64_t>> durable{{w.mcap().bytesWritten(), 0}};
  std::vector<std::uint64_t> stamps;
  GrayFrame frame;
  frame.width = 8;
  frame.height = 6;
  frame.stride = 8;
  for (int i = 0; i < 60; ++i) {
    const std::uint64_t t = 1'000'000'000ull + static_cast<std::uint64_t>(i) * 20'000'000ull;
    if (i % 10 == 0) {
      frame.stamp_ns = t;
      frame.pixels.assign(48, static_cast<std::uint8_t>(i));
      ASSERT_TRUE(w.write(frame).ok());
    } else {
      ASSERT_TRUE(w.write(WheelTicks{t, i * 7, -i * 5}).ok());
    }
    stamps.push_back(t);
    if (w.mcap().durableMessageCount() != durable.back().second)
      durable.emplace_back(w.mcap().bytesWritten(), w.mcap().durableMessageCount());
  }
  ASSERT_TRUE(w.flush().ok());  // the last chunk; then close() adds only the summary and footer
  durable.emplace_back(w.mcap().bytesWritten(), w.mcap().durableMessageCount());
  ASSERT_EQ(durable.back().second, stamps.size());
  ASSERT_TRUE(w.close().ok());
  ASSERT_GE(durable.size(), 6u) << "the test needs several chunks";
  std::size_t cut_count = 0;

  std::vector<char> bytes;
  {
    std::ifstream f(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(f), {});
  }
  const std::size_t size = bytes.size();
  std::set<std::size_t> cuts;
  // The first 64 bytes (magic, header), the end of the schema and channel records and every
  // chunk boundary +- 1, every 97th byte and the last 8 (footer): ~200 cuts (each a reader
  // open, ~10 ms under ASan).
  for (std::size_t k = 0; k <= size; ++k)
    if (k <= 64 || k % 97 == 0 || k + 8 > size) cuts.insert(k);
  for (const auto& d : durable)
    for (std::size_t k = d.first >= 1 ? d.first - 1 : 0; k <= d.first + 1 && k <= size; ++k)
      cuts.insert(k);

  const std::string cut_path = signloc::test::tempPath("torn", "cut.mcap");
  const int fd = ::open(cut_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::write(fd, bytes.data(), size), static_cast<ssize_t>(size));
  for (auto it = cuts.rbegin(); it != cuts.rend(); ++it) {  // cut shorter and shorter
    const std::size_t k = *it;
    ++cut_count;
    ASSERT_EQ(::ftruncate(fd, static_cast<off_t>(k)), 0);
    // Durable before the cut: every message of the chunks written (with their message indexes)
    // before byte k. The chunk being written at k may be whole already (its record ends before
    // its message indexes): then its messages come too, but never a part of a chunk.
    std::uint64_t expected = 0, next_chunk = 0;
    for (const auto& d : durable) {
      if (d.first <= k) expected = d.second;
      if (d.first > k && next_chunk == 0) next_chunk = d.second;
    }
    RecordingReader r;
    std::uint64_t got = 0;
    if (r.open(cut_path).ok()) {
      RecordingEvent ev;
      while (r.next(&ev)) {
        ASSERT_LT(got, stamps.size()) << "cut at " << k;
        EXPECT_EQ(ev.stamp_ns, stamps[got]) << "cut at " << k;
        if (ev.kind == RecordingEvent::Kind::kWheelTicks) {
          EXPECT_EQ(ev.ticks.left_ticks, static_cast<std::int64_t>(got) * 7) << "cut at " << k;
        }
        ++got;
      }
    }
    ASSERT_TRUE(got == expected || got == next_chunk)
        << "cut at byte " << k << " of " << size << ": " << got << " messages, durable "
        << expected << ", with the torn chunk " << next_chunk;
  }
  ::close(fd);
  std::printf("%zu cuts of a %zu-byte recording with %zu chunks\n", cut_count, size,
              durable.size() - 1);
  std::remove(cut_path.c_str());
  std::remove(path.c_str());
}

}  // namespace
}  // namespace signloc::platform
