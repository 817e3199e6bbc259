#include <gtest/gtest.h>

#include "signloc/platform/perceptron_file.hpp"

using namespace signloc;
using namespace signloc::platform;

namespace {
Perceptron sample() {
  Perceptron p;
  for (std::size_t i = 0; i < p.weights.size(); ++i)
    p.weights[i] = 0.001f * static_cast<float>(i) - 0.05f;
  p.bias = -1.25f;
  return p;
}
}  // namespace

TEST(PerceptronFile, RoundTripIsExact) {
  const Perceptron p = sample();
  const auto r = parsePerceptron(formatPerceptron(p, "trained by test\nline 2"), "mem");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.perceptron.bias, p.bias);
  for (std::size_t i = 0; i < p.weights.size(); ++i)
    EXPECT_EQ(r.perceptron.weights[i], p.weights[i]);
}

TEST(PerceptronFile, CorruptByteFailsChecksum) {
  std::string text = formatPerceptron(sample(), "x");
  const auto pos = text.find("bias -1.25");
  text[pos + 6] = '2';
  const auto r = parsePerceptron(text, "w.txt");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("w.txt"), std::string::npos);
  EXPECT_NE(r.error.find("checksum mismatch"), std::string::npos);
}

TEST(PerceptronFile, TruncatedFile) {
  const std::string text = formatPerceptron(sample(), "x");
  const auto r = parsePerceptron(text.substr(0, text.size() / 2), "w.txt");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("truncated"), std::string::npos) << r.error;
}

TEST(PerceptronFile, EmptyAndMissing) {
  EXPECT_NE(parsePerceptron("", "e").error.find("empty"), std::string::npos);
  const auto r = readPerceptronFile("/nonexistent/w.txt");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("/nonexistent/w.txt"), std::string::npos);
}

TEST(PerceptronFile, WrongCountOrNanWithValidChecksum) {
  // A file that is consistent (checksum recomputed) but malformed inside.
  auto resign = [](std::string body) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "checksum %016llx\n", fnv1a64(body));
    return body + buf;
  };
  auto r = parsePerceptron(resign("signloc-perceptron 1\ndim 128\nbias 0\nweights 1 2 3\n"), "w");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("expected 128 weights"), std::string::npos) << r.error;
  std::string w = "weights";
  for (int i = 0; i < 128; ++i) w += i == 5 ? " nan" : " 0";
  r = parsePerceptron(resign("signloc-perceptron 1\ndim 128\nbias 0\n" + w + "\n"), "w");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("weight 5"), std::string::npos) << r.error;
  r = parsePerceptron(resign("signloc-perceptron 2\ndim 128\nbias 0\n"), "w");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("version"), std::string::npos) << r.error;
}
