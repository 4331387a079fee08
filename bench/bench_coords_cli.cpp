// Benchmark of `anatex coords` all told, writing included (issue 20's goal: <= 10 s on the
// 2-core reference machine), on the ellipsoid phantom of semi-axes 126, 100, 60 mm at 1 mm
// (`anatex phantom ellipsoid --axes 126 100 60`: a 273 x 221 x 141 grid, 8.5 M voxels).
// Usage: bench_coords_cli [out.json] [runs=3] [anatex binary]
// Runs the CLI `runs` times into a temporary folder and writes the wall seconds of every
// run, their median, the stages of the median run (the report's: scan conversion,
// frames, regions, write; streamlines are traced only with --streamlines), its peak memory and
// the machine.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "anatex/core/system.h"
#include "anatex/io/report.h"
#include "cli_bench.h"

using namespace anatex;
namespace fs = std::filesystem;

int main(int argc, char** argv) {
  const std::string outPath = argc > 1 ? argv[1] : "bench_coords_cli.json";
  const int runs = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  const fs::path cli =
      argc > 3 ? fs::path(argv[3]) : fs::canonical("/proc/self/exe").parent_path().parent_path() / "bin" / "anatex";
  const fs::path tmp = fs::temp_directory_path() / ("anatex-bench-coords-cli-" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  const std::string q = "\"" + cli.string() + "\"";
  if (std::system((q + " phantom ellipsoid --axes 126 100 60 --quiet --out \"" + (tmp / "p").string() + "\"").c_str())) {
    std::fprintf(stderr, "bench_coords_cli: anatex phantom failed\n");
    return 1;
  }
  std::vector<double> secs;
  std::vector<nlohmann::json> reports;
  for (int r = 0; r < runs; ++r) {
    fs::remove_all(tmp / "c");
    Stopwatch sw;
    const std::string cmd = q + " coords --quiet --mrep \"" + (tmp / "p" / "model.mrep.json").string() +
                            "\" --reference \"" + (tmp / "p" / "ct.nii.gz").string() + "\" --out \"" +
                            (tmp / "c").string() + "\"";
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "bench_coords_cli: %s failed\n", cmd.c_str());
      return 1;
    }
    secs.push_back(sw.seconds());
    reports.push_back(readJson(tmp / "c" / "report.json"));
    std::fprintf(stderr, "run %d: %.1f s\n", r + 1, secs.back());
  }
  fs::remove_all(tmp);
  const nlohmann::json j = bench::cliRunsJson("coords_cli_ellipsoid_273x221x141", secs, reports);
  writeJson(outPath, j);
  std::printf("%s\n", j.dump(2).c_str());
  return 0;
}
