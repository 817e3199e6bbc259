// Whole MCAP files: the bytes are written to a file and read with RecordingReader (the MCAP
// reader's scan, summary, chunk decompression and CRC checks, then every message decoder).
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "signloc/platform/recording.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static signloc::fuzz::InputFile file(".mcap");
  const std::string& path = file.write(data, size);
  signloc::platform::RecordingReader reader;
  reader.shareScratch(signloc::fuzz::chunkScratch());
  if (!reader.open(path).ok()) return 0;
  signloc::platform::RecordingEvent event;
  std::size_t n = 0;
  while (reader.next(&event)) ++n;
  reader.rewind();
  if (n > 0 && !reader.next(&event)) __builtin_trap();  // rewind must replay the first message
  (void)reader.issues();
  return 0;
}
