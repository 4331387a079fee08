#pragma once
// Process and machine facts for reports and benchmarks.
#include <chrono>
#include <string>

namespace anatex {

// Peak resident memory of this process so far, in MB (getrusage ru_maxrss).
double peakMemoryMB();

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
