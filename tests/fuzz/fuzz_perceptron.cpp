// Perceptron weights text file (data/detector/perceptron.txt's format).
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "signloc/platform/perceptron_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)signloc::platform::parsePerceptron(signloc::fuzz::asText(data, size), "weights.txt");
  return 0;
}
