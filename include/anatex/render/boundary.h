#pragma once
// The sub-voxel boundary of a structure (issue 19, "Smooth anatomy"): a smooth signed
// distance of its label, from which the renderers take inside/outside, cut outlines,
// surface hits and normals (render/cut.h, render/raycast.h) instead of the binary mask.
//
// Field: phi (float, world mm, on the mask's own grid, one value per voxel), negative
// inside, positive outside, |grad phi| ~ 1 near the surface; sampled trilinearly
// (`boundaryValue`), the surface is phi = 0.
//
// Construction (once per structure):
//  1. phi0 = the signed distance of the label's voxel boundary: inside voxels
//     -(d_out - h/2), outside voxels +(d_in - h/2), d_out / d_in the distance (mm) from
//     the voxel centre to the nearest voxel centre of the other kind
//     (coords/distance_map.h, exact Euclidean; the voxels beyond the grid count as
//     outside), h the grid's mean spacing. Its zero level is the staircase of the mask.
//  2. Constrained high-order smoothing, `iterations` times:
//        phi <- Project(F phi),   F = (1 - (s^2/2) L + (s^4/8) L^2) G_s
//     with G_s the Gaussian of `sigmaVoxels` voxels (per axis in voxel units, so that
//     anisotropic grids are smoothed in index space) and L the 7-point Laplacian in the
//     same units. F's transfer function is exp(-x)(1 + x + x^2/2), x = s^2 k^2 / 2,
//     i.e. 1 - x^3/6 + ...: it removes the voxel-scale staircase but, unlike a
//     Gaussian, does not shrink curved surfaces (to sixth order in the frequency; a
//     sphere's distance function is unchanged: 1/r is harmonic). Repeating it approaches the constrained
//     biharmonic smoothing of Whitaker's "Reducing aliasing artifacts in iso-surfaces
//     of binary volumes" (VolVis 2000; there as a level-set flow), as in Gibson's
//     "Constrained elastic surface nets" (MICCAI 1998) the surface is kept inside
//     the band the label allows.
//     Project: at every voxel centre the sign of the label is kept (inside voxels
//     phi <= -margin, outside voxels phi >= +margin, margin = `marginVoxels` * the
//     smallest spacing), and phi stays within `bandVoxels` voxels (smallest spacing) of
//     phi0. Because the trilinear zero level lies between an inside and an outside
//     voxel centre, **the surface stays within half a voxel of the label's voxel
//     boundary**; voxels farther than `bandVoxels` voxels from it keep phi0.
//  3. The stored values are cubic B-spline coefficients, phi - L phi / 6 (the first-order
//     inverse of the spline's [1 4 1]/6 smoothing at the nodes), so that
//     render::boundaryValue (render/sampling.h: tricubic B-spline, C2) reproduces the
//     constrained phi at the voxel centres to second order; all renderers sample it so.
// Guarantees (on the constrained phi of step 2): a voxel centre with mask != 0 has phi < 0, every other phi > 0; the
// result is deterministic and the same for any thread count (Jacobi updates, each
// voxel written by its own loop item). An empty mask gives phi > 0 everywhere, a full
// one phi < 0 (the grid's frame counting as outside).
// Defaults chosen on the 3 mm ellipsoid phantom (bench/bench_smooth.cpp, docs/rendering.md).
// Cost: about 60 float operations per voxel and iteration over the grid, plus two
// distance maps; memory about 40 bytes per voxel while it runs (`boundaryPeakBytes`).
#include "anatex/core/progress.h"
#include "anatex/core/volume.h"

namespace anatex {

struct BoundaryOptions {
  double sigmaVoxels = 1.5;   // Gaussian of F, in voxels; in [0.5, 3]
  int iterations = 2;         // applications of Project(F .); in 0..200 (0: phi0, the mask's staircase)
  double marginVoxels = 0.02; // the sign margin at voxel centres, in [0, 0.25]
  double bandVoxels = 2.0;    // where phi may move: |phi0| < band; in [1, 16]
  // Throws anatex::Error naming "boundary.sigmaVoxels", "boundary.iterations",
  // "boundary.marginVoxels" or "boundary.bandVoxels".
  void validate() const;
};

// The smooth signed distance of `mask` (see above). Progress stage "boundary".
Volume<float> smoothBoundary(const MaskVolume& mask, const BoundaryOptions& options = {},
                             const Progress& progress = {});

// Peak resident bytes of smoothBoundary for a grid of `voxels` voxels (pipeline/memory.h).
double boundaryPeakBytes(double voxels);

}  // namespace anatex
