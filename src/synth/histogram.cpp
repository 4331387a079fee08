#include "anatex/synth/engine/histogram.h"

#include <algorithm>
#include <cmath>

#include "anatex/core/parallel.h"
#include "anatex/core/random.h"

namespace anatex::synth::engine {

namespace {

int bin(float v) { return std::clamp(static_cast<int>(v * kHistogramBins / 256.0f), 0, kHistogramBins - 1); }

// The exemplar ids the constrained orientations use.
bool used(const Level& L, int e) {
  for (int a = 0; a < 3; ++a)
    if (L.exemplarId(a) == e) return true;
  return false;
}

// The active voxels of `band` given the histogram of the sorted `target`; the change
// (matched - band) is added to `delta`. Each value's rank is read from a histogram of
// kBins bins over [-256, 256] (a band of 8-bit values lies inside it), interpolated
// linearly within its bin (monotone), and mapped to the target's quantile at that rank.
// The counts are integers summed over fixed chunks, so the result does not depend on
// the thread count.
void matchBand(const Level& L, const std::vector<float>& band, const std::vector<float>& target,
               std::vector<float>& delta) {
  constexpr int kBins = 16384;
  constexpr double kLo = -256.0, kScale = kBins / 512.0;
  const std::size_t V = band.size();
  if (target.empty() || V == 0) return;
  auto pos = [&](float x) { return std::clamp((x - kLo) * kScale, 0.0, kBins - 1e-9); };
  const std::size_t chunks = std::min<std::size_t>(16, (V + 65535) / 65536);
  std::vector<std::vector<std::uint32_t>> partial(chunks, std::vector<std::uint32_t>(kBins, 0));
  parallelForDynamic(static_cast<std::int64_t>(chunks), 1, [&](std::int64_t c) {
    std::vector<std::uint32_t>& h = partial[c];
    for (std::size_t v = V * c / chunks, end = V * (c + 1) / chunks; v < end; ++v)
      if (L.isActive(v)) ++h[static_cast<int>(pos(band[v]))];
  });
  std::vector<double> hist(kBins, 0.0), cum(kBins + 1, 0.0);
  for (const auto& h : partial)
    for (int b = 0; b < kBins; ++b) hist[b] += h[b];
  for (int b = 0; b < kBins; ++b) cum[b + 1] = cum[b] + hist[b];
  const double total = cum[kBins];
  if (total <= 0) return;
  const double T = static_cast<double>(target.size());
  parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t v) {
    if (!L.isActive(v)) return;
    const double p = pos(band[v]);
    const int b = static_cast<int>(p);
    const double rank = (cum[b] + (p - b) * hist[b]) / total;
    const double t = std::clamp(rank * T - 0.5, 0.0, T - 1);
    const std::size_t i0 = static_cast<std::size_t>(t), i1 = std::min<std::size_t>(i0 + 1, target.size() - 1);
    const double fr = t - i0;
    delta[v] += static_cast<float>(target[i0] * (1 - fr) + target[i1] * fr) - band[v];
  });
}

}  // namespace

HistogramFactors histogramFactors(const Level& L) {
  const int B = kHistogramBins, cc = L.colourC;
  const int nE = L.ex->distinctCount();
  HistogramFactors factors(nE);
  // Solid colour histogram over active voxels (counts are order independent).
  std::vector<double> hs(static_cast<std::size_t>(B) * cc, 0.0);
  std::size_t nvox = 0;
  const std::size_t V = L.val.size() / L.C;
  for (std::size_t v = 0; v < V; ++v) {
    if (!L.isActive(v)) continue;
    for (int ch = 0; ch < cc; ++ch) hs[ch * B + bin(L.val[v * L.C + ch])] += 1;
    ++nvox;
  }
  for (double& h : hs) h /= std::max<std::size_t>(1, nvox);
  for (int e = 0; e < nE; ++e) {
    const ExemplarLevel& E = L.ex->level(e, L.level);
    const int W = E.image.width, H = E.image.height, N = L.o->taps, h = L.half();
    const std::size_t P = static_cast<std::size_t>(W) * H;
    std::vector<double> he(static_cast<std::size_t>(B) * cc, 0.0);
    for (std::size_t px = 0; px < P; ++px)
      for (int ch = 0; ch < cc; ++ch) he[ch * B + bin(E.image.v[px * E.image.channels + ch])] += 1.0 / P;
    // Index histogram: coverage of each exemplar pixel by the matched windows (all axes
    // that use this exemplar) against the coverage by uniformly used anchors.
    std::vector<double> us(P, 0.0), ue(P, 0.0);
    double totalS = 0, totalE = 0;
    for (int id = 0; id < static_cast<int>(E.anchorPixel.size()); ++id) {
      int x0 = E.anchorX(id) - h, y0 = E.anchorY(id) - h;
      for (int b = 0; b < N; ++b)
        for (int t = 0; t < N; ++t) ue[static_cast<std::size_t>(y0 + b) * W + x0 + t] += 1;
    }
    totalE = double(E.anchorPixel.size()) * N * N;
    for (int a = 0; a < 3; ++a) {
      if (L.exemplarId(a) != e) continue;
      for (int m : L.match[a]) {
        if (m < 0) continue;
        int x0 = E.anchorX(m) - h, y0 = E.anchorY(m) - h;
        for (int b = 0; b < N; ++b)
          for (int t = 0; t < N; ++t) us[static_cast<std::size_t>(y0 + b) * W + x0 + t] += 1;
        totalS += N * N;
      }
    }
    std::vector<float>& f = factors[e];
    f.assign(P, 1.f);
    for (std::size_t px = 0; px < P; ++px) {
      double excess = 0;
      if (nvox > 0) {
        double ex = 0;
        for (int ch = 0; ch < cc; ++ch) {
          int bb = bin(E.image.v[px * E.image.channels + ch]);
          double hev = he[ch * B + bb];
          if (hev > 0) ex += std::max(0.0, hs[ch * B + bb] / hev - 1.0);
        }
        excess += kColourHistogramWeight * ex;
      }
      if (totalS > 0 && ue[px] > 0)
        excess += kIndexHistogramWeight * std::max(0.0, (us[px] / totalS) / (ue[px] / totalE) - 1.0);
      f[px] = static_cast<float>(1.0 / (1.0 + excess));
    }
  }
  return factors;
}

void histogramTransfer(Level& L) {
  // Target: all pixels of the used exemplars at this level (pooled).
  const int cc = L.colourC;
  const std::size_t V = L.val.size() / L.C;
  constexpr int kBins = 4096;
  for (int ch = 0; ch < cc; ++ch) {
    std::vector<float> target;
    for (int a = 0; a < 3; ++a) {
      if (L.exemplarId(a) < 0) continue;
      const ExemplarLevel& E = L.exemplar(a);
      for (std::size_t px = 0; px < E.image.v.size() / E.image.channels; ++px)
        target.push_back(E.image.v[px * E.image.channels + ch]);
    }
    std::sort(target.begin(), target.end());
    std::vector<double> hist(kBins, 0.0);
    auto fb = [&](float v) { return std::clamp(v / 256.0 * kBins, 0.0, kBins - 1e-6); };
    std::size_t total = 0;
    for (std::size_t v = 0; v < V; ++v) {
      if (!L.isActive(v)) continue;
      hist[static_cast<int>(fb(L.val[v * L.C + ch]))] += 1;
      ++total;
    }
    if (total == 0) continue;
    std::vector<double> cum(kBins + 1, 0.0);
    for (int b = 0; b < kBins; ++b) cum[b + 1] = cum[b] + hist[b];
    const double T = static_cast<double>(target.size());
    parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t v) {
      if (!L.isActive(v)) return;
      float& x = L.val[v * L.C + ch];
      // Voxels within one (1/16 grey level) bin are ordered at random (keyed on the
      // voxel), so that a spike of equal values is spread over the exemplar's quantiles.
      int b = static_cast<int>(fb(x));
      double rank = (cum[b] + uniform01(L.o->seed, 0x7a11ULL, L.level, ch, v) * hist[b]) / total;  // in [0, 1]
      double t = std::clamp(rank * T - 0.5, 0.0, T - 1);
      std::size_t i0 = static_cast<std::size_t>(t);
      std::size_t i1 = std::min<std::size_t>(i0 + 1, target.size() - 1);
      double fr = t - i0;
      x = static_cast<float>(target[i0] * (1 - fr) + target[i1] * fr);
    });
  }
}

const std::vector<float>& BandTransfer::target(const Level& L, int ch, int band) {
  const int key = (L.level * 8 + ch) * 8 + band;
  if (auto it = targets_.find(key); it != targets_.end()) return it->second;
  std::vector<float>& t = targets_[key];
  for (int e = 0; e < L.ex->distinctCount(); ++e) {
    if (!used(L, e)) continue;
    FloatImage I = L.ex->level(e, L.level).image;
    for (int b = 0; b < band; ++b) I = binomialBlur(I, 1 << b);
    const FloatImage B = binomialBlur(I, 1 << band);
    for (int y = 0; y < I.height; ++y)
      for (int x = 0; x < I.width; ++x) t.push_back(I.at(x, y, ch) - B.at(x, y, ch));
  }
  std::sort(t.begin(), t.end());
  return t;
}

void BandTransfer::apply(Level& L) {
  const int cc = L.colourC, C = L.C;
  const Index3 n = L.d;
  const std::size_t V = L.voxelCount();
  const float* k = kBinomial5;
  // One pass of the binomial along axis d, taps dl apart (rows of x are contiguous).
  auto pass = [&](const std::vector<float>& src, std::vector<float>& dst, int d, int dl) {
    parallelFor(static_cast<std::int64_t>(n[1]) * n[2], [&](std::int64_t row) {
      const int y = static_cast<int>(row % n[1]), z = static_cast<int>(row / n[1]);
      float* o = dst.data() + L.lin(0, y, z);
      if (d == 0) {
        const float* r = src.data() + L.lin(0, y, z);
        for (int x = 0; x < n[0]; ++x) {
          float acc = 0;
          if (x >= 2 * dl && x + 2 * dl < n[0]) {
            for (int t = -2; t <= 2; ++t) acc += k[t + 2] * r[x + t * dl];
          } else {
            for (int t = -2; t <= 2; ++t) acc += k[t + 2] * r[L.wrapOrClamp(x + t * dl, 0)];
          }
          o[x] = acc;
        }
      } else {
        const float* r[5];
        for (int t = -2; t <= 2; ++t)
          r[t + 2] = src.data() + (d == 1 ? L.lin(0, L.wrapOrClamp(y + t * dl, 1), z)
                                          : L.lin(0, y, L.wrapOrClamp(z + t * dl, 2)));
        for (int x = 0; x < n[0]; ++x)
          o[x] = k[0] * r[0][x] + k[1] * r[1][x] + k[2] * r[2][x] + k[3] * r[3][x] + k[4] * r[4][x];
      }
    });
  };
  // Four solid-sized buffers (the channel's values stay in L.val until the end).
  std::vector<float> cur(V), next(V), tmp(V), delta(V);
  for (int ch = 0; ch < cc; ++ch) {
    parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t v) { delta[v] = 0; });
    int axes = 0;
    for (int ax = 0; ax < 3; ++ax) {
      if (L.exemplarId(ax) < 0) continue;
      ++axes;
      // The two in-plane axes of the slices normal to ax.
      const int d0 = ax == 0 ? 1 : 0, d1 = ax == 2 ? 1 : 2;
      parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t v) { cur[v] = L.val[v * C + ch]; });
      for (int bnd = 0; bnd < kBands; ++bnd) {
        pass(cur, tmp, d0, 1 << bnd);
        pass(tmp, next, d1, 1 << bnd);
        parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t v) { cur[v] -= next[v]; });  // band bnd
        matchBand(L, cur, target(L, ch, bnd), delta);
        std::swap(cur, next);
      }
    }
    if (axes == 0) continue;
    const float inv = 1.0f / static_cast<float>(axes);
    parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t v) {
      if (L.isActive(v)) L.val[v * C + ch] += delta[v] * inv;
    });
  }
}

}  // namespace anatex::synth::engine
