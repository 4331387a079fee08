#include "anatex/synth/engine/search.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "anatex/core/parallel.h"
#include "anatex/core/random.h"

namespace anatex::synth::engine {

void search(Level& L, int iteration, bool useAnn) {
  const SynthOptions& o = *L.o;
  const Guidance& g = *L.g;
  const int N = o.taps, C = L.C, D = N * N * C;
  for (int a = 0; a < 3; ++a) {
    if (!o.axes[a]) continue;
    const int slots = L.slotsPerAxis(a);
    const ExemplarLevel& E = L.exemplar(a);
    const int d = E.pca.dims(), K = E.coherenceK;
    const std::vector<int>& prev = L.match[a];
    std::vector<int> next(slots, -1);
    std::vector<float> nd2(slots, 0.f);
    parallelForDynamic(slots, 256, [&](std::int64_t s) {
      Index3 c = L.unslot(a, static_cast<int>(s));
      if (!L.isCentre(a, c)) return;
      thread_local std::vector<float> q, y, full;
      thread_local std::vector<int> cand, idx;
      thread_local std::vector<float> dd;
      q.resize(D);
      y.resize(d);
      full.resize(D);
      L.gather(a, c, q.data());
      E.pca.project(q.data(), y.data());
      auto pcaDist = [&](int id) {
        const float* e = E.projected.row(id).data();
        float acc = 0;
        for (int t = 0; t < d; ++t) {
          float diff = y[t] - e[t];
          acc += diff * diff;
        }
        return acc;
      };
      int best = -1;
      float bestD = std::numeric_limits<float>::infinity();
      auto usable = [&](int id) { return id >= 0 && !(L.restricted() && !L.allowed(a, c, id)); };
      auto consider = [&](int id, float bias = 1.f) {
        if (!usable(id)) return;
        float dist = pcaDist(id) * bias;
        if (dist < bestD) {
          bestD = dist;
          best = id;
        }
      };
      // consider() over a list: four candidates' distances at a time, as four
      // independent sums each in component order (the same floats as pcaDist, but the
      // sums no longer wait on each other), then compared in list order.
      auto considerAll = [&](const std::vector<int>& ids) {
        const std::size_t n = ids.size();
        std::size_t i = 0;
        for (; i + 4 <= n; i += 4) {
          const float* e[4];
          bool ok[4];
          for (int k = 0; k < 4; ++k) {
            const int id = ids[i + k];
            ok[k] = usable(id);
            e[k] = E.projected.row(ok[k] ? id : 0).data();
          }
          float acc0 = 0, acc1 = 0, acc2 = 0, acc3 = 0;
          for (int t = 0; t < d; ++t) {
            const float d0 = y[t] - e[0][t], d1 = y[t] - e[1][t], d2 = y[t] - e[2][t], d3 = y[t] - e[3][t];
            acc0 += d0 * d0;
            acc1 += d1 * d1;
            acc2 += d2 * d2;
            acc3 += d3 * d3;
          }
          const float acc[4] = {acc0, acc1, acc2, acc3};
          for (int k = 0; k < 4; ++k)
            if (ok[k] && acc[k] < bestD) {
              bestD = acc[k];
              best = ids[i + k];
            }
        }
        for (; i < n; ++i) consider(ids[i]);
      };
      const std::uint64_t key = g.modelCoords ? hashKeys(o.seed, 0x5ea2c5ULL, L.level, iteration, a, L.modelCell(c))
                                              : hashKeys(o.seed, 0x5ea2c4ULL, L.level, iteration, a, s);
      if (useAnn) {
        int k = L.restricted() ? 16 : 1;
        idx.resize(k);
        dd.resize(k);
        int found = E.ann.knn(y.data(), k, 1.0f, idx.data(), dd.data());
        for (int t = 0; t < found; ++t) consider(idx[t]);
      } else {
        cand.clear();
        const int p = kSlicePlane[a][0], qa = kSlicePlane[a][1];
        // The matches of the 8 neighbouring centres in the slice, shifted to c.
        for (int dq = -1; dq <= 1; ++dq)
          for (int dp = -1; dp <= 1; ++dp) {
            Index3 cn = c;
            const int op = kStep * dp, oq = kStep * dq;
            if (o.periodic) {
              cn[p] = L.wrapOrClamp(c[p] + op, p);
              cn[qa] = L.wrapOrClamp(c[qa] + oq, qa);
            } else {
              cn[p] = c[p] + op;
              cn[qa] = c[qa] + oq;
              if (cn[p] < 0 || cn[p] >= L.d[p] || cn[qa] < 0 || cn[qa] >= L.d[qa]) continue;
            }
            int m = prev[L.slot(a, cn)];
            if (m < 0) continue;
            int id = E.anchorAt(E.anchorX(m) - op, E.anchorY(m) - oq);
            if (id < 0 || std::find(cand.begin(), cand.end(), id) != cand.end()) continue;
            cand.push_back(id);
          }
        // The matches of the same centre in the two adjacent slices (along the normal):
        // after upsampling, slices 2k and 2k+1 start from the same coarse match, and
        // these candidates let them diverge.
        for (int dn = -1; dn <= 1; dn += 2) {
          Index3 cn = c;
          cn[a] = c[a] + dn;
          if (o.periodic) cn[a] = L.wrapOrClamp(cn[a], a);
          else if (cn[a] < 0 || cn[a] >= L.d[a]) continue;
          const int m = prev[L.slot(a, cn)];
          if (m >= 0 && std::find(cand.begin(), cand.end(), m) == cand.end()) cand.push_back(m);
        }
        const std::size_t base = cand.size();
        for (std::size_t t = 0; t < base; ++t)
          for (int k = 0; k < K; ++k) cand.push_back(E.coherence[static_cast<std::size_t>(cand[t]) * K + k]);
        const int nAnchors = static_cast<int>(E.anchorPixel.size());
        for (int r = 0; r < kRandomCandidates; ++r) cand.push_back(static_cast<int>(uniformInt(nAnchors, key, r)));
        considerAll(cand);
        if (best < 0)  // every candidate was forbidden: a wider random search
          for (int r = 0; r < 64 && best < 0; ++r) consider(static_cast<int>(uniformInt(nAnchors, key, 1000 + r)));
      }
      // the model map stays a candidate, preferred where it is nearly as good
      if (g.modelCoords) consider(L.mappedAnchor(a, c), g.modelPreference);
      if (best < 0) best = prev[s] >= 0 ? prev[s] : 0;
      E.neighbourhood(best, full.data());
      float acc = 0;
      for (int t = 0; t < D; ++t) {
        float diff = q[t] - full[t];
        acc += diff * diff;
      }
      next[s] = best;
      nd2[s] = acc;
    });
    L.match[a] = std::move(next);
    L.dist2[a] = std::move(nd2);
  }
}

IterationRecord energyOfMatches(const Level& L, int iteration) {
  const SynthOptions& o = *L.o;
  double sumRms = 0, sumKopf = 0, sumNorm = 0;
  std::size_t count = 0;
  const double taps = double(o.taps) * o.taps * L.C;
  for (int a = 0; a < 3; ++a) {
    double sumA = 0;
    for (std::size_t s = 0; s < L.match[a].size(); ++s)
      if (L.match[a][s] >= 0) {
        double d2 = L.dist2[a][s];
        sumA += std::sqrt(d2 / taps);
        sumKopf += std::pow(d2, o.r / 2);
        ++count;
      }
    sumRms += sumA;
    if (L.exemplarId(a) >= 0) {
      const double own = L.ex->own(L.exemplarId(a), L.level);
      sumNorm += own > 0 ? sumA / own : 0.0;
    }
  }
  IterationRecord r;
  r.level = L.level;
  r.iteration = iteration;
  r.size = L.d[0];
  r.dims = L.d;
  r.energy = count ? sumRms / count : 0;
  r.normalisedEnergy = count ? sumNorm / count : 0;
  r.kopfEnergy = count ? sumKopf / count : 0;
  return r;
}

}  // namespace anatex::synth::engine
