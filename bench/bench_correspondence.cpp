// Consistency across instances (issue 4, Kabul et al. 2010 section 5.2): two scm
// phantoms of different shape (A: the default; B: half the arc's curvature and a belly
// 15% wider and thicker), the same stripe/blob material, guided synthesis with
// --orient full; the texture correspondence (synth/guided_metrics.h: correlation of the
// luminances at the same (u, v, tau)) for random initialisation and for initialisation in
// model coordinates (B uses A's model scale), each with the same seed and with different
// seeds. Usage: bench_correspondence [out.json] [spacing_mm=1] [preview_dir]
#include <cstdio>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "anatex/coords/model_coordinates.h"
#include "anatex/core/parallel.h"
#include "anatex/core/system.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "anatex/medial/interpolate.h"
#include "anatex/phantom/phantoms.h"
#include "anatex/render/slices.h"
#include "anatex/synth/exemplars.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/guided_metrics.h"

using namespace anatex;

namespace {
ModelCoordinates instance(double bend, double belly, double spacing) {
  return phantomCoordinates(scmInstance(bend, belly, spacing));
}
}  // namespace

int main(int argc, char** argv) {
  std::string outPath = argc > 1 ? argv[1] : "bench_correspondence.json";
  double spacing = argc > 2 ? std::atof(argv[2]) : 1.0;
  std::string previews = argc > 3 ? argv[3] : "";
  setThreadCount(0);
  ModelCoordinates A = instance(1.0, 1.0, spacing), B = instance(0.5, 1.15, spacing);
  const synth::GuidedMaterial mat = synth::referenceFibres();
  nlohmann::json j;
  j["benchmark"] = "guided_correspondence";
  j["machine"] = machineDescription();
  j["threads"] = threadCount();
  j["spacing_mm"] = spacing;
  for (synth::Init init : {synth::Init::Random, synth::Init::Model}) {
    const std::string name = init == synth::Init::Model ? "model" : "random";
    synth::GuidedOptions go;
    go.orient = synth::Orient::Full;
    go.init = init;
    go.synth.exemplarSize = 64;
    go.synth.seed = 7;
    Stopwatch sw;
    synth::GuidedResult ra = synth::synthesizeGuided(A.field, A.frames, nullptr, mat, go);
    if (init == synth::Init::Model) go.modelScale = ra.modelScale;  // B follows A's map
    synth::GuidedResult rb = synth::synthesizeGuided(B.field, B.frames, nullptr, mat, go);
    go.synth.seed = 8;
    synth::GuidedResult rc = synth::synthesizeGuided(B.field, B.frames, nullptr, mat, go);
    double same = synth::textureCorrespondence(ra.texture, A.field, rb.texture, B.field);
    double other = synth::textureCorrespondence(ra.texture, A.field, rc.texture, B.field);
    synth::OrientationFigures oa = synth::orientationError(ra.texture, A.field.mask, A.frames.du, A.frames.dv);
    j["init"][name] = {{"correspondence_same_seed", same},
                       {"correspondence_other_seed", other},
                       {"orientation_median_deg_A", oa.medianDegrees},
                       {"model_scale", ra.modelScale},
                       {"seconds_three_runs", sw.seconds()}};
    std::fprintf(stderr, "%s: correspondence same seed %.3f, other seed %.3f; orientation %.1f deg\n", name.c_str(),
                 same, other, oa.medianDegrees);
    if (!previews.empty()) {
      std::vector<Image2D> cells;
      for (const auto* r : {&ra, &rb, &rc}) {
        const Grid& g = r->texture.grid;
        cells.push_back(magnify(sliceImage(r->texture, 0, g.size[0] / 2), 3));
      }
      writePng(previews + "/correspondence-" + name + ".png", montage(cells, 3));
    }
  }
  j["peak_memory_mb"] = peakMemoryMB();
  writeJson(outPath, j);
  std::printf("%s\n", j.dump(2).c_str());
  return 0;
}
