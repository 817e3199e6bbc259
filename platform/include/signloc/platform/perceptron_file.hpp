// The perceptron weights file (data/detector/perceptron.txt), versioned and checksummed:
//
//   signloc-perceptron 1
//   dim 128
//   bias <float>
//   weights <128 floats, space separated, on one line>
//   checksum <16 hex digits>       FNV-1a 64 of every byte before the "checksum" line
//
// Lines starting with '#' before "checksum" are comments (and are covered by the checksum).
// Floats are written with %.9g, so a round trip is exact.
#pragma once

#include <string>

#include "signloc/detector/perceptron.hpp"

namespace signloc::platform {

struct PerceptronResult {
  bool ok = false;
  Perceptron perceptron;
  std::string error;  ///< "<path>: <problem>"
};

PerceptronResult readPerceptronFile(const std::string& path);
PerceptronResult parsePerceptron(const std::string& text, const std::string& name);
/// Text of a weights file with the given comment lines (each prefixed with "# ").
std::string formatPerceptron(const Perceptron& p, const std::string& comment);
bool writePerceptronFile(const std::string& path, const Perceptron& p, const std::string& comment,
                         std::string& error);
/// FNV-1a 64-bit hash (the file's checksum).
unsigned long long fnv1a64(const std::string& bytes);

}  // namespace signloc::platform
