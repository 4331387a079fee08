// 3-D candidates for the lazy engine (lazy_candidates.h; Dong et al. 2008 section 4.2).
#include "anatex/synth/lazy_candidates.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include "anatex/core/parallel.h"

namespace anatex::synth::detail {

namespace {

// The N pixels of anchor id's row (along image x) or column (along y), C floats each.
void line(const ExemplarLevel& E, int id, bool column, float* out) {
  const int x = E.anchorX(id), y = E.anchorY(id), C = E.image.channels, h = E.half;
  for (int i = -h; i <= E.taps - 1 - h; ++i) {
    const float* p = column ? E.image.pixel(x, y + i) : E.image.pixel(x + i, y);
    for (int c = 0; c < C; ++c) *out++ = p[c];
  }
}

float lineDistance(const ExemplarLevel& A, int a, bool aColumn, const ExemplarLevel& B, int b, bool bColumn) {
  const int ax = A.anchorX(a), ay = A.anchorY(a), bx = B.anchorX(b), by = B.anchorY(b), C = A.image.channels;
  float d = 0;
  for (int i = -A.half; i <= A.taps - 1 - A.half; ++i) {
    const float* p = aColumn ? A.image.pixel(ax, ay + i) : A.image.pixel(ax + i, ay);
    const float* q = bColumn ? B.image.pixel(bx, by + i) : B.image.pixel(bx + i, by);
    for (int c = 0; c < C; ++c) d += (p[c] - q[c]) * (p[c] - q[c]);
  }
  return d;
}

// The anchor at pixel (x, y), clamped into the anchors' range.
int anchorNear(const ExemplarLevel& E, int x, int y) {
  const int lo = E.half, hiX = E.image.width - 1 - (E.taps - 1 - E.half),
            hiY = E.image.height - 1 - (E.taps - 1 - E.half);
  return E.anchorAt(std::clamp(x, lo, hiX), std::clamp(y, lo, hiY));
}

// Keeps the K best (score, ids) of `found`, ties by ids; pads with the best.
void keepBest(std::vector<std::tuple<float, int, int>>& found, int K, int* out) {
  std::sort(found.begin(), found.end());
  found.erase(std::unique(found.begin(), found.end(),
                          [](const auto& u, const auto& v) { return std::get<1>(u) == std::get<1>(v) &&
                                                                    std::get<2>(u) == std::get<2>(v); }),
              found.end());
  for (int k = 0; k < K; ++k) {
    const auto& f = found[std::min<std::size_t>(k, found.size() - 1)];
    out[2 * k] = std::get<1>(f);
    out[2 * k + 1] = std::get<2>(f);
  }
}

}  // namespace

double exemplarAnisotropy(const FloatImage& im) {
  double xx = 0, yy = 0, xy = 0;
  const int C = std::min(im.channels, 3);
  auto lum = [&](int x, int y) {
    const float* p = im.pixel(x, y);
    double v = 0;
    for (int c = 0; c < C; ++c) v += p[c];
    return v / C;
  };
  for (int y = 1; y + 1 < im.height; ++y)
    for (int x = 1; x + 1 < im.width; ++x) {
      const double gx = 0.5 * (lum(x + 1, y) - lum(x - 1, y)), gy = 0.5 * (lum(x, y + 1) - lum(x, y - 1));
      xx += gx * gx;
      yy += gy * gy;
      xy += gx * gy;
    }
  const double trace = xx + yy;
  return trace > 0 ? std::sqrt((xx - yy) * (xx - yy) + 4 * xy * xy) / trace : 0.0;
}

float tripleScore(const std::array<const ExemplarLevel*, 3>& E, int p0, int p1, int p2) {
  return lineDistance(*E[0], p0, true, *E[1], p1, true) +   // along e2
         lineDistance(*E[0], p0, false, *E[2], p2, true) +  // along e1
         lineDistance(*E[1], p1, false, *E[2], p2, false);  // along e0
}

Candidates3D buildCandidates3D(const std::array<const ExemplarLevel*, 3>& E, int K, int searchK,
                               const Candidates3D* coarser, const std::array<const ExemplarLevel*, 3>* coarserE) {
  Candidates3D out;
  out.K = K;
  // the other planes of each role, and which of their lines each query matches:
  // role a's query line (its column or row) against plane b's column or row
  struct Query {
    int plane;
    bool ownColumn, theirColumn;
  };
  static const Query kQueries[3][2] = {
      {{1, true, true}, {2, false, true}},    // role 0: col0 ~ col1, row0 ~ col2
      {{0, true, true}, {2, false, false}},   // role 1: col1 ~ col0, row1 ~ row2
      {{0, true, false}, {1, false, false}},  // role 2: col2 ~ row0, row2 ~ row1
  };
  // indexes over the rows and columns of each distinct exemplar, built once
  std::map<std::pair<const ExemplarLevel*, bool>, AnnIndex> index;
  auto exact = [&](int a) { return coarser == nullptr || E[a]->anchorPixel.size() <= std::size_t(kExactCandidateAnchors); };
  for (int a = 0; a < 3; ++a) {
    if (!exact(a)) continue;
    for (const Query& q : kQueries[a]) {
      const auto key = std::make_pair(E[q.plane], q.theirColumn);
      if (index.count(key)) continue;
      const ExemplarLevel& B = *E[q.plane];
      const int n = static_cast<int>(B.anchorPixel.size()), d = B.taps * B.image.channels;
      std::vector<float> lines(std::size_t(n) * d);
      parallelFor(n, [&](std::int64_t id) { line(B, static_cast<int>(id), q.theirColumn, &lines[std::size_t(id) * d]); });
      index[key].build(lines.data(), n, d);
    }
  }
  for (int a = 0; a < 3; ++a) {
    const ExemplarLevel& A = *E[a];
    const int n = static_cast<int>(A.anchorPixel.size());
    out.other[a].assign(std::size_t(n) * K * 2, 0);
    const int b = kQueries[a][0].plane, c = kQueries[a][1].plane;
    auto score = [&](int pa, int pb, int pc) {
      int p[3];
      p[a] = pa;
      p[b] = pb;
      p[c] = pc;
      return tripleScore(E, p[0], p[1], p[2]);
    };
    if (exact(a)) {
      const AnnIndex& ib = index.at({E[b], kQueries[a][0].theirColumn});
      const AnnIndex& ic = index.at({E[c], kQueries[a][1].theirColumn});
      const int d = A.taps * A.image.channels;
      parallelFor(n, [&](std::int64_t sid) {
        const int id = static_cast<int>(sid);
        std::vector<float> qb(d), qc(d), dist(searchK);
        std::vector<int> nb(searchK), nc(searchK);
        line(A, id, kQueries[a][0].ownColumn, qb.data());
        line(A, id, kQueries[a][1].ownColumn, qc.data());
        const int kb = ib.knn(qb.data(), searchK, 0.f, nb.data(), dist.data());
        const int kc = ic.knn(qc.data(), searchK, 0.f, nc.data(), dist.data());
        std::vector<std::tuple<float, int, int>> found;
        for (int i = 0; i < kb; ++i)
          for (int j = 0; j < kc; ++j) found.emplace_back(score(id, nb[i], nc[j]), nb[i], nc[j]);
        keepBest(found, K, &out.other[a][std::size_t(id) * K * 2]);
      });
    } else {
      // inherited: plane 0's pixel is 2 (X0, Y0) + (d1, d2), plane 1's 2 (X1, Y1) + (d0, d2),
      // plane 2's 2 (X2, Y2) + (d0, d1), for the 3-D offset d of the child from its parent;
      // the anchor's own pixel fixes two of d, the third is tried as 0 and 1
      const ExemplarLevel* CE[3] = {(*coarserE)[0], (*coarserE)[1], (*coarserE)[2]};
      parallelFor(n, [&](std::int64_t sid) {
        const int id = static_cast<int>(sid);
        const int x = A.anchorX(id), y = A.anchorY(id);
        const int parent = anchorNear(*CE[a], x / 2, y / 2);
        std::vector<std::tuple<float, int, int>> found;
        for (int k = 0; k < coarser->K; ++k) {
          const int* t = coarser->triple(a, parent, k);
          int P[3];
          P[a] = parent;
          P[b] = t[0];
          P[c] = t[1];
          for (int f = 0; f < 2; ++f) {
            int d[3];
            // the axes plane a spans: role 0 (e1, e2), role 1 (e0, e2), role 2 (e0, e1)
            const int ax0 = a == 0 ? 1 : 0, ax1 = a == 2 ? 1 : 2;
            d[ax0] = x & 1;
            d[ax1] = y & 1;
            d[a] = f;  // the axis plane a does not span is e_a
            const int px[3] = {2 * CE[0]->anchorX(P[0]) + d[1], 2 * CE[1]->anchorX(P[1]) + d[0],
                               2 * CE[2]->anchorX(P[2]) + d[0]};
            const int py[3] = {2 * CE[0]->anchorY(P[0]) + d[2], 2 * CE[1]->anchorY(P[1]) + d[2],
                               2 * CE[2]->anchorY(P[2]) + d[1]};
            int q[3];
            for (int e = 0; e < 3; ++e) q[e] = e == a ? id : anchorNear(*E[e], px[e], py[e]);
            found.emplace_back(score(id, q[b], q[c]), q[b], q[c]);
          }
        }
        keepBest(found, K, &out.other[a][std::size_t(id) * K * 2]);
      });
    }
  }
  return out;
}

}  // namespace anatex::synth::detail
