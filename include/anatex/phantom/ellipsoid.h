#pragma once
// The analytic ellipsoid s-rep: the test oracle (medial-coordinates.md section 6).
//
// Ellipsoid with semi-axes a >= b > c (mm) along world x, y, z, centred at the origin.
// Its medial sheet is the ellipse z = 0 with semi-axes ma = (a^2 - c^2)/a and
// mb = (b^2 - c^2)/b. For a medial point (xm, ym), s = sqrt(1 - xm^2/ma^2 - ym^2/mb^2):
//   spoke  S = c^2 (xm/(a^2 - c^2), ym/(b^2 - c^2), +-s/c)     (+ side 0, - side 1)
//   X(xm, ym, tau) = (xm, ym, 0) + tau S
// so tau = 0 on the sheet and tau = 1 on the ellipsoid (the tip satisfies
// x^2/a^2 + y^2/b^2 + z^2/c^2 = 1, and S is parallel to the surface normal there).
// Inverse: xm(tau) = x / (1 + tau c^2/(a^2 - c^2)), ym(tau) = y / (1 + tau c^2/(b^2 - c^2)),
// and tau is the unique root in [0, 1] of tau^2 c^2 (1 - xm^2/ma^2 - ym^2/mb^2) - z^2,
// found by bisection; the side is sign(z).
#include "anatex/core/types.h"
#include "anatex/medial/mrep.h"

namespace anatex {

struct EllipsoidAxes {
  double a = 40, b = 25, c = 15;
  // Throws anatex::Error naming `flag` unless a >= b > c > 0.
  void validate(const char* flag = "--axes") const;
  double ma() const { return (a * a - c * c) / a; }
  double mb() const { return (b * b - c * c) / b; }
};

// The spoke vector at medial point (xm, ym), side 0 (+z) or 1 (-z).
Vec3 ellipsoidSpoke(const EllipsoidAxes& e, double xm, double ym, int side);

struct EllipsoidCoords {
  double xm = 0, ym = 0, tau = 0;
  int side = 0;
  bool inside = false;  // false outside the ellipsoid (tau would exceed 1)
};
EllipsoidCoords ellipsoidInverse(const EllipsoidAxes& e, const Vec3& x);

// Grid parameters (u, v) in [0,1]^2 -> medial point (xm, ym): the square is mapped onto
// the disc by the elliptical grid mapping (x = A sqrt(1 - B^2/2), y = B sqrt(1 - A^2/2),
// A = 2u - 1, B = 2v - 1), then radially warped by rho -> (rho + sin(pi rho / 2))/2 so that samples
// gather towards the rim where the spokes turn fastest (the warp keeps a non-zero slope
// at the rim, so the interpolated sheet does not fold there), then scaled by (ma, mb).
Vec2 ellipsoidMedialPoint(const EllipsoidAxes& e, double u, double v);

// The quad-grid m-rep sampling the analytic s-rep on rows x cols atoms (u along x, v
// along y); border atoms lie on the rim and carry the in-plane crest spoke.
MRep ellipsoidMRep(const EllipsoidAxes& e, int rows = 17, int cols = 17);

}  // namespace anatex
