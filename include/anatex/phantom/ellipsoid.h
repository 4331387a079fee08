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

// The same analytic s-rep in SlicerSALT's elliptical layout (medial-coordinates.md 2.2 and
// 6, "SlicerSALT's generator" step 2, without its 0.9 ellipse scale and 10 % crest shift):
// `lines` lines (rows, wrapping) x (steps + 1) atoms. Line i sits at
// theta_i = pi - 2 pi i / lines; its spine point (step 0) is (k cos theta_i, 0) with
// k = (ma^2 - mb^2) / ma, and its steps are equally spaced from there to the rim point
// (ma cos theta_i, mb sin theta_i). Lines i and lines - i therefore share their spine
// points: the sheet folds at the spine, the segment |x| <= k, y = 0. Spokes are the analytic
// ones (ellipsoidSpoke); the last step carries the in-plane crest spoke based at the atom.
// Positions in the ellipsoid's own frame (mm, centred at the origin). Throws anatex::Error
// for lines < 3 or steps < 1 (and unless a >= b > c > 0).
MRep ellipsoidEllipticalSRep(const EllipsoidAxes& e, int lines = 24, int steps = 4);

// The analytic (u, v) of medial point (xm, ym) in that layout: the step fraction
// v = t in [0, 1] solves (xm / (k + t mb^2/ma))^2 + (ym / (t mb))^2 = 1 (the level curves of
// v are the ellipses through the steps; bisection, the left side falls with t), and
// u = (pi - theta) / (2 pi) mod 1 = line / lines with theta the angle on that ellipse.
// On the spine (v = 0) u is ambiguous (lines i and lines - i); the side y >= 0 is returned.
// Points beyond the medial ellipse give v = 1.
Vec2 ellipsoidEllipticalUV(const EllipsoidAxes& e, double xm, double ym);

}  // namespace anatex
