#include "signloc/platform/image_io.hpp"
#include "temp_path.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_WRITE_NO_STDIO
#include <stb_image_write.h>

namespace signloc::platform {
namespace {

std::string tempPath(const std::string& name) {
  return signloc::test::tempPath("image_io", name);
}

std::string writeBytes(const std::string& name, const std::vector<std::uint8_t>& bytes) {
  const std::string path = tempPath(name);
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  return path;
}

std::vector<std::uint8_t> textBytes(const std::string& s) {
  return std::vector<std::uint8_t>(s.begin(), s.end());
}

void appendToVector(void* ctx, void* data, int size) {
  auto* v = static_cast<std::vector<std::uint8_t>*>(ctx);
  const auto* p = static_cast<const std::uint8_t*>(data);
  v->insert(v->end(), p, p + size);
}

std::vector<std::uint8_t> rgbTestPattern(int w, int h) {
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * h * 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = &rgb[(static_cast<std::size_t>(y) * w + x) * 3];
      p[0] = static_cast<std::uint8_t>(x * 4);
      p[1] = static_cast<std::uint8_t>(y * 4);
      p[2] = static_cast<std::uint8_t>((x + y) * 2);
    }
  return rgb;
}

std::vector<std::uint8_t> encodePng(const std::vector<std::uint8_t>& px, int w, int h, int comp) {
  std::vector<std::uint8_t> out;
  EXPECT_NE(stbi_write_png_to_func(appendToVector, &out, w, h, comp, px.data(), w * comp), 0);
  return out;
}

/// A JPEG of rgbTestPattern(64, 48) at quality 95, committed (stb_image_write's JPEG encoder
/// trips UBSan, so it is not run at test time).
std::vector<std::uint8_t> patternJpeg() {
  std::ifstream f(SIGNLOC_TEST_DATA_DIR "/features/pattern_64x48.jpg", std::ios::binary);
  std::vector<std::uint8_t> b((std::istreambuf_iterator<char>(f)),
                              std::istreambuf_iterator<char>());
  EXPECT_GT(b.size(), 500u) << "missing fixture tests/data/features/pattern_64x48.jpg";
  return b;
}

std::vector<std::uint8_t> pgm(int w, int h, std::uint8_t value) {
  std::vector<std::uint8_t> b =
      textBytes("P5\n" + std::to_string(w) + " " + std::to_string(h) + "\n255\n");
  b.insert(b.end(), static_cast<std::size_t>(w) * h, value);
  return b;
}

void expectError(const std::string& path, const std::string& fragment) {
  GrayImage img;
  std::string err;
  EXPECT_FALSE(loadGrayImage(path, img, err)) << path;
  EXPECT_NE(err.find(path), std::string::npos) << "message must name the file: " << err;
  EXPECT_NE(err.find(fragment), std::string::npos) << "got: " << err;
  EXPECT_TRUE(img.pixels.empty());
  EXPECT_EQ(img.width, 0);
}

TEST(ImageIo, LoadsPgm) {
  std::vector<std::uint8_t> b = textBytes("P5\n# comment\n3 2\n255\n");
  for (std::uint8_t v : {1, 2, 3, 4, 5, 200}) b.push_back(v);
  const std::string path = writeBytes("ok.pgm", b);
  GrayImage img;
  std::string err;
  ASSERT_TRUE(loadGrayImage(path, img, err)) << err;
  EXPECT_EQ(img.width, 3);
  EXPECT_EQ(img.height, 2);
  EXPECT_EQ(img.pixels, (std::vector<std::uint8_t>{1, 2, 3, 4, 5, 200}));
  EXPECT_EQ(img.view().at(2, 1), 200);
}

TEST(ImageIo, PpmColourBecomesBt601Gray) {
  std::vector<std::uint8_t> b = textBytes("P6\n2 1\n255\n");
  for (std::uint8_t v : {255, 0, 0, 10, 200, 30}) b.push_back(v);
  const std::string path = writeBytes("ok.ppm", b);
  GrayImage img;
  std::string err;
  ASSERT_TRUE(loadGrayImage(path, img, err)) << err;
  EXPECT_EQ(img.pixels[0], 76);   // 0.299 * 255 = 76.2
  EXPECT_EQ(img.pixels[1], 124);  // 0.299*10 + 0.587*200 + 0.114*30 = 123.8
  EXPECT_EQ(rgbToGray(255, 255, 255), 255);
  EXPECT_EQ(rgbToGray(0, 0, 0), 0);
}

TEST(ImageIo, LoadsPngGrayRgbAndRgba) {
  const int w = 40, h = 30;
  const std::vector<std::uint8_t> rgb = rgbTestPattern(w, h);
  GrayImage img;
  std::string err;
  ASSERT_TRUE(loadGrayImage(writeBytes("rgb.png", encodePng(rgb, w, h, 3)), img, err)) << err;
  ASSERT_EQ(img.width, w);
  ASSERT_EQ(img.height, h);
  for (int i = 0; i < w * h; ++i)
    ASSERT_EQ(
        img.pixels[static_cast<std::size_t>(i)],
        rgbToGray(rgb[static_cast<std::size_t>(i) * 3], rgb[static_cast<std::size_t>(i) * 3 + 1],
                  rgb[static_cast<std::size_t>(i) * 3 + 2]));
  std::vector<std::uint8_t> rgba;
  for (int i = 0; i < w * h; ++i) {
    for (int c = 0; c < 3; ++c) rgba.push_back(rgb[static_cast<std::size_t>(i) * 3 + c]);
    rgba.push_back(17);
  }
  GrayImage img4;
  ASSERT_TRUE(loadGrayImage(writeBytes("rgba.png", encodePng(rgba, w, h, 4)), img4, err)) << err;
  EXPECT_EQ(img4.pixels, img.pixels);
  std::vector<std::uint8_t> gray(static_cast<std::size_t>(w) * h, 99);
  GrayImage img1;
  ASSERT_TRUE(loadGrayImage(writeBytes("gray.png", encodePng(gray, w, h, 1)), img1, err)) << err;
  EXPECT_EQ(img1.pixels, gray);
}

TEST(ImageIo, LoadsJpeg) {
  const int w = 64, h = 48;
  const std::vector<std::uint8_t> rgb = rgbTestPattern(w, h);
  GrayImage img;
  std::string err;
  ASSERT_TRUE(loadGrayImage(writeBytes("ok.jpg", patternJpeg()), img, err)) << err;
  ASSERT_EQ(img.width, w);
  ASSERT_EQ(img.height, h);
  double max_err = 0.0;
  for (int i = 0; i < w * h; ++i) {
    const auto* p = &rgb[static_cast<std::size_t>(i) * 3];
    max_err =
        std::max(max_err, std::abs(static_cast<double>(img.pixels[static_cast<std::size_t>(i)]) -
                                   static_cast<double>(rgbToGray(p[0], p[1], p[2]))));
  }
  EXPECT_LT(max_err, 12.0);  // lossy, quality 95
}

// Corrupt JPEGs found by fuzzing (tests/fuzz/): a Huffman table declaring more than 256 codes
// (the second cut short by the end of the file), an entropy-coded segment that made stb_image
// shift by 32, a code missing from its Huffman table that tripped stb_image's assert. Each is
// refused with the file's name and the decoder's reason; nothing is half-decoded.
TEST(ImageIo, CorruptJpegsFoundByFuzzingAreRefused) {
  const std::string corpus = std::string(SIGNLOC_SOURCE_DIR) + "/tests/fuzz/corpus/";
  for (const char* name : {"image_decode/crash-27a0b39809445f339e3eb95e508219efe3a3fbbd",
                           "image_decode/crash-e4a71a49376a47147de67d66509d2eec3d9dcba1",
                           "image_decode/crash-af61fdf41f0f852a3a5f03c01bccd58020fa7080",
                           "detect/crash-72495153bfde9d62a974cea93a03815cb1e5e6a9"}) {
    const std::string path = corpus + name;
    GrayImage img;
    std::string error;
    EXPECT_FALSE(loadGrayImage(path, img, error)) << path;
    EXPECT_EQ(error.rfind(path + ": ", 0), 0u) << error;
    EXPECT_NE(error.find("corrupt"), std::string::npos) << error;
    EXPECT_TRUE(img.pixels.empty());
  }
}

// A JPEG that is whole but whose entropy-coded data is damaged is refused, not patched over
// (libjpeg-turbo's warnings are errors here).
TEST(ImageIo, JpegWithDamagedScanDataIsRefused) {
  std::vector<std::uint8_t> jpg = patternJpeg();
  std::size_t sos = 0;
  for (std::size_t i = 2; i + 1 < jpg.size(); ++i)
    if (jpg[i] == 0xFF && jpg[i + 1] == 0xDA) sos = i;
  ASSERT_GT(sos, 0u);
  const std::size_t scan = sos + 2 + ((std::size_t{jpg[sos + 2]} << 8) | jpg[sos + 3]);
  for (std::size_t i = scan + 8; i + 8 < jpg.size(); i += 3) jpg[i] = 0xFF;  // marker junk
  GrayImage img;
  std::string err;
  const std::string path = writeBytes("damaged_scan.jpg", jpg);
  EXPECT_FALSE(loadGrayImage(path, img, err));
  EXPECT_EQ(err.rfind(path + ": corrupt", 0), 0u) << err;
  EXPECT_TRUE(img.pixels.empty());
}

// A fuzz corpus input whose PGM header holds a number stb_image would overflow its int on.
void expectHugePnmNumberRefused(const char* corpus_file) {
  const std::string path =
      std::string(SIGNLOC_SOURCE_DIR) + "/tests/fuzz/corpus/image_decode/" + corpus_file;
  GrayImage img;
  std::string error;
  EXPECT_FALSE(loadGrayImage(path, img, error));
  EXPECT_NE(error.find(path + ": corrupt PGM/PPM header (a width, height or maxval of 10^9 or "
                              "more)"),
            std::string::npos)
      << error;
  EXPECT_TRUE(img.pixels.empty());
}

// A PGM whose height has 80 digits: stb_image would overflow the int it sums them in (found by
// tests/fuzz/fuzz_image_decode); refused before stb sees it.
TEST(ImageIo, PgmWithAHugeHeaderNumberIsRefused) {
  expectHugePnmNumberRefused("crash-3cb59743d880ceb4e5cf3ed866e4a5011c0fb0a2");
  GrayImage img;
  std::string error;
  const std::string ok = writeBytes("wide_number.pgm", textBytes("P5 2 0000000001 255\n\x10\x20"));
  EXPECT_TRUE(loadGrayImage(ok, img, error)) << error;
}

// The same overflow behind a vertical tab, which stb_image skips as whitespace (found by the CI
// stage's short fuzz run): the header check reads the numbers as stb does.
TEST(ImageIo, PgmWithAHugeNumberAfterAVerticalTabIsRefused) {
  expectHugePnmNumberRefused("crash-34db8f041705f03dfd76ee9212fe087051c8bed5");
  GrayImage img;
  std::string error;
  const std::string ok =
      writeBytes("vt_ff_cr.pgm", textBytes("P5\v2\f# note\r1 255\n\x10\x20"));
  EXPECT_TRUE(loadGrayImage(ok, img, error)) << error;
  EXPECT_EQ(img.width, 2);
}

TEST(ImageIo, MissingFile) {
  expectError(tempPath("does_not_exist.png"), "cannot open");
}

TEST(ImageIo, EmptyFile) {
  expectError(writeBytes("empty.png", {}), "empty");
}

TEST(ImageIo, NotAnImage) {
  expectError(writeBytes("text.png", textBytes("this is not an image at all\n")), "not an image");
}

TEST(ImageIo, CorruptPng) {
  std::vector<std::uint8_t> b = encodePng(rgbTestPattern(40, 30), 40, 30, 3);
  for (std::size_t i = 40; i < b.size() - 20; ++i) b[i] = static_cast<std::uint8_t>(i * 7);
  GrayImage img;
  std::string err;
  const std::string path = writeBytes("corrupt.png", b);
  EXPECT_FALSE(loadGrayImage(path, img, err));
  EXPECT_NE(err.find(path), std::string::npos) << err;
  EXPECT_NE(err.find("corrupt"), std::string::npos) << err;
}

TEST(ImageIo, CorruptHeader) {
  std::vector<std::uint8_t> b = encodePng(rgbTestPattern(40, 30), 40, 30, 3);
  b[12] = 'X';  // IHDR chunk type broken
  expectError(writeBytes("badheader.png", b), "corrupt");
}

TEST(ImageIo, TruncatedFiles) {
  const std::vector<std::uint8_t> png = encodePng(rgbTestPattern(40, 30), 40, 30, 3);
  expectError(
      writeBytes("cut.png", std::vector<std::uint8_t>(png.begin(), png.begin() + png.size() / 2)),
      "truncated");
  const std::vector<std::uint8_t> jpg = patternJpeg();
  expectError(
      writeBytes("cut.jpg", std::vector<std::uint8_t>(jpg.begin(), jpg.begin() + jpg.size() / 2)),
      "truncated");
  expectError(
      writeBytes("cut_header.jpg", std::vector<std::uint8_t>(jpg.begin(), jpg.begin() + 40)),
      "corrupt");
  const std::vector<std::uint8_t> p = pgm(40, 30, 7);
  expectError(writeBytes("cut.pgm", std::vector<std::uint8_t>(p.begin(), p.begin() + p.size() / 2)),
              "truncated");
}

TEST(ImageIo, ZeroSizeImage) {
  GrayImage img;
  std::string err;
  const std::string path = writeBytes("zero.pgm", textBytes("P5\n0 0\n255\n"));
  EXPECT_FALSE(loadGrayImage(path, img, err));
  EXPECT_NE(err.find(path), std::string::npos) << err;
}

TEST(ImageIo, HugeImageIsRefusedBeforeDecoding) {
  // Header claims 100000 x 100000 px with almost no data: refused on the header alone.
  expectError(writeBytes("huge.pgm", textBytes("P5\n100000 100000\n255\n\x01\x02")), "larger than");
  // One pixel more than the build's maximum width.
  expectError(writeBytes("wide.pgm", pgm(limits::kMaxImageWidth + 1, 10, 3)), "larger than");
  // The maximum itself is fine.
  GrayImage img;
  std::string err;
  EXPECT_TRUE(loadGrayImage(
      writeBytes("max.pgm", pgm(limits::kMaxImageWidth, limits::kMaxImageHeight, 3)), img, err))
      << err;
}

TEST(ImageIo, WritePgmRoundTrips) {
  std::vector<std::uint8_t> px = {0, 10, 20, 30, 40, 250};
  const std::string path = tempPath("roundtrip.pgm");
  std::string err;
  ASSERT_TRUE(writePgm(path, GrayView(px.data(), 3, 2), err)) << err;
  GrayImage img;
  ASSERT_TRUE(loadGrayImage(path, img, err)) << err;
  EXPECT_EQ(img.pixels, px);
  EXPECT_FALSE(writePgm("/nonexistent-dir/x.pgm", GrayView(px.data(), 3, 2), err));
  EXPECT_NE(err.find("/nonexistent-dir/x.pgm"), std::string::npos);
}

}  // namespace
}  // namespace signloc::platform
