#pragma once
// PNG (and, for reading, JPEG/BMP/TGA through stb_image) for 2-D images.
// Errors: anatex::Error naming the file.
#include <filesystem>

#include "anatex/core/image2d.h"

namespace anatex {

// Reads a 2-D image. desiredChannels 0 keeps the file's own (1, 2->1+alpha dropped, 3 or 4).
Image2D readImage2D(const std::filesystem::path& path, int desiredChannels = 0);
void writePng(const std::filesystem::path& path, const Image2D& image);

}  // namespace anatex
