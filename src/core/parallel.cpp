#include "anatex/core/parallel.h"

namespace anatex {

void setThreadCount(int n) {
  if (n <= 0) n = omp_get_num_procs();
  omp_set_num_threads(n);
}

int threadCount() { return omp_get_max_threads(); }

}  // namespace anatex
