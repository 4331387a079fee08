// bench_synth: seconds and peak memory of solid synthesis (synth::synthesize) per size.
//   bench_synth [OUT.json] [sizes...]      (default bench_synth.json, sizes 64 128 256)
// Each size runs $ANATEX_BENCH_REPEATS times (default 3); the JSON gives every run and the
// medians (seconds, cpu_seconds; peak_mb is the largest). $ANATEX_BENCH_SCHEDULE=average
// times synth::useAverageSchedule (`anatex synth --schedule average`, with the levels of
// synth::averageScheduleLevels: 1 for gravel), one-level-average the same with one level,
// instead of the library's default (levels).
// Exemplar: ../shared/data/exemplars/gravel.png (downsampled to 128 x 128, the issue's
// setting) when present, else a synthetic 128 x 128 blob texture. Every size runs in a
// forked child so that its peak resident memory (wait4 ru_maxrss) is its own.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/core/parallel.h"
#include "anatex/core/random.h"
#include "anatex/core/system.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "anatex/synth/synth.h"

using namespace anatex;

namespace {
Image2D syntheticExemplar() {
  Image2D img(128, 128, 1);
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x) img.at(x, y, 0) = static_cast<std::uint8_t>(90 + 40 * uniform01(9, x, y));
  for (int d = 0; d < 400; ++d) {
    double cx = uniform01(9, 2, d) * 128, cy = uniform01(9, 3, d) * 128, r = 2 + 4 * uniform01(9, 4, d);
    for (int y = 0; y < 128; ++y)
      for (int x = 0; x < 128; ++x)
        if ((x - cx) * (x - cx) + (y - cy) * (y - cy) < r * r) img.at(x, y, 0) = d % 2 ? 40 : 210;
  }
  return img;
}
}  // namespace

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "bench_synth.json";
  std::vector<int> sizes;
  for (int i = 2; i < argc; ++i) sizes.push_back(std::stoi(argv[i]));
  if (sizes.empty()) sizes = {64, 128, 256};
  // The exemplar: $ANATEX_BENCH_EXEMPLAR, else ../shared/data/exemplars/gravel.png from the
  // repository root (the working directory, or three folders above this executable).
  std::string path;
  if (const char* e = std::getenv("ANATEX_BENCH_EXEMPLAR")) path = e;
  for (const std::filesystem::path& cand :
       {std::filesystem::path("../shared/data/exemplars/gravel.png"),
        std::filesystem::read_symlink("/proc/self/exe").parent_path() / "../../../shared/data/exemplars/gravel.png"})
    if (path.empty() && std::filesystem::exists(cand)) path = cand.lexically_normal().string();
  synth::Exemplar ex;
  std::string exName;
  if (!path.empty() && std::filesystem::exists(path)) {
    ex.image = readImage2D(path);
    exName = path + " (downsampled to 128 px)";
  } else {
    ex.image = syntheticExemplar();
    exName = "synthetic 128x128 blobs";
  }
  setThreadCount(0);
  nlohmann::json j;
  j["machine"] = machineDescription();
  j["threads"] = threadCount();
  j["exemplar"] = exName;
  // $ANATEX_BENCH_SCHEDULE: levels (the library default), average (synth::useAverageSchedule
  // with synth::averageScheduleLevels), one-level-average (the same with one level).
  std::string schedule = "levels";
  if (const char* e = std::getenv("ANATEX_BENCH_SCHEDULE")) schedule = e;
  int averageLevels = 0;  // 0: the levels schedule
  double correlation = 0;
  if (schedule == "average") {
    const Image2D prep = synth::preparedExemplar(ex.image, synth::SynthOptions{}.exemplarSize);
    averageLevels = synth::averageScheduleLevels({&prep, &prep, &prep}, synth::SynthOptions{}.taps, &correlation);
    j["exemplar_correlation"] = correlation;
  } else if (schedule == "one-level-average") {
    averageLevels = 1;
  } else if (schedule != "levels") {
    std::fprintf(stderr, "ANATEX_BENCH_SCHEDULE must be levels, average or one-level-average (got '%s')\n",
                 schedule.c_str());
    return 1;
  }
  j["schedule"] = schedule;
  if (averageLevels) j["average_levels"] = averageLevels;
  int repeats = 3;
  if (const char* e = std::getenv("ANATEX_BENCH_REPEATS")) repeats = std::max(1, std::atoi(e));
  j["repeats"] = repeats;
  j["runs"] = nlohmann::json::array();
  for (int n : sizes) {
    nlohmann::json reps = nlohmann::json::array();
    for (int rep = 0; rep < repeats; ++rep) {
      int fd[2];
      if (pipe(fd) != 0) return 1;
      pid_t pid = fork();
      if (pid == 0) {
        close(fd[0]);
        synth::SynthOptions o;
        o.size = n;
        o.periodic = true;
        if (averageLevels) synth::useAverageSchedule(o, averageLevels);
        Stopwatch sw;
        synth::SynthResult r = synth::synthesize(ex, o);
        double s = sw.seconds();
        nlohmann::json levels = nlohmann::json::array();
        for (const auto& l : r.levels)
          levels.push_back({{"size", l.size}, {"final_energy", l.finalEnergy}, {"final_normalised", l.finalNormalised}});
        nlohmann::json c = {{"seconds", s},
                            {"stages", r.stages},
                            {"final_energy", r.iterations.back().energy},
                            {"final_normalised_energy", r.iterations.back().normalisedEnergy},
                            {"levels", levels}};
        std::string txt = c.dump();
        if (write(fd[1], txt.data(), txt.size()) < 0) _exit(2);
        close(fd[1]);
        _exit(0);
      }
      close(fd[1]);
      std::string txt;
      char buf[4096];
      for (ssize_t k; (k = read(fd[0], buf, sizeof buf)) > 0;) txt.append(buf, k);
      close(fd[0]);
      int status = 0;
      rusage ru{};
      wait4(pid, &status, 0, &ru);
      nlohmann::json run = {{"size", n}, {"peak_mb", ru.ru_maxrss / 1024.0},
                            {"cpu_seconds", ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 + ru.ru_stime.tv_sec +
                                                ru.ru_stime.tv_usec * 1e-6}};
      if (WIFEXITED(status) && WEXITSTATUS(status) == 0 && !txt.empty()) {
        nlohmann::json c = nlohmann::json::parse(txt);
        run["seconds"] = c["seconds"];
        run["stages"] = c["stages"];
        run["final_energy"] = c["final_energy"];
        run["final_normalised_energy"] = c["final_normalised_energy"];
        run["levels"] = c["levels"];
      } else {
        run["error"] = "child failed";
      }
      std::fprintf(stderr, "size %d run %d: %s\n", n, rep + 1, run.dump().c_str());
      reps.push_back(run);
    }
    // Medians over the repeats (the median run's stages and figures), largest peak memory.
    std::vector<nlohmann::json> ok;
    for (const auto& r : reps)
      if (!r.contains("error")) ok.push_back(r);
    nlohmann::json run = {{"size", n}, {"repeats", reps}};
    if (ok.empty()) {
      run["error"] = "every run failed";
    } else {
      std::sort(ok.begin(), ok.end(), [](const nlohmann::json& a, const nlohmann::json& b) {
        return a["seconds"].get<double>() < b["seconds"].get<double>();
      });
      const nlohmann::json& med = ok[ok.size() / 2];
      std::vector<double> cpu;
      double peak = 0;
      for (const auto& r : ok) {
        cpu.push_back(r["cpu_seconds"].get<double>());
        peak = std::max(peak, r["peak_mb"].get<double>());
      }
      std::sort(cpu.begin(), cpu.end());
      run["seconds"] = med["seconds"];
      run["cpu_seconds"] = cpu[cpu.size() / 2];
      run["peak_mb"] = peak;
      run["stages"] = med["stages"];
      run["final_energy"] = med["final_energy"];
      run["final_normalised_energy"] = med["final_normalised_energy"];
      run["levels"] = med["levels"];
    }
    j["runs"].push_back(run);
  }
  writeJson(out, j);
  return 0;
}
