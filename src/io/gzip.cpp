#include "anatex/io/gzip.h"

#include <zlib.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"

namespace anatex {

namespace {

// One gzip member of `n` bytes at level 1; false when zlib fails (no exception: it runs
// inside a parallel loop).
bool gzipMember(const unsigned char* in, std::size_t n, std::vector<unsigned char>& out) {
  z_stream z{};
  // windowBits 15 + 16: a gzip header and trailer instead of zlib's
  // Z_RLE: matches of distance 1 only, i.e. runs (a volume is mostly zeros outside its
  // structure); half the time of the default strategy for the same size on anatex's
  // float volumes (du of the 273 x 221 x 141 ellipsoid: 0.57 s against 1.12 s, 34.1 MB
  // against 34.0 MB)
  if (deflateInit2(&z, 1, Z_DEFLATED, 15 + 16, 8, Z_RLE) != Z_OK) return false;
  out.resize(deflateBound(&z, static_cast<uLong>(n)) + 64);
  z.next_in = const_cast<unsigned char*>(in);
  z.avail_in = static_cast<uInt>(n);
  z.next_out = out.data();
  z.avail_out = static_cast<uInt>(out.size());
  const int rc = deflate(&z, Z_FINISH);
  const std::size_t written = out.size() - z.avail_out;
  deflateEnd(&z);
  out.resize(written);
  return rc == Z_STREAM_END;
}

}  // namespace

void writeGzip(const std::filesystem::path& path, const void* data, std::size_t size) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  const std::size_t chunks = size == 0 ? 1 : (size + kGzipChunk - 1) / kGzipChunk;
  std::vector<std::vector<unsigned char>> members(chunks);
  std::vector<char> ok(chunks, 0);
  parallelForDynamic(static_cast<std::int64_t>(chunks), 1, [&](std::int64_t c) {
    const std::size_t begin = static_cast<std::size_t>(c) * kGzipChunk;
    const std::size_t end = std::min(size, begin + kGzipChunk);
    ok[c] = gzipMember(bytes + begin, end - begin, members[c]);
  });
  for (char k : ok)
    if (!k) fail("{}: cannot compress (zlib failed)", path.string());
  std::FILE* f = std::fopen(path.string().c_str(), "wb");
  if (!f) fail("{}: cannot write", path.string());
  bool written = true;
  for (const auto& m : members) written = written && std::fwrite(m.data(), 1, m.size(), f) == m.size();
  written = (std::fclose(f) == 0) && written;
  if (!written) fail("{}: cannot write (disk full?)", path.string());
}

}  // namespace anatex
