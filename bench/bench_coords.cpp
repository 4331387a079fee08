// Benchmark: X2U map + frames + regions (+ streamlines) of a phantom on a 256^3 grid.
// Usage: bench_coords [out.json] [runs=3]
// Writes JSON with the seconds of every run and stage, their medians, peak memory (MB)
// and the machine. Issue 2's goal: <= 10 s on the 2-core reference machine.
#include <algorithm>
#include <cstdlib>
#include <map>
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/coords/model_coordinates.h"
#include "anatex/core/parallel.h"
#include "anatex/core/system.h"
#include "anatex/io/report.h"
#include "anatex/phantom/ellipsoid.h"

using namespace anatex;

static double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

int main(int argc, char** argv) {
  std::string outPath = argc > 1 ? argv[1] : "bench_coords.json";
  int runs = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  setThreadCount(0);
  // An ellipsoid that fills most of a 256^3 grid at 1 mm.
  EllipsoidAxes ax{120, 80, 50};
  MRep model = ellipsoidMRep(ax, 17, 17);
  Grid grid;
  grid.size = {256, 256, 256};
  grid.spacing = Vec3::Ones();
  grid.origin = Vec3::Constant(-127.5);
  nlohmann::json j;
  j["benchmark"] = "coords_phantom_256";
  j["machine"] = machineDescription();
  j["threads"] = threadCount();
  j["grid"] = grid.toString();
  j["model"] = "ellipsoid 120,80,50 mm, 17 x 17 atoms";
  std::vector<double> totals, withoutStreamlines;
  std::map<std::string, std::vector<double>> stages;
  for (int r = 0; r < runs; ++r) {
    CoordsOptions opt;
    Stopwatch sw;
    ModelCoordinates mc = coordinatesFromMRep(model, "bench", grid, nullptr, opt);
    double t = sw.seconds();
    totals.push_back(t);
    double sl = 0;
    for (auto& [name, s] : mc.stageSeconds) {
      stages[name].push_back(s);
      if (name == "streamlines") sl = s;
    }
    withoutStreamlines.push_back(t - sl);
    j["voxels_with_coordinates"] = mc.figures["voxels_with_coordinates"];
    j["tetrahedra"] = mc.figures["tetrahedra"];
    std::fprintf(stderr, "run %d: %.2f s\n", r + 1, t);
  }
  j["runs"] = runs;
  j["seconds_runs"] = totals;
  j["seconds_median"] = median(totals);
  j["seconds_median_x2u_frames_regions"] = median(withoutStreamlines);
  for (auto& [name, v] : stages) j["stage_seconds_median"][name] = median(v);
  j["peak_memory_mb"] = peakMemoryMB();
  writeJson(outPath, j);
  std::printf("%s\n", j.dump(2).c_str());
  return 0;
}
