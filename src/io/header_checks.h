#pragma once
// Checks of volume headers that anatex makes itself, before ITK reads a file (the
// fuzzers' findings, docs/hardening.md); plain C++ and zlib, no ITK. Used by
// src/io/image_io_itk.cpp. Errors: anatex::Error naming the file.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string>

namespace anatex::detail {

// A path's file name in lower case, and a suffix test: how the readers tell formats apart.
inline std::string lowerName(const std::filesystem::path& p) {
  std::string s = p.filename().string();
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}
inline bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// NIfTI-1/-2 (.nii, .nii.gz): sizeof_hdr, RGB voxels without scaling, finite and bounded
// spacing and orientation fields; other files and short ones are left to ITK.
void checkNiftiHeader(const std::filesystem::path& path);

// NRRD: the most voxel-data bytes its attached data can hold, or -1 when unbounded.
double nrrdDataBound(const std::filesystem::path& path, double componentSize);

}  // namespace anatex::detail
