#include "anatex/phantom/ellipsoid.h"

#include <algorithm>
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

MRep ellipsoidEllipticalSRep(const EllipsoidAxes& e, int lines, int steps) {
  e.validate();
  if (lines < 3 || steps < 1)
    fail("elliptical s-rep: need at least 3 lines and 1 step (got {} x {})", lines, steps);
  const double ma = e.ma(), mb = e.mb(), k = (ma * ma - mb * mb) / ma;
  MRep m;
  m.rows = lines;
  m.cols = steps + 1;
  m.topology = GridTopology::Elliptical;
  m.name = "EllipticalSRep";
  m.atoms.resize(static_cast<std::size_t>(m.rows) * m.cols);
  for (int i = 0; i < lines; ++i) {
    // theta_i = pi - 2 pi i / L, written through the line's mirror so that lines i and L - i
    // get bit-identical spine points (cos(pi - x) and cos(pi + x) may differ in the last bit)
    const int mirror = std::min(i, (lines - i) % lines);
    const double ct = std::cos(M_PI - 2.0 * M_PI * mirror / lines);
    const double st = (i == mirror ? 1.0 : -1.0) * std::sin(M_PI - 2.0 * M_PI * mirror / lines);
    const Vec2 spine(k * ct, 0.0), rim(ma * ct, mb * st);
    for (int j = 0; j <= steps; ++j) {
      const double t = static_cast<double>(j) / steps;
      Vec2 mp = j == steps ? rim : Vec2(spine + t * (rim - spine));
      if (j == 0) mp = spine;
      MedialAtom& at = m.atom(i, j);
      at.x = Vec3(mp[0], mp[1], 0);
      for (int sd = 0; sd < 2; ++sd) {
        Vec3 S = ellipsoidSpoke(e, mp[0], mp[1], sd);
        at.spokes[sd] = {S.normalized(), S.norm()};
      }
      if (j == steps) {
        Vec3 S = ellipsoidSpoke(e, mp[0], mp[1], 0);
        S[2] = 0;
        at.crest = Spoke{S.normalized(), S.norm()};
      }
    }
  }
  return m;
}

Vec2 ellipsoidEllipticalUV(const EllipsoidAxes& e, double xm, double ym) {
  const double ma = e.ma(), mb = e.mb(), k = (ma * ma - mb * mb) / ma, q = mb * mb / ma;
  auto g = [&](double t) {
    double ax = k + t * q, ay = t * mb;
    double yy = ay > 0 ? ym / ay : (ym == 0 ? 0.0 : 1e300);
    return (xm / ax) * (xm / ax) + yy * yy - 1.0;
  };
  double t = 1.0;
  if (g(1.0) < 0) {
    double lo = 0, hi = 1;
    if (g(0.0) > 0) {
      for (int it = 0; it < 60; ++it) {
        double mid = 0.5 * (lo + hi);
        (g(mid) > 0 ? lo : hi) = mid;
      }
      t = 0.5 * (lo + hi);
    } else {
      t = 0.0;
    }
  }
  const double cx = xm / (k + t * q);
  const double sy = t > 0 ? ym / (t * mb) : 0.0;
  double cxc = std::clamp(cx, -1.0, 1.0);
  double theta = t > 0 ? std::atan2(sy, cx) : std::acos(cxc);
  double u = (M_PI - theta) / (2.0 * M_PI);
  u -= std::floor(u);
  return {u, t};
}

}  // namespace anatex
