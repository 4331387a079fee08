// The pipeline stage (pipeline/*.h): the built-in neck scene that `anatex demo` runs, its
// materials and seeds, the scene JSON runScene writes, the cache key, and that
// `anatex demo` and `anatex run` on the demo's own scene.json give the same textures.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/io/image_io.h"
#include "anatex/io/report.h"
#include "anatex/medial/mrep_io.h"
#include "anatex/pipeline/material.h"
#include "anatex/pipeline/neck_scene.h"
#include "anatex/pipeline/run_scene.h"
#include "anatex/synth/exemplars.h"
#include "test_util.h"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace anatex;

namespace {

// The neck scene at 2 mm (cheap to build: the CT grid is an eighth of the 1 mm one's).
const Scene& neck() {
  static const Scene s = pipeline::neckScene(2.0, 7);
  return s;
}

bool sameImage(const Image2D& a, const Image2D& b) {
  return a.width == b.width && a.height == b.height && a.channels == b.channels && a.pixels == b.pixels;
}

TEST(NeckScene, HoldsThePhantomsInMemoryWithTheDemoSettings) {
  const Scene& s = neck();
  ASSERT_EQ(s.structures.size(), 4u);
  const std::vector<std::string> names = {"mandible", "scm_left", "scm_right", "thyroid"};
  for (std::size_t k = 0; k < names.size(); ++k) {
    SCOPED_TRACE(names[k]);
    const SceneStructure& S = s.structures[k];
    EXPECT_EQ(S.name, names[k]);
    EXPECT_FALSE(S.isLabel());
    ASSERT_TRUE(S.model.has_value());
    EXPECT_GT(S.model->atoms.size(), 0u);
    EXPECT_EQ(S.mrepText, names[k] + "/model.mrep.json");  // the export that scene.json names
  }
  ASSERT_TRUE(s.ctVolume.has_value());
  EXPECT_TRUE(s.ctVolume->grid.spacing.isApprox(Vec3::Constant(2.0)));
  EXPECT_EQ(s.ctText, "ct.nii.gz");
  EXPECT_TRUE(s.inMemory());
  EXPECT_EQ(s.file.string(), pipeline::kNeckSceneName);
  EXPECT_EQ(s.seed, std::optional<std::uint64_t>(7));
  EXPECT_DOUBLE_EQ(s.marginMm, 5);
  EXPECT_DOUBLE_EQ(s.spacingMm, 2);
  EXPECT_EQ(s.exemplarSize, 64);
  EXPECT_EQ(s.levels, 3);
  EXPECT_TRUE(s.exports.frames && s.exports.transition && s.exports.streamlines);
  // the scm's regions are its m-rep's (tendons along u); the mandible's the bone layers
  EXPECT_FALSE(s.structures[1].material.regions.has_value());
  EXPECT_EQ(s.structures[1].model->regions.axis, "u");
  ASSERT_TRUE(s.structures[0].material.regions.has_value());
  EXPECT_EQ(s.structures[0].material.regions->axis, "tau");
  EXPECT_EQ(s.structures[0].material.regions->thresholds, (std::vector<double>{0.5, 0.7}));
  EXPECT_EQ(s.structures[3].material.orient, "none");
  // render: the front-left quarter cut out as a wedge
  const SceneRender& r = s.render;
  EXPECT_TRUE(r.cutaway && r.wedge);
  EXPECT_EQ(r.width, 2048);
  EXPECT_EQ(r.height, 2048);
  EXPECT_EQ(r.cutSize, 2048);
  EXPECT_DOUBLE_EQ(r.azimuth, 25);
  EXPECT_DOUBLE_EQ(r.elevation, 20);
  EXPECT_DOUBLE_EQ(r.zoom, 1.3);
  EXPECT_DOUBLE_EQ(r.ctFaceOpacity, 0.35);
  EXPECT_EQ(r.ctPreset, "skin");  // the neck as a translucent skin-coloured shell
  EXPECT_EQ(r.shading, Shading::illustrative);
  ASSERT_EQ(r.clip.size(), 2u);
  EXPECT_TRUE(r.clip[0].plane.point.isApprox(Vec3(0, -6, -10)));
  EXPECT_TRUE(r.clip[0].plane.normal.isApprox(Vec3(0, -1, 0)));
  EXPECT_TRUE(r.clip[1].plane.normal.isApprox(Vec3(1, 0, 0)));
  EXPECT_DOUBLE_EQ(r.cutMarginMm, 12);
  EXPECT_EQ(r.cuts, (std::vector<std::string>{"along", "through"}));
  // labels and a scale bar, the muscles and the gland by their anatomical names
  EXPECT_TRUE(r.labels);
  EXPECT_TRUE(r.scaleBar);
  EXPECT_EQ(r.labelText("scm_left"), "sternocleidomastoid (left)");
  EXPECT_EQ(r.labelText("scm_right"), "sternocleidomastoid (right)");
  EXPECT_EQ(r.labelText("thyroid"), "thyroid gland");
  EXPECT_EQ(r.labelText("mandible"), "mandible");
  EXPECT_NO_THROW(s.validate());
  testutil::expectError([] { pipeline::neckScene(5.0, 1); }, "--spacing");
}

// Every generated exemplar has its own look and seed, derived from the scene's seed as
// the demo has always drawn them (pipeline/neck_scene.h).
TEST(NeckScene, ExemplarsHaveTheirOwnLooksAndSeeds) {
  const Scene& s = neck();
  const std::uint64_t seed = 7;
  const SceneMaterial& scm = s.structures[1].material;
  EXPECT_EQ(scm.exemplar.generated, "stripes");
  EXPECT_EQ(scm.exemplar.seed, std::optional<std::uint64_t>(seed));
  EXPECT_EQ(scm.exemplar.look.colour, (RGB8{196, 84, 74}));
  EXPECT_DOUBLE_EQ(scm.exemplar.look.period, 8);
  ASSERT_TRUE(scm.exemplarAcross.has_value());
  EXPECT_EQ(scm.exemplarAcross->generated, "blobs");
  EXPECT_EQ(scm.exemplarAcross->seed, std::optional<std::uint64_t>(seed + 1));
  EXPECT_EQ(scm.exemplarAcross->look.colour, (RGB8{205, 95, 85}));
  // both scms draw the same exemplars
  EXPECT_EQ(s.structures[2].material.exemplar.seed, scm.exemplar.seed);
  const auto& bone = s.structures[0].material.regionExemplars;
  ASSERT_EQ(bone.size(), 3u);
  const std::uint64_t boneSeeds[] = {seed + 2, seed + 4, seed + 5};
  const double periods[] = {9, 5, 4};
  for (int r = 0; r < 3; ++r) {
    EXPECT_EQ(bone[r].exemplar.seed, std::optional<std::uint64_t>(boneSeeds[r])) << r;
    EXPECT_DOUBLE_EQ(bone[r].exemplar.look.period, periods[r]) << r;
    EXPECT_FALSE(bone[r].exemplarAcross.has_value()) << r;
  }
  EXPECT_EQ(bone[2].exemplar.generated, "stripes");
  EXPECT_EQ(s.structures[3].material.exemplar.seed, std::optional<std::uint64_t>(seed + 3));

  // The images the pipeline gives the synthesis: the seeds above, not the derived ones.
  const Regions none;
  const MaskVolume noMask;
  synth::GuidedOptions go;
  const pipeline::StructureMaterial m =
      pipeline::sceneMaterial(scm, 64, seed, 1, none, noMask, go, s.file.string());
  EXPECT_TRUE(sameImage(m.material.along, synth::stripeExemplar(64, 8, {196, 84, 74}, seed)));
  ASSERT_TRUE(m.material.across.has_value());
  EXPECT_TRUE(sameImage(*m.material.across, synth::blobExemplar(64, 9, {205, 95, 85}, seed + 1)));
  EXPECT_FALSE(m.atlas.has_value());
  EXPECT_EQ(m.transitionField(), nullptr);
  const pipeline::StructureMaterial t =
      pipeline::sceneMaterial(s.structures[3].material, 64, seed, 3, none, noMask, go, s.file.string());
  EXPECT_TRUE(sameImage(t.material.along, synth::blobExemplar(64, 10, {200, 120, 130}, seed + 3)));
  EXPECT_EQ(pipeline::sceneGuidedOptions(s, s.structures[3].material, seed, 3).orient, synth::Orient::None);
  EXPECT_EQ(pipeline::sceneGuidedOptions(s, scm, seed, 1).synth.seed, seed + 1);
}

// A material whose region count differs from the coordinates' is refused naming the field.
TEST(StructureMaterial, RegionCountMismatchNamesTheField) {
  const Scene& s = neck();
  Regions two;
  two.voxelsPerRegion = {10, 10};
  const MaskVolume mask;
  synth::GuidedOptions go;
  go.synth.exemplarSize = 64;
  testutil::expectError(
      [&] { pipeline::sceneMaterial(s.structures[0].material, 64, 1, 0, two, mask, go, "scene.json"); },
      "scene.json: structures[0].material.regions.exemplars: 3 exemplars but the coordinates have 2 regions");
}

// scene.json of a built-in scene is its JSON (paths relative to the output folder); it
// parses back to the same scene, and the same m-reps read from files give the same
// cache keys (so `anatex run DIR/scene.json --out DIR` reuses the demo's structures).
TEST(NeckScene, WrittenSceneParsesBackWithTheSameCacheKeys) {
  const Scene& s = neck();
  const json j = pipeline::writtenScene(s);
  EXPECT_EQ(j, s.source);
  const fs::path dir = testutil::tempDir("pipeline-written-neck");
  for (const auto& S : s.structures) {
    fs::create_directories(dir / S.name);
    writeMRepJson(dir / S.mrepText, *S.model);
  }
  writeImage(dir / "ct.nii.gz", *s.ctVolume);
  writeJson(dir / "scene.json", j);
  const Scene back = readScene(dir / "scene.json");
  EXPECT_NO_THROW(back.validate());
  EXPECT_FALSE(back.inMemory());
  ASSERT_EQ(back.structures.size(), s.structures.size());
  for (std::size_t k = 0; k < s.structures.size(); ++k) {
    EXPECT_EQ(back.structures[k].material.exemplar.text, s.structures[k].material.exemplar.text);
    EXPECT_EQ(pipeline::cacheKey(back, k, 7, 2.0), pipeline::cacheKey(s, k, 7, 2.0)) << s.structures[k].name;
  }
  // the key changes with what the structure's texture depends on
  EXPECT_NE(pipeline::cacheKey(s, 1, 8, 2.0), pipeline::cacheKey(s, 1, 7, 2.0));
  EXPECT_NE(pipeline::cacheKey(s, 1, 7, 1.5), pipeline::cacheKey(s, 1, 7, 2.0));
  EXPECT_NE(pipeline::cacheKey(s, 1, 7, 2.0), pipeline::cacheKey(s, 2, 7, 2.0));
  fs::remove_all(dir);
}

// A scene file's scene.json: every path absolute, the object form of exemplars included.
TEST(WrittenScene, MakesEveryPathAbsolute) {
  const json j = json::parse(R"({"ct": "ct.nii.gz", "structures": [
      {"name": "a", "label": "seg/l.nii.gz", "value": 1,
       "material": {"exemplar": {"exemplar": "ex/a.png", "colour": [1, 2, 3]}, "exemplar_across": "generated:blobs",
                    "exemplar_sheet": "ex/s.png"}},
      {"name": "b", "mrep": "m.mrep.json",
       "material": {"regions": {"thresholds": [0.5], "exemplars": ["ex/r1.png", {"exemplar": "generated:stripes", "seed": 4}],
                                "exemplars_across": [{"exemplar": "ex/x1.png"}, "generated:blobs"]}}}]})");
  const json w = pipeline::writtenScene(parseScene(j, "/data/scenes/scene.json"));
  EXPECT_EQ(w["ct"], "/data/scenes/ct.nii.gz");
  EXPECT_EQ(w["structures"][0]["label"], "/data/scenes/seg/l.nii.gz");
  EXPECT_EQ(w["structures"][0]["material"]["exemplar"]["exemplar"], "/data/scenes/ex/a.png");
  EXPECT_EQ(w["structures"][0]["material"]["exemplar_across"], "generated:blobs");
  EXPECT_EQ(w["structures"][0]["material"]["exemplar_sheet"], "/data/scenes/ex/s.png");
  EXPECT_EQ(w["structures"][1]["mrep"], "/data/scenes/m.mrep.json");
  const json& r = w["structures"][1]["material"]["regions"];
  EXPECT_EQ(r["exemplars"][0], "/data/scenes/ex/r1.png");
  EXPECT_EQ(r["exemplars"][1]["exemplar"], "generated:stripes");
  EXPECT_EQ(r["exemplars_across"][0]["exemplar"], "/data/scenes/ex/x1.png");
}

// ------------------------------------------------------------------ the CLI

int anatexCli(const fs::path& dir, const std::vector<std::string>& args) {
  std::string cmd = "cd " + testutil::shellQuote(dir.string()) + " && " + testutil::shellQuote(ANATEX_CLI);
  for (const auto& a : args) cmd += " " + testutil::shellQuote(a);
  cmd += " >/dev/null 2>" + testutil::shellQuote((dir / "stderr.txt").string()) + " </dev/null";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

// `anatex demo` and `anatex run` of the demo's scene.json (its own exports as the inputs)
// run the same pipeline call: the same textures, voxel for voxel, and the same outputs.
TEST(DemoAndRun, TheDemosSceneFileGivesTheSameTextures) {
  const fs::path dir = testutil::tempDir("pipeline-demo-run");
  ASSERT_EQ(anatexCli(dir, {"demo", "--out", "demo", "--spacing", "2", "--size", "256", "--seed", "3", "--quiet"}), 0);
  // a different --seed: the scene's own seed is used
  ASSERT_EQ(anatexCli(dir, {"run", "demo/scene.json", "--out", "run", "--quiet", "--seed", "9"}), 0);
  const json demo = readJson(dir / "demo" / "report.json"), run = readJson(dir / "run" / "report.json");
  EXPECT_EQ(demo["command"], "demo");
  EXPECT_EQ(run["command"], "run");
  EXPECT_EQ(demo["seed"], 3);
  EXPECT_EQ(run["seed"], 3);
  EXPECT_EQ(demo["parameters"]["scene"], pipeline::kNeckSceneName);
  for (const char* name : {"mandible", "scm_left", "scm_right", "thyroid"}) {
    SCOPED_TRACE(name);
    const auto a = readImage<RGB8>(dir / "demo" / name / "texture.nii.gz");
    const auto b = readImage<RGB8>(dir / "run" / name / "texture.nii.gz");
    EXPECT_TRUE(sameGrid(a.grid, b.grid));
    EXPECT_TRUE(a.data == b.data);
    EXPECT_EQ(readImage<std::uint8_t>(dir / "demo" / name / "regions.nii.gz").data,
              readImage<std::uint8_t>(dir / "run" / name / "regions.nii.gz").data);
    EXPECT_EQ(demo["figures"][name]["orientation"], run["figures"][name]["orientation"]);
  }
  EXPECT_EQ(demo["figures"]["mandible"]["regions"], run["figures"]["mandible"]["regions"]);
  // the demo draws its textures at their own scale; the lazy mandible keeps its regions
  // (pipeline::lazyRegionFigures: the marrow's fidelity measured 0.96 at 0.75 mm)
  const json& lazyRegions = demo["figures"]["mandible"]["lazy"]["regions"];
  ASSERT_EQ(lazyRegions.size(), 3u);
  for (const json& r : lazyRegions) EXPECT_GT(r["voxels"].get<int>(), 0);
  EXPECT_GT(lazyRegions[0]["fidelity"].get<double>(), 0.8);
  EXPECT_EQ(lazyRegions, run["figures"]["mandible"]["lazy"]["regions"]);
  // the cutaway is labelled, every structure, with a scale bar, in both
  for (const json* r : {&demo, &run}) {
    EXPECT_EQ((*r)["figures"]["cutaway"]["labels"], 4);
    EXPECT_GT((*r)["figures"]["cutaway"]["scale_bar_mm"].get<double>(), 0);
  }
  // the same files (the run's scene.json with absolute paths)
  std::set<std::string> a, b;
  for (const auto& e : fs::recursive_directory_iterator(dir / "demo")) a.insert(fs::relative(e.path(), dir / "demo"));
  for (const auto& e : fs::recursive_directory_iterator(dir / "run")) b.insert(fs::relative(e.path(), dir / "run"));
  EXPECT_EQ(a, b);
  fs::remove_all(dir);
}

}  // namespace
