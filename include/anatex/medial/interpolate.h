#pragma once
// Continuous spoke interpolation of an m-rep (medial-coordinates.md section 4.2;
// Han et al. / SlicerSALT's SRepInterpolation scheme, restated in our own terms).
//
// Grid parameters: s in [0, rows-1] (continuous row index; [0, rows) and periodic for
// the elliptical topology), t in [0, cols-1]. Model coordinates u = s/(rows-1)
// (s/rows when rows wrap) and v = t/(cols-1).
//
// Inside the grid cell (i, j) with local (a, b) in [0,1]^2:
//  * skeletal position x: bicubic Hermite with zero twist, H(a)^T G H(b), grid tangents by
//    central differences (x_{i+1} - x_{i-1})/2, one-sided at the grid's edge, periodic
//    across the wrapped rows;
//  * spoke lengths r0, r1: the same bicubic Hermite on the scalar radii (a second-order
//    accurate stand-in for SlicerSALT's midpoint radius formula, which needs its dyadic
//    recursion);
//  * spoke directions U0, U1: bilinear slerp, slerp(slerp(U_i,j, U_i+1,j; a),
//    slerp(U_i,j+1, U_i+1,j+1; a); b), with normalised lerp when the angle is < 1e-6.
// The spine of SlicerSALT's elliptical s-rep (lines i and L - i share their step-0 atom,
// medial-coordinates.md 2.2): the grid tangents there are central differences along the
// wrapped lines, so line L - i's tangent is the negative of line i's and the Hermite curve
// along the spine is the same from both sides (the same positions, radii and slerped
// directions); the sheet folds there, u jumping from u to 1 - u across it. Measured on the
// analytic layout in tests/coords/test_elliptical_srep.cpp (docs/coordinates.md).
// Crest fold: along the closed loop of crest atoms (MRep::crestLoop), loop parameter
// w in [0, L) (L loop atoms, periodic) and fold parameter f in [0, 1]: the base runs along
// the sheet's border (the same Hermite curve as the sheet), the direction sweeps
// slerp U0 -> Ue (f = 0.5) -> U1, the length r0 -> re -> r1 linearly in each half, and the
// base moves to the crest base (if the atom has one) at f = 0.5.
#include <array>
#include <vector>

#include "anatex/core/mesh.h"
#include "anatex/medial/mrep.h"

namespace anatex {

struct SheetSample {
  Vec3 x;                 // skeletal position, world mm
  std::array<Vec3, 2> U;  // unit spoke directions, side 0 and side 1
  std::array<double, 2> r;
};

struct FoldSample {
  Vec3 base;
  Vec3 U;
  double r;
  double s, t;  // grid parameters of the base point
};

Vec3 slerp(const Vec3& a, const Vec3& b, double t);

class MedialInterpolator {
 public:
  explicit MedialInterpolator(const MRep& m);
  SheetSample sheet(double s, double t) const;
  FoldSample fold(double w, double f) const;
  // Grid parameter -> model coordinate.
  double uOf(double s) const { return wrap_ ? s / rows_ : s / (rows_ - 1); }
  double vOf(double t) const { return t / (cols_ - 1); }
  double sMax() const { return wrap_ ? rows_ : rows_ - 1; }
  double tMax() const { return cols_ - 1; }
  int loopLength() const { return static_cast<int>(loop_.size()); }
  const MRep& model() const { return m_; }

 private:
  const MRep& m_;
  int rows_, cols_;
  bool wrap_;
  std::vector<Vec3> xs_, xt_;                 // position tangents per atom
  std::vector<std::array<double, 2>> rs_, rt_;  // radius tangents per atom
  std::vector<std::pair<int, int>> loop_;
  std::vector<double> crestRTangent_;
};

// SpokeLattice: the interpolated spokes on a dense lattice, shared by the implied
// boundary mesh and the X2U scan conversion so that both see exactly the same spokes.
// Nodes of the side-0 and side-1 sheets and of the crest fold; the fold's first and last
// columns reuse the sheets' border nodes, so shared faces match exactly.
struct SpokeLattice {
  struct Node {
    Vec3 p;  // spoke base, world mm
    Vec3 S;  // spoke vector r*U, mm
    float u, v;
  };
  std::vector<Node> nodes;
  std::vector<std::array<int, 3>> triangles;
  std::vector<std::uint8_t> trianglePart;  // PartSide0, PartSide1 or PartCrest (coords/coordinate_field.h)
  int cellSubdivision = 0, foldSamples = 0;
};

// cellSubdivision: lattice samples per grid cell edge (>= 1); foldSamples: samples across
// the crest fold from side 0 to side 1 (>= 2).
SpokeLattice buildSpokeLattice(const MRep& m, int cellSubdivision, int foldSamples);

// Chooses cellSubdivision so that adjacent lattice spoke tips are at most `tipSpacing`
// mm apart, and foldSamples so the fold's tips are too (capped at 64 each).
std::array<int, 2> latticeDensityFor(const MRep& m, double tipSpacing);

// The implied boundary: the spoke tips of the lattice as a closed triangle mesh with
// outward-facing triangles and the (u, v) of each tip; zero-area triangles are dropped.
TriMesh impliedBoundary(const MRep& m, int cellSubdivision = 4, int foldSamples = 8);

// The axis-aligned world box of the implied boundary, grown by `margin` mm on every side.
struct Box3 {
  Vec3 lo, hi;
};
Box3 boundingBox(const MRep& m, double margin = 0.0);

}  // namespace anatex
