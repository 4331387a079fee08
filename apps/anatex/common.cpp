#include "common.h"

#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>

#include "anatex/core/parallel.h"
#include "anatex/core/system.h"

namespace anatex::cli {

void addCommonOptions(CLI::App* sub, CommonOptions& o) {
  sub->add_option("--out", o.out, "Output folder (created if missing)")->required();
  sub->add_option("--seed", o.seed, "Random seed; the same seed gives the same bytes")->capture_default_str();
  sub->add_option("--threads", o.threads, "Worker threads (0: all cores)")->capture_default_str()
      ->check(CLI::Range(0, 1024));
  sub->add_flag("--quiet,-q", o.quiet, "No progress bar or messages");
}

void applyCommon(const CommonOptions& o) { setThreadCount(o.threads); }

Progress makeProgress(const CommonOptions& o) {
  if (o.quiet || !::isatty(STDERR_FILENO)) return {};
  struct State {
    std::string stage;
    int last = -1;
    Stopwatch sw;
  };
  auto st = std::make_shared<State>();
  return Progress([st](std::string_view stage, double f) {
    int pct = static_cast<int>(f * 100.0 + 0.5);
    if (stage != st->stage) {
      if (!st->stage.empty()) std::fputc('\n', stderr);
      st->stage = std::string(stage);
      st->last = -1;
      st->sw.reset();
    }
    if (pct != st->last) {
      st->last = pct;
      int width = 30, filled = pct * width / 100;
      std::fprintf(stderr, "\r%-22.22s [%.*s%*s] %3d%% %6.1fs", st->stage.c_str(), filled,
                   "##############################", width - filled, "", pct, st->sw.seconds());
      if (pct >= 100) {
        std::fputc('\n', stderr);
        st->stage.clear();
      }
      std::fflush(stderr);
    }
    return true;
  });
}

void info(const CommonOptions& o, const std::string& line) {
  if (!o.quiet) std::fprintf(stderr, "%s\n", line.c_str());
}

}  // namespace anatex::cli
