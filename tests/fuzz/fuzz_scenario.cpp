// Simulator scenario YAML (`signloc simulate SCENARIO`).
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "signloc/sim/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)signloc::sim::parseScenario(signloc::fuzz::asText(data, size), "scenario.yaml");
  return 0;
}
