// Command-line checks shared by the benchmarks whose options all come as "--name VALUE" pairs:
// --help / -h anywhere prints the usage, and an option left without its value is an error
// (the pair loops would otherwise skip it silently).
#pragma once

#include <cstdio>
#include <cstring>

namespace signloc::bench {

/// Before a benchmark parses its pairs. Returns -1 to go on, else the exit status: 0 after
/// --help printed `usage` to stdout, 2 after naming the option that lacks its value.
inline int checkPairedOptions(int argc, char** argv, const char* tool, const char* usage) {
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
      std::fputs(usage, stdout);
      return 0;
    }
  }
  if (argc % 2 == 0) {
    std::fprintf(stderr, "%s: option %s needs a value (try --help)\n", tool, argv[argc - 1]);
    return 2;
  }
  return -1;
}

}  // namespace signloc::bench
