#pragma once
// CoordinateField: the X2U map of Kabul et al. 2010 section 4.1 on a voxel grid.
//
// x2u holds (u, v, tau) per voxel: u and v in [0, 1] along and across/around the
// object, tau = 0 on the medial sheet (or ridge) and 1 on the boundary. Voxels where
// the coordinates are undefined hold (-1, -1, -1) and mask 0.
// part says which piece of the model a voxel belongs to (PartOutside..PartLabelMap).
#include <cstdint>

#include "anatex/core/volume.h"

namespace anatex {

enum : std::uint8_t {
  PartOutside = 0,
  PartSide0 = 1,   // swept by side-0 spokes of an m-rep
  PartSide1 = 2,   // swept by side-1 spokes
  PartCrest = 3,   // in the crest fold of an m-rep
  PartLabelMap = 4 // coordinates computed from a label map (no sides)
};

struct CoordinateField {
  Volume<Vec3f> x2u;
  MaskVolume mask;  // 1 where x2u is defined
  MaskVolume part;  // Part* values
};

inline constexpr Vec3f kUndefinedCoords{-1.f, -1.f, -1.f};

}  // namespace anatex
