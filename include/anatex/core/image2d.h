#pragma once
// Image2D: a small 8-bit 2-D image (exemplars, slices, renders); channels 1 (gray),
// 3 (RGB) or 4 (RGBA), interleaved, row-major, row 0 at the top.
#include <cstdint>
#include <vector>

namespace anatex {

struct Image2D {
  int width = 0, height = 0, channels = 0;
  std::vector<std::uint8_t> pixels;

  Image2D() = default;
  Image2D(int w, int h, int c, std::uint8_t fill = 0)
      : width(w), height(h), channels(c), pixels(static_cast<std::size_t>(w) * h * c, fill) {}
  std::uint8_t& at(int x, int y, int ch) {
    return pixels[(static_cast<std::size_t>(y) * width + x) * channels + ch];
  }
  std::uint8_t at(int x, int y, int ch) const {
    return pixels[(static_cast<std::size_t>(y) * width + x) * channels + ch];
  }
};

}  // namespace anatex
