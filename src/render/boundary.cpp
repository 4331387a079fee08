#include "anatex/render/boundary.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "anatex/coords/distance_map.h"
#include "anatex/core/error.h"
#include "anatex/core/parallel.h"

namespace anatex {

void BoundaryOptions::validate() const {
  if (!(sigmaVoxels >= 0.5 && sigmaVoxels <= 3))
    fail("boundary.sigmaVoxels: must be in [0.5, 3] voxels (got {})", sigmaVoxels);
  if (iterations < 0 || iterations > 200) fail("boundary.iterations: must be in 0..200 (got {})", iterations);
  if (!(marginVoxels >= 0 && marginVoxels <= 0.25))
    fail("boundary.marginVoxels: must be in [0, 0.25] voxels (got {})", marginVoxels);
  if (!(bandVoxels >= 1 && bandVoxels <= 16)) fail("boundary.bandVoxels: must be in [1, 16] voxels (got {})", bandVoxels);
}

double boundaryPeakBytes(double voxels) { return 40.0 * voxels; }

namespace {

// A box of voxels [lo, hi) of a grid, with its own linear index.
struct Box {
  int lo[3], n[3];
  std::size_t count() const { return static_cast<std::size_t>(n[0]) * n[1] * n[2]; }
  std::size_t linear(int i, int j, int k) const {
    return (static_cast<std::size_t>(k) * n[1] + j) * n[0] + i;
  }
};

// One separable pass of the 1-D kernel w (radius r) along `axis` of the box field a -> b,
// the box's values beyond its faces taken from the nearest face voxel (clamped).
void convolveAxis(const Box& B, int axis, const std::vector<float>& w, const std::vector<float>& a,
                  std::vector<float>& b) {
  const int r = static_cast<int>(w.size() / 2);
  const int n = B.n[axis];
  const std::size_t stride = axis == 0 ? 1 : axis == 1 ? static_cast<std::size_t>(B.n[0])
                                                       : static_cast<std::size_t>(B.n[0]) * B.n[1];
  const int o1 = axis == 0 ? 1 : 0, o2 = axis == 2 ? 1 : 2;  // the other two axes
  parallelFor(static_cast<std::int64_t>(B.n[o1]) * B.n[o2], [&](std::int64_t line) {
    int c1 = static_cast<int>(line % B.n[o1]), c2 = static_cast<int>(line / B.n[o1]);
    int idx[3];
    idx[axis] = 0;
    idx[o1] = c1;
    idx[o2] = c2;
    const std::size_t base = B.linear(idx[0], idx[1], idx[2]);
    for (int c = 0; c < n; ++c) {
      float s = 0;
      for (int d = -r; d <= r; ++d) {
        int cc = std::clamp(c + d, 0, n - 1);
        s += w[d + r] * a[base + static_cast<std::size_t>(cc) * stride];
      }
      b[base + static_cast<std::size_t>(c) * stride] = s;
    }
  });
}

// out = the 7-point Laplacian of a (voxel units), the box's faces clamped.
void laplacian(const Box& B, const std::vector<float>& a, std::vector<float>& out) {
  parallelFor(B.n[2], [&](std::int64_t kk) {
    const int k = static_cast<int>(kk);
    const int km = std::max(k - 1, 0), kp = std::min(k + 1, B.n[2] - 1);
    for (int j = 0; j < B.n[1]; ++j) {
      const int jm = std::max(j - 1, 0), jp = std::min(j + 1, B.n[1] - 1);
      for (int i = 0; i < B.n[0]; ++i) {
        const int im = std::max(i - 1, 0), ip = std::min(i + 1, B.n[0] - 1);
        out[B.linear(i, j, k)] = a[B.linear(im, j, k)] + a[B.linear(ip, j, k)] + a[B.linear(i, jm, k)] +
                                 a[B.linear(i, jp, k)] + a[B.linear(i, j, km)] + a[B.linear(i, j, kp)] -
                                 6 * a[B.linear(i, j, k)];
      }
    }
  });
}

}  // namespace

Volume<float> smoothBoundary(const MaskVolume& mask, const BoundaryOptions& o, const Progress& progress) {
  o.validate();
  const Grid& g = mask.grid;
  const double hMean = g.spacing.mean(), hMin = g.spacing.minCoeff();
  Volume<float> phi(g, 0.f);
  // 1. phi0 from the two distance maps.
  {
    MaskVolume outside(g);
    bool anyInside = false;
    for (std::size_t q = 0; q < mask.size(); ++q) {
      outside[q] = mask[q] ? 0 : 1;
      anyInside = anyInside || mask[q];
    }
    const Volume<float> dOut = distanceToSeeds(outside, true);
    const Volume<float> dIn = anyInside ? distanceToSeeds(mask, false) : Volume<float>(g, 0.f);
    const float far = static_cast<float>(Vec3(g.size[0] * g.spacing[0], g.size[1] * g.spacing[1], g.size[2] * g.spacing[2]).norm() + hMean);
    for (std::size_t q = 0; q < mask.size(); ++q) {
      if (mask[q]) phi[q] = -static_cast<float>(dOut[q] - 0.5 * hMean);
      else phi[q] = anyInside ? static_cast<float>(std::min<double>(dIn[q], far) - 0.5 * hMean) : far;
    }
  }
  progress.update("boundary", 0.2);
  if (o.iterations == 0) return phi;

  // 2. The box where phi may change: voxels with |phi0| < band, grown by the filter's reach.
  const double band = o.bandVoxels * hMin, margin = o.marginVoxels * hMin;
  const int radius = static_cast<int>(std::ceil(3 * o.sigmaVoxels)) + 1;
  int lo[3] = {g.size[0], g.size[1], g.size[2]}, hi[3] = {-1, -1, -1};
  for (std::size_t q = 0; q < phi.size(); ++q)
    if (std::abs(phi[q]) < band) {
      auto [i, j, k] = g.unlinear(q);
      const int ijk[3] = {i, j, k};
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], ijk[a]);
        hi[a] = std::max(hi[a], ijk[a]);
      }
    }
  if (hi[0] < 0) return phi;  // no voxel near the surface
  Box B;
  for (int a = 0; a < 3; ++a) {
    B.lo[a] = std::max(0, lo[a] - radius);
    B.n[a] = std::min(g.size[a] - 1, hi[a] + radius) - B.lo[a] + 1;
  }
  const std::size_t nb = B.count();
  std::vector<float> phi0(nb), lower(nb), upper(nb), cur(nb), tmp(nb), smooth(nb), lap(nb), lap2(nb);
  parallelFor(B.n[2], [&](std::int64_t kk) {
    const int k = static_cast<int>(kk);
    for (int j = 0; j < B.n[1]; ++j)
      for (int i = 0; i < B.n[0]; ++i) {
        const std::size_t q = g.linear(B.lo[0] + i, B.lo[1] + j, B.lo[2] + k), b = B.linear(i, j, k);
        const float p0 = phi[q];
        phi0[b] = cur[b] = p0;
        if (std::abs(p0) >= band) {
          lower[b] = upper[b] = p0;
        } else if (mask[q]) {
          lower[b] = static_cast<float>(p0 - band);
          upper[b] = static_cast<float>(std::min(p0 + band, -margin));
        } else {
          lower[b] = static_cast<float>(std::max(p0 - band, margin));
          upper[b] = static_cast<float>(p0 + band);
        }
      }
  });
  // The Gaussian of sigma voxels, normalised.
  std::vector<float> w(2 * static_cast<std::size_t>(radius) + 1);
  double wsum = 0;
  for (int d = -radius; d <= radius; ++d) wsum += std::exp(-0.5 * d * d / (o.sigmaVoxels * o.sigmaVoxels));
  for (int d = -radius; d <= radius; ++d)
    w[d + radius] = static_cast<float>(std::exp(-0.5 * d * d / (o.sigmaVoxels * o.sigmaVoxels)) / wsum);
  const float corr = static_cast<float>(0.5 * o.sigmaVoxels * o.sigmaVoxels);

  for (int it = 0; it < o.iterations; ++it) {
    // smooth = G cur (three passes: cur -> tmp -> smooth -> tmp ... ending in smooth)
    convolveAxis(B, 0, w, cur, tmp);
    convolveAxis(B, 1, w, tmp, smooth);
    convolveAxis(B, 2, w, smooth, tmp);
    std::swap(tmp, smooth);
    // lap = L smooth, lap2 = L lap (clamped faces)
    laplacian(B, smooth, lap);
    laplacian(B, lap, lap2);
    parallelFor(static_cast<std::int64_t>(nb), [&](std::int64_t qq) {
      const std::size_t b = static_cast<std::size_t>(qq);
      float v = smooth[b] - corr * lap[b];
      v += 0.5f * corr * corr * lap2[b];
      cur[b] = std::clamp(v, lower[b], upper[b]);
    });
    progress.update("boundary", 0.2 + 0.8 * (it + 1) / o.iterations);
  }
  // 3. B-spline coefficients: phi - Laplacian(phi) / 6, so that the cubic B-spline
  // (whose value at a node is (c[-1] + 4 c[0] + c[1]) / 6 per axis) reproduces phi at the
  // voxel centres to second order instead of smoothing it once more.
  laplacian(B, cur, lap);
  parallelFor(B.n[2], [&](std::int64_t kk) {
    const int k = static_cast<int>(kk);
    for (int j = 0; j < B.n[1]; ++j)
      for (int i = 0; i < B.n[0]; ++i) {
        const std::size_t b = B.linear(i, j, k);
        phi[g.linear(B.lo[0] + i, B.lo[1] + j, B.lo[2] + k)] = cur[b] - lap[b] / 6.f;
      }
  });
  return phi;
}

}  // namespace anatex
