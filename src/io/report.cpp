#include "anatex/io/report.h"

#include <fstream>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"

namespace anatex {

Report::Report(std::string command) {
  json_["command"] = std::move(command);
  json_["anatex_version"] = ANATEX_VERSION;
  json_["parameters"] = nlohmann::json::object();
  json_["stages"] = nlohmann::json::array();
  json_["figures"] = nlohmann::json::object();
}

void Report::addStage(const std::string& name, double seconds, double peakMB) {
  nlohmann::json st = {{"name", name}, {"seconds", seconds}};
  if (peakMB >= 0) st["peak_mb"] = peakMB;
  json_["stages"].push_back(std::move(st));
}

void Report::write(const std::filesystem::path& path) {
  json_["seconds_total"] = total_.seconds();
  json_["peak_memory_mb"] = peakMemoryMB();
  json_["threads"] = threadCount();
  json_["machine"] = machineDescription();
  writeJson(path, json_);
}

void writeJson(const std::filesystem::path& path, const nlohmann::json& j) {
  std::ofstream f(path);
  if (!f) fail("{}: cannot open for writing", path.string());
  f << j.dump(2) << '\n';
  f.flush();
  if (!f) fail("{}: write failed", path.string());
}

nlohmann::json readJson(const std::filesystem::path& path) {
  std::ifstream f(path);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fail("{}: no such file", path.string());
  if (!f) fail("{}: cannot open", path.string());
  try {
    return nlohmann::json::parse(f);
  } catch (const nlohmann::json::parse_error& e) {
    fail("{}: not valid JSON (byte {}): {}", path.string(), e.byte, e.what());
  } catch (const nlohmann::json::exception& e) {  // e.g. out_of_range: a number too large for a double
    fail("{}: not valid JSON: {}", path.string(), e.what());
  }
}

}  // namespace anatex
