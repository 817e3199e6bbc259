// Shared helpers of the libFuzzer harnesses (tests/fuzz/): inputs as text, inputs handed to
// loaders that read a path (a per-process file on tmpfs, rewritten for every input), and the
// MCAP readers' shared chunk scratch.
#pragma once

#include <fcntl.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>

#include "signloc/platform/mcap_reader.hpp"

namespace signloc::fuzz {

inline std::string asText(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

/// A file that holds the current input: /dev/shm when it exists (no disk writes per execution),
/// else $TMPDIR or /tmp. `suffix` keeps loaders that look at the extension happy.
class InputFile {
 public:
  explicit InputFile(const std::string& suffix) {
    const char* dir = ::access("/dev/shm", W_OK) == 0 ? "/dev/shm" : std::getenv("TMPDIR");
    path_ =
        std::string(dir ? dir : "/tmp") + "/signloc_fuzz_" + std::to_string(::getpid()) + suffix;
  }
  ~InputFile() { ::unlink(path_.c_str()); }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  /// Replaces the file's contents with `data`; returns its path.
  const std::string& write(const std::uint8_t* data, std::size_t size) {
    const int fd = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (fd < 0) std::abort();
    std::size_t done = 0;
    while (done < size) {
      const ssize_t n = ::write(fd, data + done, size - done);
      if (n <= 0) std::abort();
      done += static_cast<std::size_t>(n);
    }
    ::close(fd);
    return path_;
  }

 private:
  std::string path_;
};

/// One chunk scratch for every input of a process, shared by its readers as the replay's readers
/// share theirs: its buffers and zstd context are made once and grow to the largest input's,
/// not allocated (up to the 64 MB a header may claim) and freed again for every input.
inline std::shared_ptr<platform::McapChunkScratch> chunkScratch() {
  static const auto scratch = std::make_shared<platform::McapChunkScratch>();
  return scratch;
}

}  // namespace signloc::fuzz
