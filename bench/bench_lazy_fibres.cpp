// Fibres of a natural photograph along a real muscle, lazy engine against dense (issue 18):
// does wood grain follow the autochthon of the TotalSegmentator example?
// Usage: bench_lazy_fibres [out.json] [seg.nii.gz] [label=86] [pixel_mm=0.3] [exemplar.png] [rotate=90]
//        [spacing_mm=1.5] [box_texels=64] [across_weight=1 (both engines)]
//   defaults: ../shared/data/totalsegmentator/example_seg.nii.gz, the left autochthon (86),
//   ../shared/data/exemplars/natural/wood2.png turned 90 degrees clockwise (its grain runs
//   along its columns; fibres must run along image x). Run from the repository root.
// The label cropped (+6 mm), resampled to spacing_mm, its label-map coordinates and frames
// (as `anatex run`). Lazy: a cube of box_texels^3 points at pixel_mm centred on the voxel of
// the mask deepest inside (the largest distance to the boundary), coloured by the lazy
// engine; the mask and the frame (nearest voxel) on that cube; the median fibre error
// (synth/guided_metrics.h frameOrientation, erosion 2) for --orient full and none. Dense:
// synthesizeGuided on the voxels (exemplar at most 128 px), same figures over the whole
// structure. Continuity ratio: the mean luminance change along du over that along e_v (a
// fibre exemplar's own: about 0.2).
#include <cstdio>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "anatex/coords/model_coordinates.h"
#include "anatex/core/parallel.h"
#include "anatex/core/system.h"
#include "anatex/io/image_io.h"
#include "anatex/io/json_fields.h"
#include "anatex/io/report.h"
#include "anatex/render/scene_file.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/guided_metrics.h"
#include "anatex/synth/lazy.h"
#include "anatex/synth/material.h"

using namespace anatex;

int main(int argc, char** argv) {
  const std::string outPath = argc > 1 ? argv[1] : "bench_lazy_fibres.json";
  const std::string seg = argc > 2 ? argv[2] : "../shared/data/totalsegmentator/example_seg.nii.gz";
  const int label = argc > 3 ? std::atoi(argv[3]) : 86;
  const double pixelMm = argc > 4 ? std::atof(argv[4]) : 0.3;
  const std::string exemplar = argc > 5 ? argv[5] : "../shared/data/exemplars/natural/wood2.png";
  const int rotate = argc > 6 ? std::atoi(argv[6]) : 90;
  const double spacing = argc > 7 ? std::atof(argv[7]) : 1.5;
  const int box = argc > 8 ? std::atoi(argv[8]) : 64;
  const double acrossWeight = argc > 9 ? std::atof(argv[9]) : 1.0;
  setThreadCount(0);
  nlohmann::json j;
  j["benchmark"] = "lazy_fibres";
  j["machine"] = machineDescription();
  j["threads"] = threadCount();
  j["label_map"] = seg;
  j["label"] = label;
  j["pixel_mm"] = pixelMm;
  j["exemplar"] = exemplar;
  j["rotate"] = rotate;
  j["spacing_mm"] = spacing;
  j["box_texels"] = box;
  j["across_weight"] = acrossWeight;
  MaskVolume mask = cropLabel(readImage<std::int32_t>(seg), label, 6.0, seg);
  if (spacing > 0) mask = resampleLabel(mask, spacing);
  const ModelCoordinates mc = coordinatesFromLabel(mask);
  const Grid& g = mc.field.mask.grid;
  j["grid"] = g.toString();
  ExemplarSpec spec;
  spec.path = exemplar;
  spec.rotate = rotate;
  synth::GuidedMaterial mat;
  mat.along = synth::makeExemplar(spec, 0, 1, exemplar);
  // the deepest mask voxel (the most 6-connected erosions that keep it)
  Volume<int> depth(g, 0);
  for (std::size_t n = 0; n < g.voxelCount(); ++n) depth[n] = mc.field.mask[n] ? 1 << 20 : 0;
  for (int pass = 0; pass < 2; ++pass)  // two sweeps of a city-block distance
    for (std::size_t s = 0; s < g.voxelCount(); ++s) {
      const std::size_t n = pass ? g.voxelCount() - 1 - s : s;
      if (!depth[n]) continue;
      auto [i, jj, k] = g.unlinear(n);
      const int d = pass ? 1 : -1;
      for (int a = 0; a < 3; ++a) {
        Index3 q{i, jj, k};
        q[a] += d;
        const int v = g.contains(q[0], q[1], q[2]) ? depth.at(q[0], q[1], q[2]) : 0;
        depth[n] = std::min(depth[n], v + 1);
      }
    }
  std::size_t deepest = 0;
  for (std::size_t n = 0; n < g.voxelCount(); ++n)
    if (depth[n] > depth[deepest]) deepest = n;
  auto [ci, cj, ck] = g.unlinear(deepest);
  const Vec3 centre = g.indexToWorld(ci, cj, ck);
  j["centre_depth_voxels"] = depth[deepest];
  Grid fine;
  fine.size = {box, box, box};
  fine.spacing = Vec3::Constant(pixelMm);
  fine.origin = centre - Vec3::Constant(pixelMm * (box - 1) / 2.0);
  std::vector<Vec3> pts(fine.voxelCount());
  MaskVolume fmask(fine, 0);
  Volume<Vec3f> fdu(fine, Vec3f{0, 0, 0}), fdv(fine, Vec3f{0, 0, 0});
  for (std::size_t n = 0; n < fine.voxelCount(); ++n) {
    auto [i, jj, k] = fine.unlinear(n);
    pts[n] = fine.indexToWorld(i, jj, k);
    const Vec3 ip = g.worldToIndex(pts[n]);
    const int x = int(std::lround(ip[0])), y = int(std::lround(ip[1])), z = int(std::lround(ip[2]));
    if (!g.contains(x, y, z) || !mc.field.mask.at(x, y, z)) continue;
    fmask[n] = 1;
    fdu[n] = mc.frames.du.at(x, y, z);
    fdv[n] = mc.frames.dv.at(x, y, z);
  }
  for (auto orient : {synth::Orient::Full, synth::Orient::None}) {
    const std::string name = synth::toString(orient);
    synth::LazyOptions lo;
    lo.pixelMm = pixelMm;
    lo.orient = orient;
    lo.acrossWeight = acrossWeight;
    Stopwatch sw;
    synth::LazySynthesizer lazy(mc.field, mc.frames, nullptr, mat, lo);
    const std::vector<RGB8> c = lazy.colours(pts);
    const double t = sw.seconds();
    Volume<RGB8> tex(fine, RGB8{0, 0, 0});
    for (std::size_t n = 0; n < fine.voxelCount(); ++n) tex[n] = c[n];
    const synth::FrameOrientation of = synth::frameOrientation(tex, fmask, fdu, fdv);
    j["lazy"][name] = {{"seconds", t},
                       {"fibre_median_deg", of.fibre.medianDegrees},
                       {"continuity_ratio", of.acrossDifference > 0 ? of.alongDifference / of.acrossDifference : 0.0},
                       {"voxels", of.fibre.voxels}};
    std::fprintf(stderr, "lazy %s: %.1f s, fibre error %.1f deg over %zu texels\n", name.c_str(), t,
                 of.fibre.medianDegrees, of.fibre.voxels);
    synth::GuidedOptions go;
    go.orient = orient;
    go.synth.exemplarSize = 128;
    go.acrossWeight = acrossWeight;
    sw.reset();
    const synth::GuidedResult r = synth::synthesizeGuided(mc.field, mc.frames, nullptr, mat, go);
    const double td = sw.seconds();
    const synth::FrameOrientation od = synth::frameOrientation(r.texture, mc.field.mask, mc.frames.du, mc.frames.dv);
    j["dense"][name] = {{"seconds", td},
                        {"fibre_median_deg", od.fibre.medianDegrees},
                        {"continuity_ratio", od.acrossDifference > 0 ? od.alongDifference / od.acrossDifference : 0.0}};
    std::fprintf(stderr, "dense %s: %.1f s, fibre error %.1f deg\n", name.c_str(), td, od.fibre.medianDegrees);
  }
  j["peak_memory_mb"] = peakMemoryMB();
  writeJson(outPath, j);
  std::printf("%s\n", j.dump(2).c_str());
  return 0;
}
