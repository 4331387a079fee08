#include "anatex/medial/legality.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "anatex/coords/coordinate_field.h"
#include "anatex/medial/interpolate.h"

namespace anatex {

std::string LegalityReport::summary() const {
  if (legal) return fmt::format("legal ({} lattice triangles checked)", trianglesChecked);
  const auto& f = issues.front();
  return fmt::format("{} at u={:.3f} v={:.3f} tau={:.3f} (side {}); {} failing lattice triangles", f.what, f.u,
                     f.v, f.tau, f.side, failures);
}

LegalityReport checkLegality(const MRep& m, int n) {
  SpokeLattice L = buildSpokeLattice(m, n, 2);
  LegalityReport rep;
  auto det = [&](const std::array<int, 3>& t, double tau) {
    const auto &A = L.nodes[t[0]], &B = L.nodes[t[1]], &C = L.nodes[t[2]];
    Vec3 b0 = A.p + tau * A.S, b1 = B.p + tau * B.S, b2 = C.p + tau * C.S;
    Vec3 S = (A.S + B.S + C.S) / 3.0;
    return (b1 - b0).cross(b2 - b0).dot(S);
  };
  // |e1 x e2| |S|: det / scale is the sine of the angle between the spoke and the sheet
  auto scaleOf = [&](const std::array<int, 3>& t) {
    const auto &A = L.nodes[t[0]], &B = L.nodes[t[1]], &C = L.nodes[t[2]];
    return (B.p - A.p).cross(C.p - A.p).norm() * ((A.S + B.S + C.S) / 3.0).norm();
  };
  const double kTangent = 0.05;  // spokes within ~3 degrees of the sheet count as tangent
  // A triangle whose area is below kDegenerate times its longest edge squared has no
  // orientation to judge (its sign is rounding noise): the lattice triangles on the spine
  // of an elliptical s-rep, where lines i and L - i share their spine points and the end
  // lines 0 and L/2 run along the spine itself, are collinear.
  const double kDegenerate = 1e-6;
  auto degenerate = [&](const std::array<int, 3>& t) {
    const auto &A = L.nodes[t[0]], &B = L.nodes[t[1]], &C = L.nodes[t[2]];
    const double e2 = std::max({(B.p - A.p).squaredNorm(), (C.p - A.p).squaredNorm(), (C.p - B.p).squaredNorm()});
    return !((B.p - A.p).cross(C.p - A.p).norm() > kDegenerate * e2);
  };
  // majority sign per side
  long votes[2] = {0, 0};
  for (std::size_t k = 0; k < L.triangles.size(); ++k) {
    int side = L.trianglePart[k] == PartSide0 ? 0 : L.trianglePart[k] == PartSide1 ? 1 : -1;
    if (side < 0) continue;
    if (degenerate(L.triangles[k])) continue;
    double d = det(L.triangles[k], 0.0);
    if (std::abs(d) > kTangent * scaleOf(L.triangles[k])) votes[side] += d > 0 ? 1 : -1;
  }
  auto record = [&](const std::array<int, 3>& t, int side, double tau, const char* what) {
    ++rep.failures;
    if (rep.issues.size() < 20) {
      const auto &A = L.nodes[t[0]], &B = L.nodes[t[1]], &C = L.nodes[t[2]];
      // u wraps for the elliptical topology: average the corners on the same side of the seam
      double ua = A.u, ub = B.u, uc = C.u;
      if (m.wrapsRows()) {
        const double hi = std::max({ua, ub, uc});
        for (double* q : {&ua, &ub, &uc})
          if (hi - *q > 0.5) *q += 1.0;
      }
      double u = (ua + ub + uc) / 3.0;
      u -= std::floor(u);
      rep.issues.push_back({u, (A.v + B.v + C.v) / 3.0, tau, side, what});
    }
  };
  for (std::size_t k = 0; k < L.triangles.size(); ++k) {
    int side = L.trianglePart[k] == PartSide0 ? 0 : L.trianglePart[k] == PartSide1 ? 1 : -1;
    if (side < 0) continue;
    const auto& t = L.triangles[k];
    if (degenerate(t)) {
      ++rep.trianglesDegenerate;
      continue;
    }
    ++rep.trianglesChecked;
    double scale = scaleOf(t);
    double d0 = det(t, 0.0);
    if (!(scale > 0) || std::abs(d0) <= kTangent * scale) continue;
    if (votes[side] != 0 && (d0 > 0) != (votes[side] > 0)) {
      record(t, side, 0.0, "spoke on the wrong side of the sheet");
      continue;
    }
    for (int q = 1; q <= 8; ++q) {
      double tau = q / 8.0;
      double d = det(t, tau);
      if (d * d0 <= 0) {
        record(t, side, tau, "spokes cross");
        break;
      }
    }
  }
  rep.legal = rep.failures == 0;
  return rep;
}

}  // namespace anatex
