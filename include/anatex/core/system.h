#pragma once
// Process and machine facts for reports and benchmarks.
#include <chrono>
#include <string>

namespace anatex {

// Peak resident memory of this process so far, in MB (getrusage ru_maxrss, and the
// peaks seen before each resetStagePeak()).
double peakMemoryMB();
// The peak resident memory since the last resetStagePeak(), in MB (/proc/self/status
// VmHWM; reset through /proc/self/clear_refs, Linux >= 4.0). Where the reset is not
// allowed it is the process's peak so far. For per-stage figures (io/report.h).
void resetStagePeak();
double stagePeakMemoryMB();

// The memory this process may still take, in bytes: the kernel's MemAvailable
// (/proc/meminfo), or the cgroup's memory.max less its memory.current when that is
// smaller (a container). 0 when neither can be read.
double availableMemoryBytes();

// "1.2 GB", "840 MB", "3.4 TB": bytes in decimal units, 2-3 significant digits.
std::string bytesText(double bytes);

// "CPU model, N cores, M GiB" of this machine.
std::string machineDescription();

// Wall-clock stopwatch.
class Stopwatch {
 public:
  Stopwatch() : t0_(std::chrono::steady_clock::now()) {}
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  }
  void reset() { t0_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace anatex
