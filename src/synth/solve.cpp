#include "anatex/synth/engine/solve.h"

#include <algorithm>
#include <cmath>

#include "anatex/core/parallel.h"

namespace anatex::synth::engine {

namespace {

// The framed (rotated-neighbourhood) gather: every centre c whose rotated slice
// neighbourhood passes within half a voxel of v contributes the exemplar value at v's
// in-plane position (bilinear), weighted by (1 - distance to the slice plane).
// The candidate centres are enumerated in the slab |n_v . (c - v)| < 1 around v's own
// slice plane (n_v: v's frame normal of this axis), solved for the coordinate along
// which n_v is largest (about 3 per column instead of a whole cube); each is then tested
// exactly in its own frame. Frames that turn by more than ~30 degrees between
// neighbouring voxels can lose a few contributions; the guided stage smooths them.
template <class Push>
void gatherFramed(const Level& L, int a, const Index3& v, const ExemplarLevel& E, const std::vector<float>* fac,
                  const std::vector<float>& w, double falloff, Push& push, int exId) {
  const SynthOptions& o = *L.o;
  const int C = L.C, N = o.taps, h = L.half(), p = kSlicePlane[a][0], q = kSlicePlane[a][1];
  const Index3 n = L.d;
  const int rad = static_cast<int>(std::ceil(h * 1.4143)) + 1;
  float px[8];
  float bufV[9], buf[9];
  const float* Mv = L.frameFor(a, v, bufV);
  const double nv[3] = {Mv[a * 3 + 0], Mv[a * 3 + 1], Mv[a * 3 + 2]};
  int k = 0;
  for (int d = 1; d < 3; ++d)
    if (std::abs(nv[d]) > std::abs(nv[k])) k = d;
  const int d1 = (k + 1) % 3, d2 = (k + 2) % 3;
  // unit steps along d1, d2, k (no dynamically indexed stores in the loop: they stall
  // the store-to-load forwarding)
  const int e1x = d1 == 0, e1y = d1 == 1, e1z = d1 == 2, e2x = d2 == 0, e2y = d2 == 1, e2z = d2 == 2;
  const int ekx = k == 0, eky = k == 1, ekz = k == 2;
  constexpr double kSlab = 1.0;  // half-thickness searched: 0.5 + slack for the frame's turn
  // Centres have in-plane coordinates (p, q) that are multiples of kStep: along those of
  // d1, d2 only every kStep-th offset is visited.
  auto first = [&](int d) {
    if (d == a) return -rad;
    int off = -rad;
    while (((v[d] + off) % kStep + kStep) % kStep) ++off;
    return off;
  };
  const int s1 = d1 == a ? 1 : kStep, s2 = d2 == a ? 1 : kStep;
  const int r2 = rad * rad;
  for (int o1 = first(d1); o1 <= rad; o1 += s1)
    for (int o2 = first(d2); o2 <= rad; o2 += s2) {
      if (o1 * o1 + o2 * o2 > r2) continue;
      const double r0 = nv[d1] * o1 + nv[d2] * o2;
      double lo = (-kSlab - r0) / nv[k], hi = (kSlab - r0) / nv[k];
      if (lo > hi) std::swap(lo, hi);
      const int kLo = std::max(-rad, static_cast<int>(std::ceil(lo))), kHi = std::min(rad, static_cast<int>(std::floor(hi)));
      for (int ok = kLo; ok <= kHi; ++ok) {
        const int ox = o1 * e1x + o2 * e2x + ok * ekx, oy = o1 * e1y + o2 * e2y + ok * eky,
                  oz = o1 * e1z + o2 * e2z + ok * ekz;
        Index3 c{v[0] + ox, v[1] + oy, v[2] + oz};
        bool inside = true;
        for (int d = 0; d < 3; ++d) {
          if (o.periodic) c[d] = ((c[d] % n[d]) + n[d]) % n[d];
          else if (c[d] < 0 || c[d] >= n[d]) inside = false;
        }
        if (!inside || (c[p] % kStep) || (c[q] % kStep) || !L.isCentre(a, c)) continue;
        int s = L.slot(a, c);
        int id = L.match[a][s];
        if (id < 0) continue;
        const float* M = L.frameFor(a, c, buf);
        const double off[3] = {-double(ox), -double(oy), -double(oz)};  // v - c
        double lp = 0, lq = 0, ln = 0;
        for (int d = 0; d < 3; ++d) {
          lp += M[p * 3 + d] * off[d];
          lq += M[q * 3 + d] * off[d];
          ln += M[a * 3 + d] * off[d];
        }
        if (std::abs(ln) >= 0.5) continue;
        double fx = lp + h, fy = lq + h;
        if (fx < 0 || fy < 0 || fx > N - 1 || fy > N - 1) continue;
        double ex = E.anchorX(id) - h + fx, ey = E.anchorY(id) - h + fy;
        int x0 = static_cast<int>(std::floor(ex)), y0 = static_cast<int>(std::floor(ey));
        double ax = ex - x0, ay = ey - y0;
        int x1 = std::min(x0 + 1, E.image.width - 1), y1 = std::min(y0 + 1, E.image.height - 1);
        for (int ch = 0; ch < C; ++ch)
          px[ch] = static_cast<float>((1 - ay) * ((1 - ax) * E.image.at(x0, y0, ch) + ax * E.image.at(x1, y0, ch)) +
                                      ay * ((1 - ax) * E.image.at(x0, y1, ch) + ax * E.image.at(x1, y1, ch)));
        std::size_t pix = static_cast<std::size_t>(std::lround(ey)) * E.image.width + std::lround(ex);
        if (L.g->transitionValue && !L.pixelAllowed(E, L.g->transitionValue->data[L.finestVoxel(v)], pix)) continue;
        float wt = w[s] * static_cast<float>(1.0 - std::abs(ln)) * (fac ? (*fac)[pix] : 1.f);
        if (falloff > 0) {
          const double sg = falloff * N, dp = fx - h + 0.5, dq = fy - h + 0.5;
          wt *= static_cast<float>(std::exp(-(dp * dp + dq * dq) / (2 * sg * sg)));
        }
        push(px, wt, (static_cast<std::int64_t>(exId) << 40) | static_cast<std::int64_t>(pix));
      }
    }
}

// Per-centre weights of every constrained orientation (solve.h: IRLS, balance, factor).
std::array<std::vector<float>, 3> centreWeights(const Level& L) {
  const SynthOptions& o = *L.o;
  const double wexp = (o.r - 2.0) / 2.0;
  const double floorD2 = 1e-2 * o.taps * o.taps * L.C;
  std::array<std::vector<float>, 3> w;
  for (int a = 0; a < 3; ++a) {
    if (!o.axes[a]) continue;
    w[a].assign(L.match[a].size(), 0.f);
    parallelFor(static_cast<std::int64_t>(w[a].size()), [&](std::int64_t s) {
      if (L.match[a][s] < 0) return;
      w[a][s] = static_cast<float>(std::pow(std::max<double>(L.dist2[a][s], floorD2), wexp));
    });
    // The balance: divide by the axis' geometric mean weight (reduced in slot order), so
    // that no slice orientation wins most voxels merely because its windows copy their
    // own slices (which then stack along its normal: streaks). With the model map all
    // three orientations start coherent, and it is off.
    if (!L.g->modelCoords) {
      double sumLog = 0;
      std::size_t cnt = 0;
      for (std::size_t s = 0; s < w[a].size(); ++s)
        if (L.match[a][s] >= 0) sumLog += std::log(double(w[a][s])), ++cnt;
      if (cnt) {
        const float gm = static_cast<float>(std::exp(sumLog / cnt));
        for (float& x : w[a]) x /= gm;
      }
    }
    if (o.axisWeights[a] != 1.0)
      for (float& x : w[a]) x *= static_cast<float>(o.axisWeights[a]);
  }
  return w;
}

}  // namespace

void solve(Level& L, const HistogramFactors* factors, const SolveStep& step) {
  const SynthOptions& o = *L.o;
  const int C = L.C, N = o.taps, h = L.half();
  const Index3 n = L.d;
  const std::array<std::vector<float>, 3> w = centreWeights(L);
  const bool framed = L.framed();
  if (framed && o.solver == Solver::Best && !step.axisBlend && solveFramedBest(L, factors, w, step.falloff)) return;
  std::vector<float> out(L.val.size());
  // The repeats' blend: per voxel, the (exemplar, pixel) id that Solver::Best would copy
  // and the blended value; a second pass blends the voxels whose id repeats their lower
  // neighbour's along some axis.
  const bool repeats = step.axisBlend;
  std::vector<std::int64_t> winId;
  std::vector<float> blendVal;
  if (repeats) {
    winId.assign(L.voxelCount(), -1);
    blendVal.assign(L.val.size(), 0.f);
  }
  // Per-tap falloff factor, separable: fall[t] * fall[b], for the footprint's taps t = 0 ..
  // NF - 1 at offsets t - h from the centre: the window's N taps, or with the symmetric
  // footprint N + 1, the end taps at half weight and the falloff centred on the centre
  // voxel instead of the window's middle (N is even).
  const bool symmetric = o.symmetricFootprint;
  const int NF = symmetric ? N + 1 : N;
  float fall[33];
  for (int t = 0; t < NF; ++t) {
    const double d = symmetric ? t - h : t - h + 0.5, sg = step.falloff * N;
    fall[t] = step.falloff > 0 ? static_cast<float>(std::exp(-d * d / (2 * sg * sg))) : 1.f;
    if (symmetric && (t == 0 || t == N)) fall[t] *= 0.5f;
  }
  // The weighted mean alone (Solver::Average) sums the proposals as they come: no stores.
  const bool meanOnly = o.solver == Solver::Average;
  parallelForDynamic(static_cast<std::int64_t>(n[1]) * n[2], 16, [&](std::int64_t row) {
    const int y = static_cast<int>(row % n[1]), z = static_cast<int>(row / n[1]);
    constexpr int kMax = 4096;
    thread_local std::vector<float> vals, wts;
    thread_local std::vector<std::int64_t> ids;
    thread_local std::vector<std::uint8_t> axs;
    vals.resize(static_cast<std::size_t>(kMax) * C);
    wts.resize(kMax);
    ids.resize(kMax);
    axs.resize(kMax);
    std::vector<double> mean(C);
    double wsum = 0;
    for (int x = 0; x < n[0]; ++x) {
      const Index3 v{x, y, z};
      const std::size_t lv = L.lin(x, y, z);
      float* dst = &out[lv * C];
      const float* old = &L.val[lv * C];
      if (!L.isActive(lv)) {
        for (int ch = 0; ch < C; ++ch) dst[ch] = old[ch];
        continue;
      }
      int m = 0;
      wsum = 0;
      std::fill(mean.begin(), mean.end(), 0.0);
      const float stV = L.g->transitionValue ? L.g->transitionValue->data[L.finestVoxel(v)] : 0.f;
      // id: (distinct exemplar, pixel) of the proposal, for the repeats' test.
      int curAxis = 0;
      auto push = [&](const float* px, float wt, std::int64_t id) {
        if (m >= kMax) return;
        if (meanOnly) {
          wsum += wt;
          for (int ch = 0; ch < C; ++ch) mean[ch] += double(wt) * px[ch];
          ++m;
          return;
        }
        for (int ch = 0; ch < C; ++ch) vals[static_cast<std::size_t>(m) * C + ch] = px[ch];
        ids[m] = id;
        axs[m] = static_cast<std::uint8_t>(curAxis);
        wts[m++] = wt;
      };
      for (int a = 0; a < 3; ++a) {
        if (!o.axes[a]) continue;
        curAxis = a;
        const ExemplarLevel& E = L.exemplar(a);
        const int exId = L.exemplarId(a);
        const std::vector<float>* fac = factors ? &(*factors)[exId] : nullptr;
        if (framed) {
          gatherFramed(L, a, v, E, fac, w[a], step.falloff, push, exId);
          continue;
        }
        const int p = kSlicePlane[a][0], q = kSlicePlane[a][1];
        // The centres covering v in this slice: offsets t (columns) and b (rows) whose
        // centre coordinate is a valid centre, with that coordinate / kStep.
        int nP = 0, nQ = 0, tP[33], iP[33], bQ[33], iQ[33];
        for (int t = 0; t < NF; ++t) {
          int cp = v[p] - (t - h);
          if (o.periodic) cp = ((cp % n[p]) + n[p]) % n[p];
          if (L.inPlaneRange(cp, p)) tP[nP] = t, iP[nP++] = cp / kStep;
          int cq = v[q] - (t - h);
          if (o.periodic) cq = ((cq % n[q]) + n[q]) % n[q];
          if (L.inPlaneRange(cq, q)) bQ[nQ] = t, iQ[nQ++] = cq / kStep;
        }
        const int hp = L.slotsAlong(p), hq = L.slotsAlong(q);
        const int* matchA = L.match[a].data();
        const float* wA = w[a].data();
        // The proposal of the match of anchor pixel ap at tap (t, b): exemplar pixel
        // ap + (b - h) W + (t - h). Only the symmetric footprint's end taps (t or b = N)
        // can fall past the exemplar's last column or row.
        const int W = E.image.width, H = E.image.height;
        for (int jq = 0; jq < nQ; ++jq) {
          const int b = bQ[jq];
          const int rowSlot = (v[a] * hq + iQ[jq]) * hp;
          const std::ptrdiff_t rowOff = static_cast<std::ptrdiff_t>(b - h) * W;
          for (int jp = 0; jp < nP; ++jp) {
            const int t = tP[jp];
            const int s = rowSlot + iP[jp];
            int id = matchA[s];
            if (id < 0) continue;
            const int ap = E.anchorPixel[id];
            if ((t == N && ap % W + h >= W) || (b == N && ap / W + h >= H)) continue;
            const std::size_t px = static_cast<std::size_t>(ap + rowOff + (t - h));
            if (!L.pixelAllowed(E, stV, px)) continue;
            float wt = wA[s] * (fac ? (*fac)[px] : 1.f) * fall[t] * fall[b];
            push(&E.image.v[px * C], wt, (static_cast<std::int64_t>(exId) << 40) | static_cast<std::int64_t>(px));
          }
        }
      }
      if (m == 0) {
        for (int ch = 0; ch < C; ++ch) dst[ch] = old[ch];
        continue;
      }
      if (meanOnly) {
        for (int ch = 0; ch < C; ++ch) dst[ch] = static_cast<float>(mean[ch] / wsum);
        continue;
      }
      if (repeats) {
        // Each orientation's largest-weight proposal (first on ties), then their weighted
        // mean, the overall winner capped at kBlendCap x the largest weight of the other
        // orientations' best (a repeated window usually dominates its blend). The winner
        // is copied now; the second pass below takes the blend where it repeats.
        int bi[3], nb = 0;
        {
          int ba[3] = {-1, -1, -1};
          for (int i = 0; i < m; ++i)
            if (ba[axs[i]] < 0 || wts[i] > wts[ba[axs[i]]]) ba[axs[i]] = i;
          for (int a = 0; a < 3; ++a)
            if (ba[a] >= 0) bi[nb++] = ba[a];
        }
        int top = bi[0];  // the overall best (first on ties: lowest axis)
        for (int j = 1; j < nb; ++j)
          if (wts[bi[j]] > wts[top]) top = bi[j];
        double ws = 0, acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
        double capW = 0;
        for (int j = 0; j < nb; ++j)
          if (bi[j] != top) capW = std::max(capW, double(wts[bi[j]]));
        for (int j = 0; j < nb; ++j) {
          double wj = wts[bi[j]];
          if (bi[j] == top && nb > 1) wj = std::min(wj, kBlendCap * capW);
          ws += wj;
          for (int ch = 0; ch < C; ++ch) acc[ch] += wj * vals[static_cast<std::size_t>(bi[j]) * C + ch];
        }
        winId[lv] = ids[top];
        for (int ch = 0; ch < C; ++ch) {
          dst[ch] = vals[static_cast<std::size_t>(top) * C + ch];
          blendVal[lv * C + ch] = static_cast<float>(acc[ch] / ws);
        }
        continue;
      }
      // Solver::Best: copy the best re-weighted proposal (first on ties)
      int bestI = 0;
      for (int i = 1; i < m; ++i)
        if (wts[i] > wts[bestI]) bestI = i;
      for (int ch = 0; ch < C; ++ch) dst[ch] = vals[static_cast<std::size_t>(bestI) * C + ch];
    }
  });
  if (repeats) {
    // A voxel that copies the same exemplar pixel as its lower neighbour along x, y or
    // z (a repeat: two slices copy one neighbourhood) takes the blend (reads only the
    // first pass' arrays: deterministic).
    parallelFor(static_cast<std::int64_t>(L.voxelCount()), [&](std::int64_t v) {
      if (winId[v] < 0) return;
      const int x = static_cast<int>(v % n[0]), y = static_cast<int>((v / n[0]) % n[1]),
                z = static_cast<int>(v / (static_cast<std::int64_t>(n[0]) * n[1]));
      const int c[3] = {x, y, z};
      bool rep = false;
      for (int d = 0; d < 3 && !rep; ++d) {
        if (c[d] == 0 && !o.periodic) continue;
        int q[3] = {x, y, z};
        q[d] = (c[d] + n[d] - 1) % n[d];
        rep = winId[L.lin(q[0], q[1], q[2])] == winId[v];
      }
      if (rep)
        for (int ch = 0; ch < C; ++ch) out[v * C + ch] = blendVal[v * C + ch];
    });
  }
  L.val = std::move(out);
}

}  // namespace anatex::synth::engine
