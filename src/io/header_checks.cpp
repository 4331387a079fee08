// Volume header checks made before ITK reads a file (header_checks.h).
#include "header_checks.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <zlib.h>

#include "anatex/core/error.h"

namespace anatex::detail {

namespace fs = std::filesystem;

// Checks that the spacing and orientation fields of a NIfTI-1 or NIfTI-2 header (pixdim,
// quatern_b/c/d, qoffset, srow_x/y/z) are finite numbers: ITK turns them into a direction
// matrix, and vnl aborts the process on a NaN (the nifti fuzzer). Byte-swapped headers are
// read swapped; a file too short for a header is left to ITK.
void checkNiftiHeader(const fs::path& path) {
  const std::string n = lowerName(path);
  std::vector<unsigned char> head(540);
  std::size_t got = 0;
  if (endsWith(n, ".nii.gz")) {
    gzFile gz = gzopen(path.string().c_str(), "rb");
    if (!gz) return;
    int r = gzread(gz, head.data(), static_cast<unsigned>(head.size()));
    gzclose(gz);
    got = r > 0 ? static_cast<std::size_t>(r) : 0;
  } else if (endsWith(n, ".nii")) {
    std::ifstream f(path, std::ios::binary);
    f.read(reinterpret_cast<char*>(head.data()), static_cast<std::streamsize>(head.size()));
    got = static_cast<std::size_t>(f.gcount());
  } else {
    return;
  }
  if (got < 4) return;
  auto word = [&](std::size_t at, std::size_t bytes, bool swap) {
    unsigned char b[8];
    std::memcpy(b, head.data() + at, bytes);
    if (swap) std::reverse(b, b + bytes);
    double value;
    if (bytes == 4) {
      float v;
      std::memcpy(&v, b, 4);
      value = v;
    } else {
      std::memcpy(&value, b, 8);
    }
    return value;
  };
  std::int32_t given;
  std::memcpy(&given, head.data(), 4);
  auto swapped4 = [](std::int32_t v) {
    unsigned char b[4];
    std::memcpy(b, &v, 4);
    std::reverse(b, b + 4);
    std::memcpy(&v, b, 4);
    return v;
  };
  auto known = [](std::int32_t v) { return v == 348 || v == 540; };
  // niftilib's version comes from sizeof_hdr in either byte order, but its byte order from
  // dim[0] (1..7 as read, or after swapping; sizeof_hdr only when dim[0] is 0). A header
  // whose two fields disagree was read swapped by ITK and unswapped by this check, so the
  // RGB-scaling check below missed it (the nifti fuzzer, CI's smoke): take the byte order
  // as niftilib does, and refuse a sizeof_hdr that is wrong in it.
  const std::int32_t version = known(given) ? given : swapped4(given);
  bool swap = !known(given);
  if (known(version)) {
    const std::size_t dimAt = version == 348 ? 40 : 16, dimBytes = version == 348 ? 2 : 8;
    if (dimAt + dimBytes <= got) {
      unsigned long long dim0 = 0, dim0Swapped = 0;
      unsigned char b[8];
      std::memcpy(b, head.data() + dimAt, dimBytes);
      for (std::size_t i = 0; i < dimBytes; ++i) dim0 |= static_cast<unsigned long long>(b[i]) << (8 * i);
      for (std::size_t i = 0; i < dimBytes; ++i) dim0Swapped |= static_cast<unsigned long long>(b[dimBytes - 1 - i]) << (8 * i);
      if (dim0 >= 1 && dim0 <= 7) swap = false;
      else if (dim0Swapped >= 1 && dim0Swapped <= 7) swap = true;
      else if (dim0 != 0)
        fail("{}: corrupt header: dim[0] is not 1 to 7 in either byte order (the number of dimensions)",
             path.string());
    }
  }
  const std::int32_t size = swap ? swapped4(given) : given;
  struct Field {
    const char* name;
    std::size_t offset, count;
  };
  // offsets and counts of the float fields, NIfTI-1 (4-byte floats) and NIfTI-2 (doubles)
  static const Field kNifti1[] = {{"pixdim", 76, 8}, {"quatern_b/c/d and qoffset", 256, 6}, {"srow_x/y/z", 280, 12}};
  static const Field kNifti2[] = {{"pixdim", 104, 8}, {"quatern_b/c/d and qoffset", 352, 6}, {"srow_x/y/z", 400, 12}};
  // niftilib takes the byte order from dim[0] and reads any sizeof_hdr (a garbage one led
  // ITK's reader past its buffer: the nifti fuzzer); the standard allows only these two
  if (!known(size) && known(version))
    fail("{}: corrupt header: sizeof_hdr ({}) and dim[0] are in different byte orders", path.string(), version);
  if (size != 348 && size != 540)
    fail("{}: corrupt header: sizeof_hdr = {} (a NIfTI header has 348 or 540)", path.string(), given);
  const Field* fields = size == 348 ? kNifti1 : kNifti2;
  const std::size_t bytes = size == 348 ? 4 : 8;
  // RGB voxels with a scaling (scl_slope, scl_inter): ITK announces them as floats and
  // its reader overflowed its buffer converting them (ASan heap-buffer-overflow in
  // itk::NiftiImageIO::Read, the nifti fuzzer). Colour voxels are not scaled.
  const std::size_t datatypeAt = size == 348 ? 70 : 12, slopeAt = size == 348 ? 112 : 176;
  if (slopeAt + 2 * bytes <= got) {
    unsigned char b[2];
    std::memcpy(b, head.data() + datatypeAt, 2);
    if (swap) std::swap(b[0], b[1]);
    std::int16_t datatype;
    std::memcpy(&datatype, b, 2);
    const double slope = word(slopeAt, bytes, swap), inter = word(slopeAt + bytes, bytes, swap);
    const bool scaled = std::abs(slope) > 1e-12 && (std::abs(slope - 1) > 1e-12 || std::abs(inter) > 1e-12);
    if ((datatype == 128 || datatype == 2304) && scaled)
      fail("{}: corrupt header: RGB voxels with a scaling (scl_slope {}, scl_inter {})", path.string(), slope, inter);
  }
  for (int k = 0; k < 3; ++k) {
    const Field& field = fields[k];
    if (field.offset + field.count * bytes > got) return;
    for (std::size_t i = 0; i < field.count; ++i)
      if (!std::isfinite(word(field.offset + i * bytes, bytes, swap)))
        fail("{}: corrupt header: {} holds a value that is not a finite number", path.string(), field.name);
  }
  // Finite but absurd geometry: ITK's SVD of the orientation (vnl_svd in
  // SetImageIOOrientationFromNIfTI) ran for seconds on an sform of 1e-19 and 1e35 entries
  // (the nifti fuzzer's timeout). Voxel sizes, offsets and the sform's entries are at
  // most 1e6 mm, quaternion components at most 1, and the sform's voxel axes at least
  // 1e-6 mm long.
  constexpr double kMaxMm = 1e6, kMinAxisMm = 1e-6;
  auto value = [&](const Field& f, int i) { return word(f.offset + std::size_t(i) * bytes, bytes, swap); };
  for (int i = 1; i <= 3; ++i)
    if (std::abs(value(fields[0], i)) > kMaxMm)
      fail("{}: corrupt header: pixdim[{}] = {} mm (at most 1e6)", path.string(), i, value(fields[0], i));
  for (int i = 0; i < 6; ++i)
    if (std::abs(value(fields[1], i)) > (i < 3 ? 1.0 + 1e-6 : kMaxMm))
      fail("{}: corrupt header: {} = {} ({})", path.string(), i < 3 ? "a quaternion component" : "qoffset",
           value(fields[1], i), i < 3 ? "at most 1" : "at most 1e6 mm");
  for (int i = 0; i < 12; ++i)
    if (std::abs(value(fields[2], i)) > kMaxMm)
      fail("{}: corrupt header: srow_x/y/z holds {} (at most 1e6 mm)", path.string(), value(fields[2], i));
  const std::size_t sformAt = size == 348 ? 254 : 348;
  if (sformAt + (size == 348 ? 2 : 4) <= got) {
    std::int32_t sform = 0;
    unsigned char b[4] = {0, 0, 0, 0};
    const std::size_t n = size == 348 ? 2 : 4;
    std::memcpy(b, head.data() + sformAt, n);
    if (swap) std::reverse(b, b + n);
    if (n == 2) {
      std::int16_t v;
      std::memcpy(&v, b, 2);
      sform = v;
    } else {
      std::memcpy(&sform, b, 4);
    }
    if (sform > 0)
      for (int c = 0; c < 3; ++c) {
        double len2 = 0;
        for (int r = 0; r < 3; ++r) len2 += value(fields[2], 4 * r + c) * value(fields[2], 4 * r + c);
        if (!(std::sqrt(len2) >= kMinAxisMm))
          fail("{}: corrupt header: the sform's voxel axis {} is {} mm long (at least 1e-6)", path.string(), c,
               std::sqrt(len2));
      }
  }
}

// The most voxel-data bytes a NRRD file with attached data can hold: its bytes after the
// header's blank line, times what its encoding can expand to (raw 1, hex 1/2, text a
// value per character at most, gzip 1032 deflate's limit, rounded up); none (-1) for
// detached data (a .nhdr, "data file:") and bzip2, whose expansion has no useful bound.
// (A 390-byte gzip NRRD announced 8 GB, which ITK allocated before it read a byte: the
// nrrd fuzzer.)
double nrrdDataBound(const fs::path& path, double componentSize) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return -1;
  std::string line, encoding;
  std::size_t headerBytes = 0;
  bool detached = false;
  while (std::getline(in, line)) {
    headerBytes += line.size() + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) break;  // the header's end
    // NrrdIO reads a header line as a C string: it ends at a NUL ("encoding: ascii" and
    // NULs reached ITK unbounded, which allocated 3.5 GB for a 216-byte file: the nrrd
    // fuzzer, session 17)
    if (const auto nul = line.find('\0'); nul != std::string::npos) line.resize(nul);
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string key = line.substr(0, colon), value = line.substr(colon + 1);
    for (char& c : key) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    value.erase(0, value.find_first_not_of(" \t"));
    if (key == "data file" || key == "datafile") detached = true;
    if (key == "encoding") {
      // NrrdIO reads the encoding in any case ("aScii" reached ITK unbounded and it
      // allocated 3.5 GB for a 97-byte file: the nrrd fuzzer, session 16)
      encoding = value.substr(0, value.find_last_not_of(" \t") + 1);
      for (char& c : encoding) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
  }
  if (detached || path.extension() == ".nhdr") return -1;
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) return -1;
  const double payload = size > headerBytes ? static_cast<double>(size - headerBytes) : 0.0;
  if (encoding == "raw") return payload;
  if (encoding == "hex") return payload / 2;
  if (encoding == "ascii" || encoding == "text" || encoding == "txt") return payload * componentSize;
  if (encoding == "gzip" || encoding == "gz") return payload * 1100 + 65536;
  return -1;
}

}  // namespace anatex::detail
