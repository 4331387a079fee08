// Smooth outlines (issue 19, "Smooth anatomy"): the smoothness figures for the
// smooth renderer (render/boundary.h) and the mask-based one of before (smooth = false),
// in one binary.
//
// Usage: bench_smooth [out.json] [runs=3] [imagesDir]
// The ellipsoid phantom (anatex phantom ellipsoid: semi-axes 40, 25, 15 mm) labelled at
// 3 mm, and the same ellipsoid turned 30 degrees about x and y (labelled from the
// analytic formula); cuts through the centre normal to each of its axes at 0.1 mm per
// pixel; figures: the drawn outline's mean and largest distance to the analytic ellipse
// (mm) and its total turning (radians, at 0.5 mm steps; 2 pi for a convex outline).
// Also the seconds of smoothBoundary (median of `runs`) and of the cut. JSON with seconds,
// peak MB and the machine; with imagesDir, the cuts of the phantom normal to z
// (smooth-ellipsoid-{mask,smooth}.png).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../tests/render/smooth_util.h"
#include "anatex/core/parallel.h"
#include "anatex/core/system.h"
#include "anatex/io/png_io.h"
#include "anatex/phantom/phantoms.h"
#include "anatex/render/boundary.h"

using namespace anatex;
using json = nlohmann::json;

int main(int argc, char** argv) {
  const std::string outPath = argc > 1 ? argv[1] : "bench_smooth.json";
  const int runs = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  const std::string images = argc > 3 ? argv[3] : "";
  setThreadCount(2);
  json j;
  j["machine"] = machineDescription();
  j["threads"] = threadCount();
  PhantomOptions po;
  po.spacing = 3;
  const Phantom P = makePhantom(po);
  const Mat3 R = testutil::rotation(30, 30);
  const MaskVolume rotated = testutil::rotatedEllipsoidLabel(40, 25, 15, R, 3.0, 10);
  const double axes[3] = {40, 25, 15};
  const int pairs[3][2] = {{0, 1}, {1, 2}, {0, 2}};
  const char* normal[3] = {"z", "x", "y"};
  std::printf("%-10s %-6s %-7s %10s %10s %10s\n", "ellipsoid", "cut", "render", "mean mm", "max mm", "turning");
  for (int c = 0; c < 2; ++c) {
    const MaskVolume& label = c == 0 ? P.label : rotated;
    const Mat3 frame = c == 0 ? Mat3::Identity() : R;
    const std::string name = c == 0 ? "phantom" : "rotated";
    for (int q = 0; q < 3; ++q)
      for (bool smooth : {false, true}) {
        Image2D im;
        Stopwatch sw;
        OutlineFigures F = testutil::ellipsoidCutFigures(label, frame, pairs[q][0], pairs[q][1], axes[pairs[q][0]],
                                                         axes[pairs[q][1]], smooth, &im);
        const double sec = sw.seconds();
        const std::string render = smooth ? "smooth" : "mask";
        std::printf("%-10s %-6s %-7s %10.3f %10.3f %10.3f\n", name.c_str(), normal[q], render.c_str(), F.meanDistance,
                    F.maxDistance, F.totalTurning);
        j["outline"][name][std::string("normal_") + normal[q]][render] = {
            {"mean_distance_mm", F.meanDistance}, {"max_distance_mm", F.maxDistance},
            {"total_turning_rad", F.totalTurning}, {"turning_over_2pi", F.totalTurning / (2 * M_PI)},
            {"seconds", sec}, {"pixels", im.width * im.height}};
        if (!images.empty() && c == 0 && q == 0) {
          std::filesystem::create_directories(images);
          writePng(images + "/smooth-ellipsoid-" + render + ".png", im);
        }
      }
  }
  std::vector<double> t;
  for (int r = 0; r < runs; ++r) {
    Stopwatch sw;
    Volume<float> phi = smoothBoundary(P.label);
    t.push_back(sw.seconds());
  }
  std::sort(t.begin(), t.end());
  j["boundary_3mm_phantom"] = {{"voxels", P.label.size()}, {"seconds_median", t[t.size() / 2]}};
  // a demo-sized grid: the scm phantom at 1 mm
  PhantomOptions so;
  so.shape = "scm";
  so.spacing = 1;
  const Phantom S = makePhantom(so);
  t.clear();
  for (int r = 0; r < runs; ++r) {
    Stopwatch sw;
    Volume<float> phi = smoothBoundary(S.label);
    t.push_back(sw.seconds());
  }
  std::sort(t.begin(), t.end());
  j["boundary_scm_1mm"] = {{"voxels", S.label.size()}, {"seconds_median", t[t.size() / 2]}};
  std::printf("smoothBoundary: 3 mm phantom (%zu voxels) %.3f s, scm at 1 mm (%zu voxels) %.3f s\n", P.label.size(),
              j["boundary_3mm_phantom"]["seconds_median"].get<double>(), S.label.size(), t[t.size() / 2]);
  j["peak_memory_mb"] = peakMemoryMB();
  std::FILE* f = std::fopen(outPath.c_str(), "w");
  if (!f) return 1;
  std::fputs(j.dump(2).c_str(), f);
  std::fclose(f);
  return 0;
}
