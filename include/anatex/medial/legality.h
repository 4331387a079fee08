#pragma once
// Legality of an m-rep's interpolated spokes (medial-coordinates.md section 9).
//
// The continuous condition (Damon 2003; Siddiqi & Pizer 2008, ch. 3) is
// det(I - tau r S_rad) > 0 for tau in [0, 1]: spokes must not cross before they reach
// the boundary. We check its discrete form on the spoke lattice: for each sheet
// triangle of each side and tau in {0, 1/8, ..., 1}, the signed volume
//     J(tau) = det[b1 - b0, b2 - b0, (S0 + S1 + S2)/3],   b_i = p_i + tau S_i
// must keep the sign it has at tau = 0 (a sign change means neighbouring spokes crossed:
// the Jacobian of (u, v, tau) -> x is non-positive there), and that sign must be the
// majority sign of the side (otherwise the spoke points through the medial sheet).
// Triangles whose spokes are within about 3 degrees of the sheet (|J(0)| below
// 0.05 |(p1 - p0) x (p2 - p0)| |S|: spokes tangent to the sheet, as at a rim or crest) are
// not judged: there a sub-voxel waviness of the interpolated sheet flips the sign.
// Degenerate triangles (area below 1e-6 times the longest edge squared) have no orientation
// and are not judged either; they are counted in trianglesDegenerate. They are where the
// sheet folds onto itself: the spine of SlicerSALT's elliptical s-rep (medial-coordinates.md
// 2.2 and 6), where lines i and L - i share their spine points and the lattice triangles
// between the spine and the end lines 0 and L/2 (which run along the spine) are collinear.
// The sheets on both sides of the spine are judged as any other.
//
// Reported places: the centroid (u, v) of the failing triangle, its u averaged on one side of
// the seam u = 0 = 1 when the rows wrap.
//
// What an illegal model means downstream (coords/model_coordinates.h): a warning, the
// overlapping voxels resolved by the scan conversion's smallest-tau rule, unless the caller
// asks for strict legality, which refuses the model.
#include <cstddef>
#include <string>
#include <vector>

#include "anatex/medial/mrep.h"

namespace anatex {

struct LegalityIssue {
  double u = 0, v = 0, tau = 0;  // where (model coordinates) the first failure was seen
  int side = 0;
  std::string what;              // "spokes cross" or "spoke on the wrong side of the sheet"
};

struct LegalityReport {
  bool legal = true;
  std::size_t trianglesChecked = 0;     // side-0 and side-1 lattice triangles judged
  std::size_t trianglesDegenerate = 0;  // zero-area ones skipped (the spine of an elliptical s-rep)
  std::size_t failures = 0;
  std::vector<LegalityIssue> issues;  // the first 20
  // "spokes cross at u=0.42 v=0.10 tau=0.75 (side 0); 12 failing triangles"
  std::string summary() const;
};

LegalityReport checkLegality(const MRep& m, int cellSubdivision = 4);

}  // namespace anatex
