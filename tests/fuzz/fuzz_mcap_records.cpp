// MCAP record and chunk decoders: the input is a sequence of records (opcode, u64 length,
// content). The harness wraps it in a valid file head so that the fuzzer's bytes reach the
// record parser without first having to guess the magic, the header and a chunk CRC:
//   first byte even: the records inside one uncompressed chunk (CRC 0 = not checked, times
//                    0 .. 2^64-1), as a recorder writes them;
//   first byte odd:  the records loose in the data section (Schema, Channel, Message, ...
//                    outside any chunk), as the scan meets them.
// Every message that comes out is decoded by RecordingReader (image CDR, tick, VO, control
// point and ground-truth JSON).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "../../platform/src/recording/mcap_internal.hpp"
#include "fuzz_support.hpp"
#include "signloc/platform/recording.hpp"

namespace md = signloc::platform::mcap_detail;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const bool in_chunk = (data[0] & 1) == 0;
  ++data;
  --size;
  std::vector<std::uint8_t> file;
  md::ByteWriter w(&file);
  w.bytes(md::kMagic, sizeof md::kMagic);
  const std::size_t header = w.beginRecord(md::kHeader);
  w.str("fuzz");
  w.str("fuzz_mcap_records");
  w.endRecord(header);
  if (in_chunk) {
    const std::size_t chunk = w.beginRecord(md::kChunk);
    w.u64(0);
    w.u64(~std::uint64_t{0});
    w.u64(size);
    w.u32(0);
    w.str("");
    w.u64(size);
    w.bytes(data, size);
    w.endRecord(chunk);
  } else {
    w.bytes(data, size);
  }
  static signloc::fuzz::InputFile input(".mcap");
  const std::string& path = input.write(file.data(), file.size());
  signloc::platform::RecordingReader reader;
  reader.shareScratch(signloc::fuzz::chunkScratch());
  if (!reader.open(path).ok()) return 0;
  signloc::platform::RecordingEvent event;
  while (reader.next(&event)) {
  }
  return 0;
}
