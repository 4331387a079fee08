// anatex synth: solid texture synthesis from 2-D exemplars (Kopf et al. 2007), issue 3.
// The guided variant (`--coords DIR`, issue 4) will be added here as a second mode of
// this command: it fills synth::Guidance (frames, mask, transition values) and calls the
// same synth::synthesize(). With `--material FILE.json` the guided mode takes one
// exemplar per region of the coordinates (synth/material.h: a region atlas switched by
// the transition field, paper section 5.3) and reports each region's fidelity.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "anatex/core/error.h"
#include "anatex/io/image_io.h"
#include "anatex/io/output_dir.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "anatex/pipeline/figures.h"
#include "anatex/pipeline/material.h"
#include "anatex/synth/synth.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/guided_metrics.h"
#include "anatex/synth/material.h"
#include "anatex/render/slices.h"
#include "common.h"

#include "anatex/coords/coordinate_field.h"
#include "anatex/coords/frames.h"

namespace anatex::cli {

namespace {

struct SynthCli {
  CommonOptions common;
  std::string exemplar, exemplarX, exemplarY, exemplarZ, feature;
  std::string axes = "xyz";
  std::string search = "kcoherence", solver = "best", finalBlendWhere = "repeats", latticeJitter = "none";
  std::vector<int> iterations;
  bool noHistogramTransfer = false;
  bool noBalanceAxes = false;
  bool sizeGiven = false;  // --size on the command line
  double acrossWeight = 1.0;  // --across-weight (guided)
  std::vector<int> startFalloffIterations;
  synth::SynthOptions o;
  // guided mode (issue 4): --coords DIR
  std::string coords, exemplarAcross, exemplarSheet, orient = "full", init = "random";
  std::vector<float> modelScale;  // --model-scale SU SV SH (Init::Model)
  bool noColourTransfer = false;
  float transitionThreshold = 0.25f;
  std::string material;  // --material FILE.json: one exemplar per region (synth/material.h)
  std::string schedule = "auto";  // --schedule: auto (default), average or levels
  std::string scheduleRun;        // the schedule run (auto resolved)
  double exemplarCorrelation = 0;  // the largest exemplar correlation at taps / 2
  bool correlationMeasured = false;
  CLI::App* app = nullptr;          // to ask which flags were given (--schedule defaults)
  bool given(const char* flag) const { return app && app->count(flag) > 0; }
};

// The flags that steer the engine by hand; with any of them given, --schedule auto runs
// the levels schedule (the user is setting the engine up).
constexpr const char* kEngineFlags[] = {"--solver", "--levels", "--iterations", "--r", "--ann-levels",
                                        "--start-falloff-iterations", "--feature"};

// --schedule (cube mode). average: synth::useAverageSchedule with --levels if given, else
// synth::averageScheduleLevels (1 level when the exemplars' structures fit in a window,
// else 3); then every flag given on the command line keeps its value (--symmetric-footprint
// and --no-symmetric-footprint included). levels: the options
// as given. auto: average unless one of kEngineFlags is given, then levels.
// `prepared`: the exemplars as synthesis uses them (synth::prepareExemplars).
void applySchedule(SynthCli& a, const std::array<const Image2D*, 3>& prepared) {
  a.scheduleRun = a.schedule;
  if (a.schedule == "auto") {
    bool byHand = false;
    for (const char* f : kEngineFlags) byHand = byHand || a.given(f);
    a.scheduleRun = byHand ? "levels" : "average";
  }
  if (a.scheduleRun != "average") return;
  const int autoLevels = synth::averageScheduleLevels(prepared, a.o.taps, &a.exemplarCorrelation);
  a.correlationMeasured = true;
  const synth::SynthOptions parsed = a.o;
  synth::useAverageSchedule(a.o, a.given("--levels") ? parsed.levels : autoLevels);
  if (a.given("--solver")) a.o.solver = parsed.solver;
  if (a.given("--r")) a.o.r = parsed.r;
  if (a.given("--ann-levels")) a.o.annLevels = parsed.annLevels;
  if (a.given("--iterations")) a.o.iterations = parsed.iterations;
  if (a.given("--start-falloff-iterations")) a.o.startFalloffIterations = parsed.startFalloffIterations;
  if (a.given("--symmetric-footprint")) a.o.symmetricFootprint = parsed.symmetricFootprint;
}

Image2D loadExemplar(const std::string& path, const char* flag) {
  if (path.empty()) fail("{} is empty", flag);
  try {
    return readImage2D(path);
  } catch (const Error& e) {
    fail("{}: {}", flag, e.what());
  }
}

// Montage: exemplar | slice orthogonal to z (axial) | y (coronal) | x (sagittal), RGB.
// Every panel is magnified (nearest neighbour) by the same integer factor so that the
// larger of exemplar and solid is at least 256 pixels.
Image2D montage(const Image2D& ex, const synth::SynthResult& r) {
  const int n = r.channels == 1 ? r.gray.grid.size[0] : r.rgb.grid.size[0];
  const int z = std::max(1, 256 / std::max(ex.width, n));
  const int gap = 4, H = z * std::max(ex.height, n), W = z * ex.width + 3 * (z * n + gap);
  Image2D m(W, H, 3, 255);
  for (int y = 0; y < z * ex.height; ++y)
    for (int x = 0; x < z * ex.width; ++x)
      for (int c = 0; c < 3; ++c) m.at(x, y, c) = ex.at(x / z, y / z, ex.channels == 1 ? 0 : c);
  auto voxel = [&](int i, int j, int k, int c) -> std::uint8_t {
    std::size_t v = (static_cast<std::size_t>(k) * n + j) * n + i;
    return r.channels == 1 ? r.gray.data[v] : r.rgb.data[v][c];
  };
  const int mid = n / 2;
  for (int panel = 0; panel < 3; ++panel) {
    const int x0 = z * ex.width + gap + panel * (z * n + gap);
    for (int row = 0; row < z * n; ++row)
      for (int col = 0; col < z * n; ++col)
        for (int c = 0; c < 3; ++c) {
          const int i = col / z, j = row / z;
          std::uint8_t v = panel == 0 ? voxel(i, j, mid, c)    // z slice: columns x, rows y
                           : panel == 1 ? voxel(i, mid, j, c)  // y slice: columns x, rows z
                                        : voxel(mid, i, j, c); // x slice: columns y, rows z
          m.at(x0 + col, row, c) = v;
        }
  }
  return m;
}

// --material FILE.json with --coords: one exemplar per region of the coordinates, in a
// region atlas whose tiles eq. 2 switches by the transition field (pipeline/material.h).
pipeline::StructureMaterial materialOfFile(const SynthCli& a, const CoordsDir& cd, synth::MaterialFile& file,
                                           synth::GuidedOptions& go) {
  if (!a.exemplar.empty() || !a.exemplarAcross.empty() || !a.exemplarSheet.empty())
    fail("--material gives the exemplars of the regions: drop --exemplar, --exemplar-across and --exemplar-sheet");
  try {
    file = synth::loadMaterial(a.material);
  } catch (const Error& e) {
    fail("--material: {}", e.what());
  }
  if (cd.regionCount < 1) fail("--coords {}: regions.nii.gz has no region (all 0)", a.coords);
  file.checkRegionCount(cd.regionCount, "--coords " + a.coords);
  // generated exemplars at the size the synthesis prepares exemplars to (as `anatex metrics --material`)
  const synth::RegionImages im = file.images(a.o.exemplarSize > 0 ? a.o.exemplarSize : 128, a.common.seed);
  return pipeline::regionMaterial(im, file.transitionThreshold, cd.regionCount, cd.transition, cd.field.mask,
                                  a.common.seed, go, "--material " + a.material);
}

// Guided synthesis over a structure (`--coords DIR`, written by `anatex coords`).
void runGuided(SynthCli& a) {
  const bool withMaterial = !a.material.empty();
  const CoordsDir cd = loadCoordsDir(a.coords, "--coords", withMaterial, withMaterial);
  synth::GuidedOptions go;
  go.synth = a.o;
  go.orient = synth::parseOrient(a.orient);
  go.colourTransfer = !a.noColourTransfer;
  go.init = synth::parseInit(a.init);
  go.acrossWeight = a.acrossWeight;
  if (!a.modelScale.empty()) {
    if (a.modelScale.size() != 3) fail("--model-scale: needs three numbers (u, v, h), got {}", a.modelScale.size());
    if (go.init != synth::Init::Model) fail("--model-scale: needs --init model");
    go.modelScale = std::array<float, 3>{a.modelScale[0], a.modelScale[1], a.modelScale[2]};
  }
  synth::MaterialFile file;
  pipeline::StructureMaterial m;
  if (withMaterial) {
    m = materialOfFile(a, cd, file, go);  // also sets the engine options the atlas needs
  } else {
    if (a.exemplar.empty())
      fail("--exemplar: the guided mode needs an exemplar (the along-object planes), or --material");
    m.material.along = loadExemplar(a.exemplar, "--exemplar");
    if (!a.exemplarAcross.empty()) m.material.across = loadExemplar(a.exemplarAcross, "--exemplar-across");
    if (!a.exemplarSheet.empty()) m.material.sheet = loadExemplar(a.exemplarSheet, "--exemplar-sheet");
    m.material.transitionThreshold = a.transitionThreshold;
  }
  go.validate();

  OutputDir out(a.common.out);
  Report report("synth");
  report.setSeed(a.o.seed);
  report.parameters() = {{"coords", a.coords},
                         {"exemplar", a.exemplar},
                         {"exemplar_across", a.exemplarAcross},
                         {"exemplar_sheet", a.exemplarSheet},
                         {"orient", a.orient},
                         {"init", a.init},
                         {"colour_transfer", !a.noColourTransfer},  // with --material: per tile (the driver's is off)
                         {"levels", a.o.levels},
                         {"taps", a.o.taps},
                         {"exemplar_size", a.o.exemplarSize},
                         {"solver", a.solver},
                         {"across_weight", go.acrossWeight},
                         {"grid", cd.field.x2u.grid.toString()}};
  if (m.atlas) {
    report.parameters()["material"] = a.material;
    report.parameters()["transition_threshold"] = m.material.transitionThreshold;
  }
  synth::GuidedResult r = report.stage("guided synthesis", [&] {
    return synth::synthesizeGuided(cd.field, cd.frames, m.transitionField(), m.material, go, makeProgress(a.common));
  });
  auto& F = report.figures();
  F["synthesis"] = r.engine.toJson();
  F["engine_box"] = r.box;
  if (go.init == synth::Init::Model) F["model_scale"] = r.modelScale;  // --model-scale for another instance
  const synth::FrameOrientation of = report.stage("orientation figure", [&] {
    return synth::frameOrientation(r.texture, cd.field.mask, cd.frames.du, cd.frames.dv);
  });
  F["orientation"] = pipeline::orientationJson(of);
  if (m.atlas) pipeline::addRegionFigures(F, *m.atlas, file.regions, r.texture, cd.regions, cd.transition);
  report.stage("write", [&] {
    writeImage(out.path("texture.nii.gz"), r.texture);
    writePng(out.path("slices.png"), texturePreview(r.texture, cd.field.mask));
    if (m.atlas) writePng(out.path("atlas.png"), m.material.along);  // the region atlas the engine used
  });
  report.write(out.path("report.json"));
  out.commit();
  info(a.common, fmt::format("anatex synth: textured structure ({} orientation, median fibre error {:.1f} deg) -> {}",
                             a.orient, of.fibre.medianDegrees, out.dir().string()));
}

void run(SynthCli& a) {
  applyCommon(a.common);
  if (a.schedule != "auto" && a.schedule != "average" && a.schedule != "levels")
    fail("--schedule must be auto, average or levels (got '{}')", a.schedule);
  if (a.given("--schedule") && a.schedule != "levels" && !a.coords.empty())
    fail("--schedule {}: cube mode only (not with --coords)", a.schedule);
  // engine choices shared by both modes
  if (a.search == "kcoherence") a.o.search = synth::SearchMode::KCoherence;
  else if (a.search == "ann") a.o.search = synth::SearchMode::Ann;
  else fail("--search must be kcoherence or ann (got '{}')", a.search);
  if (a.solver == "discrete") a.o.solver = synth::Solver::Discrete;
  else if (a.solver == "average") a.o.solver = synth::Solver::Average;
  else if (a.solver == "best") a.o.solver = synth::Solver::Best;
  else if (a.solver == "vote") a.o.solver = synth::Solver::Vote;
  else fail("--solver must be best, vote, discrete or average (got '{}')", a.solver);
  if (a.finalBlendWhere == "all") a.o.finalBlendWhere = synth::BlendWhere::All;
  else if (a.finalBlendWhere == "repeats") a.o.finalBlendWhere = synth::BlendWhere::Repeats;
  else fail("--final-blend-where must be repeats or all (got '{}')", a.finalBlendWhere);
  if (a.latticeJitter == "none") a.o.latticeJitter = synth::LatticeJitter::None;
  else if (a.latticeJitter == "iteration") a.o.latticeJitter = synth::LatticeJitter::Iteration;
  else if (a.latticeJitter == "slice") a.o.latticeJitter = synth::LatticeJitter::Slice;
  else fail("--lattice-jitter must be none, iteration or slice (got '{}')", a.latticeJitter);
  if (!a.coords.empty()) {
    // cube-only flags would be ignored by the guided mode: refuse them
    if (!a.exemplarX.empty() || !a.exemplarY.empty() || !a.exemplarZ.empty())
      fail("--exemplar-x/-y/-z: cube mode only; with --coords use --exemplar, --exemplar-across, --exemplar-sheet");
    if (a.axes != "xyz") fail("--axes: cube mode only (with --coords the model frame maps the exemplars)");
    if (a.o.periodic) fail("--periodic: cube mode only (with --coords the solid is the structure)");
    if (a.sizeGiven) fail("--size: cube mode only (with --coords the structure's box sets the size)");
    a.o.seed = a.common.seed;
    a.o.histogramTransfer = !a.noHistogramTransfer;
    a.o.balanceAxes = !a.noBalanceAxes;
    if (!a.startFalloffIterations.empty())
      a.o.startFalloffIterations = {a.startFalloffIterations[0], a.startFalloffIterations[1]};
    if (!a.iterations.empty()) a.o.iterations = a.iterations;
    return runGuided(a);
  }
  if (!a.exemplarAcross.empty() || !a.exemplarSheet.empty())
    fail("{}: guided mode only (with --coords); a cube takes --exemplar-x/-y/-z",
         a.exemplarAcross.empty() ? "--exemplar-sheet" : "--exemplar-across");
  synth::SynthOptions& o = a.o;
  o.seed = a.common.seed;
  o.histogramTransfer = !a.noHistogramTransfer;
  o.balanceAxes = !a.noBalanceAxes;
  if (!a.startFalloffIterations.empty()) o.startFalloffIterations = {a.startFalloffIterations[0], a.startFalloffIterations[1]};
  if (!a.iterations.empty()) o.iterations = a.iterations;
  else if (static_cast<int>(o.iterations.size()) != o.levels) {
    // Steps per level, coarse first, for the finest three (6 4 3); a finer level's first
    // step is its upsampling projection, which --iterations does not count.
    std::vector<int> def = {6, 4, 3};
    o.iterations.assign(o.levels, 3);
    for (int l = 0; l < o.levels && l < 3; ++l) o.iterations[o.levels - 1 - l] = def[2 - l];
    for (int l = 1; l < o.levels; ++l) o.iterations[l] -= 1;
  }
  o.axes = parseAxes(a.axes);

  synth::Exemplar base, ex3[3];
  bool haveBase = !a.exemplar.empty();
  if (haveBase) base.image = loadExemplar(a.exemplar, "--exemplar");
  const std::string* per[3] = {&a.exemplarX, &a.exemplarY, &a.exemplarZ};
  const char* flags[3] = {"--exemplar-x", "--exemplar-y", "--exemplar-z"};
  std::array<const synth::Exemplar*, 3> use{nullptr, nullptr, nullptr};
  for (int i = 0; i < 3; ++i) {
    if (!o.axes[i]) continue;
    if (!per[i]->empty()) {
      ex3[i].image = loadExemplar(*per[i], flags[i]);
      use[i] = &ex3[i];
    } else if (haveBase) {
      use[i] = &base;
    } else {
      fail("no exemplar for the slices orthogonal to {}: give --exemplar or {}", "xyz"[i], flags[i]);
    }
  }
  if (!a.feature.empty()) {
    if (!haveBase) fail("--feature applies to --exemplar; it needs --exemplar");
    base.feature = loadExemplar(a.feature, "--feature");
    for (int i = 0; i < 3; ++i)
      if (use[i] && use[i] != &base) fail("--feature with per-direction exemplars is not supported by the CLI");
  }
  std::array<const Image2D*, 3> raw{nullptr, nullptr, nullptr};
  for (int i = 0; i < 3; ++i)
    if (use[i]) raw[i] = &use[i]->image;
  const synth::PreparedExemplars prepared = synth::prepareExemplars(raw, o.exemplarSize);
  applySchedule(a, prepared.pointers());  // auto looks at the exemplars
  o.validate();
  OutputDir out(a.common.out);
  // Exemplars that contradict each other along a solid axis (synth::axisConsistency):
  // warned about (even with --quiet: the solid cannot look like them), after the output
  // folder is checked, and recorded below.
  const std::array<double, 3> consistency = synth::axisConsistency(prepared.pointers());
  for (int d = 0; d < 3; ++d)
    if (consistency[d] > synth::kInconsistentAxis)
      std::fprintf(stderr,
                   "anatex synth: warning: along %c the exemplars disagree (%.1fx the neighbour contrast of the "
                   "other), so no solid can match both slice orientations there; give per-direction exemplars "
                   "(--exemplar-x/-y/-z) or constrain fewer orientations (--axes, e.g. xy for a brick wall)\n",
                   "xyz"[d], consistency[d]);
  Report report("synth");
  report.setSeed(o.seed);
  auto& P = report.parameters();
  P["exemplar"] = a.exemplar;
  P["exemplar_x"] = a.exemplarX;
  P["exemplar_y"] = a.exemplarY;
  P["exemplar_z"] = a.exemplarZ;
  P["feature"] = a.feature;
  P["size"] = o.size;
  P["periodic"] = o.periodic;
  P["levels"] = o.levels;
  P["schedule"] = a.scheduleRun;  // as run; schedule_requested: the flag
  P["schedule_requested"] = a.schedule;
  if (a.correlationMeasured) P["exemplar_correlation"] = a.exemplarCorrelation;
  P["axis_consistency"] = {{"x", consistency[0]}, {"y", consistency[1]}, {"z", consistency[2]}};
  P["iterations"] = o.iterations;
  P["band_transfer"] = o.bandTransfer;
  P["bands"] = o.bands;
  P["taps"] = o.taps;
  P["step"] = o.step;
  P["r"] = o.r;
  P["exemplar_size"] = o.exemplarSize;
  P["pca_variance"] = o.pcaVariance;
  P["pca_max_dims"] = o.pcaMaxDims;
  P["search"] = a.search;
  P["ann_levels"] = o.annLevels;
  P["ann_eps"] = o.annEps;
  P["coherence_k"] = o.coherenceK;
  P["random_candidates"] = o.randomCandidates;
  {
    const char* names[] = {"best", "vote", "discrete", "average"};
    const synth::Solver ids[] = {synth::Solver::Best, synth::Solver::Vote, synth::Solver::Discrete, synth::Solver::Average};
    for (int i = 0; i < 4; ++i)
      if (o.solver == ids[i]) P["solver"] = names[i];  // as run (--schedule may set it)
  }
  P["mode_steps"] = o.modeSteps;
  P["mode_bandwidth"] = o.modeBandwidth;
  P["patch_falloff"] = o.patchFalloff;
  P["start_falloff"] = o.startFalloff;
  P["start_falloff_iterations"] = o.startFalloffIterations;
  P["balance_axes"] = o.balanceAxes;
  P["final_blend"] = o.finalBlend;
  P["final_blend_where"] = a.finalBlendWhere;
  P["final_blend_cap"] = o.finalBlendCap;
  P["upsample_penalty"] = o.upsamplePenalty;
  P["upsample_average"] = o.upsampleAverage;
  P["lattice_jitter"] = a.latticeJitter;
  P["symmetric_footprint"] = o.symmetricFootprint;
  P["colour_histogram"] = o.colourHistogramWeight;
  P["index_histogram"] = o.indexHistogramWeight;
  P["histogram_transfer"] = o.histogramTransfer;
  P["feature_weight"] = o.featureWeight;
  P["axes"] = a.axes;
  P["threads"] = a.common.threads;

  synth::SynthResult r = report.stage("synthesis", [&] { return synth::synthesize(use, o, {}, makeProgress(a.common)); });
  auto& F = report.figures();
  F["synthesis"] = r.toJson();
  // Histogram figures of the solid against the (prepared) exemplar of z (or the first one).
  const auto preparedPtr = prepared.pointers();
  const Image2D& prep = *(preparedPtr[2] ? preparedPtr[2] : preparedPtr[1] ? preparedPtr[1] : preparedPtr[0]);
  {
    const int C = r.channels;
    nlohmann::json h;
    for (int c = 0; c < C; ++c) {
      double s = 0, s2 = 0, es = 0, es2 = 0;
      const std::size_t V = C == 1 ? r.gray.size() : r.rgb.size();
      for (std::size_t v = 0; v < V; ++v) {
        double x = C == 1 ? r.gray.data[v] : r.rgb.data[v][c];
        s += x;
        s2 += x * x;
      }
      const std::size_t P2 = static_cast<std::size_t>(prep.width) * prep.height;
      for (std::size_t p = 0; p < P2; ++p) {
        double x = prep.pixels[p * prep.channels + (prep.channels == 1 ? 0 : c)];
        es += x;
        es2 += x * x;
      }
      double m = s / V, sd = std::sqrt(std::max(0.0, s2 / V - m * m));
      double em = es / P2, esd = std::sqrt(std::max(0.0, es2 / P2 - em * em));
      h["solid_mean"].push_back(m);
      h["solid_std"].push_back(sd);
      h["exemplar_mean"].push_back(em);
      h["exemplar_std"].push_back(esd);
      h["mean_deviation_pct"].push_back(100.0 * (m - em) / std::max(1e-9, em));
      h["std_deviation_pct"].push_back(100.0 * (sd - esd) / std::max(1e-9, esd));
    }
    F["histogram"] = h;
  }
  report.stage("write", [&] {
    if (r.channels == 1) writeImage(out.path("solid.nii.gz"), r.gray);
    else writeImage(out.path("solid.nii.gz"), r.rgb);
    writePng(out.path("slices.png"), montage(prep, r));
  });
  report.write(out.path("report.json"));
  out.commit();
  info(a.common, fmt::format("anatex synth: wrote {}^3 solid to {}", o.size, out.dir().string()));
}

}  // namespace

void registerSynth(CLI::App& app) {
  auto a = std::make_shared<SynthCli>();
  CLI::App* sub = app.add_subcommand("synth", "Solid texture synthesis from 2-D exemplars (Kopf et al. 2007)");
  addCommonOptions(sub, a->common);
  sub->add_option("--exemplar", a->exemplar, "Exemplar image (PNG, JPEG, ...) for all slice orientations");
  sub->add_option("--exemplar-x", a->exemplarX, "Exemplar for slices orthogonal to x (columns y, rows z)");
  sub->add_option("--exemplar-y", a->exemplarY, "Exemplar for slices orthogonal to y (columns x, rows z)");
  sub->add_option("--exemplar-z", a->exemplarZ, "Exemplar for slices orthogonal to z (columns x, rows y)");
  sub->add_option("--feature", a->feature, "Binary feature mask of --exemplar (signed-distance channel)");
  sub->add_option("--size", a->o.size, "Solid edge length in voxels (cube mode)")
      ->capture_default_str()
      ->each([a](const std::string&) { a->sizeGiven = true; });
  sub->add_flag("--periodic", a->o.periodic, "Periodic (tileable) solid; default bounded");
  sub->add_option("--levels", a->o.levels,
                  "Pyramid levels (the default shown is --schedule levels'; --schedule average picks 1 or 3)")
      ->capture_default_str();
  sub->add_option("--iterations", a->iterations, "Optimisation iterations per level, coarse first, after each finer level's upsampling projection (default 6 3 2)");
  sub->add_option("--taps", a->o.taps, "Neighbourhood size N (N x N)")->capture_default_str();
  sub->add_option("--step", a->o.step, "Centre spacing in slice planes")->capture_default_str();
  sub->add_option("--r", a->o.r, "Robust energy exponent (IRLS)")->capture_default_str();
  sub->add_option("--exemplar-size", a->o.exemplarSize, "Downsample exemplars to this longer side (0: keep)")
      ->capture_default_str();
  sub->add_option("--pca-variance", a->o.pcaVariance, "PCA variance kept")->capture_default_str();
  sub->add_option("--pca-max-dims", a->o.pcaMaxDims, "PCA dimension cap")->capture_default_str();
  sub->add_option("--search", a->search, "kcoherence or ann")->capture_default_str();
  sub->add_option("--ann-levels", a->o.annLevels, "Coarsest levels searched by full ANN")->capture_default_str();
  sub->add_option("--ann-eps", a->o.annEps, "ANN relative error bound")->capture_default_str();
  sub->add_option("--coherence-k", a->o.coherenceK, "k-coherence set size")->capture_default_str();
  sub->add_option("--random-candidates", a->o.randomCandidates, "Random candidates per query")->capture_default_str();
  sub->add_option("--solver", a->solver,
                  "best, vote, discrete or average (the default shown is --schedule levels'; --schedule average "
                  "sets average)")
      ->capture_default_str();
  sub->add_option("--patch-falloff", a->o.patchFalloff,
                  "Gaussian falloff sigma (in taps) of proposal weights from the patch centre; 0 = flat")
      ->capture_default_str();
  sub->add_option("--start-falloff", a->o.startFalloff,
                  "Falloff sigma in the first iterations of each level (when --patch-falloff is 0); 0 = off")
      ->capture_default_str();
  sub->add_option("--start-falloff-iterations", a->startFalloffIterations,
                  "Iterations that use --start-falloff: of the coarsest level, of each finer level after its upsampling projection, which always does (default 3 0)")
      ->expected(2);
  sub->add_flag("--no-balance-axes", a->noBalanceAxes, "Do not balance the slice orientations' weights");
  sub->add_option("--across-weight", a->acrossWeight,
                  "Guided mode: factor in [0, 1] on the cross-section slices' weights")
      ->capture_default_str();
  sub->add_option("--final-blend", a->o.finalBlend,
                  "The finest level's last K iterations blend each orientation's best proposal (0: off)")
      ->capture_default_str();
  sub->add_option("--final-blend-where", a->finalBlendWhere,
                  "repeats: only at voxels that would repeat their lower neighbour's exemplar pixel; all: everywhere")
      ->capture_default_str();
  sub->add_option("--final-blend-cap", a->o.finalBlendCap,
                  "In the blend the best proposal counts at most this times the other orientations' best (0: no cap)")
      ->capture_default_str();
  sub->add_option("--upsample-penalty", a->o.upsamplePenalty,
                  "Upsampling projection of finer levels: weight / (1 + p) for windows sharing the adjacent slice's match")
      ->capture_default_str();
  sub->add_flag("--upsample-average", a->o.upsampleAverage,
                "Start finer levels from the mean of the upsampled matches' proposals, not trilinear values");
  sub->add_option("--lattice-jitter", a->latticeJitter,
                  "Shift the centre lattice after the first step of every level: none, iteration (one offset "
                  "per axis) or slice (one per slice)")
      ->capture_default_str();
  sub->add_flag("--symmetric-footprint,!--no-symmetric-footprint", a->o.symmetricFootprint,
                "Optimisation: each match proposes taps -N/2 .. N/2, the ends at half weight, so that flat "
                "weights leave no lattice seams (part of --schedule average with several levels; "
                "--no-symmetric-footprint turns it off there)");
  sub->add_option("--mode-steps", a->o.modeSteps, "Mean-shift steps of the discrete solver")->capture_default_str();
  sub->add_option("--mode-bandwidth", a->o.modeBandwidth, "Mean-shift bandwidth (x spread)")->capture_default_str();
  sub->add_option("--colour-histogram", a->o.colourHistogramWeight, "Colour histogram re-weighting lambda")
      ->capture_default_str();
  sub->add_option("--index-histogram", a->o.indexHistogramWeight, "Index histogram re-weighting lambda")
      ->capture_default_str();
  sub->add_flag("--no-histogram-transfer", a->noHistogramTransfer, "No CDF histogram transfer per iteration");
  sub->add_flag("--band-transfer", a->o.bandTransfer,
                "Match the histograms of the solid's fine bands (S - blur S, per slice orientation) to the "
                "exemplar's (Heeger-Bergen) before the histogram transfer: every iteration of the finer levels, "
                "the second-to-last of the coarsest; part of --schedule average");
  sub->add_option("--bands", a->o.bands, "Bands of the band transfer (band b: taps 2^b apart)")->capture_default_str();
  sub->add_option("--feature-weight", a->o.featureWeight, "Weight of the feature channel")->capture_default_str();
  sub->add_option("--axes", a->axes, "Slice orientations constrained (letters of xyz)")->capture_default_str();
  sub->add_option("--coords", a->coords, "Guided mode: a folder written by `anatex coords`; the texture follows "
                                         "the structure (writes texture.nii.gz)");
  sub->add_option("--exemplar-across", a->exemplarAcross, "Guided mode: exemplar of the cross-section planes");
  sub->add_option("--exemplar-sheet", a->exemplarSheet,
                  "Guided mode: exemplar of the along planes parallel to the medial sheet (du, e_v); default --exemplar");
  sub->add_option("--material", a->material,
                  "Guided mode: a material file (JSON) with one exemplar per region of --coords (docs/synthesis.md); "
                  "replaces --exemplar/--exemplar-across");
  sub->add_option("--orient", a->orient, "Guided mode: none, project2d, du or full")->capture_default_str();
  sub->add_option("--init", a->init,
                  "Guided mode: random, or model (the exemplar mapped by the model coordinates, so that instances "
                  "of one model correspond)")
      ->capture_default_str();
  sub->add_option("--model-scale", a->modelScale,
                  "Guided mode, --init model: exemplar pixels per unit u, v, h (default: this structure's own; "
                  "give another instance's report figure model_scale to make them correspond)")
      ->expected(3);
  sub->add_flag("--no-colour-transfer", a->noColourTransfer, "Guided mode: keep --exemplar-across's own colours");
  sub->add_option("--schedule", a->schedule,
                  "Cube mode: average (Kopf's weighted average of all proposals with the band transfer: 1 level "
                  "when the exemplar's luminance correlation at taps/2 is below 0.2, as for gravel and grass, else "
                  "3; --levels overrides), levels (3 levels copying the best proposal: the engine as set by the "
                  "other flags) or auto: average, unless an engine flag (--solver, --levels, --iterations, --r, "
                  "--ann-levels, --start-falloff-iterations, --feature) is given")
      ->capture_default_str();
  // --help sections: what most runs need first, the engine's knobs, the guided mode, and
  // the variants measured and not made default (docs/synthesis.md records each one).
  const std::pair<const char*, std::vector<const char*>> groups[] = {
      {"Exemplars and solid",
       {"--exemplar", "--exemplar-x", "--exemplar-y", "--exemplar-z", "--feature", "--size", "--periodic", "--axes",
        "--schedule"}},
      {"Engine (docs/synthesis.md)",
       {"--levels", "--iterations", "--taps", "--step", "--r", "--exemplar-size", "--pca-variance", "--pca-max-dims",
        "--search", "--ann-levels", "--ann-eps", "--coherence-k", "--random-candidates", "--solver", "--patch-falloff",
        "--start-falloff", "--start-falloff-iterations", "--no-balance-axes", "--colour-histogram",
        "--index-histogram", "--no-histogram-transfer", "--band-transfer", "--bands", "--symmetric-footprint",
        "--feature-weight"}},
      {"Guided mode (--coords)",
       {"--coords", "--exemplar-across", "--exemplar-sheet", "--material", "--orient", "--init", "--model-scale",
        "--no-colour-transfer", "--across-weight"}},
      {"Variants measured, not default (docs/synthesis.md)",
       {"--final-blend", "--final-blend-where", "--final-blend-cap", "--upsample-penalty", "--upsample-average",
        "--lattice-jitter", "--mode-steps", "--mode-bandwidth"}}};
  for (const auto& [name, flags] : groups)
    for (const char* f : flags) sub->get_option(f)->group(name);
  a->app = sub;
  sub->callback([a] { run(*a); });
}

}  // namespace anatex::cli
