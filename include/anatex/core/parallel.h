#pragma once
// The one parallel helper (libigl's parallel_for). Algorithm code never creates
// threads itself. Work is split in fixed contiguous chunks (OpenMP static schedule),
// so any reduction a caller does per chunk in index order is thread-count independent.
#include <cstdint>
#include <functional>
#include <vector>

#include <omp.h>

namespace anatex {

// Sets the number of worker threads for all later parallel calls; n <= 0 means all cores.
void setThreadCount(int n);
int threadCount();

// Calls f(i) for i in [0, n) in parallel. f must only write state owned by i.
template <class F>
void parallelFor(std::int64_t n, F&& f) {
#pragma omp parallel for schedule(static)
  for (std::int64_t i = 0; i < n; ++i) f(i);
}

// Like parallelFor, but with dynamic chunks of `chunk` items for unbalanced work.
template <class F>
void parallelForDynamic(std::int64_t n, std::int64_t chunk, F&& f) {
#pragma omp parallel for schedule(dynamic, chunk)
  for (std::int64_t i = 0; i < n; ++i) f(i);
}

// Runs independent tasks at the same time on the worker threads (one task per thread at
// a time, taken in list order), e.g. the files of a command's outputs, whose writing is
// mostly single-threaded (ITK's conversion, the disk). Parallel loops inside a task run
// on that task's thread alone (OpenMP does not nest). Each task must only touch its own
// state. When tasks throw, the first one's exception in list order is rethrown after all
// have ended.
void parallelTasks(const std::vector<std::function<void()>>& tasks);

}  // namespace anatex
