// A hand-written MCAP (v0, https://mcap.dev/spec) writer: chunked, compressed, CRC-checked.
//
// Layout written (everything little-endian):
//   Magic, Header, Schema*, Channel*  (uncompressed, flushed as soon as they are added)
//   { Chunk, MessageIndex* }*         (one chunk = one write(); the crash-safe unit)
//   DataEnd (data section CRC over file bytes [0, DataEnd)), Summary (Schema*, Channel*,
//   Statistics, ChunkIndex*), Summary Offset*, Footer (summary CRC), Magic   -- on close()
//
// Crash safety: messages are buffered in memory until the chunk reaches `chunk_size_bytes` of
// records or spans `chunk_duration_ns` of log time, then the whole chunk and its message
// indexes are handed to the kernel with write() (no user-space buffering; optionally fsync'ed). A
// process killed at any point leaves a file whose complete chunks are all readable (McapReader
// scans a file without footer). On a write error the writer stops (returns the error on every later
// call) but never truncates or rewrites what is already on disk.
//
// Schemas and channels are written in the data section outside chunks, so a corrupt chunk never
// takes a channel definition with it.
//
// Memory does not grow with the recording's length: the writer keeps no per-chunk state (close()
// reads each chunk's header and message-index records back from the file to build the summary's
// ChunkIndex records), and the buffers of the current chunk are reused from chunk to chunk.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace signloc::platform {

/// Chunk compression; the MCAP names are "zstd", "lz4" (LZ4 frame format) and "" (none).
enum class McapCompression : std::uint8_t { kNone, kZstd, kLz4 };

/// "zstd", "lz4" or "".
const char* mcapCompressionName(McapCompression compression) noexcept;

struct McapWriterOptions {
  McapCompression compression = McapCompression::kZstd;
  int zstd_level = 3;
  /// A chunk is closed when its uncompressed records reach this size (a reader's memory scales
  /// with it: the decoded chunk and the messages it keeps; 1 MiB holds three 640 x 480 frames)...
  std::size_t chunk_size_bytes = 1u << 20;
  /// ... or when it spans this much log time (bounds what a crash loses in a live recording).
  std::uint64_t chunk_duration_ns = 2'000'000'000ull;
  /// fsync() after every chunk (live recording on a board); off for offline simulation.
  bool fsync_each_chunk = false;
  std::string profile = "";  ///< Header.profile ("" = no well-known profile)
  std::string library = "signloc mcap writer";
};

/// Result of a writer call: empty `error` = success; otherwise a sentence naming the file.
struct McapResult {
  std::string error;
  bool ok() const { return error.empty(); }
};

class McapWriter {
 public:
  McapWriter() = default;
  ~McapWriter();  ///< close()s if still open (errors there are lost: call close() yourself)
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// Creates (truncates) `path` and writes the magic and the Header.
  McapResult open(const std::string& path, const McapWriterOptions& options = {});

  /// Registers a schema; returns its id (>= 1) in *id. Written to the file immediately.
  McapResult addSchema(const std::string& name, const std::string& encoding,
                       const std::string& data, std::uint16_t* id);
  /// Registers a channel on `schema_id` (0 = schemaless). Written to the file immediately.
  McapResult addChannel(const std::string& topic, const std::string& message_encoding,
                        std::uint16_t schema_id, const std::map<std::string, std::string>& metadata,
                        std::uint16_t* id);

  /// Appends one message to the current chunk (log_time = publish_time = time_ns).
  McapResult write(std::uint16_t channel_id, std::uint64_t time_ns, const void* data,
                   std::size_t size);

  /// Writes the current chunk now (no-op when empty), flushed.
  McapResult flushChunk();

  /// Writes the last chunk, DataEnd, the summary and the footer; closes the file.
  McapResult close();

  bool isOpen() const { return fd_ >= 0; }
  std::uint64_t messageCount() const { return message_count_; }
  /// Messages in chunks already written to the file (after fsync, when fsync_each_chunk): what
  /// a crash or a full disk from now on cannot take away.
  std::uint64_t durableMessageCount() const { return message_count_ - chunk_messages_; }
  std::uint32_t chunkCount() const { return chunk_count_; }
  /// Bytes written to the file so far.
  std::uint64_t bytesWritten() const { return offset_; }

 private:
  struct SchemaRec {
    std::uint16_t id;
    std::string name, encoding, data;
  };
  struct ChannelRec {
    std::uint16_t id, schema_id;
    std::string topic, encoding;
    std::map<std::string, std::string> metadata;
  };
  McapResult fail(const std::string& what);
  McapResult writeBytes(const std::vector<std::uint8_t>& bytes, bool flush);
  /// DataEnd, the summary, the summary offsets, the footer and the closing magic.
  McapResult writeSummary();
  /// Appends the summary's ChunkIndex records to `out`, read back from the data section
  /// [data_start_, offset_); writes `out` to the file whenever it exceeds a bound, continuing
  /// the summary CRC in *summary_crc over what it wrote.
  McapResult appendChunkIndexes(std::vector<std::uint8_t>& out, std::size_t* summary_begin,
                                std::uint32_t* summary_crc);
  /// pread() of exactly `size` bytes at `offset` of the file being written.
  bool readBack(std::uint64_t offset, void* data, std::size_t size) const;

  int fd_ = -1;
  std::string path_;
  McapWriterOptions options_;
  std::string sticky_error_;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;  ///< running CRC32 state (pre-inverted) of bytes written so far
  std::vector<SchemaRec> schemas_;
  std::vector<ChannelRec> channels_;
  std::map<std::uint16_t, std::uint32_t> sequence_;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  // Current chunk (its buffers keep their capacity; a channel without messages in it has an
  // empty entry in chunk_index_).
  std::vector<std::uint8_t> chunk_records_;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::vector<std::uint8_t> chunk_compressed_, chunk_out_;
  std::uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  std::uint64_t data_start_ =
      0;  ///< file offset after the Header: the first Schema, Channel or Chunk
  std::uint32_t chunk_count_ = 0;
  std::uint64_t message_count_ = 0, start_ns_ = 0, end_ns_ = 0;
  std::uint64_t chunk_messages_ = 0;  ///< messages buffered in the chunk not yet written
};

/// CRC-32 (IEEE 802.3, as zlib's crc32 and MCAP) of `size` bytes, continuing from `crc`
/// (0 for a fresh computation).
std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0) noexcept;

}  // namespace signloc::platform
