#pragma once
// Figures for guided (model-based) solid textures (issue 4; `anatex metrics` reports them).
//
// orientation: for an oriented exemplar (fibres), the texture's dominant direction at a
//   voxel is the least-variation eigenvector of the luminance structure tensor
//   J = G_sigma * (grad L grad L^T) projected onto the voxel's along/across plane
//   P = [du dv] (J2 = P^T J P); the error is the angle between it and du (the direction
//   the model asks the fibres to run), in degrees in [0, 90]. Gradients use only in-mask
//   neighbours; J is smoothed by mask-normalised Gaussian convolution (sigma voxels); the
//   figures are over mask voxels at least `erosion` voxels from the mask's border.
// correspondence: two instances of one model (the same (u, v, tau) parameterisation): for
//   each voxel of A (every `stride`-th), the voxel of B nearest in (u, v, tau); the Pearson
//   correlation of their luminances. About 0 for independent textures, 1 for identical
//   ones in model space.
// regions: per region r, the fraction of its voxels whose local colour (the mean over the
//   voxels of region r in the 3x3x3 block around it) is nearer (in units of the regions'
//   pooled standard deviation) to the colour mean of the exemplar region r should draw
//   from than to any other region's. Only the region's own voxels are averaged, so a
//   texture that switches tiles exactly at the region border scores 1 even on layers 2-3
//   voxels thick (a block mean over all mask voxels mixed the neighbouring region in:
//   0.94 for such a texture's 0.9 mm inner bone layer at 0.25 mm).
#include <cstddef>
#include <vector>

#include "anatex/coords/coordinate_field.h"
#include "anatex/core/image2d.h"
#include "anatex/core/volume.h"

namespace anatex::synth {

struct OrientationFigures {
  double medianDegrees = 90, p25Degrees = 90, p75Degrees = 90;
  std::size_t voxels = 0;
};
OrientationFigures orientationError(const Volume<RGB8>& texture, const MaskVolume& mask, const Volume<Vec3f>& du,
                                    const Volume<Vec3f>& dv, double sigma = 2.0, int erosion = 2);

// The fibre figure above, and the cross-section's (the roll about du):
//  cross: the least-variation eigenvector of J in the cross-section plane
//         [e_v, du x e_v] (e_v = dv made orthogonal to du) against e_v, in [0, 90]
//         degrees. It measures an exemplar whose cross-section is oriented (ribbons,
//         lamellae: `--exemplar-across` long along its image x, which `--orient full` maps
//         to e_v); for round bundles it is noise (the cross-section has no direction).
// Voxels without structure in a plane (J's larger eigenvalue there <= 1e-9) are left out
// of that figure. Together the two figures tell the modes apart: `du` and `project2d` set
// the fibres (fibre figure) but not the roll (cross figure), `none` neither, `full` both.
// Continuity (over the same voxels): the mean absolute luminance change over one step
// (the grid's smallest spacing) along du and along e_v, trilinear from in-mask voxels.
// Fibres along du change little along du: a fibre exemplar's own change along its image x
// is a fraction of that along y (stripeExemplar(64, 6): about 0.1). A texture whose
// cross-section slices each copy their own pattern shows dashes across the fibres, and
// its along change rises towards the across one.
struct FrameOrientation {
  OrientationFigures fibre, cross;
  double alongDifference = 0, acrossDifference = 0;
};
FrameOrientation frameOrientation(const Volume<RGB8>& texture, const MaskVolume& mask, const Volume<Vec3f>& du,
                                  const Volume<Vec3f>& dv, double sigma = 2.0, int erosion = 2);

double textureCorrespondence(const Volume<RGB8>& a, const CoordinateField& fa, const Volume<RGB8>& b,
                             const CoordinateField& fb, int stride = 2);

struct ColourStats {
  Vec3 mean = Vec3::Zero();
  Vec3 sd = Vec3::Ones();
};
// Colour statistics of the exemplar pixels whose value in `labels` equals `label`.
ColourStats exemplarRegionStats(const Image2D& exemplar, const std::vector<int>& labels, int label);

// fractions[r-1] for region r = 1..expected.size().
std::vector<double> regionFidelity(const Volume<RGB8>& texture, const MaskVolume& regions,
                                   const std::vector<ColourStats>& expected);

// Luminance (Rec. 601) of an RGB volume, 0..255.
Volume<float> luminance(const Volume<RGB8>& v);

}  // namespace anatex::synth
