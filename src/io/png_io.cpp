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

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <vector>

#include "anatex/core/error.h"

namespace anatex {
namespace {

// The file's bytes (a JPEG's Huffman tables checked first), with a PNG's empty IDAT chunks
// left out. They carry no data (the PNG
// specification allows them), and stb_image passes a null pointer to memcpy for one that
// comes first (undefined behaviour, UBSan: the png fuzzer). A chunk that runs past the end
// of the file is refused.
// A JPEG's Huffman tables (DHT segments, in every scan) declare at most 256 codes each:
// Debian's stb_image builds a table into arrays of 257 entries without counting (UBSan,
// index 257 out of bounds in stbi__build_huffman: the png fuzzer, session 16).
void checkJpegHuffmanTables(const std::vector<unsigned char>& b, std::size_t at, const std::filesystem::path& path) {
  const std::size_t n = b.size();  // at: just after the start of image
  auto be16 = [&](std::size_t i) { return (std::size_t{b[i]} << 8) | b[i + 1]; };
  while (at + 4 <= n) {
    if (b[at] != 0xFF) {  // padding between segments, which stb_image skips too
      ++at;
      continue;
    }
    const unsigned char m = b[at + 1];
    if (m == 0xFF) {  // fill byte
      ++at;
      continue;
    }
    if (m == 0xD9) return;  // EOI
    if (m == 0x01 || (m >= 0xD0 && m <= 0xD8)) {  // markers without a length
      at += 2;
      continue;
    }
    const std::size_t length = be16(at + 2), end = std::min(at + 2 + length, n);  // stb reads zeros past the end
    if (length < 2) return;
    if (m == 0xC4) {
      std::size_t p = at + 4;
      while (p < end) {  // (counts past the end of the file: stb reads them as 0)
        std::size_t codes = 0;
        for (std::size_t i = p + 1; i < std::min(p + 17, n); ++i) codes += b[i];
        if (codes > 256)
          fail("{}: corrupt JPEG: a Huffman table declares {} codes (at most 256)", path.string(), codes);
        p += 17 + codes;
      }
    }
    at = end;
    if (m == 0xDA) {  // entropy-coded data up to the next marker other than RSTn
      while (at + 1 < n && !(b[at] == 0xFF && b[at + 1] != 0x00 && !(b[at + 1] >= 0xD0 && b[at + 1] <= 0xD7))) ++at;
    }
  }
}

std::vector<unsigned char> imageBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("{}: cannot open for reading", path.string());
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), {});
  // a JPEG's start of image, after any fill bytes, as stb_image finds it
  std::size_t soi = 0;
  while (soi < bytes.size() && bytes[soi] == 0xFF) ++soi;
  if (soi > 0 && soi < bytes.size() && bytes[soi] == 0xD8) checkJpegHuffmanTables(bytes, soi + 1, path);
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kSignature, 8) != 0) return bytes;
  std::vector<unsigned char> out(bytes.begin(), bytes.begin() + 8);
  std::size_t at = 8;
  while (at + 12 <= bytes.size()) {
    const std::size_t length = (std::size_t{bytes[at]} << 24) | (std::size_t{bytes[at + 1]} << 16) |
                               (std::size_t{bytes[at + 2]} << 8) | bytes[at + 3];
    const bool emptyData = length == 0 && std::memcmp(bytes.data() + at + 4, "IDAT", 4) == 0;
    // a chunk longer than the rest of the file: stb_image grows its buffer to the declared
    // length before it reads (a 105-byte PNG asked for 3.6 GB: the png fuzzer)
    if (length > bytes.size() - at - 12)
      fail("{}: corrupt PNG: the chunk at byte {} declares {} bytes, more than the {} left in the file",
           path.string(), at, length, bytes.size() - at - 12);
    const std::size_t end = at + 12 + length;
    if (!emptyData) out.insert(out.end(), bytes.begin() + static_cast<std::ptrdiff_t>(at),
                               bytes.begin() + static_cast<std::ptrdiff_t>(end));
    at = end;
  }
  out.insert(out.end(), bytes.begin() + static_cast<std::ptrdiff_t>(std::min(at, bytes.size())), bytes.end());
  return out;
}

}  // namespace

Image2D readImage2D(const std::filesystem::path& path, int desiredChannels) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fail("{}: no such file", path.string());
  const std::vector<unsigned char> bytes = imageBytes(path);
  if (bytes.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    fail("{}: file too large for an image", path.string());
  const int n = static_cast<int>(bytes.size());
  int w = 0, h = 0, c = 0;
  if (!stbi_info_from_memory(bytes.data(), n, &w, &h, &c))
    fail("{}: not a readable 2-D image ({})", path.string(), stbi_failure_reason());
  // an exemplar, not a poster: a small file may still announce a huge image
  constexpr long long kMaxPixels = 8192LL * 8192;
  if (w <= 0 || h <= 0 || static_cast<long long>(w) * h > kMaxPixels)
    fail("{}: {} x {} pixels: more than anatex reads as an image (at most 8192 x 8192)", path.string(), w, h);
  int want = desiredChannels;
  if (want == 0) want = (c == 2) ? 1 : c;
  unsigned char* data = stbi_load_from_memory(bytes.data(), n, &w, &h, &c, want);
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
