#pragma once
// Volume samplers shared by the renderers (render/cut.h, render/raycast.h), in the
// continuous voxel index space of a volume's own grid (grid.h: voxel centres at integer
// indices). The domain of a volume is its voxel boxes, index in [-0.5, n - 0.5] per axis.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "anatex/core/volume.h"

namespace anatex::render {

// World <-> index affine map of a grid, precomputed (any direction matrix).
struct GridMap {
  Mat3 toIndexM = Mat3::Identity();  // inverse of direction * diag(spacing)
  Vec3 origin = Vec3::Zero();
  GridMap() = default;
  explicit GridMap(const Grid& g) : toIndexM((g.direction * g.spacing.asDiagonal()).inverse()), origin(g.origin) {}
  Vec3 point(const Vec3& world) const { return toIndexM * (world - origin); }
  Vec3 vector(const Vec3& worldVec) const { return toIndexM * worldVec; }
};

inline bool inDomain(const Grid& g, const Vec3& p) {
  return p[0] >= -0.5 && p[1] >= -0.5 && p[2] >= -0.5 && p[0] <= g.size[0] - 0.5 && p[1] <= g.size[1] - 0.5 &&
         p[2] <= g.size[2] - 0.5;
}

// Nearest voxel's value, or 0 outside the domain.
inline std::uint8_t nearestMask(const MaskVolume& m, const Vec3& p) {
  int i = static_cast<int>(std::lround(p[0])), j = static_cast<int>(std::lround(p[1])),
      k = static_cast<int>(std::lround(p[2]));
  if (!m.grid.contains(i, j, k)) return 0;
  return m.data[m.grid.linear(i, j, k)];
}

// Trilinear corner set of p clamped to [0, n-1] (so the domain's outer half voxel takes
// the edge value).
struct Corners {
  int i0, j0, k0, i1, j1, k1;
  double fx, fy, fz;
};
inline Corners corners(const Grid& g, const Vec3& p) {
  Corners c;
  double x = std::clamp(p[0], 0.0, g.size[0] - 1.0), y = std::clamp(p[1], 0.0, g.size[1] - 1.0),
         z = std::clamp(p[2], 0.0, g.size[2] - 1.0);
  c.i0 = static_cast<int>(x);
  c.j0 = static_cast<int>(y);
  c.k0 = static_cast<int>(z);
  c.i1 = std::min(c.i0 + 1, g.size[0] - 1);
  c.j1 = std::min(c.j0 + 1, g.size[1] - 1);
  c.k1 = std::min(c.k0 + 1, g.size[2] - 1);
  c.fx = x - c.i0;
  c.fy = y - c.j0;
  c.fz = z - c.k0;
  return c;
}

// Trilinear value of a scalar volume at p (clamped to the edge voxels); the caller checks
// inDomain first when outside matters.
template <class T>
inline double trilinear(const Volume<T>& v, const Vec3& p) {
  const Grid& g = v.grid;
  Corners c = corners(g, p);
  auto at = [&](int i, int j, int k) { return static_cast<double>(v.data[g.linear(i, j, k)]); };
  double c00 = at(c.i0, c.j0, c.k0) + c.fx * (at(c.i1, c.j0, c.k0) - at(c.i0, c.j0, c.k0));
  double c10 = at(c.i0, c.j1, c.k0) + c.fx * (at(c.i1, c.j1, c.k0) - at(c.i0, c.j1, c.k0));
  double c01 = at(c.i0, c.j0, c.k1) + c.fx * (at(c.i1, c.j0, c.k1) - at(c.i0, c.j0, c.k1));
  double c11 = at(c.i0, c.j1, c.k1) + c.fx * (at(c.i1, c.j1, c.k1) - at(c.i0, c.j1, c.k1));
  double c0 = c00 + c.fy * (c10 - c00), c1 = c01 + c.fy * (c11 - c01);
  return c0 + c.fz * (c1 - c0);
}

// Trilinear value with zero outside the grid (each corner outside [0, n-1] counts 0):
// for smoothed masks, whose surface must close at the grid's edge.
template <class T>
inline double trilinearZero(const Volume<T>& v, const Vec3& p) {
  const Grid& g = v.grid;
  double fl[3] = {std::floor(p[0]), std::floor(p[1]), std::floor(p[2])};
  int i0 = static_cast<int>(fl[0]), j0 = static_cast<int>(fl[1]), k0 = static_cast<int>(fl[2]);
  double fx = p[0] - fl[0], fy = p[1] - fl[1], fz = p[2] - fl[2];
  if (i0 < -1 || j0 < -1 || k0 < -1 || i0 >= g.size[0] || j0 >= g.size[1] || k0 >= g.size[2]) return 0;
  double s = 0;
  for (int dz = 0; dz < 2; ++dz) {
    int k = k0 + dz;
    if (k < 0 || k >= g.size[2]) continue;
    double wz = dz ? fz : 1 - fz;
    for (int dy = 0; dy < 2; ++dy) {
      int j = j0 + dy;
      if (j < 0 || j >= g.size[1]) continue;
      double wy = dy ? fy : 1 - fy;
      for (int dx = 0; dx < 2; ++dx) {
        int i = i0 + dx;
        if (i < 0 || i >= g.size[0]) continue;
        double w = (dx ? fx : 1 - fx) * wy * wz;
        s += w * static_cast<double>(v.data[g.linear(i, j, k)]);
      }
    }
  }
  return s;
}

// Trilinear value of a boundary field (render/boundary.h: signed distance, mm, negative
// inside) at p, each corner beyond the grid taking `outside` (> 0), so that the surface
// closes at the grid's edge.
inline double trilinearOutside(const Volume<float>& v, const Vec3& p, double outside) {
  const Grid& g = v.grid;
  double fl[3] = {std::floor(p[0]), std::floor(p[1]), std::floor(p[2])};
  int i0 = static_cast<int>(fl[0]), j0 = static_cast<int>(fl[1]), k0 = static_cast<int>(fl[2]);
  if (i0 < -1 || j0 < -1 || k0 < -1 || i0 >= g.size[0] || j0 >= g.size[1] || k0 >= g.size[2]) return outside;
  double fx = p[0] - fl[0], fy = p[1] - fl[1], fz = p[2] - fl[2];
  if (i0 >= 0 && j0 >= 0 && k0 >= 0 && i0 + 1 < g.size[0] && j0 + 1 < g.size[1] && k0 + 1 < g.size[2]) {
    const std::size_t n = g.linear(i0, j0, k0), sy = static_cast<std::size_t>(g.size[0]),
                      sz = sy * static_cast<std::size_t>(g.size[1]);
    const float* d = v.data.data() + n;
    double c00 = d[0] + fx * (d[1] - d[0]), c10 = d[sy] + fx * (d[sy + 1] - d[sy]);
    double c01 = d[sz] + fx * (d[sz + 1] - d[sz]), c11 = d[sz + sy] + fx * (d[sz + sy + 1] - d[sz + sy]);
    double c0 = c00 + fy * (c10 - c00), c1 = c01 + fy * (c11 - c01);
    return c0 + fz * (c1 - c0);
  }
  double s = 0;
  for (int dz = 0; dz < 2; ++dz) {
    int k = k0 + dz;
    double wz = dz ? fz : 1 - fz;
    for (int dy = 0; dy < 2; ++dy) {
      int j = j0 + dy;
      double wy = dy ? fy : 1 - fy;
      for (int dx = 0; dx < 2; ++dx) {
        int i = i0 + dx;
        double w = (dx ? fx : 1 - fx) * wy * wz;
        s += w * (g.contains(i, j, k) ? static_cast<double>(v.data[g.linear(i, j, k)]) : outside);
      }
    }
  }
  return s;
}

// The boundary field's value (render/boundary.h) at p: the tricubic B-spline of its
// voxel values (coefficients; C2, 4 x 4 x 4 taps), each tap beyond the grid taking
// `outside`. Where the trilinear value is farther than `exactWithin` (index-space units
// of the field's value, e.g. 2 voxels in mm) from 0 it is returned instead (the spline
// differs from it by far less, so the sign is the same): the 64 taps are only paid near
// the surface.
inline constexpr double kExact = 1e300;  // exactWithin: always the spline
inline double boundaryValue(const Volume<float>& v, const Vec3& p, double outside, double exactWithin) {
  const double lin = trilinearOutside(v, p, outside);
  if (std::abs(lin) > exactWithin) return lin;
  const Grid& g = v.grid;
  const int i0 = static_cast<int>(std::floor(p[0])) - 1, j0 = static_cast<int>(std::floor(p[1])) - 1,
            k0 = static_cast<int>(std::floor(p[2])) - 1;
  double w[3][4];
  for (int a = 0; a < 3; ++a) {
    const double t = p[a] - std::floor(p[a]), t2 = t * t, t3 = t2 * t, u = 1 - t;
    w[a][0] = u * u * u / 6;
    w[a][1] = (3 * t3 - 6 * t2 + 4) / 6;
    w[a][2] = (-3 * t3 + 3 * t2 + 3 * t + 1) / 6;
    w[a][3] = t3 / 6;
  }
  const bool interior = i0 >= 0 && j0 >= 0 && k0 >= 0 && i0 + 3 < g.size[0] && j0 + 3 < g.size[1] && k0 + 3 < g.size[2];
  double s = 0;
  for (int dz = 0; dz < 4; ++dz) {
    double sy = 0;
    for (int dy = 0; dy < 4; ++dy) {
      double sx = 0;
      if (interior) {
        const float* row = v.data.data() + g.linear(i0, j0 + dy, k0 + dz);
        sx = w[0][0] * row[0] + w[0][1] * row[1] + w[0][2] * row[2] + w[0][3] * row[3];
      } else {
        for (int dx = 0; dx < 4; ++dx) {
          const int i = i0 + dx, j = j0 + dy, k = k0 + dz;
          sx += w[0][dx] * (g.contains(i, j, k) ? static_cast<double>(v.data[g.linear(i, j, k)]) : outside);
        }
      }
      sy += w[1][dy] * sx;
    }
    s += w[2][dz] * sy;
  }
  return s;
}

// The index-space gradient of boundaryValue at p (central differences, +-0.25 voxel).
inline Vec3 boundaryGradient(const Volume<float>& v, const Vec3& p, double outside) {
  Vec3 gr;
  for (int a = 0; a < 3; ++a) {
    Vec3 e = Vec3::Zero();
    e[a] = 0.25;
    gr[a] = 2 * (boundaryValue(v, p + e, outside, kExact) - boundaryValue(v, p - e, outside, kExact));
  }
  return gr;
}

// Texture colour at p from the voxels inside `mask` only (trilinear weights renormalised
// over them); the nearest voxel's colour when none of the 8 corners is inside.
// out: 0..255 per channel.
inline void maskedTexture(const Volume<RGB8>& tex, const MaskVolume& mask, const Vec3& p, double out[3]) {
  const Grid& g = tex.grid;
  Corners c = corners(g, p);
  double acc[3] = {0, 0, 0}, wsum = 0;
  const int is[2] = {c.i0, c.i1}, js[2] = {c.j0, c.j1}, ks[2] = {c.k0, c.k1};
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        double w = (dx ? c.fx : 1 - c.fx) * (dy ? c.fy : 1 - c.fy) * (dz ? c.fz : 1 - c.fz);
        std::size_t n = g.linear(is[dx], js[dy], ks[dz]);
        if (w <= 0 || !mask.data[n]) continue;
        const RGB8& t = tex.data[n];
        acc[0] += w * t[0];
        acc[1] += w * t[1];
        acc[2] += w * t[2];
        wsum += w;
      }
  if (wsum > 0) {
    for (int q = 0; q < 3; ++q) out[q] = acc[q] / wsum;
    return;
  }
  int i = std::clamp(static_cast<int>(std::lround(p[0])), 0, g.size[0] - 1);
  int j = std::clamp(static_cast<int>(std::lround(p[1])), 0, g.size[1] - 1);
  int k = std::clamp(static_cast<int>(std::lround(p[2])), 0, g.size[2] - 1);
  const RGB8& t = tex.data[g.linear(i, j, k)];
  for (int q = 0; q < 3; ++q) out[q] = t[q];
}

// As maskedTexture, but when none of the 8 corners is inside, the mean colour of the
// inside voxels among the 5 x 5 x 5 around the nearest voxel (else the nearest voxel's
// colour): for the anti-aliased fringe of a smooth outline (render/cut.h), which may lie
// just outside the last inside voxels.
inline void maskedTextureNear(const Volume<RGB8>& tex, const MaskVolume& mask, const Vec3& p, double out[3]) {
  const Grid& g = tex.grid;
  Corners c = corners(g, p);
  const int is[2] = {c.i0, c.i1}, js[2] = {c.j0, c.j1}, ks[2] = {c.k0, c.k1};
  bool any = false;
  for (int q = 0; q < 8 && !any; ++q) any = mask.data[g.linear(is[q & 1], js[(q >> 1) & 1], ks[q >> 2])] != 0;
  if (any) {
    maskedTexture(tex, mask, p, out);
    return;
  }
  int i = std::clamp(static_cast<int>(std::lround(p[0])), 0, g.size[0] - 1);
  int j = std::clamp(static_cast<int>(std::lround(p[1])), 0, g.size[1] - 1);
  int k = std::clamp(static_cast<int>(std::lround(p[2])), 0, g.size[2] - 1);
  double acc[3] = {0, 0, 0};
  int n = 0;
  for (int dz = -2; dz <= 2; ++dz)
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx) {
        if (!g.contains(i + dx, j + dy, k + dz)) continue;
        std::size_t q = g.linear(i + dx, j + dy, k + dz);
        if (!mask.data[q]) continue;
        for (int ch = 0; ch < 3; ++ch) acc[ch] += tex.data[q][ch];
        ++n;
      }
  const RGB8& t = tex.data[g.linear(i, j, k)];
  for (int ch = 0; ch < 3; ++ch) out[ch] = n ? acc[ch] / n : t[ch];
}

}  // namespace anatex::render
