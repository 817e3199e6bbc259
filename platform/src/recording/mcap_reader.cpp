// MCAP reader (see mcap_reader.hpp for the damage-handling contract).
#define _FILE_OFFSET_BITS 64  // NOLINT: large files on 32-bit armhf
#include "signloc/platform/mcap_reader.hpp"

#include <fcntl.h>
#include <lz4frame.h>
#include <sys/stat.h>
#include <unistd.h>
#define ZSTD_STATIC_LINKING_ONLY  // ZSTD_d_stableOutBuffer: decode into `plain`, no window copy
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <new>

#include "mcap_internal.hpp"

namespace signloc::platform {

using namespace mcap_detail;

namespace {

/// Schema / channel / small records larger than this are treated as damage, not allocated.
constexpr std::uint64_t kMaxSmallRecord = 64u << 20;
/// A chunk larger than this (compressed or not) is treated as damage.
constexpr std::uint64_t kMaxChunkBytes = 1ull << 31;

std::string hex32(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08" PRIx32, v);
  return buf;
}

std::string opcodeName(std::uint8_t op) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "0x%02x", static_cast<unsigned>(op));
  return buf;
}

bool isReservedOpcode(std::uint8_t op) {
  return op == 0x00 || (op > kDataEnd && op < 0x80);
}

bool parseSchema(ByteReader& r, McapSchema* s) {
  s->id = r.u16();
  s->name = r.str();
  s->encoding = r.str();
  s->data = r.str();
  return r.ok();
}

bool parseChannel(ByteReader& r, McapChannel* c) {
  c->id = r.u16();
  c->schema_id = r.u16();
  c->topic = r.str();
  c->message_encoding = r.str();
  const std::uint32_t map_len = r.u32();
  if (!r.ok() || map_len > r.remaining()) return false;
  ByteReader m(r.here(), map_len);
  while (m.ok() && m.remaining() > 0) {
    std::string k = m.str();
    std::string v = m.str();
    if (m.ok()) c->metadata[k] = v;
  }
  r.skip(map_len);
  return r.ok() && m.ok();
}

}  // namespace

McapReader::~McapReader() {
  if (fd_ >= 0) ::close(fd_);
}

void McapReader::issue(const std::string& what) {
  issues_.push_back(path_ + ": " + what);
}

bool McapReader::readAt(std::uint64_t offset, void* out, std::size_t size) {
  if (offset > file_size_ || size > file_size_ - offset) return false;
  auto* p = static_cast<std::uint8_t*>(out);
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::pread(fd_, p + done, size - done, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

const McapChannel* McapReader::channelByTopic(const std::string& topic) const {
  for (const auto& [id, c] : channels_)
    if (c.topic == topic) return &c;
  return nullptr;
}

void McapReader::addSchema(const McapSchema& schema) {
  if (schema.id == 0) return;  // id 0 is reserved for "no schema"
  schemas_[schema.id] = schema;
}

void McapReader::addChannel(const McapChannel& channel) {
  channels_[channel.id] = channel;
}

bool McapReader::addDeclaration(std::uint8_t op, ByteReader& content) {
  if (op == kSchema) {
    McapSchema schema;
    if (!parseSchema(content, &schema)) return false;
    addSchema(schema);
    return true;
  }
  McapChannel channel;
  if (!parseChannel(content, &channel)) return false;
  addChannel(channel);
  return true;
}

McapResult McapReader::open(const std::string& path) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  file_size_ = 0;
  issues_.clear();
  schemas_.clear();
  channels_.clear();
  declared_.clear();
  chunks_.clear();
  has_summary_ = false;
  chunks_skipped_ = 0;
  rewind();
  path_ = path;
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) return McapResult{path + ": cannot open: " + std::strerror(errno)};
  struct stat st;
  if (::fstat(fd_, &st) != 0) return McapResult{path + ": cannot stat: " + std::strerror(errno)};
  if (!S_ISREG(st.st_mode)) return McapResult{path + ": not a regular file"};
  file_size_ = static_cast<std::uint64_t>(st.st_size);
  if (file_size_ == 0) return McapResult{path + ": file is empty (not an MCAP recording)"};
  std::uint8_t magic[8];
  if (file_size_ < sizeof magic || !readAt(0, magic, sizeof magic) ||
      std::memcmp(magic, kMagic, sizeof magic) != 0)
    return McapResult{path + ": not an MCAP file (the first 8 bytes are not the MCAP v0 magic)"};
  scan();
  readSummary();
  std::sort(chunks_.begin(), chunks_.end(), [](const ChunkRef& a, const ChunkRef& b) {
    return a.start_ns != b.start_ns ? a.start_ns < b.start_ns : a.offset < b.offset;
  });
  reported_.assign(chunks_.size(), false);
  reserveScratch();
  return {};
}

void McapReader::reserveScratch() {
  // The largest chunk's buffers, now: decoding then allocates nothing. A plain size beyond
  // kMaxReservedPlain (16 x the writer's default chunk; a damaged header is unchecked until the
  // chunk is decoded) is not reserved: such a chunk gets its buffer when decoded.
  constexpr std::uint64_t kMaxReservedPlain = 64u << 20;
  std::uint64_t record = 0, plain = 0;
  for (const ChunkRef& c : chunks_) {
    record = std::max(record, c.streamed ? std::min<std::uint64_t>(c.record_size, kStreamPieceBytes)
                                         : c.record_size);
    if (c.plain_size <= kMaxReservedPlain) plain = std::max(plain, c.plain_size);
  }
  try {
    if (!scratch_) scratch_ = std::make_shared<McapChunkScratch>();
    const std::lock_guard<std::mutex> lock(scratch_->mutex);
    scratch_->record.reserve(static_cast<std::size_t>(record));
    scratch_->plain.reserve(static_cast<std::size_t>(plain));
    if (scratch_->zstd == nullptr) scratch_->zstd = ZSTD_createDCtx();
  } catch (const std::bad_alloc&) {
    // decoding reports a chunk it has no memory for
  }
}

bool McapReader::parseChunkHeader(std::uint64_t offset, ChunkRef* ref, std::string* why) {
  std::uint8_t buf[kRecordPrefix + 64];
  const std::size_t n = static_cast<std::size_t>(
      std::min<std::uint64_t>(sizeof buf, file_size_ > offset ? file_size_ - offset : 0));
  if (n < kRecordPrefix || !readAt(offset, buf, n)) {
    *why = "record header cut by the end of the file";
    return false;
  }
  ByteReader r(buf, n);
  if (r.u8() != kChunk) {
    *why = "not a chunk record";
    return false;
  }
  const std::uint64_t len = r.u64();
  const std::uint64_t start = r.u64();
  const std::uint64_t end = r.u64();
  const std::uint64_t usize = r.u64();
  r.u32();  // crc
  const std::uint32_t clen = r.u32();
  if (!r.ok() || clen > 8 || clen > r.remaining()) {
    *why = "chunk header is damaged (compression name)";
    return false;
  }
  const std::string compression(reinterpret_cast<const char*>(r.here()), clen);
  r.skip(clen);
  const std::uint64_t records_len = r.u64();
  if (!r.ok()) {
    *why = "chunk header cut short";
    return false;
  }
  if (compression != "" && compression != "zstd" && compression != "lz4") {
    *why = "unsupported chunk compression '" + compression + "'";
    return false;
  }
  const std::uint64_t fixed = 8 + 8 + 8 + 4 + 4 + clen + 8;
  if (records_len > kMaxChunkBytes || usize > kMaxChunkBytes || len != fixed + records_len) {
    *why = "chunk header is damaged (inconsistent lengths)";
    return false;
  }
  if (start > end) {
    *why = "chunk header is damaged (start time after end time)";
    return false;
  }
  if (len > file_size_ - offset - kRecordPrefix) {
    *why = "chunk is cut by the end of the file (needs " + std::to_string(len + kRecordPrefix) +
           " bytes, " + std::to_string(file_size_ - offset) + " left)";
    return false;
  }
  ref->offset = offset;
  ref->record_size = kRecordPrefix + len;
  ref->start_ns = start;
  ref->end_ns = end;
  ref->plain_size = usize;
  ref->loose_message = false;
  ref->streamed = compression != "lz4";
  return true;
}

bool McapReader::resync(std::uint64_t from, std::uint64_t* found) {
  constexpr std::size_t kWindow = 1u << 20;
  if (from >= file_size_) return false;
  std::vector<std::uint8_t> window(  // no more than the rest of the file
      static_cast<std::size_t>(std::min<std::uint64_t>(kWindow, file_size_ - from)));
  for (std::uint64_t base = from; base < file_size_; base += window.size()) {
    const std::size_t n =
        static_cast<std::size_t>(std::min<std::uint64_t>(window.size(), file_size_ - base));
    if (!readAt(base, window.data(), n)) return false;
    for (std::size_t i = 0; i < n; ++i) {
      if (window[i] != kChunk) continue;
      ChunkRef ref;
      std::string why;
      if (parseChunkHeader(base + i, &ref, &why)) {
        *found = base + i;
        return true;
      }
    }
  }
  return false;
}

void McapReader::scan() {
  std::uint64_t pos = sizeof kMagic;
  bool first = true;
  bool closed = false;
  while (pos < file_size_) {
    std::uint8_t prefix[kRecordPrefix];
    if (!readAt(pos, prefix, sizeof prefix)) {
      issue("file is truncated: " + std::to_string(file_size_ - pos) + " stray bytes at offset " +
            std::to_string(pos) + " (recording interrupted?)");
      break;
    }
    ByteReader pr(prefix, sizeof prefix);
    const std::uint8_t op = pr.u8();
    const std::uint64_t len = pr.u64();
    const std::uint64_t left = file_size_ - pos - kRecordPrefix;
    if (first && op != kHeader)
      issue("the first record is not a Header (opcode " + opcodeName(op) + ")");
    first = false;
    std::string damage;
    if (isReservedOpcode(op)) {
      damage = "invalid record opcode " + opcodeName(op);
    } else if (len > left) {
      damage = "record (opcode " + opcodeName(op) + ") claims " + std::to_string(len) +
               " bytes, only " + std::to_string(left) + " remain";
    } else if (op == kChunk) {
      ChunkRef ref;
      if (parseChunkHeader(pos, &ref, &damage)) {
        chunks_.push_back(ref);
        damage.clear();
      } else {
        damage = "chunk " + damage;
      }
    }
    if (!damage.empty()) {
      std::uint64_t next = 0;
      if (resync(pos + 1, &next)) {
        issue("offset " + std::to_string(pos) + ": " + damage + "; skipped " +
              std::to_string(next - pos) + " bytes to the next chunk at offset " +
              std::to_string(next));
        pos = next;
        continue;
      }
      issue("offset " + std::to_string(pos) + ": " + damage +
            "; no readable chunk follows (file truncated?); the part before it was read");
      break;
    }
    if (op == kSchema || op == kChannel) {
      if (len > kMaxSmallRecord) {
        issue("offset " + std::to_string(pos) + ": oversized schema/channel record skipped");
      } else {
        std::vector<std::uint8_t> content(static_cast<std::size_t>(len));
        if (readAt(pos + kRecordPrefix, content.data(), content.size())) {
          ByteReader r(content.data(), content.size());
          if (!addDeclaration(op, r))
            issue("offset " + std::to_string(pos) + ": damaged " +
                  (op == kSchema ? "schema" : "channel") + " record skipped");
        }
      }
    } else if (op == kMessage) {
      std::uint8_t head[2 + 4 + 8];
      if (len >= sizeof head && readAt(pos + kRecordPrefix, head, sizeof head)) {
        ByteReader r(head, sizeof head);
        r.u16();
        r.u32();
        ChunkRef ref;
        ref.offset = pos;
        ref.record_size = kRecordPrefix + len;
        ref.start_ns = ref.end_ns = r.u64();
        ref.loose_message = true;
        chunks_.push_back(ref);
      }
    } else if (op == kDataEnd || op == kFooter) {
      closed = true;
      break;  // the summary follows; readSummary() checks it
    }
    pos += kRecordPrefix + len;
  }
  if (!closed)
    issue("no DataEnd/Footer: the recording was not closed (interrupted?); read " +
          std::to_string(chunks_.size()) + " chunk(s) by scanning");
}

void McapReader::readSummary() {
  if (file_size_ < sizeof kMagic * 2 + kFooterRecordSize) return;
  const std::uint64_t footer_at = file_size_ - sizeof kMagic - kFooterRecordSize;
  std::uint8_t tail[kFooterRecordSize + sizeof kMagic];
  if (!readAt(footer_at, tail, sizeof tail)) return;
  if (std::memcmp(tail + kFooterRecordSize, kMagic, sizeof kMagic) != 0) return;  // no footer
  ByteReader r(tail, sizeof tail);
  if (r.u8() != kFooter || r.u64() != 20) {
    issue("footer is damaged; summary not used");
    return;
  }
  const std::uint64_t summary_start = r.u64();
  r.u64();  // summary_offset_start
  const std::uint32_t stored_crc = r.u32();
  if (summary_start == 0) return;  // valid file without summary
  if (summary_start < sizeof kMagic || summary_start > footer_at) {
    issue("footer points outside the file; summary not used");
    return;
  }
  // CRC from the summary start through the footer's summary_offset_start field.
  const std::uint64_t crc_len = footer_at + kRecordPrefix + 16 - summary_start;
  if (crc_len > kMaxChunkBytes) {
    issue("summary section implausibly large; not used");
    return;
  }
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(crc_len));
  if (!readAt(summary_start, bytes.data(), bytes.size())) return;
  if (stored_crc != 0 && crc32(bytes.data(), bytes.size()) != stored_crc) {
    issue("summary CRC mismatch (stored " + hex32(stored_crc) + ", computed " +
          hex32(crc32(bytes.data(), bytes.size())) + "); summary not used");
    return;
  }
  const std::size_t records_len = static_cast<std::size_t>(footer_at - summary_start);
  ByteReader s(bytes.data(), records_len);
  std::vector<ChunkRef> indexed;
  while (s.ok() && s.remaining() > 0) {
    const std::uint8_t op = s.u8();
    const std::uint64_t len = s.u64();
    if (!s.ok() || len > s.remaining()) {
      issue("summary section is damaged; not used");
      return;
    }
    ByteReader c(s.here(), static_cast<std::size_t>(len));
    if (op == kSchema || op == kChannel) {
      (void)addDeclaration(op, c);
    } else if (op == kChunkIndex) {
      ChunkRef ref;
      ref.start_ns = c.u64();
      ref.end_ns = c.u64();
      ref.offset = c.u64();
      ref.record_size = c.u64() + 0;  // chunk_length: the whole record
      if (c.ok()) indexed.push_back(ref);
    }
    s.skip(len);
  }
  has_summary_ = true;
  for (const ChunkRef& ref : indexed) {
    const bool known = std::any_of(chunks_.begin(), chunks_.end(),
                                   [&](const ChunkRef& k) { return k.offset == ref.offset; });
    if (known) continue;
    ChunkRef checked;
    std::string why;
    if (parseChunkHeader(ref.offset, &checked, &why)) {
      issue("chunk at offset " + std::to_string(ref.offset) +
            " was found only through the summary index (the data section scan missed it)");
      chunks_.push_back(checked);
    } else {
      issue("chunk at offset " + std::to_string(ref.offset) + " (from the summary index): " + why +
            "; skipped");
      ++chunks_skipped_;
    }
  }
}

McapChunkScratch::~McapChunkScratch() {
  ZSTD_freeDCtx(zstd);
}

bool McapReader::wanted(std::uint16_t channel_id) const {
  if (topics_.empty()) return true;
  const auto it = channels_.find(channel_id);
  if (it == channels_.end()) return false;
  return std::find(topics_.begin(), topics_.end(), it->second.topic) != topics_.end();
}

std::vector<std::uint8_t> McapReader::spareBuffer(std::size_t size) {
  // Best fit: the smallest spare buffer that holds `size`, else the largest (it grows).
  std::size_t best = spare_.size();
  for (std::size_t i = 0; i < spare_.size(); ++i) {
    const std::size_t cap = spare_[i].capacity();
    if (best == spare_.size()) {
      best = i;
      continue;
    }
    const std::size_t best_cap = spare_[best].capacity();
    const bool fits = cap >= size, best_fits = best_cap >= size;
    if ((fits && (!best_fits || cap < best_cap)) || (!fits && !best_fits && cap > best_cap))
      best = i;
  }
  std::vector<std::uint8_t> out;
  // Headroom: messages of one topic differ by a few bytes (numbers printed in JSON).
  const std::size_t room = size + size / 4 + 64;
  if (best < spare_.size()) {
    out = std::move(spare_[best]);
    spare_[best] = std::move(spare_.back());
    spare_.pop_back();
  } else {
    // The pool ran dry (more messages pending than ever): it grows by half the buffers in
    // use, so that later chunks with a few messages more are decoded without allocating
    // (reserved, untouched memory is not resident).
    const std::size_t in_use = heap_.size() + decoded_.size() + 1;
    for (std::size_t i = 0; i < in_use / 2 + 1; ++i) spare_.emplace_back().reserve(room);
  }
  if (out.capacity() < size) out.reserve(room);
  return out;
}

void McapReader::parseRecords(const std::uint8_t* data, std::size_t size, const ChunkRef& ref,
                              std::vector<Pending>* out, std::string* why) {
  const bool in_chunk = !ref.loose_message;
  ByteReader r(data, size);
  while (r.ok() && r.remaining() > 0) {
    const std::uint8_t op = r.u8();
    const std::uint64_t len = r.u64();
    if (!r.ok() || len > r.remaining()) {
      *why = "a record inside is cut short (at byte " + std::to_string(r.pos()) + " of " +
             std::to_string(size) + ")";
      return;
    }
    ByteReader c(r.here(), static_cast<std::size_t>(len));
    if (op == kMessage) {
      McapMessage m;
      m.channel_id = c.u16();
      m.sequence = c.u32();
      m.log_time_ns = c.u64();
      m.publish_time_ns = c.u64();
      if (!c.ok()) {
        *why = "a message record is too short";
        return;
      }
      if (in_chunk && (m.log_time_ns < ref.start_ns || m.log_time_ns > ref.end_ns)) {
        *why = "a message's time lies outside the chunk's time range (damaged header)";
        return;
      }
      if (wanted(m.channel_id)) {
        m.data = spareBuffer(c.remaining());
        m.data.assign(c.here(), c.here() + c.remaining());
        out->push_back(Pending{0, std::move(m)});
      }
    } else if (in_chunk && (op == kSchema || op == kChannel) && !declaredAlready(op, c)) {
      const bool ok = addDeclaration(op, c);
      // Remembered as declared (a chunk repeats the declarations its messages use).
      std::vector<std::uint8_t>& raw = declared_[std::uint32_t{op} << 16 | peekId(r.here(), len)];
      if (ok) raw.assign(r.here(), r.here() + len);
    }
    r.skip(len);
  }
}

std::uint16_t McapReader::peekId(const std::uint8_t* content, std::uint64_t size) {
  ByteReader c(content, static_cast<std::size_t>(size));
  return c.u16();
}

bool McapReader::declaredAlready(std::uint8_t op, const ByteReader& content) const {
  const auto it =
      declared_.find(std::uint32_t{op} << 16 | peekId(content.here(), content.remaining()));
  // memcmp's pointers must not be null even for zero bytes (an empty record's content may be).
  return it != declared_.end() && it->second.size() == content.remaining() &&
         (content.remaining() == 0 ||
          std::memcmp(it->second.data(), content.here(), content.remaining()) == 0);
}

void McapReader::loadChunk(const ChunkRef& ref) {
  const std::size_t index = static_cast<std::size_t>(&ref - chunks_.data());
  std::string why;
  decoded_.clear();
  try {
    if (!scratch_) scratch_ = std::make_shared<McapChunkScratch>();
    const std::lock_guard<std::mutex> lock(scratch_->mutex);
    decodeChunk(ref, &decoded_, &why);
  } catch (const std::bad_alloc&) {
    why = "not enough memory to decode it";
  }
  finishChunk(ref, index, &decoded_, why);
}

namespace {
/// A chunk record's header fields as stored, read from its opcode byte on (check r.ok()).
struct StoredChunkHeader {
  std::uint64_t start_ns = 0, end_ns = 0, usize = 0, clen = 0;
  std::uint32_t crc = 0;
  std::string compression;
};
StoredChunkHeader readStoredChunkHeader(ByteReader& r) {
  StoredChunkHeader h;
  r.u8();
  r.u64();
  h.start_ns = r.u64();
  h.end_ns = r.u64();
  h.usize = r.u64();
  h.crc = r.u32();
  h.compression = r.str();
  h.clen = r.u64();
  return h;
}
/// "" if the zstd frame at src (n bytes) can hold usize bytes, else the problem. The header's
/// uncompressed_size is not covered by any CRC: it is checked before it is allocated.
std::string zstdFrameProblem(const std::uint8_t* src, std::size_t n, std::uint64_t usize) {
  const unsigned long long frame_size = ZSTD_getFrameContentSize(src, n);
  if (frame_size == ZSTD_CONTENTSIZE_ERROR)
    return "zstd data does not start with a valid frame header";
  if (frame_size != ZSTD_CONTENTSIZE_UNKNOWN && frame_size != usize)
    return "zstd frame holds " + std::to_string(frame_size) + " bytes, header says " +
           std::to_string(usize);
  return "";
}
/// "" if plain matches the stored CRC (0 = none stored), else the problem.
std::string crcProblem(const std::vector<std::uint8_t>& plain, std::uint32_t stored_crc) {
  if (stored_crc == 0) return "";
  const std::uint32_t crc = crc32(plain.data(), plain.size());
  if (crc == stored_crc) return "";
  return "CRC mismatch (stored " + hex32(stored_crc) + ", computed " + hex32(crc) + ")";
}
}  // namespace

void McapReader::decodeStreamedChunk(const ChunkRef& ref, std::vector<Pending>* out,
                                     std::string* why_out) {
  std::string& why = *why_out;
  // The header (at most 8 + 4 + 8 + 8 bytes and the name, <= 8 characters: parseChunkHeader)
  // and the first compressed bytes, which hold the zstd frame header.
  std::uint8_t head[kRecordPrefix + 64 + 32];
  const std::size_t head_n =
      static_cast<std::size_t>(std::min<std::uint64_t>(sizeof head, ref.record_size));
  if (!readAt(ref.offset, head, head_n)) {
    why = "cannot be read (" + std::string(std::strerror(errno)) + ")";
    return;
  }
  ByteReader r(head, head_n);
  const StoredChunkHeader h = readStoredChunkHeader(r);
  ChunkRef span = ref;  // the time range as stored now
  span.start_ns = h.start_ns;
  span.end_ns = h.end_ns;
  const std::uint64_t usize = h.usize, clen = h.clen;
  const std::uint32_t stored_crc = h.crc;
  const std::string& compression = h.compression;
  if (!r.ok() || clen != ref.record_size - r.pos() ||
      (compression != "" && compression != "zstd")) {
    why = "header changed since indexing (damaged)";
    return;
  }
  const std::uint64_t data_at = ref.offset + r.pos();
  const std::size_t n = static_cast<std::size_t>(clen);
  std::vector<std::uint8_t>& plain = scratch_->plain;
  plain.clear();
  if (compression.empty()) {
    if (clen != usize) {
      why = "uncompressed chunk size " + std::to_string(clen) + " differs from the header's " +
            std::to_string(usize);
      return;
    }
    plain.resize(n);
    if (!readAt(data_at, plain.data(), n)) {
      why = "cannot be read (" + std::string(std::strerror(errno)) + ")";
      return;
    }
  } else {
    why = zstdFrameProblem(r.here(), r.remaining(), usize);
    if (!why.empty()) return;
    plain.resize(static_cast<std::size_t>(usize));
    if (scratch_->zstd == nullptr) scratch_->zstd = ZSTD_createDCtx();
    if (scratch_->zstd == nullptr) throw std::bad_alloc();
    ZSTD_DCtx* dctx = scratch_->zstd;
    ZSTD_DCtx_reset(dctx, ZSTD_reset_session_only);
    // plain holds the whole output and does not move: zstd decodes into it, no window buffer.
    ZSTD_DCtx_setParameter(dctx, ZSTD_d_stableOutBuffer, 1);
    std::vector<std::uint8_t>& piece = scratch_->record;
    ZSTD_outBuffer dst{plain.data(), plain.size(), 0};
    std::size_t left = 1;  // ZSTD_decompressStream's hint: 0 once a frame is complete
    for (std::size_t done = 0; done < n;) {
      const std::size_t k = std::min(kStreamPieceBytes, n - done);
      piece.resize(k);
      if (!readAt(data_at + done, piece.data(), k)) {
        why = "cannot be read (" + std::string(std::strerror(errno)) + ")";
        return;
      }
      ZSTD_inBuffer src{piece.data(), k, 0};
      while (src.pos < src.size) {
        const std::size_t in_before = src.pos, out_before = dst.pos;
        left = ZSTD_decompressStream(dctx, &dst, &src);
        if (ZSTD_isError(left)) {  // more output than plain holds is dstSize_tooSmall
          why = std::string("zstd data does not decompress (") + ZSTD_getErrorName(left) + ")";
          return;
        }
        if (src.pos == in_before && dst.pos == out_before) {
          why = "zstd data does not decompress (no progress at byte " +
                std::to_string(done + src.pos) + ")";
          return;
        }
      }
      done += k;
    }
    if (left != 0) {
      why = "zstd data ends before its frame does";
      return;
    }
    if (dst.pos != usize) {
      why = "zstd data decompresses to " + std::to_string(dst.pos) + " bytes, header says " +
            std::to_string(usize);
      return;
    }
  }
  why = crcProblem(plain, stored_crc);
  if (why.empty()) parseRecords(plain.data(), plain.size(), span, out, &why);
}

void McapReader::decodeChunk(const ChunkRef& ref, std::vector<Pending>* out, std::string* why_out) {
  if (ref.streamed && !ref.loose_message) {
    decodeStreamedChunk(ref, out, why_out);
    return;
  }
  std::string& why = *why_out;
  std::vector<Pending>& messages = *out;
  std::vector<std::uint8_t>& record = scratch_->record;
  record.resize(static_cast<std::size_t>(ref.record_size));
  if (!readAt(ref.offset, record.data(), record.size())) {
    why = "cannot be read (" + std::string(std::strerror(errno)) + ")";
  } else if (ref.loose_message) {
    parseRecords(record.data(), record.size(), ref, &messages, &why);
  } else {
    ByteReader r(record.data(), record.size());
    const StoredChunkHeader h = readStoredChunkHeader(r);
    ChunkRef span = ref;  // the time range as stored now
  span.start_ns = h.start_ns;
  span.end_ns = h.end_ns;
    const std::uint64_t usize = h.usize, clen = h.clen;
    const std::uint32_t stored_crc = h.crc;
    const std::string& compression = h.compression;
    if (!r.ok() || clen != r.remaining()) {
      why = "header changed since indexing (damaged)";
    } else {
      std::vector<std::uint8_t>& plain = scratch_->plain;
      plain.clear();
      const std::uint8_t* src = r.here();
      const std::size_t n = static_cast<std::size_t>(clen);
      if (compression.empty()) {
        if (clen != usize)
          why = "uncompressed chunk size " + std::to_string(clen) + " differs from the header's " +
                std::to_string(usize);
        else
          plain.assign(src, src + n);
      } else if (compression == "zstd") {
        why = zstdFrameProblem(src, n, usize);
        if (why.empty()) plain.resize(static_cast<std::size_t>(usize));
      }
      if (!why.empty()) {
        // reported below
      } else if (compression == "zstd") {
        if (scratch_->zstd == nullptr) scratch_->zstd = ZSTD_createDCtx();
        if (scratch_->zstd == nullptr) throw std::bad_alloc();
        const std::size_t got =
            ZSTD_decompressDCtx(scratch_->zstd, plain.data(), plain.size(), src, n);
        if (ZSTD_isError(got))
          why = std::string("zstd data does not decompress (") + ZSTD_getErrorName(got) + ")";
        else if (got != usize)
          why = "zstd data decompresses to " + std::to_string(got) + " bytes, header says " +
                std::to_string(usize);
      } else if (compression == "lz4" && usize > 256 * clen + 1024) {  // > LZ4 max ratio
        why = "lz4 header claims " + std::to_string(usize) + " uncompressed bytes from " +
              std::to_string(clen) + " (damaged)";
      } else if (compression == "lz4") {
        plain.resize(static_cast<std::size_t>(usize));
        LZ4F_dctx* dctx = nullptr;
        if (LZ4F_isError(LZ4F_createDecompressionContext(&dctx, LZ4F_VERSION))) {
          why = "lz4 decoder unavailable";
        } else {
          std::size_t in_done = 0, out_done = 0, hint = 1;
          while (hint != 0 && why.empty()) {
            std::size_t in_n = n - in_done, out_n = plain.size() - out_done;
            hint = LZ4F_decompress(dctx, plain.data() + out_done, &out_n, src + in_done, &in_n,
                                   nullptr);
            if (LZ4F_isError(hint)) {
              why = std::string("lz4 data does not decompress (") + LZ4F_getErrorName(hint) + ")";
              break;
            }
            in_done += in_n;
            out_done += out_n;
            if (hint != 0 && in_n == 0 && out_n == 0) {
              why = "lz4 data ends before its frame does";
              break;
            }
          }
          LZ4F_freeDecompressionContext(dctx);
          if (why.empty() && out_done != usize)
            why = "lz4 data decompresses to " + std::to_string(out_done) + " bytes, header says " +
                  std::to_string(usize);
        }
      }
      if (why.empty()) why = crcProblem(plain, stored_crc);
      if (why.empty()) parseRecords(plain.data(), plain.size(), span, &messages, &why);
    }
  }
}

void McapReader::finishChunk(const ChunkRef& ref, std::size_t index, std::vector<Pending>* decoded,
                             const std::string& why) {
  std::vector<Pending>& messages = *decoded;
  if (!why.empty()) {
    for (Pending& p : messages) spare_.push_back(std::move(p.message.data));
    messages.clear();
    if (!reported_[index]) {
      reported_[index] = true;
      ++chunks_skipped_;
      issue(std::string(ref.loose_message ? "message" : "chunk") + " at offset " +
            std::to_string(ref.offset) + " (" + std::to_string(ref.record_size) +
            " bytes): " + why + "; skipped");
    }
    return;
  }
  auto later = [](const Pending& a, const Pending& b) {
    return a.message.log_time_ns != b.message.log_time_ns
               ? a.message.log_time_ns > b.message.log_time_ns
               : a.order > b.order;
  };
  for (Pending& p : messages) {
    p.order = order_++;
    heap_.push_back(std::move(p));
    std::push_heap(heap_.begin(), heap_.end(), later);
  }
}

bool McapReader::next(McapMessage* message) {
  auto later = [](const Pending& a, const Pending& b) {
    return a.message.log_time_ns != b.message.log_time_ns
               ? a.message.log_time_ns > b.message.log_time_ns
               : a.order > b.order;
  };
  if (fd_ < 0) return false;
  while (next_chunk_ < chunks_.size() &&
         (heap_.empty() || chunks_[next_chunk_].start_ns <= heap_.front().message.log_time_ns)) {
    loadChunk(chunks_[next_chunk_++]);
  }
  if (heap_.empty()) return false;
  std::pop_heap(heap_.begin(), heap_.end(), later);
  McapMessage& m = heap_.back().message;
  message->channel_id = m.channel_id;
  message->sequence = m.sequence;
  message->log_time_ns = m.log_time_ns;
  message->publish_time_ns = m.publish_time_ns;
  message->data.swap(m.data);
  spare_.push_back(std::move(m.data));  // the caller's previous buffer, for the next chunk
  heap_.pop_back();
  return true;
}

void McapReader::rewind() {
  next_chunk_ = 0;
  for (Pending& p : heap_) spare_.push_back(std::move(p.message.data));
  heap_.clear();
  order_ = 0;
}

}  // namespace signloc::platform
