#pragma once
// X2U map of an m-rep by onion-skin scan conversion (Kabul et al. 2010 section 4.1;
// the CPU form of Merck's onion-skin rasterisation, medial-coordinates.md section 5.2).
//
// The interpolated spokes (medial/interpolate.h, SpokeLattice) cut the object into
// wedges: one lattice triangle times one tau slab [tau_k, tau_k+1] (the "onion skins").
// Each wedge is split into 14 tetrahedra (the three side quads fanned about their
// centres and the wedge centroid, so neighbouring wedges agree on shared faces with no
// diagonal choice), and each tetrahedron is rasterised over the voxel centres of its
// bounding box, cropped to the grid; (u, v, tau) at a voxel is the barycentric
// interpolation of the tetrahedron's vertex coordinates.
//
// Overlaps: when several tetrahedra contain a voxel centre, the one with the smallest
// tau wins (ties: the lower tetrahedron number), which is order- and thread-independent.
// A voxel is counted as overlapping when its writers' tau differ by more than 0.05
// (folded or crossing spokes; touching faces do not count).
// Holes: voxels not covered by any tetrahedron that are inside `label` (when given) or
// enclosed by covered voxels (when not) are filled, layer by layer, from their covered
// 6-neighbours (the lowest-index one), and counted.
// Newton polish (optional, medial-coordinates.md section 5.3): for sheet voxels, solves
// X(s, t, tau) = x with the continuous interpolator starting from the scan-converted
// value; a step is kept when it converges (|X - x| < 1e-3 mm) inside the domain.
#include <cstddef>

#include "anatex/coords/coordinate_field.h"
#include "anatex/core/progress.h"
#include "anatex/medial/mrep.h"

namespace anatex {

struct ScanOptions {
  double tipSpacing = 0;    // max lattice spoke-tip spacing, mm; 0: 2 x the smallest voxel spacing
  double slabThickness = 0; // max onion-skin thickness along the longest spoke, mm; 0: the smallest voxel spacing
  bool newtonPolish = false;
  int newtonIterations = 8;
  bool fillHoles = true;
  void validate() const;  // throws anatex::Error naming the option
};

struct ScanResult {
  CoordinateField field;
  std::size_t covered = 0;      // voxels covered by some tetrahedron
  std::size_t overlapping = 0;  // covered voxels whose writers disagree (see above)
  std::size_t holesFilled = 0;
  std::size_t labelVoxels = 0;  // voxels of `label` when given
  std::size_t labelCovered = 0; // of those, covered before hole filling
  std::size_t tetrahedra = 0;
  std::size_t newtonPolished = 0;
  int cellSubdivision = 0, foldSamples = 0, tauSlabs = 0;
};

// Scan-converts `model` onto `grid`. `label` (optional, same grid) marks the voxels that
// must get coordinates (hole filling). Throws anatex::Error when the grid does not meet
// the model or `label` is on another grid.
ScanResult scanConvert(const MRep& model, const Grid& grid, const ScanOptions& options = {},
                       const MaskVolume* label = nullptr, const Progress& progress = {});

}  // namespace anatex
