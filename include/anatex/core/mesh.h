#pragma once
// TriMesh: a triangle mesh in world LPS millimetres with optional per-vertex (u, v)
// model coordinates; Polylines: a set of world-space curves (streamlines).
#include <array>
#include <vector>

#include "anatex/core/types.h"

namespace anatex {

struct TriMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> faces;  // counter-clockwise seen from outside
  std::vector<Vec2> uv;                   // empty or one per vertex
};

struct Polylines {
  std::vector<std::vector<Vec3>> lines;
};

}  // namespace anatex
