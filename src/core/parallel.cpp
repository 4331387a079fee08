#include "anatex/core/parallel.h"

#include <exception>

namespace anatex {

void setThreadCount(int n) {
  if (n <= 0) n = omp_get_num_procs();
  omp_set_num_threads(n);
}

int threadCount() { return omp_get_max_threads(); }

void parallelTasks(const std::vector<std::function<void()>>& tasks) {
  std::vector<std::exception_ptr> errors(tasks.size());
  parallelForDynamic(static_cast<std::int64_t>(tasks.size()), 1, [&](std::int64_t i) {
    try {
      tasks[i]();
    } catch (...) {
      errors[i] = std::current_exception();
    }
  });
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace anatex
