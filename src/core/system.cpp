#include "anatex/core/system.h"

#include <sys/resource.h>
#include <unistd.h>

#include <fstream>
#include <string>

#include <fmt/format.h>

namespace anatex {

double peakMemoryMB() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

std::string machineDescription() {
  std::string model = "unknown CPU";
  std::ifstream cpu("/proc/cpuinfo");
  for (std::string line; std::getline(cpu, line);) {
    if (line.rfind("model name", 0) == 0) {
      auto p = line.find(':');
      if (p != std::string::npos) model = line.substr(p + 2);
      break;
    }
  }
  long cores = sysconf(_SC_NPROCESSORS_ONLN);
  double gib = static_cast<double>(sysconf(_SC_PHYS_PAGES)) * sysconf(_SC_PAGE_SIZE) / (1024.0 * 1024 * 1024);
  return fmt::format("{}, {} cores, {:.0f} GiB", model, cores, gib);
}

}  // namespace anatex
