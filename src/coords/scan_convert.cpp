#include "anatex/coords/scan_convert.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include <Eigen/Dense>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"
#include "anatex/medial/interpolate.h"

namespace anatex {

void ScanOptions::validate() const {
  if (tipSpacing < 0 || !std::isfinite(tipSpacing)) fail("--tip-spacing: must be >= 0 mm (got {})", tipSpacing);
  if (slabThickness < 0 || !std::isfinite(slabThickness))
    fail("--slab-thickness: must be >= 0 mm (got {})", slabThickness);
  if (newtonIterations < 1 || newtonIterations > 100)
    fail("--newton-iterations: must be in [1, 100] (got {})", newtonIterations);
}

namespace {

struct TetVertex {
  Vec3 x;  // continuous voxel index
  Vec3 a;  // (u, v, tau)
};

// The 14 tetrahedra of the wedge with bottom triangle a0 a1 a2 and top b0 b1 b2.
// Vertex numbering: 0-2 bottom, 3-5 top, 6-8 side-quad centres, 9 centroid.
constexpr int kTets[14][4] = {
    {0, 1, 2, 9}, {3, 4, 5, 9},
    // side quad j between corners j and j+1: edges (a_j a_j1), (a_j1 b_j1), (b_j1 b_j), (b_j a_j)
    {0, 1, 6, 9}, {1, 4, 6, 9}, {4, 3, 6, 9}, {3, 0, 6, 9},
    {1, 2, 7, 9}, {2, 5, 7, 9}, {5, 4, 7, 9}, {4, 1, 7, 9},
    {2, 0, 8, 9}, {0, 3, 8, 9}, {3, 5, 8, 9}, {5, 2, 8, 9}};

struct Wedges {
  const SpokeLattice& L;
  const Grid& grid;
  int K;  // tau slabs
  Mat3 toIndex;
  Vec3 origin;

  std::size_t count() const { return L.triangles.size() * static_cast<std::size_t>(K); }
  void vertices(std::size_t w, TetVertex out[10]) const {
    std::size_t tri = w / K;
    int k = static_cast<int>(w % K);
    double t0 = static_cast<double>(k) / K, t1 = static_cast<double>(k + 1) / K;
    const auto& T = L.triangles[tri];
    for (int c = 0; c < 3; ++c) {
      const auto& nd = L.nodes[T[c]];
      Vec3 lo = nd.p + t0 * nd.S, hi = nd.p + t1 * nd.S;
      out[c] = {toIndex * (lo - origin), Vec3(nd.u, nd.v, t0)};
      out[3 + c] = {toIndex * (hi - origin), Vec3(nd.u, nd.v, t1)};
    }
    for (int j = 0; j < 3; ++j) {
      int j1 = (j + 1) % 3;
      out[6 + j].x = 0.25 * (out[j].x + out[j1].x + out[3 + j].x + out[3 + j1].x);
      out[6 + j].a = 0.25 * (out[j].a + out[j1].a + out[3 + j].a + out[3 + j1].a);
    }
    out[9].x = (out[6].x + out[7].x + out[8].x) / 3.0;
    out[9].a = (out[6].a + out[7].a + out[8].a) / 3.0;
  }
};

// Barycentric set-up of one tetrahedron; false when degenerate.
struct Tet {
  Vec3 v0;
  Mat3 inv;
  Vec3 a[4];
  Vec3 lo, hi;
  bool setup(const TetVertex* V, const int* ids) {
    Mat3 M;
    v0 = V[ids[0]].x;
    for (int c = 0; c < 3; ++c) M.col(c) = V[ids[c + 1]].x - v0;
    double d = M.determinant();
    double scale = M.colwise().norm().prod();
    if (!(std::abs(d) > 1e-12 * std::max(scale, 1e-30))) return false;
    inv = M.inverse();
    lo = hi = v0;
    for (int c = 0; c < 4; ++c) {
      a[c] = V[ids[c]].a;
      lo = lo.cwiseMin(V[ids[c]].x);
      hi = hi.cwiseMax(V[ids[c]].x);
    }
    return true;
  }
  // barycentric weights of point p; inside when all >= -eps
  bool weights(const Vec3& p, double w[4]) const {
    Vec3 l = inv * (p - v0);
    w[1] = l[0];
    w[2] = l[1];
    w[3] = l[2];
    w[0] = 1.0 - l[0] - l[1] - l[2];
    const double eps = -1e-10;
    return w[0] >= eps && w[1] >= eps && w[2] >= eps && w[3] >= eps;
  }
};

inline std::uint32_t tauBits(double tau) {
  float f = static_cast<float>(std::clamp(tau, 0.0, 1.0));
  return std::bit_cast<std::uint32_t>(f);  // monotone for non-negative floats
}

}  // namespace

ScanResult scanConvert(const MRep& model, const Grid& grid, const ScanOptions& opt, const MaskVolume* label,
                       const Progress& progress) {
  opt.validate();
  if (label && !sameGrid(label->grid, grid)) fail("--label: label image is on another grid than the reference");
  const double minSpacing = grid.spacing.minCoeff();
  const double tipSpacing = opt.tipSpacing > 0 ? opt.tipSpacing : 2.0 * minSpacing;
  const double slab = opt.slabThickness > 0 ? opt.slabThickness : 1.0 * minSpacing;

  auto dens = latticeDensityFor(model, tipSpacing);
  SpokeLattice L = buildSpokeLattice(model, dens[0], dens[1]);
  double rmax = 0;
  for (const auto& nd : L.nodes) rmax = std::max(rmax, nd.S.norm());
  const int K = std::clamp(static_cast<int>(std::ceil(rmax / slab)), 1, 512);

  ScanResult res;
  res.cellSubdivision = dens[0];
  res.foldSamples = dens[1];
  res.tauSlabs = K;

  Wedges W{L, grid, K, grid.indexToWorldMatrix().inverse(), grid.origin};
  const std::size_t nW = W.count();
  const std::size_t N = grid.voxelCount();
  if (nW * 14 >= std::numeric_limits<std::uint32_t>::max())
    fail("scan conversion: model too finely sampled ({} wedges); raise --tip-spacing", nW);

  // Work box: the voxels the lattice can reach, plus a one-voxel margin, clamped to the grid.
  int b0[3], b1[3];
  {
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    for (const auto& nd : L.nodes)
      for (const Vec3& q : {Vec3(W.toIndex * (nd.p - W.origin)), Vec3(W.toIndex * (nd.p + nd.S - W.origin))}) {
        lo = lo.cwiseMin(q);
        hi = hi.cwiseMax(q);
      }
    for (int a = 0; a < 3; ++a) {
      b0[a] = std::clamp(static_cast<int>(std::floor(lo[a])) - 1, 0, grid.size[a] - 1);
      b1[a] = std::clamp(static_cast<int>(std::ceil(hi[a])) + 1, 0, grid.size[a] - 1);
    }
    if (hi[0] < -1 || hi[1] < -1 || hi[2] < -1 || lo[0] > grid.size[0] || lo[1] > grid.size[1] ||
        lo[2] > grid.size[2])
      fail("scan conversion: the model does not meet the reference grid ({})", grid.toString());
  }
  const int bx = b1[0] - b0[0] + 1, by = b1[1] - b0[1] + 1, bz = b1[2] - b0[2] + 1;
  auto boxIndex = [&](int i, int j, int k) {
    return (static_cast<std::size_t>(k - b0[2]) * by + (j - b0[1])) * bx + (i - b0[0]);
  };
  const std::size_t NB = static_cast<std::size_t>(bx) * by * bz;
  // Per-voxel winner key: high 32 bits tau, low 32 bits tetrahedron number; and max tau.
  std::vector<std::uint64_t> best(NB, std::numeric_limits<std::uint64_t>::max());
  std::vector<std::uint32_t> worst(NB, 0);
  const std::int64_t chunk = 256;
  std::atomic<bool> cancelled{false};
  parallelForDynamic(static_cast<std::int64_t>(nW), chunk, [&](std::int64_t w) {
    if (cancelled.load(std::memory_order_relaxed)) return;
    if (progress && w % 65536 == 0) {
#pragma omp critical(anatex_progress)
      {
        try {
          progress.update("scan conversion", static_cast<double>(w) / nW);
        } catch (const Cancelled&) {
          cancelled = true;
        }
      }
    }
    TetVertex V[10];
    W.vertices(static_cast<std::size_t>(w), V);
    // Most wedges are about a voxel in size: skip those whose box holds no voxel centre.
    {
      Vec3 lo = V[0].x, hi = V[0].x;
      for (int c = 1; c < 6; ++c) {
        lo = lo.cwiseMin(V[c].x);
        hi = hi.cwiseMax(V[c].x);
      }
      for (int a = 0; a < 3; ++a) {
        double l = std::max(0.0, std::ceil(lo[a] - 1e-9)), h = std::min(grid.size[a] - 1.0, std::floor(hi[a] + 1e-9));
        if (l > h) return;
      }
    }
    for (int t = 0; t < 14; ++t) {
      Tet T;
      {
        // empty integer box: nothing to rasterise, skip the set-up
        bool empty = false;
        for (int a = 0; a < 3 && !empty; ++a) {
          double l = std::min({V[kTets[t][0]].x[a], V[kTets[t][1]].x[a], V[kTets[t][2]].x[a], V[kTets[t][3]].x[a]});
          double h = std::max({V[kTets[t][0]].x[a], V[kTets[t][1]].x[a], V[kTets[t][2]].x[a], V[kTets[t][3]].x[a]});
          empty = std::ceil(l - 1e-9) > std::floor(h + 1e-9);
        }
        if (empty) continue;
      }
      if (!T.setup(V, kTets[t])) continue;
      int i0 = std::max(0, static_cast<int>(std::ceil(T.lo[0] - 1e-9)));
      int j0 = std::max(0, static_cast<int>(std::ceil(T.lo[1] - 1e-9)));
      int k0 = std::max(0, static_cast<int>(std::ceil(T.lo[2] - 1e-9)));
      int i1 = std::min(grid.size[0] - 1, static_cast<int>(std::floor(T.hi[0] + 1e-9)));
      int j1 = std::min(grid.size[1] - 1, static_cast<int>(std::floor(T.hi[1] + 1e-9)));
      int k1 = std::min(grid.size[2] - 1, static_cast<int>(std::floor(T.hi[2] + 1e-9)));
      const std::uint32_t id = static_cast<std::uint32_t>(static_cast<std::size_t>(w) * 14 + t);
      for (int k = k0; k <= k1; ++k)
        for (int j = j0; j <= j1; ++j)
          for (int i = i0; i <= i1; ++i) {
            double bw[4];
            if (!T.weights(Vec3(i, j, k), bw)) continue;
            double tau = bw[0] * T.a[0][2] + bw[1] * T.a[1][2] + bw[2] * T.a[2][2] + bw[3] * T.a[3][2];
            std::uint32_t tb = tauBits(tau);
            std::uint64_t key = (static_cast<std::uint64_t>(tb) << 32) | id;
            std::size_t n = boxIndex(i, j, k);
            std::atomic_ref<std::uint64_t> b(best[n]);
            std::uint64_t cur = b.load(std::memory_order_relaxed);
            while (key < cur && !b.compare_exchange_weak(cur, key, std::memory_order_relaxed)) {
            }
            std::atomic_ref<std::uint32_t> wr(worst[n]);
            std::uint32_t cw = wr.load(std::memory_order_relaxed);
            while (tb > cw && !wr.compare_exchange_weak(cw, tb, std::memory_order_relaxed)) {
            }
          }
    }
  });
  if (cancelled) throw Cancelled();
  res.tetrahedra = nW * 14;

  // Pass 2: evaluate the winning tetrahedron at each covered voxel.
  CoordinateField& F = res.field;
  F.x2u = Volume<Vec3f>(grid, kUndefinedCoords);
  F.mask = MaskVolume(grid, 0);
  F.part = MaskVolume(grid, PartOutside);
  std::vector<std::size_t> coveredPerChunk(static_cast<std::size_t>(grid.size[2]), 0),
      overlapPerChunk(static_cast<std::size_t>(grid.size[2]), 0);
  parallelFor(bz, [&](std::int64_t kb) {
    const int k = b0[2] + static_cast<int>(kb);
    std::size_t cov = 0, ov = 0;
    for (int j = b0[1]; j <= b1[1]; ++j)
      for (int i = b0[0]; i <= b1[0]; ++i) {
        std::size_t nb = boxIndex(i, j, k);
        std::size_t n = grid.linear(i, j, k);
        if (best[nb] == std::numeric_limits<std::uint64_t>::max()) continue;
        std::uint32_t id = static_cast<std::uint32_t>(best[nb] & 0xffffffffu);
        std::size_t w = id / 14;
        int t = static_cast<int>(id % 14);
        TetVertex V[10];
        W.vertices(w, V);
        Tet T;
        T.setup(V, kTets[t]);
        double bw[4];
        T.weights(Vec3(i, j, static_cast<double>(k)), bw);
        Vec3 a = Vec3::Zero();
        double sum = 0;
        for (int c = 0; c < 4; ++c) {
          double wc = std::max(0.0, bw[c]);
          a += wc * T.a[c];
          sum += wc;
        }
        a /= sum;
        F.x2u[n] = {static_cast<float>(std::clamp(a[0], 0.0, 1.0)), static_cast<float>(std::clamp(a[1], 0.0, 1.0)),
                    static_cast<float>(std::clamp(a[2], 0.0, 1.0))};
        F.mask[n] = 1;
        F.part[n] = L.trianglePart[w / K];
        ++cov;
        float tmin = std::bit_cast<float>(static_cast<std::uint32_t>(best[nb] >> 32));
        float tmax = std::bit_cast<float>(worst[nb]);
        if (tmax - tmin > 0.05f) ++ov;
      }
    coveredPerChunk[kb] = cov;
    overlapPerChunk[kb] = ov;
  });
  for (std::size_t k = 0; k < coveredPerChunk.size(); ++k) {
    res.covered += coveredPerChunk[k];
    res.overlapping += overlapPerChunk[k];
  }
  best.clear();
  best.shrink_to_fit();
  worst.clear();
  worst.shrink_to_fit();
  if (res.covered == 0) fail("scan conversion: the model does not meet the reference grid ({})", grid.toString());
  (void)N;

  if (label) {
    for (std::size_t n = 0; n < N; ++n)
      if (label->data[n]) {
        ++res.labelVoxels;
        if (F.mask[n]) ++res.labelCovered;
      }
  }

  // Newton polish of sheet voxels.
  if (opt.newtonPolish) {
    MedialInterpolator I(model);
    const bool wrap = model.wrapsRows();
    const double sMax = I.sMax(), tMax = I.tMax();
    std::vector<std::size_t> polished(static_cast<std::size_t>(grid.size[2]), 0);
    parallelFor(grid.size[2], [&](std::int64_t k) {
      for (int j = 0; j < grid.size[1]; ++j)
        for (int i = 0; i < grid.size[0]; ++i) {
          std::size_t n = grid.linear(i, j, static_cast<int>(k));
          int side = F.part[n] == PartSide0 ? 0 : F.part[n] == PartSide1 ? 1 : -1;
          if (side < 0) continue;
          Vec3 x = grid.indexToWorld(i, j, static_cast<int>(k));
          const Vec3f& c = F.x2u[n];
          double s = wrap ? c[0] * model.rows : c[0] * (model.rows - 1);
          double t = c[1] * (model.cols - 1), tau = c[2];
          auto X = [&](double ss, double tt, double ta) {
            SheetSample sm = I.sheet(ss, tt);
            return Vec3(sm.x + ta * sm.r[side] * sm.U[side]);
          };
          bool ok = false;
          for (int it = 0; it < opt.newtonIterations; ++it) {
            Vec3 r = X(s, t, tau) - x;
            if (r.norm() < 1e-3) {
              ok = true;
              break;
            }
            const double h = 1e-4;
            Mat3 J;
            J.col(0) = (X(s + h, t, tau) - X(s - h, t, tau)) / (2 * h);
            J.col(1) = (X(s, t + h, tau) - X(s, t - h, tau)) / (2 * h);
            J.col(2) = (X(s, t, tau + h) - X(s, t, tau - h)) / (2 * h);
            if (std::abs(J.determinant()) < 1e-12) break;
            Vec3 d = J.partialPivLu().solve(r);
            s -= d[0];
            t -= d[1];
            tau -= d[2];
            if ((!wrap && (s < -1e-6 || s > sMax + 1e-6)) || t < -1e-6 || t > tMax + 1e-6 || tau < -1e-3 ||
                tau > 1 + 1e-3)
              break;
          }
          if (!ok) continue;
          if (wrap) s = std::fmod(s + sMax, sMax);
          F.x2u[n] = {static_cast<float>(std::clamp(I.uOf(s), 0.0, 1.0)),
                      static_cast<float>(std::clamp(I.vOf(t), 0.0, 1.0)),
                      static_cast<float>(std::clamp(tau, 0.0, 1.0))};
          ++polished[k];
        }
    });
    for (auto p : polished) res.newtonPolished += p;
  }

  // Holes.
  if (opt.fillHoles) {
    std::vector<std::uint8_t> hole(N, 0);
    if (label) {
      for (std::size_t n = 0; n < N; ++n) hole[n] = label->data[n] && !F.mask[n];
    } else {
      // uncovered voxels not connected to the grid border through uncovered voxels
      std::vector<std::uint8_t> outside(N, 0);
      std::vector<std::size_t> stack;
      auto push = [&](std::size_t n) {
        if (!F.mask[n] && !outside[n]) {
          outside[n] = 1;
          stack.push_back(n);
        }
      };
      // Only the work box can hold holes: everything beyond it is uncovered and outside.
      for (int k = b0[2]; k <= b1[2]; ++k)
        for (int j = b0[1]; j <= b1[1]; ++j)
          for (int i = b0[0]; i <= b1[0]; ++i)
            if (i == b0[0] || j == b0[1] || k == b0[2] || i == b1[0] || j == b1[1] || k == b1[2])
              push(grid.linear(i, j, k));
      const std::size_t sy = grid.size[0], sz = static_cast<std::size_t>(grid.size[0]) * grid.size[1];
      while (!stack.empty()) {
        std::size_t n = stack.back();
        stack.pop_back();
        auto [i, j, k] = grid.unlinear(n);
        if (i > b0[0]) push(n - 1);
        if (i < b1[0]) push(n + 1);
        if (j > b0[1]) push(n - sy);
        if (j < b1[1]) push(n + sy);
        if (k > b0[2]) push(n - sz);
        if (k < b1[2]) push(n + sz);
      }
      for (int k = b0[2]; k <= b1[2]; ++k)
        for (int j = b0[1]; j <= b1[1]; ++j)
          for (int i = b0[0]; i <= b1[0]; ++i) {
            std::size_t n = grid.linear(i, j, k);
            hole[n] = !F.mask[n] && !outside[n];
          }
    }
    std::vector<std::size_t> front;
    for (std::size_t n = 0; n < N; ++n)
      if (hole[n]) front.push_back(n);
    while (!front.empty()) {
      std::vector<std::size_t> filled, rest;
      std::vector<std::size_t> source;
      for (std::size_t n : front) {
        auto [i, j, k] = grid.unlinear(n);
        std::size_t bestN = std::numeric_limits<std::size_t>::max();
        const int di[6] = {-1, 1, 0, 0, 0, 0}, dj[6] = {0, 0, -1, 1, 0, 0}, dk[6] = {0, 0, 0, 0, -1, 1};
        for (int q = 0; q < 6; ++q) {
          int a = i + di[q], b = j + dj[q], c = k + dk[q];
          if (!grid.contains(a, b, c)) continue;
          std::size_t m2 = grid.linear(a, b, c);
          if (F.mask[m2] && m2 < bestN) bestN = m2;
        }
        if (bestN != std::numeric_limits<std::size_t>::max()) {
          filled.push_back(n);
          source.push_back(bestN);
        } else {
          rest.push_back(n);
        }
      }
      if (filled.empty()) break;  // unreachable holes (no covered neighbour anywhere)
      for (std::size_t q = 0; q < filled.size(); ++q) {
        F.x2u[filled[q]] = F.x2u[source[q]];
        F.part[filled[q]] = F.part[source[q]];
      }
      for (std::size_t n : filled) F.mask[n] = 1;
      res.holesFilled += filled.size();
      front.swap(rest);
    }
  }
  progress.update("scan conversion", 1.0);
  return res;
}

}  // namespace anatex
