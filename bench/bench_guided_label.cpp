// Guided synthesis on a real label map (issue 4): do the fibres of a stripe exemplar follow
// the autochthon muscles of the TotalSegmentator example, from label-map coordinates?
// Usage: bench_guided_label [out.json] [seg.nii.gz] [labels=86,87] [spacing_mm=0] [period=6] [seed=1]
//   seg.nii.gz defaults to ../shared/data/totalsegmentator/example_seg.nii.gz (relative to
//   the working directory: run from the repository root).
//   spacing_mm > 0: the label is resampled to that isotropic spacing first
//   (coords/label_coords.h resampleLabel); 0 keeps the label map's grid (3 mm here).
// Per label, as `anatex run` does for a label structure: the label cropped to its bounding
// box + 6 mm (render/scene_file.h cropLabel), label-map coordinates and frames
// (coordinatesFromLabel), a stripe exemplar along (fibres along image x, `period` px) and a
// blob exemplar across (64 px), then --orient none, du and full: seconds and the median
// orientation error (synth/guided_metrics.h). Also the error of an ideal texture
// (luminance a function of v only, as bench_guided computes it): the metric's floor on
// this shape and grid.
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/coords/model_coordinates.h"
#include "anatex/core/parallel.h"
#include "anatex/core/system.h"
#include "anatex/io/image_io.h"
#include "anatex/io/report.h"
#include "anatex/render/scene_file.h"
#include "anatex/synth/exemplars.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/guided_metrics.h"

using namespace anatex;

int main(int argc, char** argv) {
  const std::string outPath = argc > 1 ? argv[1] : "bench_guided_label.json";
  const std::string seg = argc > 2 ? argv[2] : "../shared/data/totalsegmentator/example_seg.nii.gz";
  std::vector<int> values;
  {
    std::stringstream ss(argc > 3 ? argv[3] : "86,87");
    std::string t;
    while (std::getline(ss, t, ',')) values.push_back(std::stoi(t));
  }
  const double spacing = argc > 4 ? std::atof(argv[4]) : 0.0;
  const double period = argc > 5 ? std::atof(argv[5]) : 6.0;
  const std::uint64_t seed = argc > 6 ? std::stoull(argv[6]) : 1;
  setThreadCount(0);
  Stopwatch sw;
  const Volume<std::int32_t> labels = readImage<std::int32_t>(seg);
  nlohmann::json j;
  j["benchmark"] = "guided_label";
  j["machine"] = machineDescription();
  j["threads"] = threadCount();
  j["label_map"] = seg;
  j["label_grid"] = labels.grid.toString();
  j["resample_spacing_mm"] = spacing;
  j["stripe_period_px"] = period;
  j["seed"] = seed;
  j["read_seconds"] = sw.seconds();
  synth::GuidedMaterial mat;
  mat.along = synth::stripeExemplar(64, period, {200, 90, 80}, seed);
  mat.across = synth::blobExemplar(64, 8, {210, 100, 90}, seed + 1);
  for (int value : values) {
    nlohmann::json& L = j["labels"][std::to_string(value)];
    sw.reset();
    MaskVolume mask = cropLabel(labels, value, 6.0, seg);
    if (spacing > 0) mask = resampleLabel(mask, spacing);
    const ModelCoordinates mc = coordinatesFromLabel(mask);
    L["coordinates_seconds"] = sw.seconds();
    std::size_t voxels = 0;
    for (auto v : mc.field.mask.data) voxels += v != 0;
    L["grid"] = mask.grid.toString();
    L["voxels"] = voxels;
    std::fprintf(stderr, "label %d: %zu voxels on %s, coordinates %.1f s\n", value, voxels,
                 mask.grid.toString().c_str(), sw.seconds());
    {
      Volume<RGB8> ideal(mask.grid, RGB8{0, 0, 0});
      for (std::size_t n = 0; n < ideal.size(); ++n)
        if (mc.field.mask[n]) {
          auto l = static_cast<std::uint8_t>(128 + 100 * std::sin(6.283185307 * mc.field.x2u[n][1] * 4));
          ideal[n] = {l, l, l};
        }
      const synth::OrientationFigures of =
          synth::orientationError(ideal, mc.field.mask, mc.frames.du, mc.frames.dv);
      L["ideal_orientation_median_deg"] = of.medianDegrees;
      L["metric_voxels"] = of.voxels;  // mask voxels 2 or more voxels inside
      std::fprintf(stderr, "  ideal: median %.1f deg over %zu voxels\n", of.medianDegrees, of.voxels);
    }
    for (auto orient : {synth::Orient::None, synth::Orient::Du, synth::Orient::Full}) {
      const std::string name = synth::toString(orient);
      synth::GuidedOptions go;
      go.orient = orient;
      go.synth.exemplarSize = 64;
      go.synth.seed = seed;
      sw.reset();
      const synth::GuidedResult r = synth::synthesizeGuided(mc.field, mc.frames, nullptr, mat, go);
      const double t = sw.seconds();
      const synth::OrientationFigures of =
          synth::orientationError(r.texture, mc.field.mask, mc.frames.du, mc.frames.dv);
      L["modes"][name] = {{"seconds", t},
                          {"orientation_median_deg", of.medianDegrees},
                          {"orientation_p25_deg", of.p25Degrees},
                          {"orientation_p75_deg", of.p75Degrees}};
      std::fprintf(stderr, "  %s: %.1f s, median %.1f deg (p25 %.1f, p75 %.1f)\n", name.c_str(), t, of.medianDegrees,
                   of.p25Degrees, of.p75Degrees);
    }
  }
  j["peak_memory_mb"] = peakMemoryMB();
  writeJson(outPath, j);
  std::printf("%s\n", j.dump(2).c_str());
  return 0;
}
