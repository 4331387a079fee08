#pragma once
// Grid: the world geometry of a voxel volume.
//
// Convention (the one ITK reads files in): world coordinates are LPS millimetres
// (x grows to the patient's Left, y to Posterior, z to Superior). For voxel index
// (i, j, k) the world position of the voxel centre is
//     world = origin + direction * diag(spacing) * (i, j, k)^T.
// RAS (3D Slicer's, NIfTI's) differs from LPS by the sign of x and y; convert only
// at the edges with lpsToRas / rasToLps.
#include <cstddef>
#include <string>

#include "anatex/core/types.h"

namespace anatex {

struct Grid {
  Index3 size{0, 0, 0};
  Vec3 origin = Vec3::Zero();
  Vec3 spacing = Vec3::Ones();
  Mat3 direction = Mat3::Identity();

  std::size_t voxelCount() const {
    return static_cast<std::size_t>(size[0]) * size[1] * size[2];
  }
  bool contains(int i, int j, int k) const {
    return i >= 0 && j >= 0 && k >= 0 && i < size[0] && j < size[1] && k < size[2];
  }
  std::size_t linear(int i, int j, int k) const {
    return (static_cast<std::size_t>(k) * size[1] + j) * size[0] + i;
  }
  Index3 unlinear(std::size_t n) const {
    int i = static_cast<int>(n % size[0]);
    n /= size[0];
    int j = static_cast<int>(n % size[1]);
    return {i, j, static_cast<int>(n / size[1])};
  }
  // Voxel (continuous) index -> world LPS mm.
  Vec3 indexToWorld(const Vec3& ijk) const { return origin + direction * spacing.cwiseProduct(ijk); }
  Vec3 indexToWorld(int i, int j, int k) const { return indexToWorld(Vec3(i, j, k)); }
  // World LPS mm -> continuous voxel index.
  Vec3 worldToIndex(const Vec3& x) const {
    return (direction.transpose() * (x - origin)).cwiseQuotient(spacing);
  }
  // Matrix M with world = origin + M * ijk.
  Mat3 indexToWorldMatrix() const { return direction * spacing.asDiagonal(); }

  // An axis-aligned grid covering [lo, hi] (world mm) with the given isotropic spacing.
  static Grid covering(const Vec3& lo, const Vec3& hi, double spacing);

  std::string toString() const;
};

// True when two grids have the same size and, within tol (mm / unitless), the same
// origin, spacing and direction.
bool sameGrid(const Grid& a, const Grid& b, double tol = 1e-4);

inline Vec3 lpsToRas(const Vec3& p) { return {-p[0], -p[1], p[2]}; }
inline Vec3 rasToLps(const Vec3& p) { return {-p[0], -p[1], p[2]}; }

}  // namespace anatex
