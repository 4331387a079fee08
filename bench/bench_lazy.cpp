// Lazy guided synthesis (issue 18, synth/lazy.h): a new cut plane through a real organ at
// the texture's own scale, cold and warm; how the work grows with the requested texels;
// the dense engine on the same structure beside it.
// Usage: bench_lazy [out.json] [seg.nii.gz] [label=5] [pixel_mm=0.2] [cut_px=512] [exemplar.png] [orient=none] [finest_passes=-1 (auto)]
//        [candidates_3d=-1 (auto: 2 for ihc)]
//   seg.nii.gz defaults to ../shared/data/totalsegmentator/example_seg.nii.gz and the
//   exemplar to ../shared/data/exemplars/ihc.png (run from the repository root); label 5
//   is the liver.
// The label cropped to its box + 6 mm on the label map's own grid (3 mm), its label-map
// coordinates and frames (as `anatex run`); then
//   * prepare: the lazy engine's exemplar levels (full size: pixel_mm is their scale);
//   * cold: a cut_px x cut_px plane of points at pixel_mm through the organ's centre,
//     normal to its shortest principal axis (the "along" cut), every point asked for;
//   * warm: the same plane moved by 1 mm along its normal;
//   * scaling: fresh engines asked for planes of 64^2 .. cut_px^2 points: seconds and
//     texels per requested point;
//   * dense: synthesizeGuided over the whole structure at its voxels (exemplar 128 px),
//     the reference engine.
// Peak memory: the process' VmHWM after each phase (each phase's engine is freed before
// the next, except that the cold and warm phases share one).
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/coords/model_coordinates.h"
#include "anatex/core/parallel.h"
#include "anatex/core/system.h"
#include "anatex/io/image_io.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "anatex/render/scene.h"
#include "anatex/render/scene_file.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/lazy.h"

using namespace anatex;

namespace {
std::vector<Vec3> plane(const PrincipalAxes& ax, double offsetMm, int n, double step) {
  std::vector<Vec3> p;
  p.reserve(std::size_t(n) * n);
  const Vec3 c = ax.centre + offsetMm * ax.axis[2];
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) p.push_back(c + (i - n / 2) * step * ax.axis[0] + (j - n / 2) * step * ax.axis[1]);
  return p;
}
nlohmann::json statsJson(const synth::LazyStats& st) {
  return {{"texels", st.texels},       {"corrections", st.corrections},
          {"requested", st.requested}, {"cache_mb", st.cacheBytes / 1048576.0},
          {"peak_cache_mb", st.peakCacheBytes / 1048576.0}, {"releases", st.releases},
          {"bricks", st.bricks},       {"exemplar_mb", st.exemplarBytes / 1048576.0},
          {"candidates_3d", st.candidates3d}, {"exemplar_anisotropy", st.anisotropy}};
}
}  // namespace

int main(int argc, char** argv) {
  const std::string outPath = argc > 1 ? argv[1] : "bench_lazy.json";
  const std::string seg = argc > 2 ? argv[2] : "../shared/data/totalsegmentator/example_seg.nii.gz";
  const int label = argc > 3 ? std::atoi(argv[3]) : 5;
  const double pixelMm = argc > 4 ? std::atof(argv[4]) : 0.2;
  const int cutPx = argc > 5 ? std::atoi(argv[5]) : 512;
  const std::string exemplar = argc > 6 ? argv[6] : "../shared/data/exemplars/ihc.png";
  const std::string orient = argc > 7 ? argv[7] : "none";
  synth::LazyOptions lo;
  if (argc > 8) lo.finestPasses = std::atoi(argv[8]);
  if (argc > 9) lo.candidates3d = std::atoi(argv[9]);
  setThreadCount(0);
  nlohmann::json j;
  j["benchmark"] = "lazy";
  j["machine"] = machineDescription();
  j["threads"] = threadCount();
  j["label_map"] = seg;
  j["label"] = label;
  j["pixel_mm"] = pixelMm;
  j["cut_px"] = cutPx;
  j["exemplar"] = exemplar;
  j["orient"] = orient;
  j["finest_passes"] = lo.finestPasses;
  j["candidates_3d_option"] = lo.candidates3d;
  Stopwatch sw;
  const MaskVolume mask = cropLabel(readImage<std::int32_t>(seg), label, 6.0, seg);
  const ModelCoordinates mc = coordinatesFromLabel(mask);
  std::size_t voxels = 0;
  for (auto v : mc.field.mask.data) voxels += v != 0;
  j["grid"] = mask.grid.toString();
  j["voxels"] = voxels;
  j["coordinates_seconds"] = sw.seconds();
  j["structure_mm3"] = voxels * mask.grid.spacing.prod();
  const PrincipalAxes ax = principalAxes(mc.field.mask);
  synth::GuidedMaterial mat;
  mat.along = readImage2D(exemplar);
  lo.pixelMm = pixelMm;
  lo.orient = synth::parseOrient(orient);
  j["structure_texels_at_pixel_mm"] = voxels * mask.grid.spacing.prod() / (pixelMm * pixelMm * pixelMm);
  {
    sw.reset();
    synth::LazySynthesizer lazy(mc.field, mc.frames, nullptr, mat, lo);
    j["prepare_seconds"] = sw.seconds();
    j["prepare_peak_mb"] = peakMemoryMB();
    const std::vector<Vec3> a = plane(ax, 0, cutPx, pixelMm);
    sw.reset();
    const std::vector<RGB8> ca = lazy.colours(a);
    j["cold"] = {{"seconds", sw.seconds()}, {"points", a.size()}, {"peak_mb", peakMemoryMB()}};
    j["cold"]["stats"] = statsJson(lazy.stats());
    std::fprintf(stderr, "cold %dx%d cut: %.2f s, peak %.0f MB\n", cutPx, cutPx, j["cold"]["seconds"].get<double>(),
                 peakMemoryMB());
    Image2D img(cutPx, cutPx, 3);
    for (std::size_t n = 0; n < ca.size(); ++n)
      for (int c = 0; c < 3; ++c) img.pixels[n * 3 + c] = ca[n][c];
    writePng(outPath + ".cut.png", img);
    const std::vector<Vec3> b = plane(ax, 1.0, cutPx, pixelMm);
    const synth::LazyStats before = lazy.stats();
    sw.reset();
    lazy.colours(b);
    const synth::LazyStats after = lazy.stats();
    std::int64_t added = 0;
    for (std::size_t l = 0; l < after.texels.size(); ++l) added += after.texels[l] - before.texels[l];
    j["warm"] = {{"seconds", sw.seconds()}, {"moved_mm", 1.0}, {"new_texels", added}, {"peak_mb", peakMemoryMB()}};
    j["warm"]["stats"] = statsJson(after);
    std::fprintf(stderr, "warm (moved 1 mm): %.2f s, %lld new texels\n", j["warm"]["seconds"].get<double>(),
                 static_cast<long long>(added));
  }
  for (int n = 64; n <= cutPx; n *= 2) {
    synth::LazySynthesizer lazy(mc.field, mc.frames, nullptr, mat, lo);
    const std::vector<Vec3> p = plane(ax, 0, n, pixelMm);
    sw.reset();
    lazy.colours(p);
    const double t = sw.seconds();
    const synth::LazyStats st = lazy.stats();
    std::int64_t texels = 0;
    for (auto v : st.texels) texels += v;
    j["scaling"].push_back({{"points", p.size()},
                            {"seconds", t},
                            {"texels", texels},
                            {"texels_per_point", double(texels) / p.size()},
                            {"microseconds_per_point", 1e6 * t / p.size()},
                            {"cache_bytes_per_point", double(st.cacheBytes) / p.size()}});
    std::fprintf(stderr, "%d^2 points: %.2f s, %.1f texels per point\n", n, t, double(texels) / p.size());
  }
  {
    synth::GuidedOptions go;
    go.orient = lo.orient;
    go.synth.exemplarSize = 128;
    sw.reset();
    const synth::GuidedResult r = synth::synthesizeGuided(mc.field, mc.frames, nullptr, mat, go);
    j["dense"] = {{"seconds", sw.seconds()}, {"voxels", voxels}, {"exemplar_size", 128},
                  {"voxel_mm", mask.grid.spacing.maxCoeff()}, {"peak_mb", peakMemoryMB()}};
    std::fprintf(stderr, "dense over the structure: %.1f s\n", j["dense"]["seconds"].get<double>());
  }
  j["peak_memory_mb"] = peakMemoryMB();
  writeJson(outPath, j);
  std::printf("%s\n", j.dump(2).c_str());
  return 0;
}
