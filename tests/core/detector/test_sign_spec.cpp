#include <gtest/gtest.h>

#include "signloc/detector/sign_spec.hpp"

using signloc::SignSpec;

TEST(SignSpec, DefaultIsSpecAndValid) {
  SignSpec s;
  EXPECT_TRUE(s.validate().isOk());
  // Centre of the E lies on the middle arm (black): the detector's g_L is a dark level.
  EXPECT_TRUE(s.insideE(0.0, 0.0));
  EXPECT_TRUE(s.insideE(-0.07, 0.0));  // vertical stroke
  EXPECT_TRUE(s.insideE(0.07, 0.11));  // top arm
  EXPECT_FALSE(s.insideE(0.07, 0.0));  // beyond the middle arm's end
  EXPECT_FALSE(s.insideE(0.0, 0.05));  // gap between arms
  EXPECT_FALSE(s.insideE(0.09, 0.0));  // outside the box
  EXPECT_FLOAT_EQ(s.grayAt(0.0, 0.0), signloc::grayOf(s.black));
  EXPECT_FLOAT_EQ(s.grayAt(0.0, 0.22), signloc::grayOf(s.ring));
  EXPECT_FLOAT_EQ(s.grayAt(0.0, 0.30), -1.0f);
}

TEST(SignSpec, ValidateRejectsBadGeometry) {
  SignSpec s;
  s.stroke_m = -1.0;
  EXPECT_FALSE(s.validate().isOk());
  s = SignSpec{};
  s.e_height_m = 0.5;
  EXPECT_FALSE(s.validate().isOk());
  s = SignSpec{};
  s.middle_arm_length_m = 0.2;
  EXPECT_FALSE(s.validate().isOk());
}
