#include "anatex/phantom/ellipsoid.h"

#include <cmath>

#include "anatex/core/error.h"

namespace anatex {

void EllipsoidAxes::validate(const char* flag) const {
  if (!(std::isfinite(a) && std::isfinite(b) && std::isfinite(c)) || !(c > 0) || !(a >= b) || !(b > c))
    fail("{}: ellipsoid axes must satisfy A >= B > C > 0 (got {}, {}, {})", flag, a, b, c);
}

Vec3 ellipsoidSpoke(const EllipsoidAxes& e, double xm, double ym, int side) {
  double q = 1.0 - (xm * xm) / (e.ma() * e.ma()) - (ym * ym) / (e.mb() * e.mb());
  double s = std::sqrt(std::max(0.0, q));
  double c2 = e.c * e.c;
  double sz = (side == 0 ? 1.0 : -1.0) * s / e.c;
  return c2 * Vec3(xm / (e.a * e.a - c2), ym / (e.b * e.b - c2), sz);
}

EllipsoidCoords ellipsoidInverse(const EllipsoidAxes& e, const Vec3& x) {
  EllipsoidCoords out;
  const double c2 = e.c * e.c, ka = c2 / (e.a * e.a - c2), kb = c2 / (e.b * e.b - c2);
  const double ma2 = e.ma() * e.ma(), mb2 = e.mb() * e.mb();
  auto f = [&](double tau) {
    double xm = x[0] / (1 + tau * ka), ym = x[1] / (1 + tau * kb);
    return tau * tau * c2 * (1 - xm * xm / ma2 - ym * ym / mb2) - x[2] * x[2];
  };
  out.inside = x[0] * x[0] / (e.a * e.a) + x[1] * x[1] / (e.b * e.b) + x[2] * x[2] / c2 <= 1.0;
  double lo = 0, hi = 1;
  if (f(hi) < 0) {
    out.tau = 1;
  } else {
    for (int it = 0; it < 60; ++it) {
      double mid = 0.5 * (lo + hi);
      (f(mid) < 0 ? lo : hi) = mid;
    }
    out.tau = 0.5 * (lo + hi);
  }
  out.xm = x[0] / (1 + out.tau * ka);
  out.ym = x[1] / (1 + out.tau * kb);
  out.side = x[2] >= 0 ? 0 : 1;
  return out;
}

Vec2 ellipsoidMedialPoint(const EllipsoidAxes& e, double u, double v) {
  double A = 2 * u - 1, B = 2 * v - 1;
  double X = A * std::sqrt(std::max(0.0, 1 - B * B / 2)), Y = B * std::sqrt(std::max(0.0, 1 - A * A / 2));
  double rho = std::hypot(X, Y);
  double r1 = std::min(rho, 1.0);
  double warped = 0.5 * r1 + 0.5 * std::sin(M_PI / 2 * r1);
  double scale = rho > 1e-12 ? warped / rho : 0.5 + M_PI / 4;
  return {e.ma() * X * scale, e.mb() * Y * scale};
}

MRep ellipsoidMRep(const EllipsoidAxes& e, int rows, int cols) {
  e.validate();
  if (rows < 3 || cols < 3) fail("ellipsoid m-rep: grid must be at least 3 x 3 (got {} x {})", rows, cols);
  MRep m;
  m.rows = rows;
  m.cols = cols;
  m.topology = GridTopology::Quad;
  m.name = "ellipsoid";
  m.regions = {"tau", {0.5, 0.7}};
  m.atoms.resize(static_cast<std::size_t>(rows) * cols);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      double u = static_cast<double>(i) / (rows - 1), v = static_cast<double>(j) / (cols - 1);
      bool border = i == 0 || j == 0 || i == rows - 1 || j == cols - 1;
      Vec2 mp = ellipsoidMedialPoint(e, u, v);
      if (border) {
        // exactly on the rim: renormalise against rounding
        double q = std::sqrt(mp[0] * mp[0] / (e.ma() * e.ma()) + mp[1] * mp[1] / (e.mb() * e.mb()));
        mp /= q;
      }
      MedialAtom& at = m.atom(i, j);
      at.x = Vec3(mp[0], mp[1], 0);
      for (int k = 0; k < 2; ++k) {
        Vec3 S = ellipsoidSpoke(e, mp[0], mp[1], k);
        at.spokes[k] = {S.normalized(), S.norm()};
      }
      if (border) {
        Vec3 S = ellipsoidSpoke(e, mp[0], mp[1], 0);
        S[2] = 0;
        at.crest = Spoke{S.normalized(), S.norm()};
      }
    }
  }
  return m;
}

}  // namespace anatex
