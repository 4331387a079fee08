#include "anatex/synth/engine/level.h"

#include <algorithm>
#include <cmath>

#include "anatex/core/parallel.h"
#include "anatex/core/random.h"

namespace anatex::synth::engine {

Index3 Level::unslot(int a, int s) const {
  const int hp = slotsAlong(kSlicePlane[a][0]), hq = slotsAlong(kSlicePlane[a][1]);
  Index3 c{};
  const int ip = s % hp;
  s /= hp;
  const int iq = s % hq;
  c[a] = s / hq;
  c[kSlicePlane[a][0]] = kStep * ip;
  c[kSlicePlane[a][1]] = kStep * iq;
  return c;
}

bool Level::isCentre(int a, const Index3& c) const {
  if (!o->axes[a]) return false;
  if (!inPlaneRange(c[kSlicePlane[a][0]], kSlicePlane[a][0]) || !inPlaneRange(c[kSlicePlane[a][1]], kSlicePlane[a][1]))
    return false;
  if (!active.empty() && !active[lin(c[0], c[1], c[2])]) return false;
  return true;
}

std::size_t Level::finestVoxel(const Index3& c) const {
  const int s = shift;
  const Index3 n = o->solidDims();
  return (static_cast<std::size_t>(std::min(c[2] << s, n[2] - 1)) * n[1] + std::min(c[1] << s, n[1] - 1)) * n[0] +
         std::min(c[0] << s, n[0] - 1);
}

const float* Level::frameFor(int a, const Index3& c, float* buf) const {
  if (g->frames) return g->frames->data[finestVoxel(c)].data();
  if (!g->projectedDirection) return nullptr;
  const Vec3f& dir = g->projectedDirection->data[finestVoxel(c)];
  const int p = kSlicePlane[a][0], q = kSlicePlane[a][1];
  float cp = dir[p], cq = dir[q];
  const float len = std::sqrt(cp * cp + cq * cq);
  if (len < 0.1f) {
    cp = 1;
    cq = 0;
  } else {
    cp /= len;
    cq /= len;
  }
  for (int i = 0; i < 9; ++i) buf[i] = 0;
  buf[a * 3 + a] = 1;
  buf[p * 3 + p] = cp;  // column p: cos e_p + sin e_q
  buf[p * 3 + q] = cq;
  buf[q * 3 + p] = -cq;  // column q: -sin e_p + cos e_q
  buf[q * 3 + q] = cp;
  return buf;
}

void Level::gather(int a, const Index3& c, float* out) const {
  const int N = o->taps, h = half(), p = kSlicePlane[a][0], q = kSlicePlane[a][1];
  float buf[9];
  const float* M = frameFor(a, c, buf);
  if (!M) {
    // Axis-aligned: the window's voxel offsets are (wrapped or clamped) column offsets
    // along p plus row offsets along q, computed once per window (taps <= 32, validate()).
    const std::size_t stride[3] = {1, static_cast<std::size_t>(d[0]), static_cast<std::size_t>(d[0]) * d[1]};
    std::size_t colOff[32], rowOff[32];
    for (int t = 0; t < N; ++t) colOff[t] = static_cast<std::size_t>(wrapOrClamp(c[p] + t - h, p)) * stride[p];
    for (int b = 0; b < N; ++b) rowOff[b] = static_cast<std::size_t>(wrapOrClamp(c[q] + b - h, q)) * stride[q];
    const std::size_t base = static_cast<std::size_t>(c[a]) * stride[a];
    const float* v = val.data();
    for (int b = 0; b < N; ++b)
      for (int t = 0; t < N; ++t) {
        const float* src = v + (base + rowOff[b] + colOff[t]) * C;
        for (int ch = 0; ch < C; ++ch) *out++ = src[ch];
      }
    return;
  }
  const Index3 n = d;
  const std::size_t sy = static_cast<std::size_t>(n[0]), sz = static_cast<std::size_t>(n[0]) * n[1];
  const float* v = val.data();
  for (int b = 0; b < N; ++b)
    for (int t = 0; t < N; ++t) {
      const float du = static_cast<float>(t - h), dv = static_cast<float>(b - h);
      const float x = c[0] + M[p * 3 + 0] * du + M[q * 3 + 0] * dv, y = c[1] + M[p * 3 + 1] * du + M[q * 3 + 1] * dv,
                  z = c[2] + M[p * 3 + 2] * du + M[q * 3 + 2] * dv;
      const float fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
      const int ix = static_cast<int>(fx), iy = static_cast<int>(fy), iz = static_cast<int>(fz);
      if (ix >= 0 && iy >= 0 && iz >= 0 && ix + 1 < n[0] && iy + 1 < n[1] && iz + 1 < n[2]) {
        // interior: the eight corners directly
        const float ax = x - fx, ay = y - fy, az = z - fz;
        const float w00 = (1 - ay) * (1 - az), w10 = ay * (1 - az), w01 = (1 - ay) * az, w11 = ay * az;
        const float* v0 = v + ((iz * sz) + iy * sy + ix) * C;
        const float* v1 = v0 + sy * C;
        const float* v2 = v0 + sz * C;
        const float* v3 = v2 + sy * C;
        for (int ch = 0; ch < C; ++ch)
          out[ch] = (1 - ax) * (w00 * v0[ch] + w10 * v1[ch] + w01 * v2[ch] + w11 * v3[ch]) +
                    ax * (w00 * v0[C + ch] + w10 * v1[C + ch] + w01 * v2[C + ch] + w11 * v3[C + ch]);
      } else {
        const double pos[3] = {x, y, z};
        sampleTrilinear(v, d.data(), C, o->periodic, pos, out);
      }
      out += C;
    }
}

std::array<double, 3> Level::modelPixels(const Index3& c) const {
  const Vec3f& m = g->modelCoords->data[finestVoxel(c)];
  // a whole-pixel offset per coordinate from the seed (the same at every level), so
  // that different seeds give independent textures and the same seed corresponding ones
  const double f = 1 << shift;
  std::array<double, 3> out;
  for (int i = 0; i < 3; ++i)
    out[i] = (m[i] * g->modelScale[i] +
              static_cast<double>(uniformInt(1 << 12, o->seed, 0x0ff5e7ULL, i) << (o->levels - 1))) / f;
  return out;
}

std::uint64_t Level::modelCell(const Index3& c) const {
  auto m = modelPixels(c);
  std::uint64_t k = 0x6d6f64656cULL;
  for (double x : m) k = hashKeys(k, static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(x))));
  return k;
}

int Level::mappedAnchor(int a, const Index3& c) const {
  const ExemplarLevel& E = exemplar(a);
  auto m = modelPixels(c);
  const int nA = static_cast<int>(E.anchorPixel.size());
  const int loX = E.anchorX(0), loY = E.anchorY(0), hiX = E.anchorX(nA - 1), hiY = E.anchorY(nA - 1);
  auto wrap = [](double x, int lo, int hi) {  // periodic over [lo, hi]
    const int w = hi - lo + 1;
    long t = std::lround(std::floor(x));
    return lo + static_cast<int>(((t % w) + w) % w);
  };
  int id = E.anchorAt(wrap(m[g->modelAxes[a][0]], loX, hiX), wrap(m[g->modelAxes[a][1]], loY, hiY));
  return id >= 0 ? id : 0;
}

bool Level::allowed(int a, const Index3& c, int anchor) const {
  const ExemplarLevel& E = exemplar(a);
  if (g->transitionValue) {
    float st = g->transitionValue->data[finestVoxel(c)];
    float et = E.transition[E.anchorPixel[anchor]];
    if (!(std::abs(st - et) < g->transitionThreshold)) return false;
  }
  if (g->candidateAllowed) {
    const int s = shift;
    if (!g->candidateAllowed(finestVoxel(c), a, E.anchorX(anchor) << s, E.anchorY(anchor) << s)) return false;
  }
  return true;
}

namespace {

// The guidance mask at this level (a voxel is active when any of its finest voxels is in
// the mask), dilated by taps/2 (separable box max), so the mask's neighbourhoods are
// synthesised too.
void buildActive(Level& L) {
  L.active.clear();
  if (!L.g->mask) return;
  const Index3 n = L.d;
  const int f = 1 << L.shift;
  const Index3 N = L.o->solidDims();
  std::vector<std::uint8_t> act(L.voxelCount(), 0);
  parallelFor(n[2], [&](std::int64_t z) {
    for (int y = 0; y < n[1]; ++y)
      for (int x = 0; x < n[0]; ++x) {
        bool any = false;
        for (int zz = int(z) * f; zz < std::min(N[2], int(z + 1) * f) && !any; ++zz)
          for (int yy = y * f; yy < std::min(N[1], (y + 1) * f) && !any; ++yy)
            for (int xx = x * f; xx < std::min(N[0], (x + 1) * f) && !any; ++xx)
              any = L.g->mask->data[(static_cast<std::size_t>(zz) * N[1] + yy) * N[0] + xx] != 0;
        act[L.lin(x, y, int(z))] = any;
      }
  });
  const int r = L.half();
  for (int d = 0; d < 3; ++d) {
    std::vector<std::uint8_t> tmp(act.size(), 0);
    const int d1 = (d + 1) % 3, d2 = (d + 2) % 3, nd = n[d];
    parallelFor(static_cast<std::int64_t>(n[d1]) * n[d2], [&](std::int64_t line) {
      int u = static_cast<int>(line % n[d1]), w2 = static_cast<int>(line / n[d1]);
      for (int t = 0; t < nd; ++t) {
        std::uint8_t any = 0;
        for (int k = -r; k <= r && !any; ++k) {
          int tt = t + k;
          if (L.o->periodic) tt = ((tt % nd) + nd) % nd;
          else if (tt < 0 || tt >= nd) continue;
          Index3 c{};
          c[d] = tt;
          c[(d + 1) % 3] = u;
          c[(d + 2) % 3] = w2;
          any = act[L.lin(c[0], c[1], c[2])];
        }
        Index3 c{};
        c[d] = t;
        c[(d + 1) % 3] = u;
        c[(d + 2) % 3] = w2;
        tmp[L.lin(c[0], c[1], c[2])] = any;
      }
    });
    act = std::move(tmp);
  }
  L.active = std::move(act);
}

// The first constrained orientation of z, y, x (whose exemplar starts the values).
int firstAxis(const SynthOptions& o) { return o.axes[2] ? 2 : (o.axes[1] ? 1 : 0); }

void randomInit(Level& L) {
  const int C = L.C;
  L.val.assign(L.voxelCount() * C, 0.f);
  const int a0 = firstAxis(*L.o);
  const ExemplarLevel& E = L.exemplar(a0);
  const std::uint64_t P = static_cast<std::uint64_t>(E.image.width) * E.image.height;
  const int W = E.image.width, H = E.image.height;
  parallelFor(static_cast<std::int64_t>(L.voxelCount()), [&](std::int64_t v) {
    std::uint64_t px;
    if (L.g->modelCoords) {  // the exemplar mapped through the model coordinates
      const Index3 c{static_cast<int>(v % L.d[0]), static_cast<int>((v / L.d[0]) % L.d[1]),
                     static_cast<int>(v / (static_cast<std::int64_t>(L.d[0]) * L.d[1]))};
      auto m = L.modelPixels(c);
      long x = std::lround(std::floor(m[L.g->modelAxes[a0][0]])), y = std::lround(std::floor(m[L.g->modelAxes[a0][1]]));
      px = static_cast<std::uint64_t>(((y % H) + H) % H) * W + static_cast<std::uint64_t>(((x % W) + W) % W);
    } else {
      px = uniformInt(P, L.o->seed, 0x1417ULL, L.level, v);
    }
    for (int ch = 0; ch < C; ++ch) L.val[v * C + ch] = E.image.v[px * C + ch];
  });
}

}  // namespace

Level makeLevel(const SynthOptions& o, const Guidance& g, const ExemplarSet& ex, int level) {
  Level L;
  L.o = &o;
  L.g = &g;
  L.ex = &ex;
  L.level = level;
  L.shift = o.levels - 1 - level;
  for (int d = 0; d < 3; ++d) L.d[d] = o.solidDims()[d] >> L.shift;
  L.C = ex.channels();
  L.colourC = ex.colourChannels();
  buildActive(L);
  randomInit(L);
  return L;
}

void randomMatches(Level& L) {
  for (int a = 0; a < 3; ++a) {
    L.match[a].assign(L.o->axes[a] ? L.slotsPerAxis(a) : 0, -1);
    L.dist2[a].assign(L.match[a].size(), 0.f);
    if (!L.o->axes[a]) continue;
    const int nA = static_cast<int>(L.exemplar(a).anchorPixel.size());
    parallelFor(static_cast<std::int64_t>(L.match[a].size()), [&](std::int64_t s) {
      const Index3 c = L.unslot(a, static_cast<int>(s));
      if (!L.isCentre(a, c)) return;
      L.match[a][s] = L.g->modelCoords ? L.mappedAnchor(a, c)
                                       : static_cast<int>(uniformInt(nA, L.o->seed, 0xa11ULL, L.level, a, s));
    });
  }
}

void upsampleValues(Level& L, const Level& coarse) {
  const int C = L.C;
  const Index3 n = L.d, nc = coarse.d;
  const bool periodic = L.o->periodic;
  auto cw = [&](int c, int d) { return periodic ? ((c % nc[d]) + nc[d]) % nc[d] : std::clamp(c, 0, nc[d] - 1); };
  parallelFor(static_cast<std::int64_t>(n[1]) * n[2], [&](std::int64_t row) {
    const int y = static_cast<int>(row % n[1]), z = static_cast<int>(row / n[1]);
    for (int x = 0; x < n[0]; ++x) {
      const std::size_t lv = L.lin(x, y, z);
      if (!L.isActive(lv)) continue;
      const double p[3] = {(x + 0.5) / 2 - 0.5, (y + 0.5) / 2 - 0.5, (z + 0.5) / 2 - 0.5};
      int i0[3];
      double f[3];
      for (int d = 0; d < 3; ++d) {
        i0[d] = static_cast<int>(std::floor(p[d]));
        f[d] = p[d] - i0[d];
      }
      float* dst = &L.val[lv * C];
      for (int ch = 0; ch < C; ++ch) dst[ch] = 0;
      for (int k = 0; k < 8; ++k) {
        double w = ((k & 1) ? f[0] : 1 - f[0]) * ((k & 2) ? f[1] : 1 - f[1]) * ((k & 4) ? f[2] : 1 - f[2]);
        const int cx = cw(i0[0] + (k & 1), 0), cy = cw(i0[1] + ((k >> 1) & 1), 1), cz = cw(i0[2] + ((k >> 2) & 1), 2);
        const float* src = &coarse.val[((static_cast<std::size_t>(cz) * nc[1] + cy) * nc[0] + cx) * C];
        for (int ch = 0; ch < C; ++ch) dst[ch] += static_cast<float>(w * src[ch]);
      }
    }
  });
}

void upsampleMatches(Level& L, const Level& coarse) {
  const Index3 nc = coarse.d;
  const SynthOptions& o = *L.o;
  for (int a = 0; a < 3; ++a) {
    L.match[a].assign(o.axes[a] ? L.slotsPerAxis(a) : 0, -1);
    L.dist2[a].assign(L.match[a].size(), 0.f);
    if (!o.axes[a]) continue;
    const ExemplarLevel& E = L.exemplar(a);
    const ExemplarLevel& Ec = coarse.exemplar(a);
    const int p = kSlicePlane[a][0], q = kSlicePlane[a][1], hpc = (nc[p] + kStep - 1) / kStep,
              hqc = (nc[q] + kStep - 1) / kStep;
    const int nA = static_cast<int>(E.anchorPixel.size());
    const int loX = E.anchorX(0), loY = E.anchorY(0), hiX = E.anchorX(nA - 1), hiY = E.anchorY(nA - 1);
    parallelFor(static_cast<std::int64_t>(L.match[a].size()), [&](std::int64_t s) {
      Index3 c = L.unslot(a, static_cast<int>(s));
      if (!L.isCentre(a, c)) return;
      Index3 cc{c[0] / 2, c[1] / 2, c[2] / 2};
      Index3 pc = cc;
      pc[p] = cc[p] / kStep * kStep;
      pc[q] = cc[q] / kStep * kStep;
      if (!o.periodic) {  // bounded coarse centres live in [h, nc - taps + h]
        const int lo = (L.half() + kStep - 1) / kStep * kStep;
        pc[p] = std::clamp(pc[p], lo, (nc[p] - o.taps + L.half()) / kStep * kStep);
        pc[q] = std::clamp(pc[q], lo, (nc[q] - o.taps + L.half()) / kStep * kStep);
      }
      const int dp = cc[p] - pc[p], dq = cc[q] - pc[q];
      const int cs = (pc[a] * hqc + pc[q] / kStep) * hpc + pc[p] / kStep;
      const int m = coarse.match[a][cs];
      int id;
      if (m >= 0) {
        int X = 2 * (Ec.anchorX(m) + dp), Y = 2 * (Ec.anchorY(m) + dq);
        X = std::clamp(X, loX, hiX);
        Y = std::clamp(Y, loY, hiY);
        id = E.anchorAt(X, Y);
      } else {
        id = static_cast<int>(uniformInt(nA, o.seed, 0xa12ULL, L.level, a, s));
      }
      L.match[a][s] = id;
    });
  }
}

void computeCoverage(const Level& L, std::array<double, 3>& coverage, std::array<double, 3>& maxUse) {
  const int N = L.o->taps, h = L.half();
  for (int a = 0; a < 3; ++a) {
    if (!L.o->axes[a]) continue;
    const ExemplarLevel& E = L.exemplar(a);
    std::vector<double> use(static_cast<std::size_t>(E.image.width) * E.image.height, 0.0);
    double total = 0;
    for (int m : L.match[a]) {
      if (m < 0) continue;
      for (int b = 0; b < N; ++b)
        for (int t = 0; t < N; ++t)
          use[static_cast<std::size_t>(E.anchorY(m) - h + b) * E.image.width + E.anchorX(m) - h + t] += 1;
      total += N * N;
    }
    std::size_t used = 0;
    double mx = 0;
    for (double u : use) {
      used += u > 0;
      mx = std::max(mx, u);
    }
    coverage[a] = double(used) / use.size();
    maxUse[a] = total > 0 ? mx / (total / use.size()) : 0;
  }
}

}  // namespace anatex::synth::engine
