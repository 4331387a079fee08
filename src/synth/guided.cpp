#include "anatex/synth/guided.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"
#include "anatex/synth/colour_transfer.h"

namespace anatex::synth {

Orient parseOrient(const std::string& s) {
  if (s == "none") return Orient::None;
  if (s == "du") return Orient::Du;
  if (s == "full") return Orient::Full;
  fail("--orient: must be none, du or full (got '{}')", s);
}

std::string toString(Orient o) { return o == Orient::None ? "none" : o == Orient::Du ? "du" : "full"; }

void GuidedOptions::validate() const {
  SynthOptions s = synth;
  s.size = std::max(s.size, 1 << s.levels);  // the driver chooses the size
  s.validate();
}

namespace {
Mat3f toMat3f(const Mat3& m) {
  Mat3f out;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) out[c * 3 + r] = static_cast<float>(m(r, c));
  return out;
}
}  // namespace

GuidedResult synthesizeGuided(const CoordinateField& field, const Frames& frames, const Volume<float>* transition,
                              const GuidedMaterial& mat, const GuidedOptions& opt, const Progress& progress) {
  opt.validate();
  const Grid& g = field.mask.grid;
  if (!sameGrid(g, frames.du.grid)) fail("guided synthesis: frames and coordinates are on different grids");
  if (transition && !sameGrid(g, transition->grid)) fail("guided synthesis: transition field is on another grid");
  if (mat.along.pixels.empty()) fail("--exemplar: empty exemplar");
  if (mat.transition && !transition) fail("--material: transition images need the coordinates' transition field");
  // bounding box of the mask
  int lo[3] = {g.size[0], g.size[1], g.size[2]}, hi[3] = {-1, -1, -1};
  std::size_t inside = 0;
  for (std::size_t n = 0; n < g.voxelCount(); ++n)
    if (field.mask[n]) {
      auto ijk = g.unlinear(n);
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], ijk[a]);
        hi[a] = std::max(hi[a], ijk[a]);
      }
      ++inside;
    }
  if (!inside) fail("guided synthesis: the coordinates' mask is empty");
  const int margin = opt.synth.taps / 2;
  int ext = 0;
  for (int a = 0; a < 3; ++a) ext = std::max(ext, hi[a] - lo[a] + 1 + 2 * margin);
  SynthOptions so = opt.synth;
  const int f = 1 << (so.levels - 1);
  int cube = std::max(ext, so.taps * f);
  // the engine needs the coarsest level compatible with its step: try upwards
  for (int c = ((cube + f - 1) / f) * f;; c += f) {
    so.size = c;
    try {
      so.validate();
      cube = c;
      break;
    } catch (const Error&) {
      if (c > 4 * ext + 64 * f) throw;
    }
  }
  Grid cg;
  cg.size = {cube, cube, cube};
  const int off[3] = {lo[0] - margin, lo[1] - margin, lo[2] - margin};
  auto toCube = [&](int i, int j, int k) -> std::int64_t {
    int a = i - off[0], b = j - off[1], c = k - off[2];
    if (a < 0 || b < 0 || c < 0 || a >= cube || b >= cube || c >= cube) return -1;
    return (static_cast<std::int64_t>(c) * cube + b) * cube + a;
  };
  Volume<std::uint8_t> cmask(cg, 0);
  Volume<Mat3f> cframes(cg, toMat3f(Mat3::Identity()));
  Volume<float> ctrans(cg, 0.f);
  // world frame -> voxel index space of the original grid (the cube shares its axes)
  const Mat3 toIndex = g.indexToWorldMatrix().inverse();
  for (std::size_t n = 0; n < g.voxelCount(); ++n) {
    auto [i, j, k] = g.unlinear(n);
    std::int64_t q = toCube(i, j, k);
    if (q < 0) continue;
    if (field.mask[n]) cmask[q] = 1;
    if (transition) ctrans[q] = (*transition)[n];
    Vec3 du = toVec3(frames.du[n]);
    if (du.norm() < 0.5) continue;
    Mat3 R = Mat3::Identity();
    if (opt.orient == Orient::Full) {
      // dtau points away from the medial sheet on both of its sides, and at the crest it
      // turns into the sheet's plane, so [du dv dtau] jumps by 180 degrees across the
      // sheet and by 90 at the rim. Neighbourhoods need one continuous frame: take the
      // second axis along grad v (v is continuous through the whole object), made
      // orthogonal to du; the third is du x that. Where grad v vanishes, dv is used.
      Vec3 gi = Vec3::Zero();
      for (int d = 0; d < 3; ++d) {
        int o[3] = {0, 0, 0};
        o[d] = 1;
        bool hp = g.contains(i + o[0], j + o[1], k + o[2]) && field.mask.at(i + o[0], j + o[1], k + o[2]);
        bool hm = g.contains(i - o[0], j - o[1], k - o[2]) && field.mask.at(i - o[0], j - o[1], k - o[2]);
        double vp = hp ? field.x2u.at(i + o[0], j + o[1], k + o[2])[1] : field.x2u[n][1];
        double vm = hm ? field.x2u.at(i - o[0], j - o[1], k - o[2])[1] : field.x2u[n][1];
        gi[d] = (hp && hm) ? 0.5 * (vp - vm) : (vp - vm);
      }
      Vec3 dv = toIndex.transpose() * gi;  // d v / d world
      dv -= dv.dot(du) * du;
      if (dv.norm() < 1e-9) dv = toVec3(frames.dv[n]);
      dv.normalize();
      R.col(0) = du;
      R.col(1) = dv;
      R.col(2) = du.cross(dv);
    } else if (opt.orient == Orient::Du) {
      // smallest rotation taking the grid's x axis (in world) to du
      Vec3 x = g.direction.col(0).normalized();
      R = Eigen::Quaterniond::FromTwoVectors(x, du).toRotationMatrix() * g.direction;
    } else {
      continue;
    }
    Mat3 Ri;
    for (int c = 0; c < 3; ++c) Ri.col(c) = (toIndex * R.col(c)).normalized();
    cframes[q] = toMat3f(Ri);
  }
  // The engine also synthesises a margin of taps/2 voxels around the mask, where the
  // coordinates have no frame; give those voxels the frame of a neighbour, layer by
  // layer, so that boundary neighbourhoods see texture in the structure's orientation
  // (with the identity there, thin tilted structures lost their orientation).
  if (opt.orient != Orient::None) {
    std::vector<std::uint8_t> has(cg.voxelCount(), 0);
    for (std::size_t n = 0; n < g.voxelCount(); ++n) {
      if (!field.mask[n] || toVec3(frames.du[n]).norm() < 0.5) continue;
      auto [i, j, k] = g.unlinear(n);
      std::int64_t q = toCube(i, j, k);
      if (q >= 0) has[q] = 1;
    }
    const std::int64_t sy = cube, sz = static_cast<std::int64_t>(cube) * cube;
    for (int layer = 0; layer <= margin + 1; ++layer) {
      std::vector<std::pair<std::int64_t, std::int64_t>> fill;
      for (std::int64_t q = 0; q < static_cast<std::int64_t>(cg.voxelCount()); ++q) {
        if (has[q]) continue;
        auto [a, b, c] = cg.unlinear(static_cast<std::size_t>(q));
        const std::int64_t nb[6] = {a > 0 ? q - 1 : -1, a + 1 < cube ? q + 1 : -1, b > 0 ? q - sy : -1,
                                    b + 1 < cube ? q + sy : -1, c > 0 ? q - sz : -1, c + 1 < cube ? q + sz : -1};
        for (std::int64_t m : nb)
          if (m >= 0 && has[m]) {
            fill.emplace_back(q, m);
            break;
          }
      }
      if (fill.empty()) break;
      for (auto [q, m] : fill) cframes[q] = cframes[m];
      for (auto [q, m] : fill) has[q] = 1;
    }
  }
  // exemplars: x slice (cross-section) <- across, y and z slices <- along
  Exemplar along{mat.along, std::nullopt, mat.transition};
  Image2D acrossImg = mat.across ? *mat.across : mat.along;
  if (mat.across && opt.colourTransfer) acrossImg = transferColours(acrossImg, mat.along);
  Exemplar across{acrossImg, std::nullopt, mat.transition};
  Guidance gd;
  gd.mask = &cmask;
  if (opt.orient != Orient::None) gd.frames = &cframes;
  if (mat.transition) {
    gd.transitionValue = &ctrans;
    gd.transitionThreshold = mat.transitionThreshold;
  }
  GuidedResult res;
  res.cube = cube;
  res.engine = synthesize({&across, &along, &along}, so, gd, progress);
  res.texture = Volume<RGB8>(g, RGB8{0, 0, 0});
  for (std::size_t n = 0; n < g.voxelCount(); ++n) {
    if (!field.mask[n]) continue;
    auto [i, j, k] = g.unlinear(n);
    std::int64_t q = toCube(i, j, k);
    if (res.engine.channels == 3) {
      res.texture[n] = res.engine.rgb[q];
    } else {
      std::uint8_t v = res.engine.gray[q];
      res.texture[n] = {v, v, v};
    }
  }
  return res;
}

}  // namespace anatex::synth
