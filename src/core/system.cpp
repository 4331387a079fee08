#include "anatex/core/system.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <fstream>
#include <string>

#include <fmt/format.h>

namespace anatex {

namespace {
std::atomic<double> gPeakBeforeReset{0.0};

// VmHWM of /proc/self/status in MB; < 0 when unreadable.
double vmHwmMB() {
  std::ifstream st("/proc/self/status");
  for (std::string line; std::getline(st, line);)
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // kB
  return -1;
}
}  // namespace

double peakMemoryMB() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  // ru_maxrss is in KiB on Linux; it follows the same high-water mark resetStagePeak() resets
  return std::max({static_cast<double>(ru.ru_maxrss) / 1024.0, vmHwmMB(), gPeakBeforeReset.load()});
}

void resetStagePeak() {
  const double now = std::max(peakMemoryMB(), 0.0);
  double seen = gPeakBeforeReset.load();
  while (now > seen && !gPeakBeforeReset.compare_exchange_weak(seen, now)) {
  }
  std::ofstream("/proc/self/clear_refs") << "5";
}

double stagePeakMemoryMB() {
  const double v = vmHwmMB();
  return v >= 0 ? v : peakMemoryMB();
}

namespace {
// The first number in a file (cgroup v2 files hold one, or "max"); < 0 when unreadable.
double fileNumber(const char* path) {
  std::ifstream f(path);
  double v = -1;
  if (!(f >> v)) return -1;
  return v;
}
}  // namespace

double availableMemoryBytes() {
  double avail = 0;
  std::ifstream mi("/proc/meminfo");
  for (std::string line; std::getline(mi, line);)
    if (line.rfind("MemAvailable:", 0) == 0) {
      avail = std::stod(line.substr(13)) * 1024.0;  // kB
      break;
    }
  const double max = fileNumber("/sys/fs/cgroup/memory.max"), cur = fileNumber("/sys/fs/cgroup/memory.current");
  if (max > 0) {
    const double room = std::max(0.0, max - std::max(0.0, cur));
    if (avail <= 0 || room < avail) avail = room;
  }
  return avail;
}

std::string bytesText(double b) {
  const char* units[] = {"B", "kB", "MB", "GB", "TB", "PB", "EB"};
  int u = 0;
  while (b >= 1000 && u < 6) {
    b /= 1000;
    ++u;
  }
  return b >= 100 || u == 0 ? fmt::format("{:.0f} {}", b, units[u]) : fmt::format("{:.{}f} {}", b, b >= 10 ? 0 : 1, units[u]);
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
