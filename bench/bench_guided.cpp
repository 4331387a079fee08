// Benchmark and comparison of the orientation modes of guided synthesis (issue 4).
// Usage: bench_guided [out.json] [spacing_mm=1] [preview_dir] [scm|neck]
// ("neck": the left scm of the demo's neck scene, tilted against the grid axes)
// The scm phantom's coordinates at `spacing`, a generated stripe exemplar along (fibres
// along image x) and a blob exemplar across; for --orient none, du and full: seconds,
// peak MB and the median orientation error (synth/guided_metrics.h). With preview_dir,
// writes slices of each texture there as PNG.
#include <cstdio>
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

int main(int argc, char** argv) {
  std::string outPath = argc > 1 ? argv[1] : "bench_guided.json";
  double spacing = argc > 2 ? std::atof(argv[2]) : 1.0;
  std::string previews = argc > 3 ? argv[3] : "";
  std::string which = argc > 4 ? argv[4] : "scm";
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
  synth::GuidedMaterial mat;
  mat.along = synth::stripeExemplar(64, 6, {200, 90, 80}, 1);
  mat.across = synth::blobExemplar(64, 8, {210, 100, 90}, 2);
  std::size_t voxels = 0;
  for (auto v : mc.field.mask.data) voxels += v;
  nlohmann::json j;
  j["benchmark"] = "guided_scm";
  j["machine"] = machineDescription();
  j["threads"] = threadCount();
  j["grid"] = grid.toString();
  j["structure"] = which;
  j["structure_voxels"] = voxels;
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
  }
  for (auto orient : {synth::Orient::None, synth::Orient::Du, synth::Orient::Full}) {
    synth::GuidedOptions go;
    go.orient = orient;
    go.synth.exemplarSize = 64;
    Stopwatch sw;
    synth::GuidedResult r = synth::synthesizeGuided(mc.field, mc.frames, nullptr, mat, go);
    double t = sw.seconds();
    synth::OrientationFigures of = synth::orientationError(r.texture, mc.field.mask, mc.frames.du, mc.frames.dv);
    const std::string name = synth::toString(orient);
    j["modes"][name] = {{"seconds", t},
                        {"cube", r.cube},
                        {"orientation_median_deg", of.medianDegrees},
                        {"orientation_p25_deg", of.p25Degrees},
                        {"orientation_p75_deg", of.p75Degrees},
                        {"peak_memory_mb", peakMemoryMB()}};
    std::fprintf(stderr, "%s: %.1f s, orientation error median %.1f deg\n", name.c_str(), t, of.medianDegrees);
    if (!previews.empty()) {
      std::vector<Image2D> cells;
      const Grid& g = r.texture.grid;
      for (int axis : {0, 1, 2}) cells.push_back(magnify(sliceImage(r.texture, axis, g.size[axis] / 2), 3));
      writePng(previews + "/guided-" + name + ".png", montage(cells, 3));
    }
  }
  j["peak_memory_mb"] = peakMemoryMB();
  writeJson(outPath, j);
  std::printf("%s\n", j.dump(2).c_str());
  return 0;
}
