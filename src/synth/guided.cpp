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
      // dtau points away from the medial sheet on both of its sides, so [du dv dtau]
      // turns by 180 degrees about du across the sheet. Neighbourhoods that straddle the
      // sheet need one continuous frame: take dv along +grad v (v is continuous across
      // the sheet), judged by the difference of v one and a half voxels either way.
      Vec3 dv = toVec3(frames.dv[n]);
      Vec3 step = 1.5 * (toIndex * dv);
      auto vAt = [&](const Vec3& d) -> double {
        int a = i + static_cast<int>(std::lround(d[0])), b = j + static_cast<int>(std::lround(d[1])),
            c = k + static_cast<int>(std::lround(d[2]));
        if (!g.contains(a, b, c) || !field.mask.at(a, b, c)) return field.x2u[n][1];
        return field.x2u.at(a, b, c)[1];
      };
      if (vAt(step) - vAt(-step) < 0) dv = -dv;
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
