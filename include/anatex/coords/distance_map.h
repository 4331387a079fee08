#pragma once
// Exact Euclidean distance maps in world millimetres (ITK-free interface).
//
// Implemented with ITK's SignedMaurerDistanceMapImageFilter (Maurer, Qi and Raghavan,
// IEEE TPAMI 25(2), 2003) in src/coords/distance_map_itk.cpp, the only coords
// translation unit that includes ITK.
//
// Distances are between voxel centres and honour the grid's (possibly anisotropic)
// spacing. The grid's direction matrix is assumed orthonormal (as ITK requires), so it
// does not change distances and is ignored.
#include "anatex/core/volume.h"

namespace anatex {

// For every voxel of seeds.grid: the Euclidean distance (mm) from its centre to the
// centre of the nearest seed voxel (seeds[n] != 0). Seed voxels hold 0.
// outsideIsSeed: the voxels just beyond the grid (a one-voxel frame around it) count as
//   seeds too, so that "distance to the background" stays correct for a mask that
//   touches or was cropped at the edge of the grid.
// With no seed at all (and outsideIsSeed false) every voxel holds +infinity.
Volume<float> distanceToSeeds(const MaskVolume& seeds, bool outsideIsSeed = false);

}  // namespace anatex
