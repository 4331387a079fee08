#pragma once
// Shared by the benchmarks that time the CLI (bench_demo, bench_coords_cli): the JSON of
// `runs` timed runs, each with the report.json the command wrote.
#include <algorithm>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/core/system.h"

namespace anatex::bench {

// benchmark, machine, runs, seconds_runs, seconds_median, and of the median run its
// report's stages (stages_of_median_run), peak_memory_mb and threads.
inline nlohmann::json cliRunsJson(const std::string& name, const std::vector<double>& secs,
                                  const std::vector<nlohmann::json>& reports) {
  std::vector<double> sorted = secs;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted[sorted.size() / 2];
  const std::size_t mi = std::find(secs.begin(), secs.end(), median) - secs.begin();
  nlohmann::json j;
  j["benchmark"] = name;
  j["machine"] = machineDescription();
  j["runs"] = secs.size();
  j["seconds_runs"] = secs;
  j["seconds_median"] = median;
  j["stages_of_median_run"] = reports[mi]["stages"];
  j["peak_memory_mb"] = reports[mi]["peak_memory_mb"];
  j["threads"] = reports[mi]["threads"];
  return j;
}

}  // namespace anatex::bench
