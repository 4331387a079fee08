// Lazy cubes against the dense engine's on natural photographs (issue 18, "lazy cubes at
// least as good as the dense engine on the same exemplars").
// Usage: bench_lazy_cubes [out.json] [size=64] [exemplar.png ...]
//   default exemplars: every PNG of ../shared/data/exemplars/natural/ (run from the
//   repository root; the benchmark says so and exits 0 where ../shared is absent).
// Per exemplar, at its own size (one voxel or texel per exemplar pixel):
//   * dense: synth::synthesize, a size^3 bounded cube with `anatex synth`'s defaults (the
//     average schedule, its levels chosen from the exemplar), exemplar not shrunk;
//   * lazy: synth::lazyCube, size^3 texels of the finest level (LazyOptions defaults: 3-D
//     candidates where the exemplar has no dominant direction), "lazy_candidates_3d" the
//     same with them forced on (candidates3d 2), "lazy_planes_alone" forced off (0: each
//     plane chosen alone);
// both judged by synth::computeMetrics as `anatex metrics` judges them (exemplar not
// shrunk), and the figures that say "as good": energy (lower is better), completeness
// ratio (about 1 is good: lower is closer), spectrum error (lower), sharpness (1 is the
// exemplar's fine contrast), axis-aligned edge ratio (1 is the exemplar's), line-strength
// ratio (1), histogram L1 (lower). Seconds and peak memory per engine.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/core/parallel.h"
#include "anatex/core/system.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "anatex/synth/lazy.h"
#include "anatex/synth/metrics.h"
#include "anatex/synth/synth.h"

using namespace anatex;

namespace {

nlohmann::json summary(const nlohmann::json& m) {
  auto at = [&](const char* a, const char* s, const char* b) -> double {
    return m.contains(a) && m[a].contains(s) && m[a][s].contains(b) && m[a][s][b].is_number() ? m[a][s][b].get<double>()
                                                                                               : -1.0;
  };
  nlohmann::json j;
  j["energy_axes_s1"] = at("energy", "1", "axes_mean");
  j["energy_oblique_s1"] = at("energy", "1", "oblique_mean");
  j["energy_axes_s2"] = at("energy", "2", "axes_mean");
  j["completeness_ratio_s1"] = at("completeness", "1", "ratio");
  j["completeness_ratio_s2"] = at("completeness", "2", "ratio");
  j["completeness_ratio_s4"] = at("completeness", "4", "ratio");
  j["spectrum_axes_s1"] = at("spectrum", "1", "axes");
  j["spectrum_axes_s4"] = at("spectrum", "4", "axes");
  j["axis_aligned_edges_ratio_s1"] = at("axis_aligned_edges", "1", "ratio");
  j["lines_ratio_s1"] = at("lines", "1", "ratio_mean");
  j["sharpness_mean"] = m["gradient"].value("sharpness_mean", -1.0);
  j["coverage_s1"] = at("coverage", "1", "fraction_used");
  double l1 = 0;
  if (m.contains("histogram") && m["histogram"].contains("l1")) {
    for (const auto& v : m["histogram"]["l1"]) l1 = std::max(l1, v.get<double>());
  }
  j["histogram_l1_max"] = l1;
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string outPath = argc > 1 ? argv[1] : "bench_lazy_cubes.json";
  const int size = argc > 2 ? std::atoi(argv[2]) : 64;
  std::vector<std::string> paths;
  for (int i = 3; i < argc; ++i) paths.push_back(argv[i]);
  const std::filesystem::path natural = "../shared/data/exemplars/natural";
  if (paths.empty()) {
    std::error_code ec;
    if (!std::filesystem::is_directory(natural, ec)) {
      std::fprintf(stderr, "bench_lazy_cubes: %s not found (run from the repository root, ../shared beside it)\n",
                   natural.c_str());
      return 0;
    }
    for (const auto& e : std::filesystem::directory_iterator(natural))
      if (e.path().extension() == ".png") paths.push_back(e.path().string());
    std::sort(paths.begin(), paths.end());
  }
  setThreadCount(0);
  nlohmann::json j;
  j["benchmark"] = "lazy_cubes";
  j["machine"] = machineDescription();
  j["threads"] = threadCount();
  j["size"] = size;
  int lazyAsGood = 0;
  for (const std::string& path : paths) {
    const Image2D image = readImage2D(path);
    const std::string name = std::filesystem::path(path).stem().string();
    nlohmann::json e;
    e["exemplar"] = path;
    e["exemplar_px"] = {image.width, image.height};
    synth::MetricsOptions mo;
    mo.exemplarSize = 0;
    const std::array<const Image2D*, 3> ex{&image, &image, &image};
    // dense, as `anatex synth --exemplar X --size N --exemplar-size 0`
    synth::SynthOptions o;
    o.size = size;
    o.exemplarSize = 0;
    const synth::PreparedExemplars prepared = synth::prepareExemplars(ex, 0);
    synth::useAverageSchedule(o, synth::averageScheduleLevels(prepared.pointers(), o.taps));
    synth::Exemplar dex;
    dex.image = image;
    Stopwatch sw;
    const synth::SynthResult dense = synth::synthesize(dex, o);
    const double denseSeconds = sw.seconds();
    const synth::SolidSamples ds = dense.channels == 1 ? synth::toSamples(dense.gray) : synth::toSamples(dense.rgb);
    const nlohmann::json dm = summary(synth::computeMetrics(ds, ex, mo));
    e["dense"] = {{"seconds", denseSeconds}, {"levels", o.levels}, {"figures", dm}};
    // lazy
    synth::GuidedMaterial mat;
    mat.along = image;
    synth::LazyOptions lo;
    lo.pixelMm = 1.0;
    lo.colourTransfer = false;
    sw.reset();
    const Volume<RGB8> lazy = synth::lazyCube(mat, size, lo);
    const double lazySeconds = sw.seconds();
    const nlohmann::json lm = summary(synth::computeMetrics(synth::toSamples(lazy), ex, mo));
    e["lazy"] = {{"seconds", lazySeconds}, {"figures", lm}};
    // the same with 3-D candidates forced on (2) and off (0: each plane chosen alone)
    for (int c3 : {2, 0}) {
      synth::LazyOptions v = lo;
      v.candidates3d = c3;
      sw.reset();
      const Volume<RGB8> cube = synth::lazyCube(mat, size, v);
      e[c3 ? "lazy_candidates_3d" : "lazy_planes_alone"] = {
          {"seconds", sw.seconds()}, {"figures", summary(synth::computeMetrics(synth::toSamples(cube), ex, mo))}};
    }
    // the verdict on the figures with a direction: lower energy, spectrum and histogram
    // error; completeness, sharpness, edge and line ratios nearer 1
    int better = 0, figures = 0;
    for (const char* f : {"energy_axes_s1", "energy_oblique_s1", "spectrum_axes_s1", "histogram_l1_max"}) {
      ++figures;
      better += lm[f].get<double>() <= dm[f].get<double>();
    }
    for (const char* f : {"completeness_ratio_s1", "completeness_ratio_s4", "sharpness_mean",
                          "axis_aligned_edges_ratio_s1", "lines_ratio_s1"}) {
      ++figures;
      better += std::abs(lm[f].get<double>() - 1) <= std::abs(dm[f].get<double>() - 1);
    }
    e["lazy_as_good_on"] = better;
    e["figures_compared"] = figures;
    lazyAsGood += 2 * better >= figures;
    std::fprintf(stderr, "%s: dense %.1f s, lazy %.1f s; lazy as good or better on %d of %d figures\n", name.c_str(),
                 denseSeconds, lazySeconds, better, figures);
    j["exemplars"][name] = e;
  }
  j["exemplars_where_lazy_is_as_good_on_most_figures"] = lazyAsGood;
  j["exemplars_compared"] = paths.size();
  j["peak_memory_mb"] = peakMemoryMB();
  writeJson(outPath, j);
  std::printf("%s\n", j.dump(2).c_str());
  return 0;
}
