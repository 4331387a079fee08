#pragma once
// Fast gzip writing for the compressed volumes anatex writes (.nii.gz; issue 20, "fast
// writing").
//
// writeGzip compresses `size` bytes at zlib level 1 (the fastest; ITK's NIfTI writer
// ignores a requested level and deflates at zlib's default 6, about 3x slower) in chunks of
// kGzipChunk bytes, in parallel (core/parallel.h), each chunk one gzip member (RFC 1952
// section 2.2: a gzip file is a series of members). zlib's gzread (ITK, 3D Slicer),
// Python's gzip (nibabel) and gunzip read such files as one stream. The bytes written do
// not depend on the thread count. Throws anatex::Error naming the path when it cannot
// write.
#include <cstddef>
#include <filesystem>

namespace anatex {

inline constexpr std::size_t kGzipChunk = std::size_t{4} << 20;

void writeGzip(const std::filesystem::path& path, const void* data, std::size_t size);

}  // namespace anatex
