// Benchmark of `anatex demo` (what `make demo` runs; issue 5's goal: <= 3 minutes on the
// 2-core reference machine). Usage: bench_demo [out.json] [runs=3] [anatex binary]
// Runs the CLI `runs` times into a temporary folder and writes the seconds of every run,
// their median, the per-stage seconds of the median run, the peak memory and the machine.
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
  std::string outPath = argc > 1 ? argv[1] : "bench_demo.json";
  int runs = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  fs::path cli = argc > 3 ? fs::path(argv[3]) : fs::canonical("/proc/self/exe").parent_path().parent_path() / "bin" / "anatex";
  fs::path tmp = fs::temp_directory_path() / ("anatex-bench-demo-" + std::to_string(::getpid()));
  std::vector<double> secs;
  std::vector<nlohmann::json> reports;
  for (int r = 0; r < runs; ++r) {
    fs::remove_all(tmp);
    Stopwatch sw;
    std::string cmd = "\"" + cli.string() + "\" demo --quiet --out \"" + tmp.string() + "\"";
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "bench_demo: %s failed\n", cmd.c_str());
      return 1;
    }
    secs.push_back(sw.seconds());
    reports.push_back(readJson(tmp / "report.json"));
    std::fprintf(stderr, "run %d: %.1f s\n", r + 1, secs.back());
  }
  fs::remove_all(tmp);
  const nlohmann::json j = bench::cliRunsJson("demo", secs, reports);
  writeJson(outPath, j);
  std::printf("%s\n", j.dump(2).c_str());
  return 0;
}
