// Benchmark of issue 20's gray-as-RGB goal: "an RGB-saved gray exemplar costs the same as
// the gray one". `anatex synth --exemplar E --size S` (the default cube schedule) on
// ../shared/data/exemplars/gravel.png (8-bit gray; relative to the repository root) and on an RGB copy of it (R = G = B,
// written here), alternated in one run so that both see the same machine load.
// Usage: bench_gray_rgb [out.json] [runs=3] [size=64] [anatex binary]
// Writes, per variant, the wall seconds of every run and their median, the ratio of the
// medians (RGB / gray), whether the two solids have the same voxels, and the machine.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "anatex/core/system.h"
#include "anatex/io/image_io.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"

using namespace anatex;
namespace fs = std::filesystem;

namespace {
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
}  // namespace

int main(int argc, char** argv) {
  const std::string outPath = argc > 1 ? argv[1] : "bench_gray_rgb.json";
  const int runs = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  const int size = argc > 3 ? std::max(8, std::atoi(argv[3])) : 64;
  const fs::path cli =
      argc > 4 ? fs::path(argv[4]) : fs::canonical("/proc/self/exe").parent_path().parent_path() / "bin" / "anatex";
  // relative to the repository root, where scripts/run-benchmarks.sh runs
  const fs::path gravel = fs::absolute("../shared/data/exemplars/gravel.png");
  if (!fs::exists(gravel)) {
    std::fprintf(stderr, "bench_gray_rgb: skipped, %s is absent\n", gravel.string().c_str());
    return 0;
  }
  const fs::path tmp = fs::temp_directory_path() / ("anatex-bench-gray-rgb-" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  const Image2D gray = readImage2D(gravel);
  Image2D rgb(gray.width, gray.height, 3);
  for (int y = 0; y < gray.height; ++y)
    for (int x = 0; x < gray.width; ++x)
      for (int c = 0; c < 3; ++c) rgb.at(x, y, c) = gray.at(x, y, 0);
  writePng(tmp / "gravel-rgb.png", rgb);
  const std::vector<std::pair<std::string, fs::path>> variants = {{"gray", gravel}, {"rgb", tmp / "gravel-rgb.png"}};
  nlohmann::json j;
  j["benchmark"] = "synth_gray_vs_rgb_copy_gravel";
  j["machine"] = machineDescription();
  j["size"] = size;
  j["runs"] = runs;
  std::vector<std::vector<double>> secs(variants.size());
  for (int r = 0; r < runs; ++r)
    for (std::size_t v = 0; v < variants.size(); ++v) {
      const fs::path out = tmp / variants[v].first;
      fs::remove_all(out);
      const std::string cmd = "\"" + cli.string() + "\" synth --quiet --exemplar \"" + variants[v].second.string() +
                              "\" --size " + std::to_string(size) + " --out \"" + out.string() + "\"";
      Stopwatch sw;
      if (std::system(cmd.c_str()) != 0) {
        std::fprintf(stderr, "bench_gray_rgb: %s failed\n", cmd.c_str());
        return 1;
      }
      secs[v].push_back(sw.seconds());
      std::fprintf(stderr, "run %d %s: %.1f s\n", r + 1, variants[v].first.c_str(), secs[v].back());
    }
  for (std::size_t v = 0; v < variants.size(); ++v) {
    const nlohmann::json rep = readJson(tmp / variants[v].first / "report.json");
    j[variants[v].first] = {{"exemplar", variants[v].second.filename().string()},
                            {"seconds_runs", secs[v]},
                            {"seconds_median", median(secs[v])},
                            {"peak_memory_mb", rep["peak_memory_mb"]}};
  }
  j["ratio_rgb_over_gray"] = median(secs[1]) / median(secs[0]);
  // the solids: written as the user gave the exemplar (gray: 1 channel, RGB copy: 3), the same values
  std::vector<std::string> solids;
  for (const auto& e : fs::directory_iterator(tmp / "gray"))
    if (e.path().string().size() > 7 && e.path().string().ends_with(".nii.gz")) solids.push_back(e.path().filename().string());
  bool same = !solids.empty();
  for (const auto& f : solids) {
    if (!fs::exists(tmp / "rgb" / f)) {
      same = false;
      continue;
    }
    const ImageInfo a = readImageInfo(tmp / "gray" / f), b = readImageInfo(tmp / "rgb" / f);
    j["channels"][f] = {a.components, b.components};
    if (a.components == 1 && b.components == 3) {
      const auto g = readImage<std::uint8_t>(tmp / "gray" / f);
      const auto c = readImage<RGB8>(tmp / "rgb" / f);
      for (std::size_t n = 0; n < g.size() && same; ++n) same = c[n][0] == g[n] && c[n][1] == g[n] && c[n][2] == g[n];
    }
  }
  j["same_voxels"] = same;
  fs::remove_all(tmp);
  writeJson(outPath, j);
  std::printf("%s\n", j.dump(2).c_str());
  return 0;
}
