#include "anatex/io/mesh_io.h"

#include <charconv>
#include <cstdint>
#include <cstring>
#include <vector>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <fmt/os.h>

#include "anatex/core/error.h"

namespace anatex {
namespace {
std::ofstream openOut(const std::filesystem::path& path) {
  std::ofstream f(path);
  if (!f) fail("{}: cannot open for writing", path.string());
  f.precision(7);
  return f;
}
void checkWritten(std::ofstream& f, const std::filesystem::path& path) {
  f.flush();
  if (!f) fail("{}: write failed", path.string());
}
}  // namespace

void writeObj(const std::filesystem::path& path, const TriMesh& mesh) {
  auto f = openOut(path);
  f << "# anatex mesh: world LPS millimetres; vt = model (u, v)\n";
  for (const auto& v : mesh.vertices) f << "v " << v[0] << ' ' << v[1] << ' ' << v[2] << '\n';
  bool uv = mesh.uv.size() == mesh.vertices.size() && !mesh.uv.empty();
  if (uv)
    for (const auto& t : mesh.uv) f << "vt " << t[0] << ' ' << t[1] << '\n';
  for (const auto& t : mesh.faces) {
    if (uv)
      f << "f " << t[0] + 1 << '/' << t[0] + 1 << ' ' << t[1] + 1 << '/' << t[1] + 1 << ' ' << t[2] + 1 << '/'
        << t[2] + 1 << '\n';
    else
      f << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
  }
  checkWritten(f, path);
}

void writeVtk(const std::filesystem::path& path, const TriMesh& mesh) {
  auto f = openOut(path);
  f << "# vtk DataFile Version 3.0\nanatex mesh (world LPS mm)\nASCII\nDATASET POLYDATA\n";
  f << "POINTS " << mesh.vertices.size() << " float\n";
  for (const auto& v : mesh.vertices) f << v[0] << ' ' << v[1] << ' ' << v[2] << '\n';
  f << "POLYGONS " << mesh.faces.size() << ' ' << mesh.faces.size() * 4 << '\n';
  for (const auto& t : mesh.faces) f << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  if (mesh.uv.size() == mesh.vertices.size() && !mesh.uv.empty()) {
    f << "POINT_DATA " << mesh.vertices.size() << "\nTEXTURE_COORDINATES uv 2 float\n";
    for (const auto& t : mesh.uv) f << t[0] << ' ' << t[1] << '\n';
  }
  checkWritten(f, path);
}

namespace {
// Legacy VTK BINARY data are big-endian. Appended to a buffer written at once (4-byte
// stream writes took over a second for 10^7 points).
template <class T>
void putBigEndian(std::vector<char>& buf, T v) {
  static_assert(sizeof(T) == 4);
  std::uint32_t u;
  std::memcpy(&u, &v, 4);
  const char b[4] = {static_cast<char>(u >> 24), static_cast<char>(u >> 16), static_cast<char>(u >> 8),
                     static_cast<char>(u)};
  buf.insert(buf.end(), b, b + 4);
}
}  // namespace

void writeVtk(const std::filesystem::path& path, const Polylines& lines) {
  auto f = openOut(path);
  std::size_t points = 0, cells = 0;
  for (const auto& l : lines.lines) {
    points += l.size();
    if (!l.empty()) cells += 1;
  }
  // BINARY: a du streamline field of a large grid is some 10^7 points, which take minutes
  // to print as text (ParaView, VTK and 3D Slicer read both).
  f << "# vtk DataFile Version 3.0\nanatex polylines (world LPS mm)\nBINARY\nDATASET POLYDATA\n";
  f << "POINTS " << points << " float\n";
  std::vector<char> buf;
  buf.reserve(12 * points);
  for (const auto& l : lines.lines)
    for (const auto& p : l)
      for (int c = 0; c < 3; ++c) putBigEndian(buf, static_cast<float>(p[c]));
  f.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  f << "\nLINES " << cells << ' ' << points + cells << '\n';
  buf.clear();
  std::size_t base = 0;
  for (const auto& l : lines.lines) {
    if (l.empty()) continue;
    putBigEndian(buf, static_cast<std::int32_t>(l.size()));
    for (std::size_t i = 0; i < l.size(); ++i) putBigEndian(buf, static_cast<std::int32_t>(base + i));
    base += l.size();
  }
  f.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  f << '\n';
  checkWritten(f, path);
}

TriMesh readObj(const std::filesystem::path& path) {
  std::ifstream f(path);
  if (!f) fail("{}: cannot open", path.string());
  TriMesh m;
  std::string line;
  int lineNo = 0;
  while (std::getline(f, line)) {
    ++lineNo;
    std::istringstream s(line);
    std::string tag;
    s >> tag;
    if (tag == "v") {
      Vec3 v;
      if (!(s >> v[0] >> v[1] >> v[2])) fail("{}:{}: malformed vertex", path.string(), lineNo);
      m.vertices.push_back(v);
    } else if (tag == "vt") {
      Vec2 t;
      if (!(s >> t[0] >> t[1])) fail("{}:{}: malformed texture coordinate", path.string(), lineNo);
      m.uv.push_back(t);
    } else if (tag == "f") {
      std::array<int, 3> tri{};
      for (int k = 0; k < 3; ++k) {
        std::string tok;
        if (!(s >> tok)) fail("{}:{}: face with fewer than 3 vertices", path.string(), lineNo);
        std::string idx = tok.substr(0, tok.find('/'));
        int value = 0;
        auto [end, ec] = std::from_chars(idx.data(), idx.data() + idx.size(), value);
        if (ec != std::errc() || end != idx.data() + idx.size() || value < 1)
          fail("{}:{}: bad vertex index '{}'", path.string(), lineNo, idx);
        tri[k] = value - 1;
      }
      m.faces.push_back(tri);
    }
  }
  for (const auto& t : m.faces)
    for (int k : t)
      if (k >= static_cast<int>(m.vertices.size())) fail("{}: face refers to missing vertex {}", path.string(), k + 1);
  return m;
}

}  // namespace anatex
