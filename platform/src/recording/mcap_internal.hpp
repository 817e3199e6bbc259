// Private definitions of the MCAP writer and reader: opcodes, the magic, little-endian encoding.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace signloc::platform::mcap_detail {

inline constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// Record prefix: opcode (1 byte) + content length (8 bytes).
inline constexpr std::size_t kRecordPrefix = 9;
/// Footer record size including its prefix: summary_start, summary_offset_start, summary_crc.
inline constexpr std::size_t kFooterRecordSize = kRecordPrefix + 8 + 8 + 4;

/// Appends little-endian fields to a byte vector.
class ByteWriter {
 public:
  explicit ByteWriter(std::vector<std::uint8_t>* out) : out_(out) {}
  void u8(std::uint8_t v) { out_->push_back(v); }
  void u16(std::uint16_t v) { le(v, 2); }
  void u32(std::uint32_t v) { le(v, 4); }
  void u64(std::uint64_t v) { le(v, 8); }
  void bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const std::uint8_t*>(data);
    out_->insert(out_->end(), p, p + n);
  }
  void str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size()));
    bytes(s.data(), s.size());
  }
  /// Starts a record; returns the position of its length field for endRecord().
  std::size_t beginRecord(std::uint8_t opcode) {
    u8(opcode);
    const std::size_t at = out_->size();
    u64(0);
    return at;
  }
  void endRecord(std::size_t length_at) { patch64(length_at, out_->size() - length_at - 8); }
  /// Starts a uint32 byte-length prefixed block (maps, arrays).
  std::size_t beginBlock32() {
    const std::size_t at = out_->size();
    u32(0);
    return at;
  }
  void endBlock32(std::size_t at) {
    const auto n = static_cast<std::uint32_t>(out_->size() - at - 4);
    for (int i = 0; i < 4; ++i) (*out_)[at + i] = static_cast<std::uint8_t>(n >> (8 * i));
  }
  void patch64(std::size_t at, std::uint64_t v) {
    for (int i = 0; i < 8; ++i) (*out_)[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  std::size_t size() const { return out_->size(); }

 private:
  void le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out_->push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  std::vector<std::uint8_t>* out_;
};

/// Reads little-endian fields from a bounded buffer; every read checks the bounds and latches
/// failure (ok() false) instead of reading past the end.
class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}
  bool ok() const { return ok_; }
  std::size_t pos() const { return pos_; }
  std::size_t remaining() const { return ok_ ? n_ - pos_ : 0; }
  const std::uint8_t* here() const { return p_ + pos_; }
  std::uint8_t u8() { return static_cast<std::uint8_t>(le(1)); }
  std::uint16_t u16() { return static_cast<std::uint16_t>(le(2)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(le(4)); }
  std::uint64_t u64() { return le(8); }
  bool skip(std::uint64_t n) {
    if (!ok_ || n > n_ - pos_) return ok_ = false;
    pos_ += static_cast<std::size_t>(n);
    return true;
  }
  std::string str() {
    const std::uint32_t len = u32();
    if (!ok_ || len > n_ - pos_) {
      ok_ = false;
      return {};
    }
    std::string s(reinterpret_cast<const char*>(p_ + pos_), len);
    pos_ += len;
    return s;
  }

 private:
  std::uint64_t le(int n) {
    if (!ok_ || static_cast<std::size_t>(n) > n_ - pos_) {
      ok_ = false;
      return 0;
    }
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(p_[pos_ + i]) << (8 * i);
    pos_ += static_cast<std::size_t>(n);
    return v;
  }
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

}  // namespace signloc::platform::mcap_detail
