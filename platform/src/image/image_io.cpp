#include "signloc/platform/image_io.hpp"

#include <stb_image.h>
#include <turbojpeg.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

namespace signloc::platform {

namespace {

bool fail(std::string& error, const std::string& name, const std::string& problem) {
  error = name + ": " + problem;
  return false;
}

enum class Format { kUnknown, kJpeg, kPng, kPnm };

Format sniff(const std::uint8_t* b, std::size_t n) {
  if (n >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return Format::kJpeg;
  static const std::uint8_t kPngSig[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  if (n >= 8 && std::memcmp(b, kPngSig, 8) == 0) return Format::kPng;
  if (n >= 2 && b[0] == 'P' && (b[1] == '5' || b[1] == '6')) return Format::kPnm;
  return Format::kUnknown;
}

std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

/// A cut-off JPEG is named as such before decoding (a decoder only sees corrupt data): the
/// structure is segments up to the first start-of-scan, then an end-of-image marker after it.
bool jpegComplete(const std::uint8_t* b, std::size_t n) {
  std::size_t i = 2;
  while (i + 4 <= n) {
    if (b[i] != 0xFF) return false;
    const std::uint8_t marker = b[i + 1];
    if (marker == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    const std::size_t len = (std::size_t{b[i + 2]} << 8) | b[i + 3];
    if (len < 2 || i + 2 + len > n) return false;
    i += 2 + len;
    if (marker == 0xDA) break;  // entropy-coded data follows
  }
  for (; i + 1 < n; ++i)
    if (b[i] == 0xFF && b[i + 1] == 0xD9) return true;
  return false;
}

/// A PNG is complete when its chunk chain reaches IEND inside the file.
bool pngComplete(const std::uint8_t* b, std::size_t n) {
  std::size_t i = 8;
  while (i + 12 <= n) {
    const std::size_t len = be32(b + i);
    if (len > n || i + 12 + len > n) return false;
    if (std::memcmp(b + i + 4, "IEND", 4) == 0) return true;
    i += 12 + len;
  }
  return false;
}

/// Skips a PNM header's whitespace and comments from b[i] by stb_image's own rules (space, \t,
/// \n, \v, \f, \r; a comment ends at \n or \r): the checks below must read the numbers stb reads.
void skipPnmSpace(const std::uint8_t* b, std::size_t n, std::size_t& i) {
  const auto space = [](std::uint8_t c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\v' || c == '\f' || c == '\r';
  };
  for (;;) {
    while (i < n && space(b[i])) ++i;
    if (i < n && b[i] == '#') {
      while (i < n && b[i] != '\n' && b[i] != '\r') ++i;
      continue;
    }
    return;
  }
}

/// stb_image sums a PNM header's width, height and maxval digits in an int (signed overflow
/// from 2^31 on, found by tests/fuzz/fuzz_image_decode): each must stay below 10^9.
bool pnmNumbersFit(const std::uint8_t* b, std::size_t n) {
  std::size_t i = 2;
  for (int f = 0; f < 3; ++f) {
    skipPnmSpace(b, n, i);
    std::uint64_t value = 0;
    while (i < n && b[i] >= '0' && b[i] <= '9') {
      value = value * 10 + (b[i++] - '0');
      if (value >= 1000000000u) return false;
    }
  }
  return true;
}

/// stb_image accepts a PNM whose pixel data is cut short; check the size the header implies.
bool pnmComplete(const std::uint8_t* b, std::size_t n) {
  std::size_t i = 2;
  std::uint64_t fields[3] = {0, 0, 0};
  for (int f = 0; f < 3; ++f) {
    skipPnmSpace(b, n, i);
    if (i >= n || b[i] < '0' || b[i] > '9') return false;
    while (i < n && b[i] >= '0' && b[i] <= '9' && fields[f] < (std::uint64_t{1} << 40))
      fields[f] = fields[f] * 10 + (b[i++] - '0');
  }
  ++i;  // the single whitespace byte after maxval
  const std::uint64_t channels = b[1] == '6' ? 3 : 1;
  const std::uint64_t bytes_per_sample = fields[2] > 255 ? 2 : 1;
  const std::uint64_t need = fields[0] * fields[1] * channels * bytes_per_sample;
  return i <= n && n - i >= need;
}

/// The header's size against the accepted range (before any pixel is decoded).
bool sizeAccepted(int w, int h, int max_width, int max_height, const std::string& name,
                  std::string& error) {
  if (w <= 0 || h <= 0) return fail(error, name, "image has zero width or height");
  if (w > max_width || h > max_height)
    return fail(error, name,
                "image is " + std::to_string(w) + "x" + std::to_string(h) +
                    " px, larger than the maximum " + std::to_string(max_width) + "x" +
                    std::to_string(max_height) + " px (SIGNLOC_MAX_IMAGE_WIDTH/HEIGHT)");
  return true;
}

/// JPEG through libjpeg-turbo's TurboJPEG API: it validates the Huffman tables, the scan
/// headers and the entropy-coded data, which Debian's stb_image (2.27) does not (fuzzing found
/// writes past a Huffman table, shifts by 32 and assertion aborts on corrupt entropy data;
/// corpus crash-27a0b398…, crash-af61fdf4…, detect/crash-72495153…). Every warning is an error
/// (corrupt data is refused, not patched over), and a progressive file may hold at most 500
/// scans (libjpeg-turbo's limit against scan floods). A colour JPEG gives its stored luma Y.
bool decodeJpeg(const std::uint8_t* bytes, std::size_t size, const std::string& name,
                GrayImage& out, std::string& error, int max_width, int max_height) {
  const std::unique_ptr<void, int (*)(tjhandle)> handle(tjInitDecompress(), tjDestroy);
  if (handle == nullptr) return fail(error, name, "cannot start the JPEG decoder");
  const auto reason = [&handle] { return std::string(tjGetErrorStr2(handle.get())); };
  const auto length = static_cast<unsigned long>(size);
  int w = 0, h = 0, subsampling = 0, colorspace = 0;
  if (tjDecompressHeader3(handle.get(), bytes, length, &w, &h, &subsampling, &colorspace) != 0)
    return fail(error, name, "corrupt image header (" + reason() + ")");
  if (!sizeAccepted(w, h, max_width, max_height, name, error)) return false;
  if (colorspace == TJCS_CMYK || colorspace == TJCS_YCCK)
    return fail(error, name, "unsupported JPEG colour space (CMYK)");
  if (!jpegComplete(bytes, size))
    return fail(error, name, "truncated or corrupt JPEG (no end-of-image marker)");
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  if (tjDecompress2(handle.get(), bytes, length, pixels.data(), w, w, h, TJPF_GRAY,
                    TJFLAG_STOPONWARNING | TJFLAG_LIMITSCANS) != 0)
    return fail(error, name, "corrupt or truncated image (" + reason() + ")");
  out.width = w;
  out.height = h;
  out.pixels = std::move(pixels);
  return true;
}

}  // namespace

bool decodeGrayImage(const std::uint8_t* bytes, std::size_t size, const std::string& name,
                     GrayImage& out, std::string& error, int max_width, int max_height) {
  out = GrayImage{};
  if (size == 0) return fail(error, name, "file is empty (0 bytes)");
  const Format format = sniff(bytes, size);
  if (format == Format::kUnknown)
    return fail(error, name, "not an image (expected a PGM/PPM, PNG or JPEG file)");
  if (size > static_cast<std::size_t>(INT32_MAX))
    return fail(error, name, "file too large to decode");
  const int len = static_cast<int>(size);
  if (format == Format::kJpeg)
    return decodeJpeg(bytes, size, name, out, error, max_width, max_height);
  if (format == Format::kPnm && !pnmNumbersFit(bytes, size))
    return fail(error, name, "corrupt PGM/PPM header (a width, height or maxval of 10^9 or more)");
  int w = 0, h = 0, channels = 0;
  if (stbi_info_from_memory(bytes, len, &w, &h, &channels) == 0) {
    const char* why = stbi_failure_reason();
    return fail(error, name,
                std::string("corrupt image header (") + (why != nullptr ? why : "unknown") + ")");
  }
  if (!sizeAccepted(w, h, max_width, max_height, name, error)) return false;
  if (format == Format::kPnm && !pnmComplete(bytes, size))
    return fail(error, name, "truncated PGM/PPM (pixel data shorter than the header says)");
  if (format == Format::kPng && !pngComplete(bytes, size))
    return fail(error, name, "truncated or corrupt PNG (chunks end before IEND)");
  stbi_uc* data = stbi_load_from_memory(bytes, len, &w, &h, &channels, 0);
  if (data == nullptr) {
    const char* why = stbi_failure_reason();
    return fail(
        error, name,
        std::string("corrupt or truncated image (") + (why != nullptr ? why : "unknown") + ")");
  }
  out.width = w;
  out.height = h;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  out.pixels.resize(n);
  const std::size_t c = static_cast<std::size_t>(channels);
  for (std::size_t i = 0; i < n; ++i) {
    const stbi_uc* p = data + i * c;
    out.pixels[i] = c >= 3 ? rgbToGray(p[0], p[1], p[2]) : p[0];  // gray (+ alpha): gray
  }
  stbi_image_free(data);
  return true;
}

bool loadGrayImage(const std::string& path, GrayImage& out, std::string& error, int max_width,
                   int max_height) {
  out = GrayImage{};
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return fail(error, path, std::string("cannot open: ") + std::strerror(errno));
  // One read of the exact size (no growth copies: keeps the tool's peak memory low).
  std::vector<std::uint8_t> bytes;
  bool too_big = false;
  long size = -1;
  if (std::fseek(f, 0, SEEK_END) == 0) size = std::ftell(f);
  if (size >= 0 && std::fseek(f, 0, SEEK_SET) == 0) {
    if (static_cast<unsigned long>(size) > kMaxImageFileBytes) {
      too_big = true;
    } else {
      bytes.resize(static_cast<std::size_t>(size));
      const std::size_t got = bytes.empty() ? 0 : std::fread(bytes.data(), 1, bytes.size(), f);
      bytes.resize(got);
    }
  } else {  // not seekable (a pipe): read in chunks
    std::uint8_t chunk[65536];
    for (;;) {
      const std::size_t got = std::fread(chunk, 1, sizeof chunk, f);
      if (got > 0) bytes.insert(bytes.end(), chunk, chunk + got);
      if (bytes.size() > kMaxImageFileBytes) {
        too_big = true;
        break;
      }
      if (got < sizeof chunk) break;
    }
  }
  const bool read_error = std::ferror(f) != 0;
  const int saved_errno = errno;
  std::fclose(f);
  if (read_error)
    return fail(error, path, std::string("read error: ") + std::strerror(saved_errno));
  if (too_big)
    return fail(error, path,
                "file larger than " + std::to_string(kMaxImageFileBytes >> 20) +
                    " MiB, not an image signloc accepts");
  return decodeGrayImage(bytes.data(), bytes.size(), path, out, error, max_width, max_height);
}

bool writePgm(const std::string& path, const GrayView& image, std::string& error) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return fail(error, path, std::string("cannot create: ") + std::strerror(errno));
  bool ok = std::fprintf(f, "P5\n%d %d\n255\n", image.width, image.height) > 0;
  for (int v = 0; ok && v < image.height; ++v)
    ok = std::fwrite(image.row(v), 1, static_cast<std::size_t>(image.width), f) ==
         static_cast<std::size_t>(image.width);
  if (std::fclose(f) != 0) ok = false;
  if (!ok) return fail(error, path, "write failed");
  return true;
}

}  // namespace signloc::platform
