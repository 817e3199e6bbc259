// Image views with a stride, and fixed-capacity image storage.
//
// Pixel convention (../shared/spec/sign.md): u = column (x), v = row (y); the centre of the
// top-left pixel is (0, 0). `stride` is the distance between the starts of two rows, in
// elements (not bytes), so sub-images and padded camera buffers are views without copies.
#pragma once

#include <array>
#include <cassert>
#include <cstddef>
#include <cstdint>

#include "signloc/limits.hpp"
#include "signloc/status.hpp"

namespace signloc {

template <typename T>
struct ImageView {
  T* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;  ///< elements from one row start to the next (>= width)

  constexpr ImageView() noexcept = default;
  constexpr ImageView(T* pixels, int w, int h, std::ptrdiff_t row_stride) noexcept
      : data(pixels), width(w), height(h), stride(row_stride) {}
  constexpr ImageView(T* pixels, int w, int h) noexcept : ImageView(pixels, w, h, w) {}
  /// ImageView<const T> from ImageView<T>.
  template <typename U>
  constexpr ImageView(const ImageView<U>& other) noexcept  // NOLINT: implicit
      : data(other.data), width(other.width), height(other.height), stride(other.stride) {}

  constexpr bool empty() const noexcept { return data == nullptr || width <= 0 || height <= 0; }
  constexpr bool contains(int u, int v) const noexcept {
    return u >= 0 && v >= 0 && u < width && v < height;
  }
  T* row(int v) const noexcept {
    assert(v >= 0 && v < height);
    return data + static_cast<std::ptrdiff_t>(v) * stride;
  }
  T& at(int u, int v) const noexcept {
    assert(contains(u, v));
    return data[static_cast<std::ptrdiff_t>(v) * stride + u];
  }
  /// Sub-image [u0, u0 + w) x [v0, v0 + h), clipped to this image; shares the pixels.
  ImageView crop(int u0, int v0, int w, int h) const noexcept {
    if (u0 < 0) {
      w += u0;
      u0 = 0;
    }
    if (v0 < 0) {
      h += v0;
      v0 = 0;
    }
    if (u0 + w > width) w = width - u0;
    if (v0 + h > height) h = height - v0;
    if (w <= 0 || h <= 0) return ImageView();
    return ImageView(data + static_cast<std::ptrdiff_t>(v0) * stride + u0, w, h, stride);
  }
};

using GrayView = ImageView<const std::uint8_t>;
using MutableGrayView = ImageView<std::uint8_t>;

/// Validates a view handed to core: non-empty, stride >= width, within the build's limits.
[[nodiscard]] inline Status checkImage(const GrayView& image) noexcept {
  if (image.empty()) return Status(StatusCode::kInvalidArgument, "image is empty");
  if (image.stride < image.width)
    return Status(StatusCode::kInvalidArgument, "image stride is smaller than its width");
  if (image.width > limits::kMaxImageWidth || image.height > limits::kMaxImageHeight)
    return Status(StatusCode::kCapacityExceeded,
                  "image larger than the build's maximum (SIGNLOC_MAX_IMAGE_WIDTH/HEIGHT)");
  return Status::ok();
}

/// Image storage of at most MaxWidth x MaxHeight pixels, inline (no heap). Large: place it in
/// an object created at initialisation, not on the stack.
template <typename T, int MaxWidth = limits::kMaxImageWidth,
          int MaxHeight = limits::kMaxImageHeight>
class FixedImage {
 public:
  static constexpr int kMaxWidth = MaxWidth;
  static constexpr int kMaxHeight = MaxHeight;

  /// Sets the size (contents unspecified). Fails, leaving the image unchanged, if too large.
  [[nodiscard]] Status reshape(int width, int height) noexcept {
    if (width < 0 || height < 0) return Status(StatusCode::kInvalidArgument, "negative image size");
    if (width > MaxWidth || height > MaxHeight)
      return Status(StatusCode::kCapacityExceeded, "image larger than the fixed capacity");
    width_ = width;
    height_ = height;
    return Status::ok();
  }
  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }
  ImageView<T> view() noexcept { return ImageView<T>(pixels_.data(), width_, height_, width_); }
  ImageView<const T> view() const noexcept {
    return ImageView<const T>(pixels_.data(), width_, height_, width_);
  }
  void fill(const T& value) noexcept {
    for (std::size_t i = 0; i < static_cast<std::size_t>(width_) * height_; ++i) pixels_[i] = value;
  }

 private:
  std::array<T, static_cast<std::size_t>(MaxWidth) * MaxHeight> pixels_{};
  int width_ = 0;
  int height_ = 0;
};

}  // namespace signloc
