#include "anatex/medial/interpolate.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "anatex/coords/coordinate_field.h"
#include "anatex/core/error.h"

namespace anatex {
namespace {

inline double h1(double s) { return 2 * s * s * s - 3 * s * s + 1; }
inline double h2(double s) { return -2 * s * s * s + 3 * s * s; }
inline double h3(double s) { return s * s * s - 2 * s * s + s; }
inline double h4(double s) { return s * s * s - s * s; }

}  // namespace

Vec3 slerp(const Vec3& a, const Vec3& b, double t) {
  double c = std::clamp(a.dot(b), -1.0, 1.0);
  double phi = std::acos(c);
  if (phi < 1e-6) return ((1 - t) * a + t * b).normalized();
  if (phi > M_PI - 1e-6) {
    // antipodal: rotate a about a fixed axis normal to it (any great circle would do)
    Vec3 helper = std::abs(a[0]) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
    Vec3 axis = a.cross(helper).normalized();
    return std::cos(t * M_PI) * a + std::sin(t * M_PI) * axis.cross(a);
  }
  double sp = std::sin(phi);
  return (std::sin((1 - t) * phi) / sp) * a + (std::sin(t * phi) / sp) * b;
}

MedialInterpolator::MedialInterpolator(const MRep& m)
    : m_(m), rows_(m.rows), cols_(m.cols), wrap_(m.wrapsRows()) {
  std::size_t n = static_cast<std::size_t>(rows_) * cols_;
  xs_.resize(n);
  xt_.resize(n);
  rs_.resize(n);
  rt_.resize(n);
  auto idx = [&](int i, int j) { return static_cast<std::size_t>(i) * cols_ + j; };
  // Grid tangents: central differences inside, second-order one-sided differences
  // (-3 f0 + 4 f1 - f2)/2 at a grid edge (first-order when the grid is 2 wide), periodic
  // across wrapped rows. The one-sided second-order form avoids the overshoot (and a
  // folded sheet) that a first-order edge tangent causes where atoms crowd towards a rim.
  auto deriv = [&](auto get, int i, int j, bool alongRows) {
    int n = alongRows ? rows_ : cols_;
    int q = alongRows ? i : j;
    auto at = [&](int k) { return alongRows ? get(wrap_ ? (k + rows_) % rows_ : k, j) : get(i, k); };
    bool periodic = alongRows && wrap_;
    if (periodic || (q > 0 && q < n - 1)) return decltype(at(q))((at(q + 1) - at(q - 1)) / 2.0);
    if (n < 3) return decltype(at(q))(q == 0 ? at(1) - at(0) : at(q) - at(q - 1));
    if (q == 0) return decltype(at(q))((-3.0 * at(0) + 4.0 * at(1) - at(2)) / 2.0);
    return decltype(at(q))((3.0 * at(q) - 4.0 * at(q - 1) + at(q - 2)) / 2.0);
  };
  for (int i = 0; i < rows_; ++i) {
    for (int j = 0; j < cols_; ++j) {
      auto X = [&](int a, int b) -> Vec3 { return m.atom(a, b).x; };
      xs_[idx(i, j)] = deriv(X, i, j, true);
      xt_[idx(i, j)] = deriv(X, i, j, false);
      for (int k = 0; k < 2; ++k) {
        auto R = [&](int a, int b) -> double { return m.atom(a, b).spokes[k].r; };
        rs_[idx(i, j)][k] = deriv(R, i, j, true);
        rt_[idx(i, j)][k] = deriv(R, i, j, false);
      }
    }
  }
  loop_ = m.crestLoop();
  int L = static_cast<int>(loop_.size());
  crestRTangent_.assign(L, 0.0);
  for (int n2 = 0; n2 < L; ++n2) {
    const auto& a = m.atom(loop_[(n2 + 1) % L].first, loop_[(n2 + 1) % L].second);
    const auto& b = m.atom(loop_[(n2 + L - 1) % L].first, loop_[(n2 + L - 1) % L].second);
    if (a.crest && b.crest) crestRTangent_[n2] = (a.crest->r - b.crest->r) / 2.0;
  }
}

SheetSample MedialInterpolator::sheet(double s, double t) const {
  int i, i1;
  double a;
  if (wrap_) {
    s = std::fmod(s, static_cast<double>(rows_));
    if (s < 0) s += rows_;
    i = std::min(static_cast<int>(std::floor(s)), rows_ - 1);
    i1 = (i + 1) % rows_;
    a = s - i;
  } else {
    s = std::clamp(s, 0.0, static_cast<double>(rows_ - 1));
    i = std::min(static_cast<int>(std::floor(s)), rows_ - 2);
    i1 = i + 1;
    a = s - i;
  }
  t = std::clamp(t, 0.0, static_cast<double>(cols_ - 1));
  int j = std::min(static_cast<int>(std::floor(t)), cols_ - 2);
  int j1 = j + 1;
  double b = t - j;
  auto idx = [&](int r, int c) { return static_cast<std::size_t>(r) * cols_ + c; };
  const int ri[2] = {i, i1}, cj[2] = {j, j1};
  const double Ha[2] = {h1(a), h2(a)}, Hb[2] = {h1(b), h2(b)};
  const double Da[2] = {h3(a), h4(a)}, Db[2] = {h3(b), h4(b)};
  SheetSample out;
  out.x.setZero();
  out.r = {0, 0};
  for (int mm = 0; mm < 2; ++mm) {
    for (int nn = 0; nn < 2; ++nn) {
      std::size_t q = idx(ri[mm], cj[nn]);
      const auto& at = m_.atoms[q];
      double w0 = Ha[mm] * Hb[nn], ws = Da[mm] * Hb[nn], wt = Ha[mm] * Db[nn];
      out.x += w0 * at.x + ws * xs_[q] + wt * xt_[q];
      for (int k = 0; k < 2; ++k) out.r[k] += w0 * at.spokes[k].r + ws * rs_[q][k] + wt * rt_[q][k];
    }
  }
  for (int k = 0; k < 2; ++k) {
    Vec3 lo = slerp(m_.atoms[idx(i, j)].spokes[k].U, m_.atoms[idx(i1, j)].spokes[k].U, a);
    Vec3 hi = slerp(m_.atoms[idx(i, j1)].spokes[k].U, m_.atoms[idx(i1, j1)].spokes[k].U, a);
    out.U[k] = slerp(lo, hi, b).normalized();
  }
  return out;
}

FoldSample MedialInterpolator::fold(double w, double f) const {
  int L = static_cast<int>(loop_.size());
  w = std::fmod(w, static_cast<double>(L));
  if (w < 0) w += L;
  int n = std::min(static_cast<int>(std::floor(w)), L - 1);
  int n1 = (n + 1) % L;
  double a = w - n;
  auto [ra, ca] = loop_[n];
  auto [rb, cb] = loop_[n1];
  // Loop neighbours are grid neighbours, except across the wrap of an elliptical grid.
  double sa = ra, sb = rb;
  if (wrap_ && std::abs(rb - ra) > 1) (rb < ra ? sb : sa) += rows_;
  double s = (1 - a) * sa + a * sb, t = (1 - a) * ca + a * cb;
  SheetSample sh = sheet(s, t);
  const MedialAtom& A = m_.atom(ra, ca);
  const MedialAtom& B = m_.atom(rb, cb);
  Vec3 Ue = slerp(A.crest->U, B.crest->U, a).normalized();
  double re = h1(a) * A.crest->r + h2(a) * B.crest->r + h3(a) * crestRTangent_[n] + h4(a) * crestRTangent_[n1];
  Vec3 cbase = (1 - a) * (A.crestOrigin() - A.x) + a * (B.crestOrigin() - B.x);
  FoldSample out;
  out.s = s;
  out.t = t;
  double g = 1.0 - std::abs(2.0 * f - 1.0);  // 0 at the sides, 1 at the crest
  out.base = sh.x + g * cbase;
  if (f <= 0.5) {
    double q = 2.0 * f;
    out.U = slerp(sh.U[0], Ue, q).normalized();
    out.r = (1 - q) * sh.r[0] + q * re;
  } else {
    double q = 2.0 * f - 1.0;
    out.U = slerp(Ue, sh.U[1], q).normalized();
    out.r = (1 - q) * re + q * sh.r[1];
  }
  return out;
}

SpokeLattice buildSpokeLattice(const MRep& m, int n, int F) {
  if (n < 1) fail("lattice: cell subdivision must be >= 1 (got {})", n);
  if (F < 2) fail("lattice: fold samples must be >= 2 (got {})", F);
  MedialInterpolator I(m);
  SpokeLattice L;
  L.cellSubdivision = n;
  L.foldSamples = F;
  const bool wrap = m.wrapsRows();
  const int Ns = wrap ? m.rows * n : (m.rows - 1) * n + 1;
  const int Nt = (m.cols - 1) * n + 1;
  auto sheetIndex = [&](int side, int a, int b) { return side * Ns * Nt + a * Nt + b; };
  L.nodes.resize(static_cast<std::size_t>(2) * Ns * Nt);
  for (int a = 0; a < Ns; ++a) {
    double s = static_cast<double>(a) / n;
    for (int b = 0; b < Nt; ++b) {
      double t = static_cast<double>(b) / n;
      SheetSample sm = I.sheet(s, t);
      for (int side = 0; side < 2; ++side) {
        auto& nd = L.nodes[sheetIndex(side, a, b)];
        nd.p = sm.x;
        nd.S = sm.r[side] * sm.U[side];
        nd.u = static_cast<float>(I.uOf(s));
        nd.v = static_cast<float>(I.vOf(t));
      }
    }
  }
  // sheet triangles
  const int cellsS = wrap ? Ns : Ns - 1;
  for (int side = 0; side < 2; ++side) {
    for (int a = 0; a < cellsS; ++a) {
      int a1 = wrap ? (a + 1) % Ns : a + 1;
      for (int b = 0; b < Nt - 1; ++b) {
        int q00 = sheetIndex(side, a, b), q10 = sheetIndex(side, a1, b);
        int q01 = sheetIndex(side, a, b + 1), q11 = sheetIndex(side, a1, b + 1);
        L.triangles.push_back({q00, q10, q11});
        L.triangles.push_back({q00, q11, q01});
        L.trianglePart.push_back(side == 0 ? PartSide0 : PartSide1);
        L.trianglePart.push_back(side == 0 ? PartSide0 : PartSide1);
      }
    }
  }
  // crest fold: loop samples (n per loop edge) x F+1 fold samples; columns 0 and F reuse
  // the sheets' border nodes.
  auto loop = m.crestLoop();
  const int La = static_cast<int>(loop.size());
  std::vector<std::array<int, 2>> borderLattice;  // lattice (a, b) of each loop sample
  for (int e = 0; e < La; ++e) {
    auto [r0, c0] = loop[e];
    auto [r1, c1] = loop[(e + 1) % La];
    int dr = r1 - r0;
    if (wrap && std::abs(dr) > 1) dr = dr > 0 ? dr - m.rows : dr + m.rows;
    int dc = c1 - c0;
    for (int k = 0; k < n; ++k) {
      int a = r0 * n + dr * k, b = c0 * n + dc * k;
      if (wrap) a = ((a % Ns) + Ns) % Ns;
      borderLattice.push_back({a, b});
    }
  }
  const int Wn = static_cast<int>(borderLattice.size());
  std::vector<int> foldIdx(static_cast<std::size_t>(Wn) * (F + 1));
  for (int w = 0; w < Wn; ++w) {
    foldIdx[w * (F + 1) + 0] = sheetIndex(0, borderLattice[w][0], borderLattice[w][1]);
    foldIdx[w * (F + 1) + F] = sheetIndex(1, borderLattice[w][0], borderLattice[w][1]);
    for (int f = 1; f < F; ++f) {
      FoldSample fs = I.fold(static_cast<double>(w) / n, static_cast<double>(f) / F);
      SpokeLattice::Node nd;
      nd.p = fs.base;
      nd.S = fs.r * fs.U;
      nd.u = static_cast<float>(I.uOf(fs.s));
      nd.v = static_cast<float>(I.vOf(fs.t));
      foldIdx[w * (F + 1) + f] = static_cast<int>(L.nodes.size());
      L.nodes.push_back(nd);
    }
  }
  for (int w = 0; w < Wn; ++w) {
    int w1 = (w + 1) % Wn;
    for (int f = 0; f < F; ++f) {
      int q00 = foldIdx[w * (F + 1) + f], q10 = foldIdx[w1 * (F + 1) + f];
      int q01 = foldIdx[w * (F + 1) + f + 1], q11 = foldIdx[w1 * (F + 1) + f + 1];
      L.triangles.push_back({q00, q10, q11});
      L.triangles.push_back({q00, q11, q01});
      L.trianglePart.push_back(PartCrest);
      L.trianglePart.push_back(PartCrest);
    }
  }
  return L;
}

std::array<int, 2> latticeDensityFor(const MRep& m, double tipSpacing) {
  if (!(tipSpacing > 0)) fail("lattice: tip spacing must be > 0 (got {})", tipSpacing);
  double maxEdge = 0, maxFold = 0;
  auto tip = [&](int i, int j, int k) { return m.atom(i, j).x + m.atom(i, j).spokes[k].r * m.atom(i, j).spokes[k].U; };
  for (int i = 0; i < m.rows; ++i) {
    for (int j = 0; j < m.cols; ++j) {
      for (int k = 0; k < 2; ++k) {
        if (i + 1 < m.rows || m.wrapsRows())
          maxEdge = std::max(maxEdge, (tip(i, j, k) - tip((i + 1) % m.rows, j, k)).norm());
        if (j + 1 < m.cols) maxEdge = std::max(maxEdge, (tip(i, j, k) - tip(i, j + 1, k)).norm());
      }
      const auto& at = m.atom(i, j);
      if (at.crest) {
        double r = std::max({at.spokes[0].r, at.spokes[1].r, at.crest->r});
        double ang = std::acos(std::clamp(at.spokes[0].U.dot(at.crest->U), -1.0, 1.0)) +
                     std::acos(std::clamp(at.crest->U.dot(at.spokes[1].U), -1.0, 1.0));
        maxFold = std::max(maxFold, r * ang);
      }
    }
  }
  int n = std::clamp(static_cast<int>(std::ceil(maxEdge / tipSpacing)), 1, 64);
  int F = std::clamp(static_cast<int>(std::ceil(maxFold / tipSpacing)), 2, 64);
  return {n, F};
}

TriMesh impliedBoundary(const MRep& m, int cellSubdivision, int foldSamples) {
  SpokeLattice L = buildSpokeLattice(m, cellSubdivision, foldSamples);
  TriMesh mesh;
  mesh.vertices.reserve(L.nodes.size());
  for (const auto& nd : L.nodes) {
    mesh.vertices.push_back(nd.p + nd.S);
    mesh.uv.emplace_back(nd.u, nd.v);
  }
  for (const auto& t : L.triangles) {
    const Vec3 &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
    Vec3 nrm = (b - a).cross(c - a);
    double area2 = nrm.norm();
    double scale = std::max({(b - a).squaredNorm(), (c - a).squaredNorm(), 1e-30});
    if (area2 < 1e-9 * scale) continue;  // degenerate (a collapsed fold)
    Vec3 out = L.nodes[t[0]].S + L.nodes[t[1]].S + L.nodes[t[2]].S;
    if (nrm.dot(out) < 0)
      mesh.faces.push_back({t[0], t[2], t[1]});
    else
      mesh.faces.push_back(t);
  }
  return mesh;
}

Box3 boundingBox(const MRep& m, double margin) {
  TriMesh b = impliedBoundary(m, 2, 4);
  Box3 box{Vec3::Constant(1e300), Vec3::Constant(-1e300)};
  for (const auto& v : b.vertices) {
    box.lo = box.lo.cwiseMin(v);
    box.hi = box.hi.cwiseMax(v);
  }
  box.lo -= Vec3::Constant(margin);
  box.hi += Vec3::Constant(margin);
  return box;
}

}  // namespace anatex
