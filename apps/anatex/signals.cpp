// Ctrl-C and SIGTERM (issue 20, item 6): stop within a second, leave --out as it was,
// exit 130.
//
// The handler only does async-signal-safe things: it asks every long call to stop
// (requestCancel(): the next Progress::update throws Cancelled, main() unwinds, each
// OutputDir's destructor removes its staging folder, and main returns 130) and wakes a
// watchdog thread. A stage can run for a while between two progress updates (a distance
// map inside ITK, a compressed write), so the watchdog gives the cooperative stop
// kGraceSeconds; if the process is still running then, or a second signal comes, it
// removes every staging folder itself (OutputDir::abandonAll) and ends the process with
// _exit(130). Nothing else is touched: the files already in --out stay as they were.
#include <errno.h>
#include <semaphore.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <thread>

#include "anatex/core/progress.h"
#include "anatex/io/output_dir.h"
#include "common.h"

namespace anatex::cli {

namespace {

constexpr double kGraceSeconds = 0.6;
sem_t gSignalled;
std::atomic<bool> gReported{false};

void onSignal(int) {
  requestCancel();
  sem_post(&gSignalled);  // async-signal-safe
}

void watchdog() {
  while (sem_wait(&gSignalled) != 0 && errno == EINTR) {
  }
  timespec deadline{};
  clock_gettime(CLOCK_REALTIME, &deadline);
  const long ns = deadline.tv_nsec + static_cast<long>(kGraceSeconds * 1e9);
  deadline.tv_sec += ns / 1000000000L;
  deadline.tv_nsec = ns % 1000000000L;
  while (sem_timedwait(&gSignalled, &deadline) != 0 && errno == EINTR) {
  }
  OutputDir::abandonAll();
  _exit(cancelledExit());
}

}  // namespace

int cancelledExit() {
  if (!gReported.exchange(true)) {
    std::fputs("anatex: cancelled\n", stderr);
    std::fflush(stderr);
  }
  return 130;
}

void installSignalHandlers() {
  sem_init(&gSignalled, 0, 0);
  std::thread(watchdog).detach();
  struct sigaction sa {};
  sa.sa_handler = onSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

}  // namespace anatex::cli
