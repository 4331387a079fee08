#pragma once
// Small value types shared by every stage.
#include <array>
#include <cstdint>

#include <Eigen/Dense>  // Core, LU (inverse) and Geometry (cross): small enough to include everywhere

namespace anatex {

using Vec3 = Eigen::Vector3d;   // world positions and directions, millimetres, LPS
using Mat3 = Eigen::Matrix3d;
using Vec2 = Eigen::Vector2d;
using Index3 = std::array<int, 3>;  // voxel index (i, j, k), i fastest in memory

// Voxel types that volumes are instantiated for (docs/ARCHITECTURE.md, "Volumes").
using Vec3f = std::array<float, 3>;     // 3-vectors: (u, v, tau) coordinates, frame vectors
using RGB8 = std::array<std::uint8_t, 3>;
using RGBA8 = std::array<std::uint8_t, 4>;

inline Vec3 toVec3(const Vec3f& v) { return {v[0], v[1], v[2]}; }
inline Vec3f toVec3f(const Vec3& v) {
  return {static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])};
}

}  // namespace anatex
