// signlocd's onboard.yaml.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "signloc/platform/onboard_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  signloc::platform::OnboardConfig config;
  (void)signloc::platform::parseOnboardConfig(signloc::fuzz::asText(data, size), "onboard.yaml",
                                              config);
  return 0;
}
