// OpenVDB files (io/vdb_io.h). The only file that includes OpenVDB.
#include "anatex/io/vdb_io.h"

#include <algorithm>
#include <cmath>
#include <mutex>

#include <openvdb/openvdb.h>

#include "anatex/core/error.h"
#include "anatex/io/atomic_file.h"

namespace anatex {

namespace {

void initialiseOnce() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

}  // namespace

void writeVdb(const std::filesystem::path& path, const SparseColours& v) {
  if (v.texels.size() != v.colours.size())
    fail("{}: {} texels but {} colours", path.string(), v.texels.size(), v.colours.size());
  if (!(v.spacing > 0) || !std::isfinite(v.spacing)) fail("{}: texel spacing {} mm must be > 0", path.string(), v.spacing);
  initialiseOnce();
  const auto transform = openvdb::math::Transform::createLinearTransform(v.spacing);
  auto colour = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.f, 0.f, 0.f));
  colour->setName("Cd");
  colour->setTransform(transform);
  colour->setGridClass(openvdb::GRID_UNKNOWN);
  auto density = openvdb::FloatGrid::create(0.f);
  density->setName("density");
  density->setTransform(transform);
  density->setGridClass(openvdb::GRID_FOG_VOLUME);
  {
    auto ca = colour->getAccessor();
    auto da = density->getAccessor();
    for (std::size_t n = 0; n < v.texels.size(); ++n) {
      const openvdb::Coord c(v.texels[n][0], v.texels[n][1], v.texels[n][2]);
      const RGB8& rgb = v.colours[n];
      ca.setValue(c, openvdb::Vec3s(rgb[0] / 255.f, rgb[1] / 255.f, rgb[2] / 255.f));
      da.setValue(c, 1.f);
    }
  }
  colour->insertMeta("anatex", openvdb::StringMetadata("texels at their own scale, LPS mm"));
  const std::filesystem::path tmp = atomicTempPath(path);
  try {
    openvdb::io::File file(tmp.string());
    file.write({colour, density});
    file.close();
  } catch (const std::exception& e) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    fail("{}: cannot write the VDB file ({})", path.string(), e.what());
  }
  commitAtomic(tmp, path);
}

SparseColours readVdb(const std::filesystem::path& path) {
  initialiseOnce();
  SparseColours out;
  try {
    openvdb::io::File file(path.string());
    file.open();
    openvdb::GridBase::Ptr base = file.readGrid("Cd");
    file.close();
    auto grid = openvdb::gridPtrCast<openvdb::Vec3SGrid>(base);
    if (!grid) fail("{}: the \"Cd\" grid is not a vec3s grid", path.string());
    out.spacing = grid->transform().voxelSize()[0];
    for (auto it = grid->cbeginValueOn(); it; ++it) {
      const openvdb::Coord c = it.getCoord();
      out.texels.push_back({c.x(), c.y(), c.z()});
      const openvdb::Vec3s s = *it;
      out.colours.push_back({static_cast<std::uint8_t>(std::lround(std::clamp(s.x(), 0.f, 1.f) * 255.f)),
                             static_cast<std::uint8_t>(std::lround(std::clamp(s.y(), 0.f, 1.f) * 255.f)),
                             static_cast<std::uint8_t>(std::lround(std::clamp(s.z(), 0.f, 1.f) * 255.f))});
    }
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    fail("{}: cannot read it as a VDB file ({})", path.string(), e.what());
  }
  // lattice order z, y, x
  std::vector<std::size_t> order(out.texels.size());
  for (std::size_t n = 0; n < order.size(); ++n) order[n] = n;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const Index3 &p = out.texels[a], &q = out.texels[b];
    return p[2] != q[2] ? p[2] < q[2] : (p[1] != q[1] ? p[1] < q[1] : p[0] < q[0]);
  });
  SparseColours sorted;
  sorted.spacing = out.spacing;
  for (std::size_t n : order) {
    sorted.texels.push_back(out.texels[n]);
    sorted.colours.push_back(out.colours[n]);
  }
  return sorted;
}

}  // namespace anatex
