// MCAP writer/reader and the signloc recording channels: round trips, damaged and truncated
// files, bad inputs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "signloc/platform/mcap_reader.hpp"
#include "signloc/platform/mcap_writer.hpp"
#include "signloc/platform/recording.hpp"
#include "temp_path.hpp"

namespace signloc::platform {
namespace {

std::string tempPath(const std::string& name) {
  return signloc::test::tempPath("mcap", name);
}

std::vector<std::uint8_t> readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), {});
}

void writeFile(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

bool anyIssueContains(const std::vector<std::string>& issues, const std::string& a,
                      const std::string& b = "") {
  for (const std::string& s : issues)
    if (s.find(a) != std::string::npos && s.find(b) != std::string::npos) return true;
  return false;
}

std::string joined(const std::vector<std::string>& issues) {
  std::string s;
  for (const auto& i : issues) s += i + "\n";
  return s;
}

TEST(Crc32, MatchesTheIeeeCheckValue) {
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);
  // Incremental == one shot.
  EXPECT_EQ(crc32("6789", 4, crc32("12345", 5)), 0xCBF43926u);
}

class McapCompressionTest : public ::testing::TestWithParam<McapCompression> {};

GrayFrame makeFrame(std::uint64_t t_ns, int w, int h, int stride, int seed) {
  GrayFrame f;
  f.stamp_ns = t_ns;
  f.width = w;
  f.height = h;
  f.stride = stride;
  f.pixels.assign(static_cast<std::size_t>(stride) * static_cast<std::size_t>(h), 0);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
      f.pixels[static_cast<std::size_t>(v) * stride + u] =
          static_cast<std::uint8_t>((u * 7 + v * 13 + seed * 31) & 0xFF);
  return f;
}

TEST_P(McapCompressionTest, RoundTripOfEveryChannelInTimeOrder) {
  const std::string path = tempPath(std::string("roundtrip_") + mcapCompressionName(GetParam()));
  McapWriterOptions opt;
  opt.compression = GetParam();
  opt.chunk_size_bytes = 200000;  // several chunks
  RecordingWriter w;
  ASSERT_TRUE(w.open(path, opt).ok());
  std::vector<WheelTicks> ticks;
  std::vector<VisualOdometry> vos;
  for (int i = 0; i < 200; ++i) {
    const std::uint64_t t = 1'000'000'000ull + static_cast<std::uint64_t>(i) * 20'000'000ull;
    ticks.push_back(WheelTicks{t, -5 + 3 * i, 1'000'000'000'000LL + 7 * i});
    ASSERT_TRUE(w.write(ticks.back()).ok());
    if (i % 2 == 0) {
      vos.push_back(VisualOdometry{t + 1, 0.1 * i, -0.0123456789012345 * i});
      ASSERT_TRUE(w.write(vos.back()).ok());
    }
    if (i % 10 == 0) {
      ASSERT_TRUE(w.write(GroundTruthPose{t + 2, 1.5 * i, -2.25, 0.0, 0.3}).ok());
    }
    if (i % 40 == 5) {
      // A padded frame (stride > width) and a full VGA frame.
      ASSERT_TRUE(w.write(makeFrame(t + 3, 640, 480, 640, i)).ok());
      ASSERT_TRUE(w.write(makeFrame(t + 4, 33, 20, 40, i)).ok());
    }
  }
  ASSERT_TRUE(w.write(ControlPointEvent{1'500'000'000ull, "G \"quoted\" \\ \n"}).ok());
  ASSERT_TRUE(w.close().ok());
  EXPECT_GT(w.mcap().chunkCount(), 2u);

  RecordingReader r;
  ASSERT_TRUE(r.open(path).ok());
  EXPECT_TRUE(r.mcap().hasSummary());
  RecordingEvent ev;
  std::size_t n_ticks = 0, n_vo = 0, n_gt = 0, n_frames = 0, n_cp = 0;
  std::uint64_t last = 0;
  while (r.next(&ev)) {
    EXPECT_GE(ev.stamp_ns, last);
    last = ev.stamp_ns;
    switch (ev.kind) {
      case RecordingEvent::Kind::kWheelTicks:
        ASSERT_LT(n_ticks, ticks.size());
        EXPECT_EQ(ev.ticks.stamp_ns, ticks[n_ticks].stamp_ns);
        EXPECT_EQ(ev.ticks.left_ticks, ticks[n_ticks].left_ticks);
        EXPECT_EQ(ev.ticks.right_ticks, ticks[n_ticks].right_ticks);
        ++n_ticks;
        break;
      case RecordingEvent::Kind::kVisualOdometry:
        ASSERT_LT(n_vo, vos.size());
        EXPECT_EQ(ev.vo.v_mps, vos[n_vo].v_mps);  // %.17g round-trips exactly
        EXPECT_EQ(ev.vo.omega_radps, vos[n_vo].omega_radps);
        ++n_vo;
        break;
      case RecordingEvent::Kind::kGroundFrame:
        ADD_FAILURE() << "no ground camera frame was written";
        break;
      case RecordingEvent::Kind::kGroundTruth:
        EXPECT_EQ(ev.ground_truth.y_m, -2.25);
        EXPECT_EQ(ev.ground_truth.yaw_rad, 0.3);
        ++n_gt;
        break;
      case RecordingEvent::Kind::kFrame: {
        const int w_px = (n_frames % 2 == 0) ? 640 : 33;
        ASSERT_EQ(ev.frame.width, w_px);
        // Written packed: the reader's stride is the width.
        EXPECT_EQ(ev.frame.stride, w_px);
        const int seed = static_cast<int>(n_frames / 2) * 40 + 5;
        const GrayFrame expect = makeFrame(0, w_px, ev.frame.height, w_px, seed);
        EXPECT_EQ(ev.frame.pixels, expect.pixels);
        ++n_frames;
        break;
      }
      case RecordingEvent::Kind::kControlPoint:
        EXPECT_EQ(ev.control_point.name, "G \"quoted\" \\ \n");
        ++n_cp;
        break;
    }
  }
  EXPECT_EQ(n_ticks, 200u);
  EXPECT_EQ(n_vo, 100u);
  EXPECT_EQ(n_gt, 20u);
  EXPECT_EQ(n_frames, 10u);
  EXPECT_EQ(n_cp, 1u);
  EXPECT_TRUE(r.issues().empty()) << joined(r.issues());
  std::remove(path.c_str());
}

// setFramesInPlace: the frame's pixels are a view into the reader's message buffer (nothing
// copied into GrayFrame::pixels), equal to the copied ones, and re-encodable as they are.
TEST(RecordingReader, FramesInPlaceViewTheMessageBuffer) {
  const std::string path = tempPath("frames_in_place");
  RecordingWriter w;
  ASSERT_TRUE(w.open(path, McapWriterOptions{}).ok());
  for (int i = 0; i < 3; ++i)
    ASSERT_TRUE(w.write(makeFrame(1000 + static_cast<std::uint64_t>(i), 33, 20, 40, i)).ok());
  ASSERT_TRUE(w.close().ok());
  RecordingReader copied, in_place;
  ASSERT_TRUE(copied.open(path).ok());
  ASSERT_TRUE(in_place.open(path).ok());
  in_place.setFramesInPlace(true);
  RecordingEvent a, b;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(copied.next(&a));
    ASSERT_TRUE(in_place.next(&b));
    EXPECT_EQ(a.frame.borrowed, nullptr);
    ASSERT_NE(b.frame.borrowed, nullptr);
    EXPECT_TRUE(b.frame.pixels.empty());
    ASSERT_EQ(b.frame.width, 33);
    EXPECT_EQ(b.frame.stride, 33);  // written packed
    const GrayFrame expect = makeFrame(0, 33, 20, 33, i);
    EXPECT_TRUE(std::equal(expect.pixels.begin(), expect.pixels.end(), b.frame.borrowed));
    EXPECT_EQ(a.frame.pixels, expect.pixels);
  }
  EXPECT_FALSE(in_place.next(&b));
  std::remove(path.c_str());
}

/// Writes three chunks of 50 tick messages each; returns the chunk start offsets.
std::vector<std::uint64_t> writeThreeChunks(const std::string& path, McapCompression c,
                                            bool close = true) {
  McapWriterOptions opt;
  opt.compression = c;
  RecordingWriter w;
  EXPECT_TRUE(w.open(path, opt).ok());
  std::vector<std::uint64_t> offsets;
  for (int chunk = 0; chunk < 3; ++chunk) {
    offsets.push_back(w.mcap().bytesWritten());
    for (int i = 0; i < 50; ++i) {
      const int k = chunk * 50 + i;
      EXPECT_TRUE(w.write(WheelTicks{static_cast<std::uint64_t>(k) * 1000, k, 2 * k}).ok());
    }
    EXPECT_TRUE(w.flush().ok());
  }
  if (close) {
    EXPECT_TRUE(w.close().ok());
  } else {
    // Simulate kill -9: copy what is on disk while the writer is still open.
    const std::vector<std::uint8_t> bytes = readFile(path);
    writeFile(path + ".copy", bytes);
  }
  return offsets;
}

std::vector<std::int64_t> readTicks(RecordingReader& r) {
  std::vector<std::int64_t> left;
  RecordingEvent ev;
  while (r.next(&ev))
    if (ev.kind == RecordingEvent::Kind::kWheelTicks) left.push_back(ev.ticks.left_ticks);
  return left;
}

std::vector<std::int64_t> range(int from, int to) {
  std::vector<std::int64_t> v;
  for (int i = from; i < to; ++i) v.push_back(i);
  return v;
}

TEST_P(McapCompressionTest, CorruptChunkIsReportedWithFileAndOffsetAndSkipped) {
  const std::string path = tempPath(std::string("corrupt_") + mcapCompressionName(GetParam()));
  const std::vector<std::uint64_t> offsets = writeThreeChunks(path, GetParam());
  std::vector<std::uint8_t> bytes = readFile(path);
  const std::size_t flip = static_cast<std::size_t>(offsets[1] + 70);  // inside chunk 2's data
  ASSERT_LT(flip, offsets[2]);
  bytes[flip] ^= 0x5A;
  writeFile(path, bytes);

  RecordingReader r;
  ASSERT_TRUE(r.open(path).ok());
  std::vector<std::int64_t> expect = range(0, 50);
  const std::vector<std::int64_t> tail = range(100, 150);
  expect.insert(expect.end(), tail.begin(), tail.end());
  EXPECT_EQ(readTicks(r), expect);
  EXPECT_EQ(r.mcap().chunksSkipped(), 1u);
  EXPECT_TRUE(anyIssueContains(r.issues(), path + ": chunk at offset " + std::to_string(offsets[1]),
                               "skipped"))
      << joined(r.issues());
  std::remove(path.c_str());
}

TEST_P(McapCompressionTest, DamagedChunkHeaderIsSkippedAndLaterChunksFound) {
  const std::string path = tempPath(std::string("header_") + mcapCompressionName(GetParam()));
  const std::vector<std::uint64_t> offsets = writeThreeChunks(path, GetParam());
  std::vector<std::uint8_t> bytes = readFile(path);
  bytes[static_cast<std::size_t>(offsets[1]) + 8] = 0x7F;  // chunk 2 length: beyond the file
  writeFile(path, bytes);
  RecordingReader r;
  ASSERT_TRUE(r.open(path).ok());
  std::vector<std::int64_t> expect = range(0, 50);
  const std::vector<std::int64_t> tail = range(100, 150);
  expect.insert(expect.end(), tail.begin(), tail.end());
  EXPECT_EQ(readTicks(r), expect);
  EXPECT_TRUE(anyIssueContains(r.issues(), "offset " + std::to_string(offsets[1])))
      << joined(r.issues());
  std::remove(path.c_str());
}

TEST_P(McapCompressionTest, WrongUncompressedSizeFieldIsReportedNotTrusted) {
  const std::string path = tempPath(std::string("usize_") + mcapCompressionName(GetParam()));
  const std::vector<std::uint64_t> offsets = writeThreeChunks(path, GetParam());
  std::vector<std::uint8_t> bytes = readFile(path);
  // Chunk record: opcode, length, start, end, uncompressed_size (not covered by the CRC).
  bytes[static_cast<std::size_t>(offsets[1]) + 1 + 8 + 8 + 8 + 1] ^= 0x01;  // +256 bytes
  writeFile(path, bytes);
  RecordingReader r;
  ASSERT_TRUE(r.open(path).ok());
  std::vector<std::int64_t> expect = range(0, 50);
  const std::vector<std::int64_t> tail = range(100, 150);
  expect.insert(expect.end(), tail.begin(), tail.end());
  EXPECT_EQ(readTicks(r), expect);
  EXPECT_TRUE(anyIssueContains(r.issues(), "chunk at offset " + std::to_string(offsets[1])))
      << joined(r.issues());
  std::remove(path.c_str());
}

TEST_P(McapCompressionTest, KilledWriterLeavesEveryFlushedChunkReadable) {
  const std::string path = tempPath(std::string("killed_") + mcapCompressionName(GetParam()));
  writeThreeChunks(path, GetParam(), /*close=*/false);
  RecordingReader r;
  ASSERT_TRUE(r.open(path + ".copy").ok());
  EXPECT_FALSE(r.mcap().hasSummary());
  EXPECT_EQ(readTicks(r), range(0, 150));
  EXPECT_TRUE(anyIssueContains(r.issues(), path + ".copy", "not closed")) << joined(r.issues());
  std::remove(path.c_str());
  std::remove((path + ".copy").c_str());
}

TEST_P(McapCompressionTest, TruncatedFileYieldsItsReadablePart) {
  const std::string path = tempPath(std::string("trunc_") + mcapCompressionName(GetParam()));
  const std::vector<std::uint64_t> offsets = writeThreeChunks(path, GetParam());
  std::vector<std::uint8_t> bytes = readFile(path);
  bytes.resize(static_cast<std::size_t>(offsets[2]) + 40);  // cut inside chunk 3
  writeFile(path, bytes);
  RecordingReader r;
  ASSERT_TRUE(r.open(path).ok());
  EXPECT_EQ(readTicks(r), range(0, 100));
  EXPECT_TRUE(anyIssueContains(r.issues(), path + ": offset " + std::to_string(offsets[2])))
      << joined(r.issues());
  std::remove(path.c_str());
}

INSTANTIATE_TEST_SUITE_P(AllCompressions, McapCompressionTest,
                         ::testing::Values(McapCompression::kNone, McapCompression::kZstd,
                                           McapCompression::kLz4),
                         [](const ::testing::TestParamInfo<McapCompression>& p) {
                           const char* n = mcapCompressionName(p.param);
                           return std::string(*n ? n : "none");
                         });

TEST(McapWriter, DataSectionAndSummaryCrcsAreThoseOfTheFileBytes) {
  const std::string path = tempPath("crc");
  writeThreeChunks(path, McapCompression::kZstd);
  const std::vector<std::uint8_t> b = readFile(path);
  auto u64 = [&](std::size_t at) {
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(b[at + i]) << (8 * i);
    return v;
  };
  auto u32 = [&](std::size_t at) { return static_cast<std::uint32_t>(u64(at) & 0xFFFFFFFFu); };
  ASSERT_GT(b.size(), 60u);
  const std::size_t footer = b.size() - 8 - 29;
  ASSERT_EQ(b[footer], 0x02);
  const std::size_t summary_start = static_cast<std::size_t>(u64(footer + 9));
  const std::size_t data_end = summary_start - 13;  // DataEnd: 1 + 8 + 4 bytes
  ASSERT_EQ(b[data_end], 0x0F);
  EXPECT_EQ(u32(data_end + 9), crc32(b.data(), data_end));
  EXPECT_EQ(u32(footer + 25), crc32(b.data() + summary_start, footer + 25 - summary_start));
  EXPECT_EQ(std::memcmp(b.data() + b.size() - 8, "\x89MCAP0\r\n", 8), 0);
  std::remove(path.c_str());
}

// The summary's ChunkIndex records are read back from the data section at close(): each must
// name a chunk's offset, length, times and sizes and its MessageIndex records, also when the
// summary is longer than the piece close() writes at once (3000 chunks: about 290 kB).
TEST(McapWriter, ChunkIndexesOfALongRecordingDescribeEveryChunk) {
  const std::string path = tempPath("chunk_indexes");
  McapWriter w;
  ASSERT_TRUE(w.open(path, McapWriterOptions{McapCompression::kNone}).ok());
  std::uint16_t a = 0, b = 0, schema = 0;
  ASSERT_TRUE(w.addSchema("s", "jsonschema", "{}", &schema).ok());
  ASSERT_TRUE(w.addChannel("/a", "json", schema, {}, &a).ok());
  ASSERT_TRUE(w.addChannel("/b", "json", schema, {}, &b).ok());
  constexpr int kChunks = 3000;
  for (int i = 0; i < kChunks; ++i) {
    ASSERT_TRUE(w.write(a, 10 * i, "{}", 2).ok());
    if (i % 3 == 0) {
      ASSERT_TRUE(w.write(b, 10 * i + 5, "{\"x\":1}", 7).ok());
    }
    ASSERT_TRUE(w.flushChunk().ok());
  }
  ASSERT_TRUE(w.close().ok());
  EXPECT_EQ(w.chunkCount(), static_cast<std::uint32_t>(kChunks));
  const std::vector<std::uint8_t> f = readFile(path);
  auto le = [&](std::uint64_t at, int n) {
    std::uint64_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | f.at(static_cast<std::size_t>(at) + i);
    return v;
  };
  const std::uint64_t footer = f.size() - 8 - 29;
  ASSERT_EQ(f[footer], 0x02);
  EXPECT_EQ(le(footer + 25, 4),
            crc32(f.data() + le(footer + 9, 8), footer + 25 - le(footer + 9, 8)));
  int indexes = 0;
  for (std::uint64_t pos = le(footer + 9, 8); pos < footer; pos += 9 + le(pos + 1, 8)) {
    if (f[pos] != 0x08) continue;  // ChunkIndex
    const std::uint64_t chunk = le(pos + 25, 8), length = le(pos + 33, 8);
    ASSERT_EQ(f[chunk], 0x06) << "ChunkIndex " << indexes;
    EXPECT_EQ(9 + le(chunk + 1, 8), length);
    EXPECT_EQ(le(pos + 9, 8), le(chunk + 9, 8));    // message_start_time
    EXPECT_EQ(le(pos + 17, 8), le(chunk + 17, 8));  // message_end_time
    EXPECT_EQ(le(pos + 9, 8), 10u * indexes);
    const std::uint64_t n_offsets = le(pos + 41, 4) / 10;
    EXPECT_EQ(n_offsets, indexes % 3 == 0 ? 2u : 1u);
    std::uint64_t index_end = chunk + length;
    for (std::uint64_t k = 0; k < n_offsets; ++k) {
      const std::uint64_t at = pos + 45 + 10 * k;
      EXPECT_EQ(le(at, 2), k == 0 ? a : b);
      EXPECT_EQ(le(at + 2, 8), index_end);
      ASSERT_EQ(f[index_end], 0x07);
      EXPECT_EQ(le(index_end + 9, 2), le(at, 2));
      index_end += 9 + le(index_end + 1, 8);
    }
    const std::uint64_t tail = pos + 45 + 10 * n_offsets;
    EXPECT_EQ(le(tail, 8), index_end - chunk - length);  // message_index_length
    EXPECT_EQ(le(tail + 8, 4), 0u);                      // compression ""
    EXPECT_EQ(le(tail + 12, 8), le(chunk + 41, 8));      // compressed_size
    EXPECT_EQ(le(tail + 20, 8), le(chunk + 25, 8));      // uncompressed_size
    ++indexes;
  }
  EXPECT_EQ(indexes, kChunks);
  RecordingReader r;
  ASSERT_TRUE(r.open(path).ok());
  EXPECT_TRUE(r.issues().empty()) << joined(r.issues());
  std::remove(path.c_str());
}

TEST(McapReader, MessagesOfOverlappingChunksComeOutInTimeOrder) {
  const std::string path = tempPath("overlap");
  McapWriter w;
  ASSERT_TRUE(w.open(path).ok());
  std::uint16_t ch = 0;
  ASSERT_TRUE(w.addChannel("/x", "raw", 0, {}, &ch).ok());
  for (std::uint64_t t : {100, 300, 500}) ASSERT_TRUE(w.write(ch, t, &t, sizeof t).ok());
  ASSERT_TRUE(w.flushChunk().ok());
  for (std::uint64_t t : {50, 200, 400, 600}) ASSERT_TRUE(w.write(ch, t, &t, sizeof t).ok());
  ASSERT_TRUE(w.close().ok());
  McapReader r;
  ASSERT_TRUE(r.open(path).ok());
  McapMessage m;
  std::vector<std::uint64_t> times;
  while (r.next(&m)) times.push_back(m.log_time_ns);
  EXPECT_EQ(times, (std::vector<std::uint64_t>{50, 100, 200, 300, 400, 500, 600}));
  r.rewind();
  ASSERT_TRUE(r.next(&m));
  EXPECT_EQ(m.log_time_ns, 50u);
  std::remove(path.c_str());
}

TEST(McapReader, MissingEmptyAndNonMcapFilesAreClearErrors) {
  McapReader r;
  const std::string missing = tempPath("does_not_exist.mcap");
  McapResult res = r.open(missing);
  EXPECT_FALSE(res.ok());
  EXPECT_NE(res.error.find(missing), std::string::npos);
  EXPECT_NE(res.error.find("cannot open"), std::string::npos);

  const std::string empty = tempPath("empty.mcap");
  writeFile(empty, {});
  res = r.open(empty);
  EXPECT_FALSE(res.ok());
  EXPECT_NE(res.error.find(empty + ": file is empty"), std::string::npos) << res.error;

  const std::string text = tempPath("text.mcap");
  const std::string hello = "hello, this is not a recording\n";
  writeFile(text, std::vector<std::uint8_t>(hello.begin(), hello.end()));
  res = r.open(text);
  EXPECT_FALSE(res.ok());
  EXPECT_NE(res.error.find(text + ": not an MCAP file"), std::string::npos) << res.error;

  // Just the magic: a recording killed right after it started. Opens, holds nothing.
  const std::string magic = tempPath("magic.mcap");
  writeFile(magic, {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'});
  res = r.open(magic);
  EXPECT_TRUE(res.ok()) << res.error;
  McapMessage m;
  EXPECT_FALSE(r.next(&m));
  EXPECT_TRUE(anyIssueContains(r.issues(), magic, "not closed"));
  for (const auto& p : {empty, text, magic}) std::remove(p.c_str());
}

TEST(McapWriter, WriteErrorsNameTheFileAndStick) {
  McapWriter w;
  McapResult res = w.open("/nonexistent-dir/x.mcap");
  EXPECT_FALSE(res.ok());
  EXPECT_NE(res.error.find("/nonexistent-dir/x.mcap: cannot create"), std::string::npos);
  if (::access("/dev/full", W_OK) == 0) {
    McapWriter full;
    res = full.open("/dev/full");  // every write fails with ENOSPC
    EXPECT_FALSE(res.ok());
    EXPECT_NE(res.error.find("/dev/full: write failed at offset 0"), std::string::npos)
        << res.error;
    std::uint16_t id = 0;
    EXPECT_FALSE(full.addChannel("/x", "raw", 0, {}, &id).ok());  // sticky
  }
}

TEST(RecordingReader, UndecodableMessagesAreReportedAndSkipped) {
  const std::string path = tempPath("baddecode");
  McapWriter w;
  ASSERT_TRUE(w.open(path).ok());
  std::uint16_t ticks = 0, image = 0;
  ASSERT_TRUE(w.addChannel(kTopicWheelTicks, "json", 0, {}, &ticks).ok());
  ASSERT_TRUE(w.addChannel(kTopicCameraImage, "cdr", 0, {}, &image).ok());
  const std::string good = R"({"stamp_ns":1,"left_ticks":4,"right_ticks":5})";
  const std::string bad_json = R"({"stamp_ns":2,"left_ticks":)";
  const std::string missing = R"({"stamp_ns":3,"left_ticks":4})";
  const std::string nan = R"({"stamp_ns":3,"left_ticks":4.5,"right_ticks":1})";
  ASSERT_TRUE(w.write(ticks, 1, good.data(), good.size()).ok());
  ASSERT_TRUE(w.write(ticks, 2, bad_json.data(), bad_json.size()).ok());
  ASSERT_TRUE(w.write(ticks, 3, missing.data(), missing.size()).ok());
  ASSERT_TRUE(w.write(ticks, 4, nan.data(), nan.size()).ok());
  const std::uint8_t short_image[6] = {0, 1, 0, 0, 1, 2};
  ASSERT_TRUE(w.write(image, 5, short_image, sizeof short_image).ok());
  ASSERT_TRUE(w.close().ok());
  RecordingReader r;
  ASSERT_TRUE(r.open(path).ok());
  EXPECT_EQ(readTicks(r), (std::vector<std::int64_t>{4}));
  const std::vector<std::string> issues = r.issues();
  EXPECT_EQ(issues.size(), 4u) << joined(issues);
  EXPECT_TRUE(anyIssueContains(issues, "/odometry/wheel_ticks message at 3 ns",
                               "missing field 'right_ticks'"));
  EXPECT_TRUE(anyIssueContains(issues, "/camera/image message at 5 ns", "cut short"));
  std::remove(path.c_str());
}

// /camera/exposure annotates the frame of the same stamp; frames without it (and recordings
// written before the channel existed) read as exposure 0 = unknown; a bad exposure message is
// an issue and leaves its frame unknown.
TEST(RecordingReader, CameraExposureReachesTheFrameOfItsStamp) {
  const std::string path = tempPath("exposure");
  std::vector<std::uint8_t> px(6 * 4, 7);
  {
    RecordingWriter w;
    ASSERT_TRUE(w.open(path).ok());
    ASSERT_TRUE(w.writeFrame(10, GrayView(px.data(), 6, 4), "camera", 8000, 2.5f).ok());
    ASSERT_TRUE(w.writeFrame(20, GrayView(px.data(), 6, 4)).ok());  // exposure not reported
    GrayFrame f;
    f.stamp_ns = 30;
    f.width = 6;
    f.height = 4;
    f.stride = 6;
    f.pixels = px;
    f.exposure_us = 12345;
    ASSERT_TRUE(w.write(f).ok());
    ASSERT_TRUE(w.close().ok());
  }
  RecordingReader r;
  ASSERT_TRUE(r.open(path).ok());
  std::vector<std::pair<std::uint64_t, std::int32_t>> got;
  float gain10 = 0.0f;
  RecordingEvent ev;
  while (r.next(&ev)) {
    ASSERT_EQ(ev.kind, RecordingEvent::Kind::kFrame);  // exposure is not an event of its own
    got.emplace_back(ev.stamp_ns, ev.frame.exposure_us);
    if (ev.stamp_ns == 10) gain10 = ev.frame.analogue_gain;
  }
  EXPECT_EQ(
      got, (std::vector<std::pair<std::uint64_t, std::int32_t>>{{10, 8000}, {20, 0}, {30, 12345}}));
  EXPECT_FLOAT_EQ(gain10, 2.5f);
  EXPECT_TRUE(r.issues().empty()) << joined(r.issues());
  EXPECT_EQ(r.ignored(), 0u);
  std::remove(path.c_str());
}

TEST(RecordingReader, BadCameraExposureIsAnIssueAndTheFrameStaysUnknown) {
  const std::string path = tempPath("badexposure");
  McapWriter w;
  ASSERT_TRUE(w.open(path).ok());
  std::uint16_t exposure = 0, image = 0;
  ASSERT_TRUE(w.addChannel(kTopicCameraExposure, "json", 0, {}, &exposure).ok());
  ASSERT_TRUE(w.addChannel(kTopicCameraImage, "cdr", 0, {}, &image).ok());
  const std::string negative = R"({"stamp_ns":5,"exposure_us":-3})";
  ASSERT_TRUE(w.write(exposure, 5, negative.data(), negative.size()).ok());
  std::vector<std::uint8_t> px(4 * 2, 1);
  const std::vector<std::uint8_t> img = encodeImageCdr(5, GrayView(px.data(), 4, 2), "camera");
  ASSERT_TRUE(w.write(image, 5, img.data(), img.size()).ok());
  ASSERT_TRUE(w.close().ok());
  RecordingReader r;
  ASSERT_TRUE(r.open(path).ok());
  RecordingEvent ev;
  ASSERT_TRUE(r.next(&ev));
  EXPECT_EQ(ev.kind, RecordingEvent::Kind::kFrame);
  EXPECT_EQ(ev.frame.exposure_us, 0);
  EXPECT_TRUE(
      anyIssueContains(r.issues(), "/camera/exposure message at 5 ns", "exposure_us must be"))
      << joined(r.issues());
  std::remove(path.c_str());
}

// The default chunk closes at 1 MiB of records: three 640 x 480 frames (a replaying reader's
// memory scales with it: docs/realtime.md's memory budget).
TEST(RecordingWriter, DefaultChunksCloseAtOneMiBOfRecords) {
  const std::string path = tempPath("default_chunks");
  RecordingWriter w;
  ASSERT_TRUE(w.open(path, McapWriterOptions{}).ok());
  std::vector<std::uint8_t> pixels(640 * 480);
  constexpr int kFrames = 9;  // 0.9 s: the 2 s duration limit does not bind
  for (int i = 0; i < kFrames; ++i)
    ASSERT_TRUE(w.writeFrame(static_cast<std::uint64_t>(i) * 100'000'000,
                             GrayView(pixels.data(), 640, 480)).ok());
  ASSERT_TRUE(w.close().ok());
  RecordingReader r;
  ASSERT_TRUE(r.open(path).ok());
  EXPECT_EQ(r.mcap().chunkCount(), 3u);
  std::remove(path.c_str());
}

// A topic filter keeps only its topics; readers sharing a scratch read the same events as a
// reader of its own; after the first three messages (the caller's, the pending and the decoded
// message buffer in the pool), reading allocates nothing.
TEST(RecordingReader, FilteredReadersShareAScratchAndAllocateNothingOnceWarm) {
  const std::string path = tempPath("filtered");
  RecordingWriter w;
  McapWriterOptions opt;
  opt.chunk_size_bytes = 3 * 64 * 48;  // a chunk every three frames
  ASSERT_TRUE(w.open(path, opt).ok());
  std::vector<std::uint8_t> pixels(64 * 48);
  constexpr int kFrames = 30;
  for (int i = 0; i < kFrames; ++i) {
    const auto t_ns = static_cast<std::uint64_t>(i) * 10'000'000;
    pixels[0] = static_cast<std::uint8_t>(i);
    ASSERT_TRUE(w.writeFrame(t_ns, GrayView(pixels.data(), 64, 48)).ok());
    ASSERT_TRUE(w.write(WheelTicks{t_ns + 1, i, -i}).ok());
    ASSERT_TRUE(w.write(VisualOdometry{t_ns + 2, 0.5, 0.1}).ok());
  }
  ASSERT_TRUE(w.close().ok());
  auto scratch = std::make_shared<McapChunkScratch>();
  RecordingReader frames, ticks;
  frames.shareScratch(scratch);
  ticks.shareScratch(scratch);
  frames.setTopicFilter({kTopicCameraImage});
  ticks.setTopicFilter({kTopicWheelTicks});
  ASSERT_TRUE(frames.open(path).ok());
  ASSERT_TRUE(ticks.open(path).ok());
  ASSERT_GE(frames.mcap().chunkCount(), 8u);
  RecordingEvent f, t;
  int n_frames = 0, n_ticks = 0;
  std::uint64_t allocations = 0;
  for (int i = 0; i < kFrames; ++i) {
    const test::AllocationScope scope;
    const bool got_frame = frames.next(&f), got_ticks = ticks.next(&t);
    if (i >= 3) allocations += scope.allocations();
    ASSERT_TRUE(got_frame && got_ticks) << i;
    EXPECT_EQ(f.kind, RecordingEvent::Kind::kFrame);
    EXPECT_EQ(f.frame.pixels[0], static_cast<std::uint8_t>(i));
    EXPECT_EQ(t.kind, RecordingEvent::Kind::kWheelTicks);
    EXPECT_EQ(t.ticks.left_ticks, i);
    n_frames += 1;
    n_ticks += 1;
  }
  EXPECT_FALSE(frames.next(&f));  // nothing but the filtered topic
  EXPECT_FALSE(ticks.next(&t));
  EXPECT_EQ(n_frames, kFrames);
  EXPECT_EQ(n_ticks, kFrames);
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(frames.issues().empty()) << joined(frames.issues());
  std::remove(path.c_str());
}

}  // namespace
}  // namespace signloc::platform
