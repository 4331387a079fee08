#pragma once
// Per-voxel orthonormal frames from the gradients of the model coordinates
// (Kabul et al. 2010 section 4.2 item 1: "vector fields along, across, and through the
// object ... derived from the gradient of the uvtau coordinates ... Laplacian smoothing").
//
// Construction, per voxel of the mask (world LPS, unit vectors):
//  1. g_u, g_v, g_tau: central differences of u, v, tau in voxel index space, mapped to
//     world by the inverse transpose of the grid's index-to-world matrix; one-sided where
//     a neighbour is outside the mask.
//  2. `smoothingIterations` Jacobi steps of Laplacian smoothing inside the mask
//     (each vector becomes the mean of itself and its 6 in-mask neighbours). g_tau is
//     smoothed as an axis (a neighbour pointing the other way is flipped before it is
//     averaged), because tau grows away from the medial sheet on both of its sides.
//  3. du = g_u / |g_u|;  dtau = g_tau orthogonalised against du and normalised, its sign
//     that of the raw g_tau (outwards);  dv = dtau x du.
//     So [du dv dtau] is right-handed (du x dv = dtau). dv equals the direction of
//     +grad v on side 0 and of -grad v on side 1 of an m-rep.
// Voxels where |g_u| or the orthogonalised |g_tau| is below 1e-6 per mm (the medial
// sheet or ridge, crest points, flat regions) take the nearest well-defined frame and
// are counted in `degenerate`.
// Outside the mask all three vectors are (0, 0, 0).
#include <cstddef>

#include "anatex/coords/coordinate_field.h"
#include "anatex/core/progress.h"

namespace anatex {

struct FrameOptions {
  int smoothingIterations = 10;  // Jacobi iterations of Laplacian smoothing
  void validate() const;         // throws anatex::Error naming the option
};

struct Frames {
  Volume<Vec3f> du, dv, dtau;
  std::size_t degenerate = 0;  // voxels whose frame was filled from a neighbour
};

Frames computeFrames(const CoordinateField& field, const FrameOptions& options = {},
                     const Progress& progress = {});

}  // namespace anatex
