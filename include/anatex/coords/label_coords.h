#pragma once
// Model coordinates (u, v, tau) straight from a label map, with no m-rep: the path for
// TotalSegmentator / 3D Slicer segmentations (issue 2; docs: medial-coordinates.md §8).
//
// All distances are world millimetres (the grid's spacing is honoured, so anisotropic
// CT voxels are fine); all directions are world LPS (core/grid.h).
//
// Method (labelMapCoordinates), on the mask's bounding box (plus a one-voxel margin):
//  tau  Distance ratio (medial-coordinates.md §8.1 option 1):
//         tau = d_S / (d_S + d_b)
//       d_B  = Euclidean distance from a voxel centre to the nearest background voxel
//              centre. Where the mask touches the edge of the grid, the outside of the
//              grid is background only if options.gridEdgeIsBoundary (see there).
//       S    = the medial ridge of d_B. Ridge criterion: an interior mask voxel x (not a
//              boundary voxel) is on S when, along one of the 13 neighbour directions e
//              (26-neighbourhood, world length |e|), d_B has a discrete peak at x:
//                d_B(x) - d_B(x-e) >= k|e|  and either  d_B(x) - d_B(x+e) >= k|e|
//                (a one-voxel peak), or d_B(x+e) == d_B(x) and
//                d_B(x+e) - d_B(x+2e) >= k|e| (a two-voxel plateau: the true ridge lies
//                between x and x+e, both are marked),
//              with k = ridgeSharpness, d_B = 0 off the mask, and no decision along a
//              line that leaves an open grid edge. Boundary voxels that pass (parts one
//              or two voxels thick, convex edges and corners) are counted in
//              thinVoxels and left out of S. A component with an interior but no ridge
//              voxel gets its interior voxels of maximal d_B as its ridge.
//       d_S  = Euclidean (not geodesic) distance to S;
//       d_b  = distance to the boundary voxels (mask voxels with a 6-neighbour in the
//              background). Normalisation: tau is 1 on the centres of the boundary
//              voxels, which lie half a voxel inside the true surface, and 0 on S, so
//              tau spans [0, 1] exactly; relative to the continuous surface it is high
//              by at most about h / (2 R) (h the spacing, R the local half-thickness).
//  u    Laplace solve (the Laplace-coordinate idea of Jones et al., Hum. Brain Mapp.
//       11:12-32, 2000; as hippocampal "unfolding" coordinates, DeKraker et al.,
//       NeuroImage 167:408-418, 2018): Delta u = 0 in the mask, Dirichlet u on two end
//       caps, zero normal flux elsewhere, on the 6-neighbour stencil with weights
//       1/h_axis^2 (world distances), solved per 6-connected component by Eigen's
//       ConjugateGradient (diagonal preconditioner) from the linear guess. The caps of
//       a component are its voxels within capFraction * (the mask's extent along its
//       principal (PCA) axis) of the component's two extremes along that axis; their
//       values are the extremes' normalised positions on the axis, so separate pieces
//       of one label keep their order (a single component gets 0 and 1). Then, if
//       arcLengthU, u is re-parameterised by arc length along the centreline (the
//       polyline through the centroids of `slabs` equal-u slabs), so that equal steps
//       of u are equal lengths in mm (uniform texture scale); u is normalised to [0, 1].
//       The sign of the principal axis is canonical (see LabelCoordsResult::axis), so
//       u grows along it.
//  v    A second Laplace solve between two rims (as HippUnfold's second, across
//       coordinate): the mask is cut into `slabs` slabs of equal u; in each slab the
//       voxels are projected onto the slab's own across axis (the principal axis of its
//       voxels after removing the centreline tangent; its sign kept consistent from
//       slab to slab and, for the first slab, with the mask's second principal axis);
//       the voxels within rimFraction of the slab's width of either side are the v = 0
//       and v = 1 rims (slabs narrower than 3 voxels are skipped). v is in [0, 1].
//  Fallback: components smaller than minComponentVoxels or flat along the principal
//       axis take u from the normalised projection onto it; components with no usable
//       rims take v from the normalised projection onto the second axis; such voxels
//       are counted in fallbackVoxels. Every mask voxel gets coordinates.
//  The medial-ridge tau is cheap and exact on slabs of constant thickness and on the
//  central part of an ellipsoid; the Yezzi-Prince Eulerian thickness (IEEE TMI 22(10),
//  2003; medial-coordinates.md §8.1 option 3) would be smoother but is not implemented.
//
// Degenerate input: an empty mask throws anatex::Error. A single voxel gets
// (0.5, 0.5, 1). Parts one or two voxels thick are all boundary (tau = 1). A mask that
// fills the whole grid uses the grid's edge as its boundary.
#include <cstddef>
#include <string>

#include "anatex/coords/coordinate_field.h"
#include "anatex/core/progress.h"

namespace anatex {

// A 0/1 mask of the voxels where labels == value (same grid). Throws anatex::Error
// "SOURCE: label value N is not in the image (values present: a, b, ...)" when no voxel
// has that value; source names the file (or other origin) in the message.
MaskVolume selectLabel(const Volume<std::int32_t>& labels, int value, const std::string& source);

// The mask resampled to isotropic voxels of `spacingMm` (finer or coarser) over the same
// world region: the new grid has the old one's direction, and its voxels tile the old
// grid's extent (the union of the old voxels' cells, size * spacing per axis), each axis
// holding round(size * spacing / spacingMm) voxels (at least 1), centred on that extent.
// A new voxel is inside when the trilinear interpolation of the 0/1 mask at its centre
// is >= 0.5 (any non-zero value counts as 1; beyond the outermost old centres the edge
// voxels are repeated, so a mask cut by the grid's edge stays cut there). With an
// integer refinement factor the old cells are tiled exactly and the volume is kept up to
// the smoothing of the boundary: the trilinear level set rounds convex corners (refining
// a box by 2 drops one fine voxel at each of its 8 corners; an isolated voxel vanishes).
// Coarsening can lose thin parts.
// Use: label-map coordinates and guided synthesis on a grid finer than the CT's, where a
// structure is only a few CT voxels thick (the texture's neighbourhoods then have too
// little room: see tests/synth/test_guided_real.cpp).
// Throws anatex::Error when spacingMm is not > 0 or the result would exceed 2^31 voxels.
MaskVolume resampleLabel(const MaskVolume& mask, double spacingMm);
// The grid resampleLabel(mask, spacingMm) gives a mask on `grid`, without resampling
// (and without its 2^31-voxel limit: for estimates).
Grid resampledLabelGrid(const Grid& grid, double spacingMm);

struct LabelCoordsOptions {
  // u end caps: voxels within capFraction * (extent along the principal axis) of either
  // end, and at least one voxel deep. In (0, 0.5).
  double capFraction = 0.05;
  // v rims: per slab, the voxels within rimFraction * (slab width) of either side.
  // In (0, 0.5).
  double rimFraction = 0.15;
  // Number of equal-u slabs for the arc-length centreline and the v rims; 0 = automatic:
  // extent along the principal axis / (2 * largest spacing), clamped to [4, 128].
  int slabs = 0;
  // Ridge criterion sharpness k (see above): larger prunes more of the medial ridge
  // near the boundary and the rim. In (0, 1].
  double ridgeSharpness = 0.5;
  // 6-connected components with fewer voxels get the projection fallback. >= 1.
  int minComponentVoxels = 27;
  // Re-parameterise u by arc length along the centreline (uniform texture scale).
  bool arcLengthU = true;
  // Whether the edge of the image grid counts as the object's boundary where the mask
  // touches it. Default false: a structure cut by the scan's field of view continues
  // beyond it, so the cut face is neither boundary (tau = 1) nor a source of medial
  // sheets. (A mask with no in-grid background at all always uses the grid edge.)
  bool gridEdgeIsBoundary = false;
  // Conjugate-gradient stopping rule: relative residual |r| / |b| and iteration cap.
  double solverTolerance = 1e-8;
  int maxSolverIterations = 10000;

  void validate() const;  // throws anatex::Error naming the option
};

struct LabelCoordsResult {
  // x2u = (u, v, tau) on the mask's grid; mask and part = PartLabelMap where defined,
  // (-1, -1, -1) / 0 / PartOutside elsewhere.
  CoordinateField field;

  std::size_t maskVoxels = 0;     // voxels of the input mask
  std::size_t definedVoxels = 0;  // of those, voxels that got finite coordinates
  double coverage = 0.0;          // definedVoxels / maskVoxels
  std::size_t fallbackVoxels = 0; // voxels whose u or v came from the projection fallback
  int components = 0;             // 6-connected components of the mask
  int solvedComponents = 0;       // components whose u came from a Laplace solve
  std::size_t capU0Voxels = 0, capU1Voxels = 0;  // Dirichlet voxels of the u solve
  std::size_t capV0Voxels = 0, capV1Voxels = 0;  // Dirichlet voxels of the v solve
  std::size_t ridgeVoxels = 0;    // voxels of the medial ridge S
  std::size_t thinVoxels = 0;     // boundary voxels that passed the ridge criterion (not in S)
  bool gridEdgeUsedAsBoundary = false;  // options.gridEdgeIsBoundary, or forced (see there)
  int slabs = 0;                  // slabs used
  // Conjugate gradients, worst component: iterations and final relative residual.
  int uIterations = 0, vIterations = 0;
  double uResidual = 0.0, vResidual = 0.0;
  // PCA of the mask's voxel centres (world LPS mm): centroid, unit axes by decreasing
  // variance, extents (mm) along them. Signs: axis[0] and axis[1] have their
  // largest-magnitude coordinate positive; axis[2] = axis[0] x axis[1].
  Vec3 centroid = Vec3::Zero();
  Vec3 axis[3] = {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()};
  Vec3 extentMm = Vec3::Zero();
  double tauMin = 0.0, tauMax = 0.0;  // over defined voxels
};

// Coordinates of the voxels where mask != 0 (see the method above).
LabelCoordsResult labelMapCoordinates(const MaskVolume& mask, const LabelCoordsOptions& options = {},
                                      const Progress& progress = {});

}  // namespace anatex
