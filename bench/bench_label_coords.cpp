// Benchmark (not a test): label-map coordinates (+ frames) of the TotalSegmentator
// autochthon, label 86. Issue 2 goal: at most 5 s on the 2-core CI machine.
//
// usage: bench_label_coords OUT.json [SEGMENTATION [LABEL]]
//   SEGMENTATION defaults to ../shared/data/totalsegmentator/example_seg.nii.gz (relative
//   to the working directory, the repository root), LABEL to 86.
// Writes {"seconds", "coords_seconds", "frames_seconds", "stage_seconds", "peak_mb",
// "machine", ...figures} to OUT.json.
#include <cstdio>
#include <fstream>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "anatex/coords/frames.h"
#include "anatex/coords/label_coords.h"
#include "anatex/core/error.h"
#include "anatex/core/parallel.h"
#include "anatex/core/system.h"
#include "anatex/io/image_io.h"

int main(int argc, char** argv) {
  using namespace anatex;
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s OUT.json [SEGMENTATION [LABEL]]\n", argv[0]);
    return 2;
  }
  const std::string seg = argc > 2 ? argv[2] : "../shared/data/totalsegmentator/example_seg.nii.gz";
  const int label = argc > 3 ? std::stoi(argv[3]) : 86;
  try {
    const Volume<std::int32_t> labels = readImage<std::int32_t>(seg);
    Stopwatch total;
    const MaskVolume mask = selectLabel(labels, label, seg);

    // Per-stage seconds through the progress callback (time from one stage name to the next).
    std::map<std::string, double> stages;
    std::string current;
    Stopwatch stageClock;
    Progress progress([&](std::string_view stage, double) {
      if (stage != current) {
        if (!current.empty()) stages[current] += stageClock.seconds();
        current = std::string(stage);
        stageClock.reset();
      }
      return true;
    });
    LabelCoordsResult r = labelMapCoordinates(mask, {}, progress);
    const double coordsSeconds = total.seconds();
    Stopwatch framesClock;
    Frames frames = computeFrames(r.field);
    const double framesSeconds = framesClock.seconds();
    const double seconds = total.seconds();

    nlohmann::json j;
    j["benchmark"] = "label_coords";
    j["input"] = seg;
    j["label"] = label;
    j["grid"] = r.field.x2u.grid.toString();
    j["voxels"] = r.maskVoxels;
    j["seconds"] = seconds;
    j["coords_seconds"] = coordsSeconds;
    j["frames_seconds"] = framesSeconds;
    j["stage_seconds"] = stages;
    j["goal_seconds"] = 5.0;
    j["peak_mb"] = peakMemoryMB();
    j["machine"] = machineDescription();
    j["threads"] = threadCount();
    j["coverage"] = r.coverage;
    j["tau_min"] = r.tauMin;
    j["tau_max"] = r.tauMax;
    j["components"] = r.components;
    j["fallback_voxels"] = r.fallbackVoxels;
    j["u_iterations"] = r.uIterations;
    j["v_iterations"] = r.vIterations;
    j["degenerate_frames"] = frames.degenerate;
    std::ofstream(argv[1]) << j.dump(2) << "\n";
    std::printf("%s\n", j.dump().c_str());
    return 0;
  } catch (const Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
