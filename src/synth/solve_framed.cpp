// The framed optimisation for Solver::Best in scatter form (engine/solve.h): the same
// proposals as the framed gather, found from the centres' side. A centre c's rotated
// slice neighbourhood covers the voxels v with |n . (v - c)| < 1/2 and in-plane offset
// (lp, lq) = (M_p . (v - c), M_q . (v - c)) in [-h, h - 1]^2; each such voxel lies in the
// unit cell of exactly one tap (t, b) (|lp - (t - h)| <= 1/2, |lq - (b - h)| <= 1/2), and
// the integer points of a tap's unit cell are among the 8 corners of floor(tap
// position), because a unit cube extends less than one voxel along every grid axis. So
// every centre visits 8 corners per tap. A voxel copies the proposal with the largest
// weight w_c (1 - |n . (v - c)|) * histogram factor * falloff, the exemplar sampled
// bilinearly at anchor + (lp, lq), like the gather. The maximum is taken with a 64-bit
// atomic on (the weight's top 24 bits, axis, slot), a total order, so the result does
// not depend on the threads' order. Cost: 8 N^2 cheap tests per centre instead of a
// search of the centres around every voxel.
#include <atomic>
#include <bit>
#include <cmath>

#include "anatex/core/parallel.h"
#include "anatex/synth/engine/solve.h"

namespace anatex::synth::engine {

bool solveFramedBest(Level& L, const HistogramFactors* factors, const std::array<std::vector<float>, 3>& w,
                     double falloff) {
  const SynthOptions& o = *L.o;
  // Proposal ids: (axis 2 bits, slot 28 bits).
  for (int a = 0; a < 3; ++a)
    if (o.axes[a] && L.slotsPerAxis(a) >= (1 << 28)) return false;
  const int C = L.C, N = o.taps, h = L.half();
  const Index3 n = L.d;
  const std::size_t V = L.voxelCount();
  std::vector<std::atomic<std::uint64_t>> best(V);
  parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t v) { best[v].store(0, std::memory_order_relaxed); });
  // the exemplar position (continuous) of voxel v in centre c's neighbourhood
  auto local = [&](int a, const Index3& c, const float* M, const int* v, double& lp, double& lq, double& ln) {
    const int p = kSlicePlane[a][0], q = kSlicePlane[a][1];
    lp = lq = ln = 0;
    for (int d = 0; d < 3; ++d) {
      int off = v[d] - c[d];
      if (o.periodic) {  // the nearest periodic image
        if (off > n[d] / 2) off -= n[d];
        if (off < -n[d] / 2) off += n[d];
      }
      lp += M[p * 3 + d] * off;
      lq += M[q * 3 + d] * off;
      ln += M[a * 3 + d] * off;
    }
  };
  for (int a = 0; a < 3; ++a) {
    if (!o.axes[a]) continue;
    const ExemplarLevel& E = L.exemplar(a);
    const std::vector<float>* fac = factors ? &(*factors)[L.exemplarId(a)] : nullptr;
    const int p = kSlicePlane[a][0], q = kSlicePlane[a][1];
    parallelForDynamic(static_cast<std::int64_t>(L.match[a].size()), 256, [&](std::int64_t s) {
      const int id = L.match[a][s];
      if (id < 0) return;
      const Index3 c = L.unslot(a, static_cast<int>(s));
      float buf[9];
      const float* M = L.frameFor(a, c, buf);
      for (int b = 0; b < N; ++b)
        for (int t = 0; t < N; ++t) {
          const double tp = t - h, tq = b - h;
          int base[3];
          for (int d = 0; d < 3; ++d)
            base[d] = static_cast<int>(std::floor(c[d] + M[p * 3 + d] * tp + M[q * 3 + d] * tq));
          for (int corner = 0; corner < 8; ++corner) {
            int v[3] = {base[0] + (corner & 1), base[1] + ((corner >> 1) & 1), base[2] + ((corner >> 2) & 1)};
            double lp, lq, ln;
            local(a, c, M, v, lp, lq, ln);
            if (!(std::abs(ln) < 0.5) || !(std::abs(lp - tp) <= 0.5) || !(std::abs(lq - tq) <= 0.5)) continue;
            const double fx = lp + h, fy = lq + h;
            if (fx < 0 || fy < 0 || fx > N - 1 || fy > N - 1) continue;
            bool inside = true;
            for (int d = 0; d < 3; ++d) {
              if (o.periodic) v[d] = ((v[d] % n[d]) + n[d]) % n[d];
              else if (v[d] < 0 || v[d] >= n[d]) inside = false;
            }
            if (!inside) continue;
            const std::size_t lv = L.lin(v[0], v[1], v[2]);
            if (!L.isActive(lv)) continue;
            const double ex = E.anchorX(id) - h + fx, ey = E.anchorY(id) - h + fy;
            const std::size_t pix = static_cast<std::size_t>(std::lround(ey)) * E.image.width + std::lround(ex);
            if (L.g->transitionValue &&
                !L.pixelAllowed(E, L.g->transitionValue->data[L.finestVoxel(Index3{v[0], v[1], v[2]})], pix))
              continue;
            float wt = w[a][s] * static_cast<float>(1.0 - std::abs(ln)) * (fac ? (*fac)[pix] : 1.f);
            if (falloff > 0) {
              const double sg = falloff * N, dp = fx - h + 0.5, dq = fy - h + 0.5;
              wt *= static_cast<float>(std::exp(-(dp * dp + dq * dq) / (2 * sg * sg)));
            }
            if (!(wt > 0)) continue;
            const std::uint64_t key = (static_cast<std::uint64_t>(std::bit_cast<std::uint32_t>(wt) >> 8) << 30) |
                                      (static_cast<std::uint64_t>(a) << 28) | static_cast<std::uint64_t>(s);
            std::uint64_t cur = best[lv].load(std::memory_order_relaxed);
            while (key > cur && !best[lv].compare_exchange_weak(cur, key, std::memory_order_relaxed)) {
            }
          }
        }
    });
  }
  parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t lvi) {
    const std::uint64_t key = best[lvi].load(std::memory_order_relaxed);
    if (!key) return;  // no proposal: keep the value
    const int a = static_cast<int>((key >> 28) & 3), s = static_cast<int>(key & ((1u << 28) - 1));
    const ExemplarLevel& E = L.exemplar(a);
    const int id = L.match[a][s];
    const Index3 c = L.unslot(a, s);
    float buf[9];
    const float* M = L.frameFor(a, c, buf);
    const std::size_t lv = static_cast<std::size_t>(lvi);
    const int v[3] = {static_cast<int>(lv % n[0]), static_cast<int>((lv / n[0]) % n[1]),
                      static_cast<int>(lv / (static_cast<std::size_t>(n[0]) * n[1]))};
    double lp, lq, ln;
    local(a, c, M, v, lp, lq, ln);
    const double ex = E.anchorX(id) + lp, ey = E.anchorY(id) + lq;
    const int x0 = static_cast<int>(std::floor(ex)), y0 = static_cast<int>(std::floor(ey));
    const double ax = ex - x0, ay = ey - y0;
    const int x1 = std::min(x0 + 1, E.image.width - 1), y1 = std::min(y0 + 1, E.image.height - 1);
    for (int ch = 0; ch < C; ++ch)
      L.val[lv * C + ch] =
          static_cast<float>((1 - ay) * ((1 - ax) * E.image.at(x0, y0, ch) + ax * E.image.at(x1, y0, ch)) +
                             ay * ((1 - ax) * E.image.at(x0, y1, ch) + ax * E.image.at(x1, y1, ch)));
  });
  return true;
}

}  // namespace anatex::synth::engine
