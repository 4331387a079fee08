// Benchmark and comparison of the orientation modes of guided synthesis (issue 4).
// Usage: bench_guided [out.json] [spacing_mm=1] [preview_dir] [scm|neck] [seeds=3]
//        [modes=none,project2d,du,full] [across=blobs|ribbons|ribbons-sheet]
//        [across_weight=GuidedOptions' default]
// ("neck": the left scm of the demo's neck scene, tilted against the grid axes)
// The scm phantom's coordinates at `spacing`, a generated stripe exemplar along (fibres
// along image x) and a blob exemplar across (or, with `ribbons`, flattened bundles long
// along image x: an oriented cross-section; with ribbons-sheet also stripes as wide as
// the bundles are long on the sheet planes, GuidedMaterial::sheet); for each mode: seconds, peak MB and the
// median orientation errors of the fibres and of the cross-section
// (synth/guided_metrics.h, frameOrientation). With preview_dir,
// writes slices of each texture there as PNG.
#include <algorithm>
#include <cstdio>
#include <vector>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "anatex/coords/model_coordinates.h"
#include "anatex/core/parallel.h"
#include "anatex/core/system.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "anatex/phantom/phantoms.h"
#include "anatex/medial/interpolate.h"
#include "anatex/render/slices.h"
#include "anatex/synth/exemplars.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/guided_metrics.h"

using namespace anatex;

namespace {
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}
}  // namespace

int main(int argc, char** argv) {
  std::string outPath = argc > 1 ? argv[1] : "bench_guided.json";
  double spacing = argc > 2 ? std::atof(argv[2]) : 1.0;
  std::string previews = argc > 3 ? argv[3] : "";
  std::string which = argc > 4 ? argv[4] : "scm";
  const int seeds = argc > 5 ? std::atoi(argv[5]) : 3;
  std::vector<std::string> modes;
  {
    std::string list = argc > 6 ? argv[6] : "none,project2d,du,full";
    for (std::size_t a = 0; a <= list.size();) {
      std::size_t b = list.find(',', a);
      if (b == std::string::npos) b = list.size();
      modes.push_back(list.substr(a, b - a));
      a = b + 1;
    }
  }
  const std::string acrossKind = argc > 7 ? argv[7] : "blobs";
  const double acrossWeight = argc > 8 ? std::atof(argv[8]) : synth::GuidedOptions{}.acrossWeight;
  if (acrossKind != "blobs" && acrossKind != "ribbons" && acrossKind != "ribbons-sheet") {
    std::fprintf(stderr, "bench_guided: across must be blobs, ribbons or ribbons-sheet (got %s)\n", acrossKind.c_str());
    return 2;
  }
  setThreadCount(0);
  MRep model;
  if (which == "neck") {
    NeckScene scene = makeNeckScene(2.0);
    model = scene.structures[1].second;  // scm_left
  } else {
    PhantomOptions po;
    po.shape = "scm";
    model = phantomModel(po);
  }
  Box3 box = boundingBox(model, 5.0);
  Grid grid = Grid::covering(box.lo, box.hi, spacing);
  ModelCoordinates mc = coordinatesFromMRep(model, which, grid, nullptr);
  synth::GuidedMaterial mat = synth::referenceFibres();
  if (acrossKind != "blobs") {  // bundles 6 x 18 px
    mat.across = synth::ribbonExemplar(64, 6, 3, {210, 100, 90}, 2);
    // with -sheet, the sheet planes (du, e_v) see the bundles' length
    if (acrossKind == "ribbons-sheet") mat.sheet = synth::stripeExemplar(64, 18, {200, 90, 80}, 3);
  }
  std::size_t voxels = 0;
  for (auto v : mc.field.mask.data) voxels += v;
  nlohmann::json j;
  j["benchmark"] = "guided_scm";
  j["machine"] = machineDescription();
  j["threads"] = threadCount();
  j["grid"] = grid.toString();
  j["structure"] = which;
  j["structure_voxels"] = voxels;
  j["across"] = acrossKind;
  j["across_weight"] = acrossWeight;
  {
    // the metric on a perfect texture: luminance a function of v only (fibres along u)
    Volume<RGB8> ideal(grid, RGB8{0, 0, 0});
    for (std::size_t n = 0; n < grid.voxelCount(); ++n)
      if (mc.field.mask[n]) {
        auto l = static_cast<std::uint8_t>(128 + 100 * std::sin(6.283185307 * mc.field.x2u[n][1] * 4));
        ideal[n] = {l, l, l};
      }
    synth::OrientationFigures of = synth::orientationError(ideal, mc.field.mask, mc.frames.du, mc.frames.dv);
    j["ideal_texture_orientation_median_deg"] = of.medianDegrees;
    std::fprintf(stderr, "ideal texture: orientation error median %.1f deg\n", of.medianDegrees);
    // the cross-section figure on a perfect lamellar texture: luminance a function of the
    // height h only (layers parallel to the medial sheet, so long along e_v in the cross-section)
    Volume<RGB8> layers(grid, RGB8{0, 0, 0});
    for (std::size_t n = 0; n < grid.voxelCount(); ++n)
      if (mc.field.mask[n]) {
        // h = tau (dtau . n3), n3 = du x e_v: the height above the medial sheet (guided.h)
        const Vec3 a = toVec3(mc.frames.du[n]).normalized(), b = toVec3(mc.frames.dv[n]);
        const Vec3 n3 = a.cross(b - b.dot(a) * a).normalized();
        const double h = mc.field.x2u[n][2] * toVec3(mc.frames.dtau[n]).dot(n3);
        auto l = static_cast<std::uint8_t>(128 + 100 * std::sin(6.283185307 * h * 3));
        layers[n] = {l, l, l};
      }
    const synth::FrameOrientation lf = synth::frameOrientation(layers, mc.field.mask, mc.frames.du, mc.frames.dv);
    j["ideal_layers_cross_section_median_deg"] = lf.cross.medianDegrees;
    std::fprintf(stderr, "ideal layers: cross-section error median %.1f deg\n", lf.cross.medianDegrees);
  }
  // The orientation figure of one run varies with the seed by several degrees on thin
  // structures, so each mode runs `seeds` seeds and the medians over seeds are reported.
  for (const std::string& name : modes) {
    synth::GuidedOptions go;
    go.orient = synth::parseOrient(name);
    go.acrossWeight = acrossWeight;
    go.synth.exemplarSize = 64;
    std::vector<double> secs, meds, crossMeds;
    nlohmann::json perSeed = nlohmann::json::array();
    for (int seed = 1; seed <= seeds; ++seed) {
      go.synth.seed = static_cast<std::uint64_t>(seed);
      Stopwatch sw;
      synth::GuidedResult r = synth::synthesizeGuided(mc.field, mc.frames, nullptr, mat, go);
      double t = sw.seconds();
      const synth::FrameOrientation fo = synth::frameOrientation(r.texture, mc.field.mask, mc.frames.du, mc.frames.dv);
      const synth::OrientationFigures& of = fo.fibre;
      double search = 0, optimise = 0;
      for (const auto& it : r.engine.iterations) {
        search += it.searchSeconds;
        optimise += it.optimiseSeconds;
      }
      secs.push_back(t);
      meds.push_back(of.medianDegrees);
      crossMeds.push_back(fo.cross.medianDegrees);
      perSeed.push_back({{"seed", seed},
                         {"seconds", t},
                         {"search_seconds", search},
                         {"optimise_seconds", optimise},
                         {"box", r.box},
                         {"orientation_median_deg", of.medianDegrees},
                         {"orientation_p25_deg", of.p25Degrees},
                         {"orientation_p75_deg", of.p75Degrees},
                         {"cross_section_median_deg", fo.cross.medianDegrees}});
      std::fprintf(stderr, "%s seed %d: %.1f s, median error: fibre %.1f, cross-section %.1f deg\n", name.c_str(), seed,
                   t, of.medianDegrees, fo.cross.medianDegrees);
      if (!previews.empty() && seed == 1) {
        std::vector<Image2D> cells;
        const Grid& g = r.texture.grid;
        for (int axis : {0, 1, 2}) cells.push_back(magnify(sliceImage(r.texture, axis, g.size[axis] / 2), 3));
        writePng(previews + "/guided-" + name + ".png", montage(cells, 3));
      }
    }
    j["modes"][name] = {{"seconds_median", median(secs)},
                        {"orientation_median_deg", median(meds)},
                        {"cross_section_median_deg", median(crossMeds)},
                        {"seeds", perSeed},
                        {"peak_memory_mb", peakMemoryMB()}};
  }
  if (j["modes"].contains("full") && j["modes"].contains("none"))
    j["cost_full_over_none"] =
        j["modes"]["full"]["seconds_median"].get<double>() / j["modes"]["none"]["seconds_median"].get<double>();
  j["peak_memory_mb"] = peakMemoryMB();
  writeJson(outPath, j);
  std::printf("%s\n", j.dump(2).c_str());
  return 0;
}
