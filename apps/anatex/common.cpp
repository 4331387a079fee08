#include "common.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"
#include "anatex/core/system.h"
#include "anatex/io/image_io.h"
#include "anatex/io/output_dir.h"
#include "anatex/io/report.h"
#include "anatex/pipeline/memory.h"
#include "anatex/pipeline/run_scene.h"

namespace anatex::cli {

void addCommonOptions(CLI::App* sub, CommonOptions& o) {
  sub->add_option("--out", o.out, "Output folder (created if missing)")->required();
  sub->add_option("--seed", o.seed, "Random seed; the same seed gives the same bytes")->capture_default_str();
  sub->add_option("--threads", o.threads, "Worker threads (0: all cores)")->capture_default_str()
      ->check(CLI::Range(0, 1024));
  sub->add_flag("--quiet,-q", o.quiet, "No progress bar or messages");
}

void applyCommon(const CommonOptions& o) { setThreadCount(o.threads); }

void addMemoryOption(CLI::App* sub, CommonOptions& o) {
  sub->add_option("--max-memory", o.maxMemory,
                  "Refuse before any work when the estimated peak memory exceeds this, e.g. 8G or 512M "
                  "(default: the memory available now)");
}

double maxMemoryBytes(const CommonOptions& o) {
  return o.maxMemory.empty() ? 0.0 : pipeline::parseMemorySize(o.maxMemory, "--max-memory");
}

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

void runSceneInto(const Scene& scene, bool cache, Report& report, const CommonOptions& o, const Progress& progress) {
  pipeline::RunOptions r;
  r.maxMemoryBytes = maxMemoryBytes(o);  // a bad --max-memory is refused before --out is touched
  OutputDir out(o.out);  // creates DIR if needed and checks it is writable
  r.seed = o.seed;
  r.cache = cache;
  r.log = [o](const std::string& line) { info(o, line); };
  pipeline::runScene(scene, r, report, out, progress);
  report.write(out.path("report.json"));
  out.commit();
}

std::array<bool, 3> parseAxes(const std::string& axes) {
  std::array<bool, 3> named = {false, false, false};
  for (char c : axes) {
    if (c < 'x' || c > 'z') fail("--axes takes letters x, y, z (got '{}')", axes);
    named[c - 'x'] = true;
  }
  return named;
}

namespace {
// The number of regions of an `anatex coords` folder: its report's thresholds + 1, else
// the largest label of regions.nii.gz.
int regionCount(const std::filesystem::path& dir, const MaskVolume& regions) {
  const std::filesystem::path rp = dir / "report.json";
  std::error_code ec;
  if (std::filesystem::exists(rp, ec)) {
    try {
      const nlohmann::json j = readJson(rp);
      for (const auto* t : {&j["figures"]["regions"]["thresholds"], &j["parameters"]["thresholds"]})
        if (t->is_array()) return static_cast<int>(t->size()) + 1;
    } catch (const std::exception&) {
      // fall back to the labels
    }
  }
  int R = 0;
  for (std::size_t n = 0; n < regions.size(); ++n) R = std::max<int>(R, regions[n]);
  return R;
}
}  // namespace

CoordsDir loadCoordsDir(const std::string& dirName, const std::string& flag, bool withRegions, bool withTransition) {
  const std::filesystem::path dir = dirName;
  std::error_code ec;
  if (dirName.empty()) fail("{}: empty folder name", flag);
  if (!std::filesystem::is_directory(dir, ec))
    fail("{} {}: no such folder (run `anatex coords` first)", flag, dirName);
  auto need = [&](const char* name) {
    std::filesystem::path p = dir / name;
    std::error_code e;
    if (!std::filesystem::exists(p, e)) fail("{} {}: missing {} (run `anatex coords` first)", flag, dirName, name);
    return p;
  };
  CoordsDir c;
  c.field.x2u = readImage<Vec3f>(need("x2u.nii.gz"));
  c.field.mask = readImage<std::uint8_t>(need("mask.nii.gz"));
  c.field.part = MaskVolume(c.field.mask.grid, PartLabelMap);
  c.frames.du = readImage<Vec3f>(need("du.nii.gz"));
  c.frames.dv = readImage<Vec3f>(need("dv.nii.gz"));
  c.frames.dtau = readImage<Vec3f>(need("dtau.nii.gz"));
  if (withRegions) {
    c.regions = readImage<std::uint8_t>(need("regions.nii.gz"));
    c.regionCount = regionCount(dir, c.regions);
  }
  for (const auto* g : {&c.field.mask.grid, &c.frames.du.grid, &c.frames.dv.grid, &c.frames.dtau.grid})
    if (!sameGrid(*g, c.grid())) fail("{} {}: the coordinate volumes are on different grids", flag, dirName);
  if (withTransition) c.transition = readImage<float>(need("transition.nii.gz"));
  if (withRegions && !sameGrid(c.regions.grid, c.grid()))
    fail("{} {}: regions.nii.gz is not on the grid of x2u.nii.gz", flag, dirName);
  if (withTransition && !sameGrid(c.transition.grid, c.grid()))
    fail("{} {}: transition.nii.gz is not on the grid of x2u.nii.gz", flag, dirName);
  return c;
}

}  // namespace anatex::cli
