// The library's warnings through spdlog (contract in include/anatex/core/log.h).
#include "anatex/core/log.h"

#include <atomic>
#include <memory>

#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

namespace anatex {

namespace {

std::atomic<std::size_t> gWarnings{0};

spdlog::logger& logger() {
  // Unbuffered stderr sink (not the coloured one: the line must read the same in a file).
  static std::shared_ptr<spdlog::logger> l = [] {
    auto sink = std::make_shared<spdlog::sinks::stderr_sink_mt>();
    auto lg = std::make_shared<spdlog::logger>("anatex", sink);
    lg->set_pattern("%n: %l: %v");
    lg->set_level(spdlog::level::info);
    lg->flush_on(spdlog::level::warn);
    return lg;
  }();
  return *l;
}

}  // namespace

void logWarning(const std::string& line) {
  ++gWarnings;
  logger().warn("{}", line);
}

std::size_t warningCount() { return gWarnings.load(); }

}  // namespace anatex
