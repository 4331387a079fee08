#pragma once
// Report: the report.json every command writes beside its outputs: the command, its
// parameters, the seed and thread count, seconds per stage, peak memory (MB), the
// machine, the anatex version and the command's own figures.
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "anatex/core/system.h"

namespace anatex {

class Report {
 public:
  explicit Report(std::string command);
  nlohmann::json& parameters() { return json_["parameters"]; }
  nlohmann::json& figures() { return json_["figures"]; }
  nlohmann::json& json() { return json_; }
  void setSeed(std::uint64_t seed) { json_["seed"] = seed; }
  // Records the seconds of a finished stage (stages keep their order) and, when >= 0,
  // its peak resident memory in MB ("peak_mb").
  void addStage(const std::string& name, double seconds, double peakMB = -1);
  // Times f() as stage `name`, with its peak memory (core/system.h stagePeakMemoryMB:
  // the resident peak while the stage ran, the memory held from earlier stages
  // included), and returns its result. Stages do not nest.
  template <class F>
  auto stage(const std::string& name, F&& f) {
    Stopwatch sw;
    resetStagePeak();
    if constexpr (std::is_void_v<decltype(f())>) {
      f();
      addStage(name, sw.seconds(), stagePeakMemoryMB());
    } else {
      auto r = f();
      addStage(name, sw.seconds(), stagePeakMemoryMB());
      return r;
    }
  }
  // Fills total seconds, peak memory and the machine, then writes the JSON.
  void write(const std::filesystem::path& path);

 private:
  nlohmann::json json_;
  Stopwatch total_;
};

// Writes JSON (pretty, 2 spaces) to path; throws anatex::Error naming the path.
void writeJson(const std::filesystem::path& path, const nlohmann::json& j);
// Reads JSON; throws anatex::Error naming the file and the parse position.
nlohmann::json readJson(const std::filesystem::path& path);

}  // namespace anatex
