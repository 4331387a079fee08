#include "anatex/io/png_io.h"

#define STB_IMAGE_IMPLEMENTATION
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_NO_GIF
#define STBI_NO_PSD
#define STBI_NO_PIC
#define STBI_NO_PNM
#define STBI_NO_HDR
// TGA has no signature: stb takes almost any bytes for a TGA header (an 18-byte file of
// 20617 x 51790 pixels took 29 s and 740 MB: the png fuzzer). PNG, JPEG and BMP remain.
#define STBI_NO_TGA
#include <stb/stb_image.h>
#include <stb/stb_image_write.h>

#include <cstring>

#include "anatex/core/error.h"

namespace anatex {

Image2D readImage2D(const std::filesystem::path& path, int desiredChannels) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fail("{}: no such file", path.string());
  int w = 0, h = 0, c = 0;
  if (!stbi_info(path.string().c_str(), &w, &h, &c))
    fail("{}: not a readable 2-D image ({})", path.string(), stbi_failure_reason());
  // an exemplar, not a poster: a small file may still announce a huge image
  constexpr long long kMaxPixels = 8192LL * 8192;
  if (w <= 0 || h <= 0 || static_cast<long long>(w) * h > kMaxPixels)
    fail("{}: {} x {} pixels: more than anatex reads as an image (at most 8192 x 8192)", path.string(), w, h);
  int want = desiredChannels;
  if (want == 0) want = (c == 2) ? 1 : c;
  unsigned char* data = stbi_load(path.string().c_str(), &w, &h, &c, want);
  if (!data) fail("{}: cannot decode image ({})", path.string(), stbi_failure_reason());
  Image2D img(w, h, want);
  std::memcpy(img.pixels.data(), data, img.pixels.size());
  stbi_image_free(data);
  return img;
}

void writePng(const std::filesystem::path& path, const Image2D& image) {
  if (image.width <= 0 || image.height <= 0 || image.channels < 1 || image.channels > 4)
    fail("{}: cannot write an empty or {}-channel image", path.string(), image.channels);
  if (!stbi_write_png(path.string().c_str(), image.width, image.height, image.channels, image.pixels.data(),
                      image.width * image.channels))
    fail("{}: cannot write PNG", path.string());
}

}  // namespace anatex
