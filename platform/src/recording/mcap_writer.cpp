// MCAP writer (see mcap_writer.hpp for the layout and the crash-safety contract).
#define _FILE_OFFSET_BITS 64  // NOLINT: large files on 32-bit armhf
#include "signloc/platform/mcap_writer.hpp"

#include <fcntl.h>
#include <lz4frame.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>

#include "mcap_internal.hpp"

namespace signloc::platform {

using namespace mcap_detail;

namespace {

std::array<std::uint32_t, 256> makeCrcTable() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (0xEDB88320u ^ (c >> 1)) : (c >> 1);
    table[i] = c;
  }
  return table;
}

}  // namespace

std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc) noexcept {
  static const std::array<std::uint32_t, 256> kTable = makeCrcTable();
  const auto* p = static_cast<const std::uint8_t*>(data);
  std::uint32_t c = crc ^ 0xFFFFFFFFu;
  for (std::size_t i = 0; i < size; ++i) c = kTable[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

const char* mcapCompressionName(McapCompression compression) noexcept {
  switch (compression) {
    case McapCompression::kZstd:
      return "zstd";
    case McapCompression::kLz4:
      return "lz4";
    case McapCompression::kNone:
      break;
  }
  return "";
}

McapWriter::~McapWriter() {
  if (isOpen()) (void)close();
}

McapResult McapWriter::fail(const std::string& what) {
  if (sticky_error_.empty()) sticky_error_ = path_ + ": " + what;
  return McapResult{sticky_error_};
}

McapResult McapWriter::writeBytes(const std::vector<std::uint8_t>& bytes, bool flush) {
  if (!sticky_error_.empty()) return McapResult{sticky_error_};
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      return fail(std::string("write failed at offset ") + std::to_string(offset_ + done) + ": " +
                  std::strerror(errno) + " (the chunks before this offset are intact)");
    }
    done += static_cast<std::size_t>(n);
  }
  data_crc_ = crc32(bytes.data(), bytes.size(), data_crc_);
  offset_ += bytes.size();
  if (flush && options_.fsync_each_chunk && ::fsync(fd_) != 0)
    return fail(std::string("fsync failed: ") + std::strerror(errno));
  return {};
}

McapResult McapWriter::open(const std::string& path, const McapWriterOptions& options) {
  if (isOpen()) return McapResult{path_ + ": writer already open"};
  // Fresh state (a writer may be reused after close()).
  sticky_error_.clear();
  offset_ = 0;
  data_crc_ = 0;
  schemas_.clear();
  channels_.clear();
  sequence_.clear();
  channel_counts_.clear();
  chunk_records_.clear();
  chunk_index_.clear();
  chunk_count_ = 0;
  message_count_ = start_ns_ = end_ns_ = 0;
  chunk_messages_ = 0;
  path_ = path;
  options_ = options;
  // Read and write: close() reads the chunk headers back for the summary.
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) return fail(std::string("cannot create: ") + std::strerror(errno));
  std::vector<std::uint8_t> out;
  ByteWriter w(&out);
  w.bytes(kMagic, sizeof kMagic);
  const std::size_t at = w.beginRecord(kHeader);
  w.str(options.profile);
  w.str(options.library);
  w.endRecord(at);
  McapResult r = writeBytes(out, true);
  data_start_ = offset_;
  return r;
}

McapResult McapWriter::addSchema(const std::string& name, const std::string& encoding,
                                 const std::string& data, std::uint16_t* id) {
  if (!isOpen()) return McapResult{path_ + ": writer not open"};
  if (schemas_.size() >= 65535) return fail("too many schemas");
  SchemaRec rec{static_cast<std::uint16_t>(schemas_.size() + 1), name, encoding, data};
  std::vector<std::uint8_t> out;
  ByteWriter w(&out);
  const std::size_t at = w.beginRecord(kSchema);
  w.u16(rec.id);
  w.str(rec.name);
  w.str(rec.encoding);
  w.str(rec.data);  // uint32 length-prefixed bytes: same encoding as a string
  w.endRecord(at);
  McapResult r = writeBytes(out, true);
  if (!r.ok()) return r;
  *id = rec.id;
  schemas_.push_back(std::move(rec));
  return {};
}

namespace {
void writeChannel(ByteWriter& w, std::uint16_t id, std::uint16_t schema_id,
                  const std::string& topic, const std::string& encoding,
                  const std::map<std::string, std::string>& metadata) {
  const std::size_t at = w.beginRecord(kChannel);
  w.u16(id);
  w.u16(schema_id);
  w.str(topic);
  w.str(encoding);
  const std::size_t m = w.beginBlock32();
  for (const auto& [k, v] : metadata) {
    w.str(k);
    w.str(v);
  }
  w.endBlock32(m);
  w.endRecord(at);
}
}  // namespace

McapResult McapWriter::addChannel(const std::string& topic, const std::string& message_encoding,
                                  std::uint16_t schema_id,
                                  const std::map<std::string, std::string>& metadata,
                                  std::uint16_t* id) {
  if (!isOpen()) return McapResult{path_ + ": writer not open"};
  if (schema_id > schemas_.size())
    return McapResult{path_ + ": channel " + topic + " refers to unknown schema " +
                      std::to_string(schema_id)};
  if (channels_.size() >= 65535) return fail("too many channels");
  ChannelRec rec{static_cast<std::uint16_t>(channels_.size()), schema_id, topic, message_encoding,
                 metadata};
  std::vector<std::uint8_t> out;
  ByteWriter w(&out);
  writeChannel(w, rec.id, rec.schema_id, rec.topic, rec.encoding, rec.metadata);
  McapResult r = writeBytes(out, true);
  if (!r.ok()) return r;
  *id = rec.id;
  channels_.push_back(std::move(rec));
  return {};
}

McapResult McapWriter::write(std::uint16_t channel_id, std::uint64_t time_ns, const void* data,
                             std::size_t size) {
  if (!isOpen()) return McapResult{path_ + ": writer not open"};
  if (!sticky_error_.empty()) return McapResult{sticky_error_};
  if (channel_id >= channels_.size())
    return McapResult{path_ + ": message on unknown channel " + std::to_string(channel_id)};
  if (!chunk_records_.empty() &&
      (chunk_records_.size() + size > options_.chunk_size_bytes ||
       (time_ns > chunk_start_ns_ && time_ns - chunk_start_ns_ > options_.chunk_duration_ns))) {
    McapResult r = flushChunk();
    if (!r.ok()) return r;
  }
  if (chunk_records_.empty()) {
    chunk_start_ns_ = time_ns;
    chunk_end_ns_ = time_ns;
  }
  chunk_start_ns_ = std::min(chunk_start_ns_, time_ns);
  chunk_end_ns_ = std::max(chunk_end_ns_, time_ns);
  chunk_index_[channel_id].emplace_back(time_ns, chunk_records_.size());
  ByteWriter w(&chunk_records_);
  const std::size_t at = w.beginRecord(kMessage);
  w.u16(channel_id);
  w.u32(sequence_[channel_id]++);
  w.u64(time_ns);  // log_time
  w.u64(time_ns);  // publish_time
  w.bytes(data, size);
  w.endRecord(at);
  if (message_count_ == 0) {
    start_ns_ = end_ns_ = time_ns;
  }
  start_ns_ = std::min(start_ns_, time_ns);
  end_ns_ = std::max(end_ns_, time_ns);
  ++message_count_;
  ++chunk_messages_;
  ++channel_counts_[channel_id];
  return {};
}

McapResult McapWriter::flushChunk() {
  if (!isOpen()) return McapResult{path_ + ": writer not open"};
  if (!sticky_error_.empty()) return McapResult{sticky_error_};
  if (chunk_records_.empty()) return {};
  // Compress.
  std::vector<std::uint8_t>& compressed = chunk_compressed_;
  const std::uint8_t* payload = chunk_records_.data();
  std::size_t payload_size = chunk_records_.size();
  if (options_.compression == McapCompression::kZstd) {
    compressed.resize(ZSTD_compressBound(chunk_records_.size()));
    const std::size_t n = ZSTD_compress(compressed.data(), compressed.size(), chunk_records_.data(),
                                        chunk_records_.size(), options_.zstd_level);
    if (ZSTD_isError(n))
      return fail(std::string("zstd compression failed: ") + ZSTD_getErrorName(n));
    payload = compressed.data();
    payload_size = n;
  } else if (options_.compression == McapCompression::kLz4) {
    LZ4F_preferences_t prefs;
    std::memset(&prefs, 0, sizeof prefs);
    prefs.frameInfo.contentSize = chunk_records_.size();
    compressed.resize(LZ4F_compressFrameBound(chunk_records_.size(), &prefs));
    const std::size_t n = LZ4F_compressFrame(compressed.data(), compressed.size(),
                                             chunk_records_.data(), chunk_records_.size(), &prefs);
    if (LZ4F_isError(n))
      return fail(std::string("lz4 compression failed: ") + LZ4F_getErrorName(n));
    payload = compressed.data();
    payload_size = n;
  }
  std::vector<std::uint8_t>& out = chunk_out_;
  out.clear();
  out.reserve(payload_size + 256);
  ByteWriter w(&out);
  const std::size_t at = w.beginRecord(kChunk);
  w.u64(chunk_start_ns_);
  w.u64(chunk_end_ns_);
  w.u64(chunk_records_.size());
  w.u32(crc32(chunk_records_.data(), chunk_records_.size()));
  w.str(mcapCompressionName(options_.compression));
  w.u64(payload_size);
  w.bytes(payload, payload_size);
  w.endRecord(at);
  for (const auto& [channel, entries] : chunk_index_) {
    if (entries.empty()) continue;
    const std::size_t mi = w.beginRecord(kMessageIndex);
    w.u16(channel);
    const std::size_t arr = w.beginBlock32();
    for (const auto& [t, off] : entries) {
      w.u64(t);
      w.u64(off);
    }
    w.endBlock32(arr);
    w.endRecord(mi);
  }
  McapResult r = writeBytes(out, true);
  if (!r.ok()) return r;  // the chunk stays buffered; nothing on disk was touched
  ++chunk_count_;
  chunk_records_.clear();
  for (auto& entry : chunk_index_) entry.second.clear();
  chunk_messages_ = 0;
  return {};
}

bool McapWriter::readBack(std::uint64_t offset, void* data, std::size_t size) const {
  auto* p = static_cast<std::uint8_t*>(data);
  while (size > 0) {
    const ssize_t n = ::pread(fd_, p, size, static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n;
    size -= static_cast<std::size_t>(n);
    offset += static_cast<std::uint64_t>(n);
  }
  return true;
}

McapResult McapWriter::appendChunkIndexes(std::vector<std::uint8_t>& out,
                                          std::size_t* summary_begin, std::uint32_t* summary_crc) {
  constexpr std::size_t kFlushBytes = 256u << 10;  // bounds `out` for recordings of any length
  auto le = [](const std::uint8_t* p, int n) {
    std::uint64_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | p[i];
    return v;
  };
  const std::uint64_t data_end = offset_;  // the DataEnd record is still in `out`
  ByteWriter w(&out);
  std::uint8_t head[kRecordPrefix + 8 + 8 + 8 + 4 + 4];
  std::uint64_t pos = data_start_;
  while (pos < data_end) {
    if (!readBack(pos, head, kRecordPrefix))
      return fail("cannot read back the record at offset " + std::to_string(pos));
    const std::uint64_t record_end = pos + kRecordPrefix + le(head + 1, 8);
    if (head[0] != kChunk) {  // a Schema or Channel between chunks
      pos = record_end;
      continue;
    }
    // Chunk: start, end, uncompressed size, CRC, compression (u32 length + name), compressed size.
    std::uint8_t compressed_size[8];
    if (!readBack(pos, head, sizeof head) ||
        !readBack(pos + sizeof head + le(head + 37, 4), compressed_size, sizeof compressed_size))
      return fail("cannot read back the chunk at offset " + std::to_string(pos));
    const std::size_t at = w.beginRecord(kChunkIndex);
    w.u64(le(head + 9, 8));
    w.u64(le(head + 17, 8));
    w.u64(pos);
    w.u64(record_end - pos);
    const std::size_t offsets = w.beginBlock32();
    std::uint64_t index = record_end;  // its MessageIndex records follow it, one per channel
    std::uint8_t mi[kRecordPrefix + 2];
    while (index < data_end && readBack(index, mi, kRecordPrefix) && mi[0] == kMessageIndex) {
      if (!readBack(index, mi, sizeof mi))
        return fail("cannot read back the message index at offset " + std::to_string(index));
      w.u16(static_cast<std::uint16_t>(le(mi + kRecordPrefix, 2)));
      w.u64(index);
      index += kRecordPrefix + le(mi + 1, 8);
    }
    w.endBlock32(offsets);
    w.u64(index - record_end);
    w.str(mcapCompressionName(options_.compression));
    w.u64(le(compressed_size, 8));
    w.u64(le(head + 25, 8));
    w.endRecord(at);
    pos = index;
    if (out.size() >= kFlushBytes) {
      *summary_crc = crc32(out.data() + *summary_begin, out.size() - *summary_begin, *summary_crc);
      McapResult r = writeBytes(out, false);
      if (!r.ok()) return r;
      out.clear();
      *summary_begin = 0;
    }
  }
  return {};
}

McapResult McapWriter::close() {
  if (!isOpen()) return McapResult{path_.empty() ? "writer not open" : path_ + ": writer not open"};
  McapResult r = flushChunk();
  if (r.ok()) r = writeSummary();
  if (::close(fd_) != 0 && r.ok()) r = fail(std::string("close failed: ") + std::strerror(errno));
  fd_ = -1;
  return r;
}

McapResult McapWriter::writeSummary() {
  std::vector<std::uint8_t> out;
  ByteWriter w(&out);
  std::size_t at = w.beginRecord(kDataEnd);
  w.u32(data_crc_);
  w.endRecord(at);
  const std::uint64_t summary_start = offset_ + out.size();
  // File offsets: `out` may be written in pieces while the chunk indexes are appended.
  auto here = [&] { return offset_ + out.size(); };
  struct Group {
    std::uint8_t opcode;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](std::uint8_t opcode, std::uint64_t begin) {
    if (here() > begin) groups.push_back(Group{opcode, begin, here() - begin});
  };
  std::uint64_t begin = here();
  for (const SchemaRec& s : schemas_) {
    at = w.beginRecord(kSchema);
    w.u16(s.id);
    w.str(s.name);
    w.str(s.encoding);
    w.str(s.data);
    w.endRecord(at);
  }
  group(kSchema, begin);
  begin = here();
  for (const ChannelRec& c : channels_)
    writeChannel(w, c.id, c.schema_id, c.topic, c.encoding, c.metadata);
  group(kChannel, begin);
  begin = here();
  at = w.beginRecord(kStatistics);
  w.u64(message_count_);
  w.u16(static_cast<std::uint16_t>(schemas_.size()));
  w.u32(static_cast<std::uint32_t>(channels_.size()));
  w.u32(0);  // attachments
  w.u32(0);  // metadata
  w.u32(chunk_count_);
  w.u64(start_ns_);
  w.u64(end_ns_);
  const std::size_t m = w.beginBlock32();
  for (const auto& [channel, count] : channel_counts_) {
    w.u16(channel);
    w.u64(count);
  }
  w.endBlock32(m);
  w.endRecord(at);
  group(kStatistics, begin);
  begin = here();
  // Summary CRC: from the summary's first byte through the footer's summary_offset_start,
  // continued over the pieces of `out` written early.
  std::uint32_t summary_crc = 0;
  std::size_t summary_begin = static_cast<std::size_t>(summary_start - offset_);
  McapResult r = appendChunkIndexes(out, &summary_begin, &summary_crc);
  if (!r.ok()) return r;
  group(kChunkIndex, begin);
  const std::uint64_t summary_offset_start = here();
  for (const Group& g : groups) {
    at = w.beginRecord(kSummaryOffset);
    w.u8(g.opcode);
    w.u64(g.start);
    w.u64(g.length);
    w.endRecord(at);
  }
  at = w.beginRecord(kFooter);
  w.u64(summary_start);
  w.u64(summary_offset_start);
  w.patch64(at, 8 + 8 + 4);  // the length must be in place before it is hashed
  w.u32(crc32(out.data() + summary_begin, out.size() - summary_begin, summary_crc));
  w.endRecord(at);
  w.bytes(kMagic, sizeof kMagic);
  return writeBytes(out, true);
}

}  // namespace signloc::platform
