// anatex synth: solid texture synthesis from 2-D exemplars (Kopf et al. 2007; synth/synth.h).
// Cube mode: a solid from one exemplar or one per slice orientation. Guided mode
// (`--coords DIR`): synthesis in place over a structure (synth/guided.h), with
// `--material FILE.json` one exemplar per region (synth/material.h, paper section 5.3);
// with `--lazy`, the texture at its own scale in two cuts (synth/lazy.h).
#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "anatex/core/error.h"
#include "anatex/io/image_io.h"
#include "anatex/io/output_dir.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "anatex/pipeline/figures.h"
#include "anatex/io/vdb_io.h"
#include "anatex/pipeline/lazy_texture.h"
#include "anatex/pipeline/material.h"
#include "anatex/render/boundary.h"
#include "anatex/render/cut.h"
#include "anatex/render/scene.h"
#include "anatex/render/slices.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/guided_metrics.h"
#include "anatex/synth/lazy.h"
#include "anatex/synth/material.h"
#include "anatex/synth/metrics.h"
#include "anatex/synth/synth.h"
#include "common.h"

namespace anatex::cli {

namespace {

struct SynthCli {
  CommonOptions common;
  std::string exemplar, exemplarX, exemplarY, exemplarZ, feature;
  std::string axes = "xyz";
  std::string solver = "best";
  std::vector<int> iterations;
  bool noHistograms = false;
  bool sizeGiven = false;     // --size on the command line
  double acrossWeight = 1.0;  // --across-weight (guided)
  synth::SynthOptions o;
  // guided mode: --coords DIR
  std::string coords, exemplarAcross, exemplarSheet, orient = "full", init = "random";
  std::vector<float> modelScale;  // --model-scale SU SV SH (Init::Model)
  bool noColourTransfer = false;
  float transitionThreshold = 0.25f;
  std::string material;  // --material FILE.json: one exemplar per region (synth/material.h)
  bool lazy = false;      // --lazy: cuts from the lazy engine (synth/lazy.h)
  bool vdb = false;       // --vdb (with --lazy --coords): texels.vdb, the texels the cuts computed
  double pixelMm = 0.2;   // --pixel-mm
  int cutSize = 1024;     // --cut-size
  int candidates3d = -1;  // --candidates-3d (synth::LazyOptions::candidates3d; -1: auto)
  int rotate = 0;         // --exemplar-rotate (guided modes, --exemplar only)
  std::string schedule = "auto";  // --schedule: auto (default), average or levels
  std::string scheduleRun;        // the schedule run (auto resolved)
  double exemplarCorrelation = 0;  // the largest exemplar correlation at taps / 2
  bool correlationMeasured = false;
  CLI::App* app = nullptr;          // to ask which flags were given (--schedule defaults)
  bool given(const char* flag) const { return app && app->count(flag) > 0; }
};

// The flags that steer the engine by hand; with any of them given, --schedule auto runs
// the levels schedule (the user is setting the engine up).
constexpr const char* kEngineFlags[] = {"--solver", "--levels", "--iterations", "--r", "--ann-levels", "--feature"};

// --schedule (cube mode). average: synth::useAverageSchedule with --levels if given, else
// synth::averageScheduleLevels (1 level when the exemplars' structures fit in a window,
// else 3); then every flag given on the command line keeps its value. levels: the options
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
  if (a.given("--symmetric-footprint") || a.given("--no-symmetric-footprint"))
    a.o.symmetricFootprint = parsed.symmetricFootprint;
}

Image2D loadExemplar(const std::string& path, const char* flag) {
  if (path.empty()) fail("{} is empty", flag);
  try {
    return readImage2D(path);
  } catch (const Error& e) {
    fail("{}: {}", flag, e.what());
  }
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

// The material of the guided modes: --material's region atlas, or --exemplar (with
// --exemplar-across and --exemplar-sheet).
pipeline::StructureMaterial guidedMaterial(const SynthCli& a, const CoordsDir& cd, synth::MaterialFile& file,
                                           synth::GuidedOptions& go) {
  pipeline::StructureMaterial m;
  if (!a.material.empty()) return materialOfFile(a, cd, file, go);  // also sets the engine options the atlas needs
  if (a.exemplar.empty())
    fail("--exemplar: the guided mode needs an exemplar (the along-object planes), or --material");
  if (a.rotate != 0 && a.rotate != 90 && a.rotate != 180 && a.rotate != 270)
    fail("--exemplar-rotate: must be 0, 90, 180 or 270 degrees clockwise (got {})", a.rotate);
  m.material.along = synth::rotated(loadExemplar(a.exemplar, "--exemplar"), a.rotate);
  if (!a.exemplarAcross.empty()) m.material.across = loadExemplar(a.exemplarAcross, "--exemplar-across");
  if (!a.exemplarSheet.empty()) m.material.sheet = loadExemplar(a.exemplarSheet, "--exemplar-sheet");
  m.material.transitionThreshold = a.transitionThreshold;
  return m;
}

// --lazy: the texture at its own scale (synth/lazy.h), drawn only where two cuts through
// the structure look (along: the plane of its two longest principal axes; through: normal
// to the longest), cut_size px on their long side, inside the structure's sub-voxel
// outline, black outside. Writes cut-along.png, cut-through.png and report.json.
void runLazy(SynthCli& a) {
  const bool withMaterial = !a.material.empty();
  const CoordsDir cd = loadCoordsDir(a.coords, "--coords", withMaterial, withMaterial);
  synth::GuidedOptions go;
  go.synth = a.o;
  synth::MaterialFile file;
  const pipeline::StructureMaterial m = guidedMaterial(a, cd, file, go);
  synth::LazyOptions lo;
  lo.pixelMm = a.pixelMm;
  lo.seed = a.common.seed;
  lo.orient = synth::parseOrient(a.orient);
  lo.colourTransfer = !a.noColourTransfer;
  lo.candidates3d = a.candidates3d;
  lo.acrossWeight = a.acrossWeight;
  lo.validate();
  if (a.cutSize < 64 || a.cutSize > 4096) fail("--cut-size: must be in 64..4096 pixels (got {})", a.cutSize);
  OutputDir out(a.common.out);
  Report report("synth");
  report.setSeed(a.common.seed);
  report.parameters() = {{"coords", a.coords},     {"exemplar", a.exemplar}, {"exemplar_across", a.exemplarAcross},
                         {"exemplar_sheet", a.exemplarSheet}, {"material", a.material}, {"orient", a.orient},
                         {"lazy", true},            {"pixel_mm", a.pixelMm},  {"cut_size", a.cutSize},
                         {"across_weight", a.acrossWeight}, {"candidates_3d", a.candidates3d}};
  auto lazy = report.stage("lazy exemplars", [&] {
    return std::make_unique<synth::LazySynthesizer>(cd.field, cd.frames, m.transitionField(), m.material, lo,
                                                    makeProgress(a.common));
  });
  // the structure as the cut renderer takes it: its mask and boundary, the lazy engine as
  // its texture source (its voxel texture, never read, is black)
  pipeline::LazyTextureSource source(*lazy);
  const Volume<RGB8> black(cd.field.mask.grid, RGB8{0, 0, 0});
  const Volume<float> boundary = smoothBoundary(cd.field.mask);
  RenderScene rs;
  rs.structures.push_back({"structure", &black, &cd.field.mask, &boundary, &source});
  const PrincipalAxes axes = principalAxes(cd.field.mask);
  for (const char* kind : {"along", "through"}) {
    CutOptions co;
    co.plane = structurePlane(axes, kind, "--lazy");
    fitCutToMask(co, cd.field.mask, 2.0, a.cutSize);
    const Image2D img =
        report.stage(std::string("cut ") + kind, [&] { return renderCut(rs, co, makeProgress(a.common)); });
    report.stage("write", [&] { writePng(out.path(std::string("cut-") + kind + ".png"), img); });
  }
  report.figures()["lazy"] = pipeline::lazyFigures(*lazy);
  if (a.vdb)
    report.stage("write vdb", [&] {
      const SparseColours t = pipeline::lazyTexels(*lazy, cd.field.mask);
      writeVdb(out.path("texels.vdb"), t);
      report.figures()["lazy"]["vdb_texels"] = t.texels.size();
    });
  report.write(out.path("report.json"));
  out.commit();
  info(a.common, fmt::format("anatex synth --lazy: cuts along and through at {} mm per exemplar pixel -> {}", a.pixelMm,
                             out.dir().string()));
}

// --lazy without --coords: a cube from the lazy engine (synth::lazyCube), the texture at
// one texel per exemplar pixel, for comparing with the dense engine's cubes (anatex
// metrics). --exemplar (turned by --exemplar-rotate) for every slice orientation unless
// --exemplar-x/-y/-z gives its own. Writes solid.nii.gz (RGB, pixel_mm voxels) and report.json.
void runLazyCube(SynthCli& a) {
  if (!a.exemplarAcross.empty() || !a.exemplarSheet.empty() || !a.material.empty())
    fail("{}: guided mode only (with --coords); a lazy cube takes --exemplar or --exemplar-x/-y/-z",
         !a.material.empty() ? "--material" : (a.exemplarAcross.empty() ? "--exemplar-sheet" : "--exemplar-across"));
  if (a.given("--cut-size") || a.vdb) fail("--cut-size, --vdb: with --lazy --coords (the cuts through a structure)");
  for (const char* f : {"--periodic", "--schedule", "--levels", "--iterations", "--solver", "--feature", "--axes",
                        "--exemplar-size", "--taps", "--band-transfer"})
    if (a.given(f)) fail("{}: an option of the dense engine; the lazy cube takes --size, --pixel-mm, --seed", f);
  if (a.rotate != 0 && a.rotate != 90 && a.rotate != 180 && a.rotate != 270)
    fail("--exemplar-rotate: must be 0, 90, 180 or 270 degrees clockwise (got {})", a.rotate);
  const std::string* per[3] = {&a.exemplarX, &a.exemplarY, &a.exemplarZ};
  const char* flags[3] = {"--exemplar-x", "--exemplar-y", "--exemplar-z"};
  std::optional<Image2D> img[3];
  for (int i = 0; i < 3; ++i) {
    if (!per[i]->empty()) img[i] = loadExemplar(*per[i], flags[i]);
    else if (!a.exemplar.empty()) img[i] = synth::rotated(loadExemplar(a.exemplar, "--exemplar"), a.rotate);
    else fail("no exemplar for the slices orthogonal to {}: give --exemplar or {}", "xyz"[i], flags[i]);
  }
  synth::GuidedMaterial m;
  m.along = *img[1];
  m.across = *img[0];
  m.sheet = *img[2];
  synth::LazyOptions lo;
  lo.pixelMm = a.pixelMm;
  lo.seed = a.common.seed;
  lo.colourTransfer = false;  // the user's exemplars as given
  lo.candidates3d = a.candidates3d;
  lo.validate();
  OutputDir out(a.common.out);
  Report report("synth");
  report.setSeed(a.common.seed);
  report.parameters() = {{"lazy", true},       {"size", a.o.size},         {"pixel_mm", a.pixelMm},
                         {"exemplar", a.exemplar}, {"exemplar_x", a.exemplarX}, {"exemplar_y", a.exemplarY},
                         {"exemplar_z", a.exemplarZ}, {"exemplar_rotate", a.rotate}, {"threads", a.common.threads},
                         {"candidates_3d", a.candidates3d}};
  const Volume<RGB8> solid =
      report.stage("lazy cube", [&] { return synth::lazyCube(m, a.o.size, lo, makeProgress(a.common)); });
  report.stage("write", [&] { writeImage(out.path("solid.nii.gz"), solid); });
  report.write(out.path("report.json"));
  out.commit();
  info(a.common, fmt::format("anatex synth --lazy: wrote a {}^3 cube at {} mm per exemplar pixel to {}", a.o.size,
                             a.pixelMm, out.dir().string()));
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
  pipeline::StructureMaterial m = guidedMaterial(a, cd, file, go);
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
                         {"ann_levels", a.o.annLevels},
                         {"across_weight", go.acrossWeight},
                         {"grid", cd.field.x2u.grid.toString()}};
  if (m.atlas) {
    auto& P = report.parameters();
    P["material"] = a.material;
    P["transition_threshold"] = m.material.transitionThreshold;
    P["falloff_every_iteration"] = go.synth.falloffEveryIteration;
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

// The exemplars of a cube: --exemplar for every constrained orientation unless
// --exemplar-x/-y/-z gives its own; --feature belongs to --exemplar.
struct CubeExemplars {
  synth::Exemplar base, own[3];
  std::array<const synth::Exemplar*, 3> use{nullptr, nullptr, nullptr};
};

void loadCubeExemplars(const SynthCli& a, CubeExemplars& c) {
  const bool haveBase = !a.exemplar.empty();
  if (haveBase) c.base.image = loadExemplar(a.exemplar, "--exemplar");
  const std::string* per[3] = {&a.exemplarX, &a.exemplarY, &a.exemplarZ};
  const char* flags[3] = {"--exemplar-x", "--exemplar-y", "--exemplar-z"};
  for (int i = 0; i < 3; ++i) {
    if (!a.o.axes[i]) continue;
    if (!per[i]->empty()) {
      c.own[i].image = loadExemplar(*per[i], flags[i]);
      c.use[i] = &c.own[i];
    } else if (haveBase) {
      c.use[i] = &c.base;
    } else {
      fail("no exemplar for the slices orthogonal to {}: give --exemplar or {}", "xyz"[i], flags[i]);
    }
  }
  if (!a.feature.empty()) {
    if (!haveBase) fail("--feature applies to --exemplar; it needs --exemplar");
    c.base.feature = loadExemplar(a.feature, "--feature");
    for (int i = 0; i < 3; ++i)
      if (c.use[i] && c.use[i] != &c.base) fail("--feature with per-direction exemplars is not supported by the CLI");
  }
}

void runCube(SynthCli& a) {
  if (!a.exemplarAcross.empty() || !a.exemplarSheet.empty())
    fail("{}: guided mode only (with --coords); a cube takes --exemplar-x/-y/-z",
         a.exemplarAcross.empty() ? "--exemplar-sheet" : "--exemplar-across");
  if (a.given("--pixel-mm") || a.given("--candidates-3d")) fail("--pixel-mm, --candidates-3d: with --lazy only");
  synth::SynthOptions& o = a.o;
  if (!a.iterations.empty()) o.iterations = a.iterations;
  else if (static_cast<int>(o.iterations.size()) != o.levels) o.iterations = synth::defaultIterations(o.levels);
  o.axes = parseAxes(a.axes);
  CubeExemplars ce;
  loadCubeExemplars(a, ce);
  std::array<const Image2D*, 3> raw{nullptr, nullptr, nullptr};
  for (int i = 0; i < 3; ++i)
    if (ce.use[i]) raw[i] = &ce.use[i]->image;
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
  P = synth::toJson(o);  // every engine option, as run (--schedule may set them)
  P["exemplar"] = a.exemplar;
  P["exemplar_x"] = a.exemplarX;
  P["exemplar_y"] = a.exemplarY;
  P["exemplar_z"] = a.exemplarZ;
  P["feature"] = a.feature;
  P["schedule"] = a.scheduleRun;  // as run; schedule_requested: the flag
  P["schedule_requested"] = a.schedule;
  if (a.correlationMeasured) P["exemplar_correlation"] = a.exemplarCorrelation;
  P["axis_consistency"] = {{"x", consistency[0]}, {"y", consistency[1]}, {"z", consistency[2]}};
  P["threads"] = a.common.threads;
  synth::SynthResult r =
      report.stage("synthesis", [&] { return synth::synthesize(ce.use, o, {}, makeProgress(a.common)); });
  auto& F = report.figures();
  F["synthesis"] = r.toJson();
  // Histogram figures of the solid against the (prepared) exemplar of z (or the first one).
  const auto preparedPtr = prepared.pointers();
  const Image2D& prep = *(preparedPtr[2] ? preparedPtr[2] : preparedPtr[1] ? preparedPtr[1] : preparedPtr[0]);
  F["histogram"] = synth::histogramDeviation(r, prep);
  report.stage("write", [&] {
    if (r.channels == 1) writeImage(out.path("solid.nii.gz"), r.gray);
    else writeImage(out.path("solid.nii.gz"), r.rgb);
    writePng(out.path("slices.png"), solidMontage(prep, r));
  });
  report.write(out.path("report.json"));
  out.commit();
  info(a.common, fmt::format("anatex synth: wrote {}^3 solid to {}", o.size, out.dir().string()));
}

void run(SynthCli& a) {
  applyCommon(a.common);
  if (a.schedule != "auto" && a.schedule != "average" && a.schedule != "levels")
    fail("--schedule must be auto, average or levels (got '{}')", a.schedule);
  if (a.given("--schedule") && a.schedule != "levels" && !a.coords.empty())
    fail("--schedule {}: cube mode only (not with --coords)", a.schedule);
  a.o.solver = synth::parseSolver(a.solver);
  a.o.histograms = !a.noHistograms;
  a.o.seed = a.common.seed;
  if (a.coords.empty()) {
    if (a.lazy) return runLazyCube(a);
    return runCube(a);
  }
  // cube-only flags would be ignored by the guided mode: refuse them
  if (!a.exemplarX.empty() || !a.exemplarY.empty() || !a.exemplarZ.empty())
    fail("--exemplar-x/-y/-z: cube mode only; with --coords use --exemplar, --exemplar-across, --exemplar-sheet");
  if (a.axes != "xyz") fail("--axes: cube mode only (with --coords the model frame maps the exemplars)");
  if (a.o.periodic) fail("--periodic: cube mode only (with --coords the solid is the structure)");
  if (a.sizeGiven) fail("--size: cube mode only (with --coords the structure's box sets the size)");
  if (!a.iterations.empty()) a.o.iterations = a.iterations;
  if (a.lazy) return runLazy(a);
  if (a.given("--pixel-mm") || a.given("--cut-size") || a.given("--candidates-3d") || a.vdb)
    fail("--pixel-mm, --cut-size, --candidates-3d, --vdb: with --lazy only");
  runGuided(a);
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
  sub->add_option("--axes", a->axes, "Slice orientations constrained (letters of xyz)")->capture_default_str();
  sub->add_option("--schedule", a->schedule,
                  "Cube mode: average (Kopf's weighted average of all proposals with the band transfer: 1 level "
                  "when the exemplar's luminance correlation at taps/2 is below 0.2, as for gravel and grass, else "
                  "3; --levels overrides), levels (3 levels copying the best proposal: the engine as set by the "
                  "other flags) or auto: average, unless an engine flag (--solver, --levels, --iterations, --r, "
                  "--ann-levels, --feature) is given")
      ->capture_default_str();
  sub->add_option("--levels", a->o.levels,
                  "Pyramid levels (the default shown is --schedule levels'; --schedule average picks 1 or 3)")
      ->capture_default_str();
  sub->add_option("--iterations", a->iterations,
                  "Optimisation iterations per level, coarse first, after each finer level's upsampling projection "
                  "(default 6 3 2)");
  sub->add_option("--taps", a->o.taps, "Neighbourhood size N (N x N)")->capture_default_str();
  sub->add_option("--r", a->o.r, "Robust energy exponent (IRLS)")->capture_default_str();
  sub->add_option("--exemplar-size", a->o.exemplarSize, "Downsample exemplars to this longer side (0: keep)")
      ->capture_default_str();
  sub->add_option("--ann-levels", a->o.annLevels,
                  "Coarsest levels searched by PCA + ANN over all anchors (the others by k-coherence; >= --levels: "
                  "Kopf's all-ANN search)")
      ->capture_default_str();
  sub->add_option("--solver", a->solver,
                  "best (copy the best proposal) or average (Kopf's weighted mean; set by --schedule average)")
      ->capture_default_str();
  sub->add_flag("--no-histograms", a->noHistograms,
                "No histogram matching (Kopf's colour and index re-weighting and the CDF transfer)");
  sub->add_flag("--band-transfer", a->o.bandTransfer,
                "Match the histograms of the solid's two finest bands per slice orientation to the exemplar's "
                "(Heeger-Bergen); part of --schedule average");
  sub->add_flag("--symmetric-footprint,!--no-symmetric-footprint", a->o.symmetricFootprint,
                "Optimisation: each match proposes taps -N/2 .. N/2, the ends at half weight, so that flat "
                "weights leave no lattice seams (part of --schedule average with several levels)");
  sub->add_option("--falloff", a->o.falloff,
                  "Gaussian falloff sigma (in taps) of proposal weights from the window centre in the steps that "
                  "assemble each level; 0 = flat")
      ->capture_default_str();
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
  sub->add_option("--across-weight", a->acrossWeight,
                  "Guided mode: factor in [0, 1] on the cross-section slices' weights")
      ->capture_default_str();
  sub->add_option("--exemplar-rotate", a->rotate,
                  "Guided mode: turn --exemplar clockwise by 0, 90, 180 or 270 degrees (fibres must run along "
                  "image x)")
      ->capture_default_str();
  sub->add_flag("--lazy", a->lazy,
                "Guided mode: the texture at its own scale (--pixel-mm), drawn only in cuts along and through "
                "the structure (cut-along.png, cut-through.png; synth/lazy.h); without --coords, a --size cube "
                "from the lazy engine (solid.nii.gz), to compare with the dense engine");
  sub->add_option("--pixel-mm", a->pixelMm, "With --lazy: mm per exemplar pixel")->capture_default_str();
  sub->add_flag("--vdb", a->vdb,
                "With --lazy --coords: also texels.vdb, the texels the cuts computed inside the structure, as a "
                "sparse OpenVDB volume (grids Cd and density; Blender, Houdini, ParaView)");
  sub->add_option("--cut-size", a->cutSize, "With --lazy: the cuts' long side in pixels")->capture_default_str();
  sub->add_option("--candidates-3d", a->candidates3d,
                  "With --lazy: 3-D candidates per exemplar pixel (Dong et al. 2008: the three planes of a texel "
                  "chosen together), 0 for none; -1: 2 for exemplars without a dominant direction, else 0 "
                  "(docs/synthesis.md)")
      ->capture_default_str();
  // --help sections: what most runs need first, the engine (docs/synthesis.md), the guided mode.
  const std::pair<const char*, std::vector<const char*>> groups[] = {
      {"Exemplars and solid",
       {"--exemplar", "--exemplar-x", "--exemplar-y", "--exemplar-z", "--feature", "--size", "--periodic", "--axes",
        "--schedule"}},
      {"Engine (docs/synthesis.md)",
       {"--levels", "--iterations", "--taps", "--r", "--exemplar-size", "--ann-levels", "--solver", "--no-histograms",
        "--band-transfer", "--symmetric-footprint", "--falloff"}},
      {"Guided mode (--coords)",
       {"--coords", "--exemplar-across", "--exemplar-sheet", "--material", "--orient", "--init", "--model-scale",
        "--no-colour-transfer", "--across-weight", "--exemplar-rotate", "--lazy", "--pixel-mm", "--cut-size",
        "--candidates-3d", "--vdb"}}};
  for (const auto& [name, flags] : groups)
    for (const char* f : flags) sub->get_option(f)->group(name);
  a->app = sub;
  sub->callback([a] { run(*a); });
}

}  // namespace anatex::cli
