// The lazy engine's options, memory figures, its guidance at any world point, and the
// cube of its finest texels (synth/lazy.h); the engine itself is src/synth/lazy.cpp.
#include <algorithm>
#include <cmath>
#include <deque>
#include <vector>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"
#include "anatex/synth/lazy.h"

namespace anatex::synth {

void LazyOptions::validate() const {
  if (!(pixelMm > 0) || !std::isfinite(pixelMm)) fail("--pixel-mm: must be > 0 mm (got {})", pixelMm);
  if (levels < 1 || levels > 8) fail("--levels: must be in 1..8 for lazy synthesis (got {})", levels);
  if (coarsePasses < 0 || coarsePasses > 16) fail("--coarse-passes: must be in 0..16 (got {})", coarsePasses);
  if (passes < 0 || passes > 16) fail("--passes: must be in 0..16 (got {})", passes);
  if (finestPasses < -1 || finestPasses > 16)
    fail("--finest-passes: must be in 0..16, or -1 for the default (got {})", finestPasses);
  if (taps < 3 || taps > 9 || taps % 2 == 0) fail("--taps: must be odd, 3..9, for lazy synthesis (got {})", taps);
  if (coherence < 0 || coherence > 4) fail("--coherence: must be in 0..4 (got {})", coherence);
  if (pcaDims < 1 || pcaDims > 64) fail("--pca-dims: must be in 1..64 (got {})", pcaDims);
  if (brick < 4 || brick > 32) fail("--brick: must be in 4..32 (got {})", brick);
  if (!(cacheMb >= 0) || !std::isfinite(cacheMb)) fail("--cache-mb: must be >= 0 MB (got {})", cacheMb);
  if (candidates3d < -1 || candidates3d > 16)
    fail("--candidates-3d: must be in 0..16, or -1 for the default (got {})", candidates3d);
  if (!(acrossWeight >= 0 && acrossWeight <= 1)) fail("--across-weight: must be in [0, 1] (got {})", acrossWeight);
  if (maxExemplarSize != 0 && maxExemplarSize < 16)
    fail("--exemplar-size: must be 0 (as given) or >= 16 (got {})", maxExemplarSize);
}

double lazyHeldBytes(double exemplarPixels) { return 160.0 * exemplarPixels + 100e6; }
double lazyRequestPeakBytes(const LazyOptions& o) { return 1.25 * o.cacheMb * 1048576.0; }

// ------------------------------------------------------------------ guidance

LazyGuidance::LazyGuidance(const CoordinateField& field, const Frames& frames, const Volume<float>* transition,
                           Orient orient)
    : orient_(orient), transition_(transition ? *transition : Volume<float>()) {
  const Grid& g = field.mask.grid;
  if (!sameGrid(g, frames.du.grid)) fail("lazy synthesis: frames and coordinates are on different grids");
  if (transition && !sameGrid(g, transition->grid)) fail("lazy synthesis: the transition field is on another grid");
  du_ = Volume<Vec3f>(g, Vec3f{0.f, 0.f, 0.f});
  ev_ = Volume<Vec3f>(g, Vec3f{0.f, 0.f, 0.f});
  if (orient == Orient::None) return;
  // the continuous frame inside the mask, then every other voxel takes its nearest
  // (6-connected breadth-first) mask voxel's, so texels beyond the structure see its
  // orientation (the coarse levels' cones reach well outside it)
  std::vector<std::uint8_t> has(g.voxelCount(), 0);
  parallelFor(static_cast<std::int64_t>(g.voxelCount()), [&](std::int64_t sn) {
    const std::size_t n = static_cast<std::size_t>(sn);
    if (!field.mask[n] || toVec3(frames.du[n]).norm() < 0.5) return;
    const Mat3 F = continuousFrame(field, frames, n);
    du_[n] = toVec3f(F.col(0));
    ev_[n] = toVec3f(F.col(1));
    has[n] = 1;
  });
  std::deque<std::size_t> queue;
  for (std::size_t n = 0; n < g.voxelCount(); ++n)
    if (has[n]) queue.push_back(n);
  if (queue.empty()) fail("lazy synthesis: the coordinates have no frame (an empty mask?)");
  while (!queue.empty()) {
    const std::size_t n = queue.front();
    queue.pop_front();
    auto [i, j, k] = g.unlinear(n);
    const int nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k}, {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
    for (const auto& c : nb) {
      if (!g.contains(c[0], c[1], c[2])) continue;
      const std::size_t m = g.linear(c[0], c[1], c[2]);
      if (has[m]) continue;
      has[m] = 1;
      du_[m] = du_[n];
      ev_[m] = ev_[n];
      queue.push_back(m);
    }
  }
}

LazyGuidance::Sample LazyGuidance::at(const Vec3& world) const {
  Sample s;
  const Grid& g = du_.grid;
  Vec3 c[3] = {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()};
  Vec3 ijk = g.worldToIndex(world);
  for (int d = 0; d < 3; ++d) ijk[d] = std::clamp(ijk[d], 0.0, double(g.size[d] - 1));
  const int i0[3] = {std::min(int(std::floor(ijk[0])), std::max(0, g.size[0] - 2)),
                     std::min(int(std::floor(ijk[1])), std::max(0, g.size[1] - 2)),
                     std::min(int(std::floor(ijk[2])), std::max(0, g.size[2] - 2))};
  const bool hasTransition = transition_.size() > 0;
  if (hasTransition || orient_ != Orient::None) {
    Vec3 du = Vec3::Zero(), ev = Vec3::Zero();
    double tr = 0;
    for (int corner = 0; corner < 8; ++corner) {
      int x[3];
      double w = 1;
      for (int d = 0; d < 3; ++d) {
        const int bit = (corner >> d) & 1;
        x[d] = std::min(i0[d] + bit, g.size[d] - 1);
        const double f = ijk[d] - i0[d];
        w *= bit ? f : 1 - f;
      }
      if (w == 0) continue;
      const std::size_t n = g.linear(x[0], x[1], x[2]);
      du += w * toVec3(du_[n]);
      ev += w * toVec3(ev_[n]);
      if (hasTransition) tr += w * transition_[n];
    }
    s.transition = static_cast<float>(tr);
    if (orient_ != Orient::None && du.norm() > 1e-6) {
      du.normalize();
      ev -= ev.dot(du) * du;
      if (ev.norm() < 1e-6) ev = du.unitOrthogonal();
      ev.normalize();
      if (orient_ == Orient::Full) {
        c[0] = du;
        c[1] = ev;
        c[2] = du.cross(ev);
      } else if (orient_ == Orient::Du) {
        const Mat3 R = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitX(), du).toRotationMatrix();
        for (int a = 0; a < 3; ++a) c[a] = R.col(a);
      } else {  // Project2d: the world planes, each turned in itself towards du's projection
        const int pa[3][2] = {{1, 2}, {0, 2}, {0, 1}};
        for (int a = 0; a < 3; ++a) {
          const Vec3 e1 = Vec3::Unit(pa[a][0]), e2 = Vec3::Unit(pa[a][1]);
          const double px = du.dot(e1), py = du.dot(e2), len = std::hypot(px, py);
          if (len < 0.1) {
            s.axis[a][0] = e1;
            s.axis[a][1] = e2;
          } else {
            s.axis[a][0] = (px * e1 + py * e2) / len;
            s.axis[a][1] = (-py * e1 + px * e2) / len;
          }
        }
        return s;
      }
    }
  }
  s.axis[0][0] = c[1];
  s.axis[0][1] = c[2];
  s.axis[1][0] = c[0];
  s.axis[1][1] = c[2];
  s.axis[2][0] = c[0];
  s.axis[2][1] = c[1];
  return s;
}

// ------------------------------------------------------------------ engine

Volume<RGB8> lazyCube(const GuidedMaterial& material, int size, const LazyOptions& options,
                      const Progress& progress) {
  if (size < 8 || size > 512) fail("--size: a lazy cube's edge must be in 8..512 texels (got {})", size);
  if (material.transition) fail("--material: a lazy cube has no coordinates for the material's regions");
  LazyOptions o = options;
  o.orient = Orient::None;
  o.validate();
  // the guidance of a cube: one box, frame = the world axes (only its grid is read)
  Grid g;
  g.size = {2, 2, 2};
  g.spacing = Vec3::Constant(size * o.pixelMm);
  g.origin = Vec3::Zero();
  CoordinateField field;
  field.mask = MaskVolume(g, 1);
  field.part = MaskVolume(g, PartLabelMap);
  field.x2u = Volume<Vec3f>(g, Vec3f{0.5f, 0.5f, 0.5f});
  Frames frames;
  frames.du = Volume<Vec3f>(g, Vec3f{1.f, 0.f, 0.f});
  frames.dv = Volume<Vec3f>(g, Vec3f{0.f, 1.f, 0.f});
  frames.dtau = Volume<Vec3f>(g, Vec3f{0.f, 0.f, 1.f});
  LazySynthesizer lazy(field, frames, nullptr, material, o, progress);
  Grid cube;
  cube.size = {size, size, size};
  cube.spacing = Vec3::Constant(o.pixelMm);
  cube.origin = Vec3::Zero();
  std::vector<Vec3> points(cube.voxelCount());
  for (std::size_t n = 0; n < points.size(); ++n) {
    auto [i, j, k] = cube.unlinear(n);
    points[n] = Vec3(i, j, k) * o.pixelMm;
  }
  const std::vector<RGB8> c = lazy.colours(points, progress);
  Volume<RGB8> out(cube, RGB8{0, 0, 0});
  for (std::size_t n = 0; n < points.size(); ++n) out[n] = c[n];
  return out;
}

}  // namespace anatex::synth
