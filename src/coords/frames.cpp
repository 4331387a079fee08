#include "anatex/coords/frames.h"

#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"

namespace anatex {

void FrameOptions::validate() const {
  if (smoothingIterations < 0 || smoothingIterations > 1000)
    fail("--smoothing: must be in [0, 1000] iterations (got {})", smoothingIterations);
}

namespace {

const int kDi[6] = {-1, 1, 0, 0, 0, 0}, kDj[6] = {0, 0, -1, 1, 0, 0}, kDk[6] = {0, 0, 0, 0, -1, 1};

// Gradient of channel c of x2u at (i, j, k), in voxel-index units.
Vec3 indexGradient(const CoordinateField& F, int i, int j, int k, int c) {
  const Grid& g = F.x2u.grid;
  Vec3 out;
  const int d[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  double centre = F.x2u.at(i, j, k)[c];
  for (int a = 0; a < 3; ++a) {
    int ip = i + d[a][0], jp = j + d[a][1], kp = k + d[a][2];
    int im = i - d[a][0], jm = j - d[a][1], km = k - d[a][2];
    bool hp = g.contains(ip, jp, kp) && F.mask.at(ip, jp, kp);
    bool hm = g.contains(im, jm, km) && F.mask.at(im, jm, km);
    if (hp && hm)
      out[a] = 0.5 * (F.x2u.at(ip, jp, kp)[c] - F.x2u.at(im, jm, km)[c]);
    else if (hp)
      out[a] = F.x2u.at(ip, jp, kp)[c] - centre;
    else if (hm)
      out[a] = centre - F.x2u.at(im, jm, km)[c];
    else
      out[a] = 0;
  }
  return out;
}

}  // namespace

Frames computeFrames(const CoordinateField& F, const FrameOptions& opt, const Progress& progress) {
  opt.validate();
  const Grid& g = F.x2u.grid;
  if (!sameGrid(g, F.mask.grid)) fail("frames: coordinate and mask volumes are on different grids");
  const std::size_t N = g.voxelCount();
  // d(value)/d(world) = M^{-T} d(value)/d(index), M = index-to-world matrix
  const Mat3 Minvt = g.indexToWorldMatrix().inverse().transpose();

  std::vector<std::size_t> voxels;
  for (std::size_t n = 0; n < N; ++n)
    if (F.mask[n]) voxels.push_back(n);
  const std::int64_t V = static_cast<std::int64_t>(voxels.size());
  std::vector<std::int64_t> slot(N, -1);
  for (std::int64_t q = 0; q < V; ++q) slot[voxels[q]] = q;

  std::vector<Vec3> gu(V), gv(V), gt(V), gtRaw(V);
  parallelFor(V, [&](std::int64_t q) {
    auto [i, j, k] = g.unlinear(voxels[q]);
    gu[q] = Minvt * indexGradient(F, i, j, k, 0);
    gv[q] = Minvt * indexGradient(F, i, j, k, 1);
    gt[q] = Minvt * indexGradient(F, i, j, k, 2);
    gtRaw[q] = gt[q];
  });
  progress.update("frames", 0.1);

  // neighbour lists inside the mask
  std::vector<std::array<std::int64_t, 6>> nb(V);
  parallelFor(V, [&](std::int64_t q) {
    auto [i, j, k] = g.unlinear(voxels[q]);
    for (int d = 0; d < 6; ++d) {
      int a = i + kDi[d], b = j + kDj[d], c = k + kDk[d];
      nb[q][d] = g.contains(a, b, c) ? slot[g.linear(a, b, c)] : -1;
    }
  });

  std::vector<Vec3> tu(V), tv(V), tt(V);
  for (int it = 0; it < opt.smoothingIterations; ++it) {
    parallelFor(V, [&](std::int64_t q) {
      Vec3 su = gu[q], sv = gv[q], st = gt[q];
      int count = 1;
      for (int d = 0; d < 6; ++d) {
        std::int64_t r = nb[q][d];
        if (r < 0) continue;
        su += gu[r];
        sv += gv[r];
        st += gt[r].dot(gt[q]) < 0 ? Vec3(-gt[r]) : gt[r];  // tau's gradient is an axis
        ++count;
      }
      tu[q] = su / count;
      tv[q] = sv / count;
      tt[q] = st / count;
    });
    gu.swap(tu);
    gv.swap(tv);
    gt.swap(tt);
    progress.update("frames", 0.1 + 0.7 * (it + 1) / std::max(1, opt.smoothingIterations));
  }

  Frames out;
  out.du = Volume<Vec3f>(g, Vec3f{0, 0, 0});
  out.dv = Volume<Vec3f>(g, Vec3f{0, 0, 0});
  out.dtau = Volume<Vec3f>(g, Vec3f{0, 0, 0});
  std::vector<std::uint8_t> ok(V, 0);
  parallelFor(V, [&](std::int64_t q) {
    auto [i, j, k] = g.unlinear(voxels[q]);
    (void)i;
    double nu = gu[q].norm();
    if (!(nu > 1e-6)) return;
    Vec3 du = gu[q] / nu;
    Vec3 t = gt[q] - gt[q].dot(du) * du;
    double nt = t.norm();
    if (!(nt > 1e-6)) return;
    t /= nt;
    if (t.dot(gtRaw[q]) < 0) t = -t;  // outwards, as tau grows
    Vec3 dv = t.cross(du);
    std::size_t n = voxels[q];
    out.du[n] = toVec3f(du);
    out.dv[n] = toVec3f(dv);
    out.dtau[n] = toVec3f(t);
    ok[q] = 1;
  });
  // fill degenerate voxels from defined neighbours, layer by layer (deterministic)
  std::vector<std::int64_t> pending;
  for (std::int64_t q = 0; q < V; ++q)
    if (!ok[q]) pending.push_back(q);
  out.degenerate = pending.size();
  while (!pending.empty()) {
    std::vector<std::int64_t> rest, filled, from;
    for (std::int64_t q : pending) {
      std::int64_t src = -1;
      for (int d = 0; d < 6; ++d)
        if (nb[q][d] >= 0 && ok[nb[q][d]]) {
          src = nb[q][d];
          break;
        }
      if (src >= 0) {
        filled.push_back(q);
        from.push_back(src);
      } else {
        rest.push_back(q);
      }
    }
    if (filled.empty()) break;  // an isolated component with no defined frame: left (0,0,0)
    for (std::size_t z = 0; z < filled.size(); ++z) {
      std::size_t n = voxels[filled[z]], m = voxels[from[z]];
      out.du[n] = out.du[m];
      out.dv[n] = out.dv[m];
      out.dtau[n] = out.dtau[m];
    }
    for (auto q : filled) ok[q] = 1;
    pending.swap(rest);
  }
  progress.update("frames", 1.0);
  return out;
}

}  // namespace anatex
