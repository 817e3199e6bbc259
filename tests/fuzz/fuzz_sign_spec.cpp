// Sign spec YAML (data/signs/parking-e.yaml's format).
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "signloc/platform/sign_spec_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)signloc::platform::parseSignSpec(signloc::fuzz::asText(data, size), "sign.yaml");
  return 0;
}
