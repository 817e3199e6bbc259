// The shipped sign spec and perceptron weights (data/), loaded for detector tests; a failed
// load is a test failure. Header-only: needs signloc_platform and SIGNLOC_SOURCE_DIR.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "signloc/detector/perceptron.hpp"
#include "signloc/detector/sign_spec.hpp"
#include "signloc/platform/perceptron_file.hpp"
#include "signloc/platform/sign_spec_file.hpp"

namespace signloc::test {

struct ShippedDetectorInputs {
  SignSpec spec;
  Perceptron perceptron;
  ShippedDetectorInputs() {
    const auto s =
        platform::readSignSpecFile(std::string(SIGNLOC_SOURCE_DIR) + "/data/signs/parking-e.yaml");
    const auto w = platform::readPerceptronFile(std::string(SIGNLOC_SOURCE_DIR) +
                                                "/data/detector/perceptron.txt");
    EXPECT_TRUE(s.ok) << s.error;
    EXPECT_TRUE(w.ok) << w.error;
    spec = s.spec;
    perceptron = w.perceptron;
  }
};

}  // namespace signloc::test
