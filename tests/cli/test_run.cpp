// `anatex run SCENE.json --out DIR` (apps/anatex/cmd_run.cpp, render/scene_file.h,
// docs/scenes.md), driven through the shell as a user drives it:
//  * a small synthetic scene (a label structure and an m-rep structure over a CT): the
//    exports read back through io/image_io.h with the right pixel type and the
//    coordinates' grid, alpha is 0 exactly outside the mask, the textures are coloured;
//  * bad scenes are refused before any work with one line naming the file and field,
//    and --out is left untouched;
//  * the TotalSegmentator example (examples/totalsegmentator.json) on ../shared/data.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <iostream>
#include <map>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/core/grid.h"
#include "anatex/io/image_io.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "anatex/io/vdb_io.h"
#include "anatex/medial/legality.h"
#include "anatex/medial/mrep_io.h"
#include "anatex/phantom/phantoms.h"
#include "anatex/pipeline/lazy_texture.h"
#include "anatex/render/scene_file.h"
#include "anatex/synth/exemplars.h"
#include "srep_fixtures.h"
#include "test_util.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using testutil::slurp;

struct RunResult {
  int rc = -1;
  std::string err;
  std::string describe() const { return "exit " + std::to_string(rc) + "\n--- stderr:\n" + err; }
};

std::set<std::string> tree(const fs::path& dir) {
  std::set<std::string> s;
  for (const auto& e : fs::recursive_directory_iterator(dir)) s.insert(fs::relative(e.path(), dir).string());
  return s;
}

class RunScene : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string name = std::string("run-") + ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = testutil::tempDir(name);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  RunResult anatex(const std::vector<std::string>& args) {
    std::string cmd = "cd " + testutil::shellQuote(dir_.string()) + " && " + testutil::shellQuote(ANATEX_CLI);
    for (const auto& a : args) cmd += " " + testutil::shellQuote(a);
    const fs::path e = dir_ / "stderr.txt";
    cmd += " >/dev/null 2>" + testutil::shellQuote(e.string()) + " </dev/null";
    const int status = std::system(cmd.c_str());
    RunResult r;
    r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
    r.err = slurp(e);
    fs::remove(e);
    return r;
  }

  // dir_/data: ct.nii.gz (48^3, 2 mm, centred on 0), seg.nii.gz (label 3: an ellipsoid
  // at x = -26 mm, on the CT's grid), far.nii.gz (label 3, 1 m away), ell.mrep.json (an
  // ellipsoid m-rep at the origin).
  void makeData() {
    const fs::path d = dir_ / "data";
    fs::create_directories(d);
    anatex::Grid g;
    g.size = {48, 48, 48};
    g.spacing = anatex::Vec3::Constant(2.0);
    g.origin = anatex::Vec3::Constant(-47.0);
    anatex::Volume<std::int16_t> ct(g, -1000);
    anatex::Volume<std::int32_t> seg(g, 0);
    for (int k = 0; k < 48; ++k)
      for (int j = 0; j < 48; ++j)
        for (int i = 0; i < 48; ++i) {
          const anatex::Vec3 x = g.indexToWorld(i, j, k);
          if (x.norm() < 44) ct.at(i, j, k) = 40;
          const anatex::Vec3 q((x[0] + 26) / 10, x[1] / 7, x[2] / 5);
          if (q.norm() <= 1) seg.at(i, j, k) = 3;
        }
    anatex::writeImage(d / "ct.nii.gz", ct);
    anatex::writeImage(d / "seg.nii.gz", seg);
    seg.grid.origin += anatex::Vec3(1000, 0, 0);
    anatex::writeImage(d / "far.nii.gz", seg);
    anatex::PhantomOptions po;
    po.shape = "ellipsoid";
    po.axes = {14, 9, 6};
    anatex::writeMRepJson(d / "ell.mrep.json", anatex::phantomModel(po));
  }

  json goodScene() const {
    return json::parse(R"({
      "ct": "data/ct.nii.gz",
      "spacing_mm": 2,
      "synth": {"exemplar_size": 32},
      "structures": [
        {"name": "blob", "label": "data/seg.nii.gz", "value": 3,
         "material": {"exemplar": "generated:blobs", "colour": [200, 120, 130], "orient": "none"}},
        {"name": "ell", "mrep": "data/ell.mrep.json",
         "material": {"exemplar": "generated:stripes", "exemplar_across": "generated:blobs",
                      "colour": [190, 80, 70], "regions": {"axis": "tau", "thresholds": [0.5]}}}
      ],
      "render": {"size": [96, 96], "cutaway": {"clip": [{"structure": "ell", "kind": "along"}]}}
    })");
  }

  fs::path writeScene(const json& j, const std::string& name = "scene.json") {
    std::ofstream(dir_ / name) << j.dump(2);
    return dir_ / name;
  }

  // Expects a refusal: exit 1, one stderr line "anatex: error: scene.json: ..." holding
  // every `needle`, and `out` exactly as before.
  void expectRefused(const json& scene, const std::vector<std::string>& needles) {
    writeScene(scene);
    const fs::path out = dir_ / "out";
    fs::create_directories(out);
    std::ofstream(out / "old.txt") << "keep me";
    const auto before = tree(out);
    const RunResult r = anatex({"run", "scene.json", "--out", "out", "--quiet"});
    EXPECT_EQ(r.rc, 1) << r.describe();
    EXPECT_EQ(r.err.rfind("anatex: error: ", 0), 0u) << r.describe();
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.describe();
    for (const auto& n : needles) EXPECT_NE(r.err.find(n), std::string::npos) << "missing \"" << n << "\" in " << r.err;
    EXPECT_EQ(tree(out), before);
    EXPECT_EQ(slurp(out / "old.txt"), "keep me");
  }

  fs::path dir_;
};

// Alpha 255 exactly inside the mask, 0 outside; RGB equal to the RGB export; the
// texture non-black on (nearly) every mask voxel. Returns the texture coverage.
double checkExports(const fs::path& d) {
  using namespace anatex;
  const Grid coordsGrid = readImageInfo(d / "x2u.nii.gz").grid;
  const auto mask = readImage<std::uint8_t>(d / "label.nii.gz");
  EXPECT_TRUE(sameGrid(mask.grid, coordsGrid));
  const auto rgbNii = readImage<RGB8>(d / "texture.nii.gz");
  const auto rgbNrrd = readImage<RGB8>(d / "texture.nrrd");
  EXPECT_EQ(readImageInfo(d / "texture.nii.gz").components, 3);
  EXPECT_EQ(readImageInfo(d / "texture.nrrd").components, 3);
  EXPECT_TRUE(sameGrid(rgbNii.grid, coordsGrid)) << rgbNii.grid.toString() << " vs " << coordsGrid.toString();
  EXPECT_TRUE(sameGrid(rgbNrrd.grid, coordsGrid));
  EXPECT_EQ(rgbNii.data, rgbNrrd.data);
  std::size_t inside = 0, coloured = 0;
  for (const char* f : {"texture_rgba.nii.gz", "texture_rgba.nrrd", "texture_rgba.mha"}) {
    EXPECT_EQ(readImageInfo(d / f).components, 4) << f;
    const auto rgba = readImage<RGBA8>(d / f);
    EXPECT_TRUE(sameGrid(rgba.grid, coordsGrid)) << f;
    if (rgba.size() != mask.size() || rgbNii.size() != mask.size()) {
      ADD_FAILURE() << f << ": size differs";
      continue;
    }
    std::size_t wrongAlpha = 0, wrongRgb = 0;
    inside = coloured = 0;
    for (std::size_t n = 0; n < mask.size(); ++n) {
      if (rgba[n][3] != (mask[n] ? 255 : 0)) ++wrongAlpha;
      if (rgba[n][0] != rgbNii[n][0] || rgba[n][1] != rgbNii[n][1] || rgba[n][2] != rgbNii[n][2]) ++wrongRgb;
      if (mask[n]) {
        ++inside;
        coloured += (rgbNii[n][0] | rgbNii[n][1] | rgbNii[n][2]) != 0;
      }
    }
    EXPECT_EQ(wrongAlpha, 0u) << f;
    EXPECT_EQ(wrongRgb, 0u) << f;
  }
  EXPECT_GT(inside, 0u);
  return inside ? double(coloured) / inside : 0.0;
}

// ------------------------------------------------------------------ synthetic scene

TEST_F(RunScene, SyntheticSceneWritesExportsOnTheCoordinatesGrid) {
  makeData();
  writeScene(goodScene());
  const RunResult r = anatex({"run", "scene.json", "--out", "out", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  const fs::path out = dir_ / "out";
  for (const char* f : {"report.json", "scene.json", "ct.nii.gz", "cutaway.png", "blob/cut-along.png",
                        "blob/cut-through.png", "ell/cut-along.png", "ell/cut-through.png", "ell/boundary.obj",
                        "ell/model.mrep.json"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  for (const auto& e : fs::directory_iterator(out)) EXPECT_NE(e.path().filename().string()[0], '.') << e.path();
  // the optional exports are off by default ("exports")
  for (const char* f : {"du.nii.gz", "dv.nii.gz", "dtau.nii.gz", "transition.nii.gz", "streamlines.vtk"})
    EXPECT_FALSE(fs::exists(out / "ell" / f)) << f;
  EXPECT_TRUE(fs::exists(out / "ell" / "cache.json"));
  EXPECT_GE(checkExports(out / "blob"), 0.99);
  EXPECT_GE(checkExports(out / "ell"), 0.99);
  // The label structure's grid is the label map's, cropped: same spacing and direction,
  // origin on a voxel of the label map, smaller than the map.
  const auto g = anatex::readImageInfo(out / "blob" / "texture.nii.gz").grid;
  const auto seg = anatex::readImageInfo(dir_ / "data" / "seg.nii.gz").grid;
  EXPECT_LT(g.voxelCount(), seg.voxelCount());
  EXPECT_TRUE(g.spacing.isApprox(seg.spacing));
  const anatex::Vec3 idx = seg.worldToIndex(g.origin);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(idx[k], std::round(idx[k]), 1e-3);
  const json rep = anatex::readJson(out / "report.json");
  EXPECT_EQ(rep["command"], "run");
  std::set<std::string> stages;
  for (const auto& s : rep["stages"]) stages.insert(s["name"].get<std::string>());
  for (const char* s : {"blob: coordinates", "blob: texture", "ell: coordinates", "ell: texture", "cuts", "cutaway"})
    EXPECT_TRUE(stages.count(s)) << s << " in " << rep["stages"].dump();
  EXPECT_GE(rep["figures"]["blob"]["texture_coverage"].get<double>(), 0.99);
  EXPECT_EQ(rep["figures"]["cutaway"]["clip_planes"], 1);
  // DIR/scene.json (absolute paths) parses and validates from anywhere.
  EXPECT_NO_THROW(anatex::readScene(out / "scene.json").validate());
}

TEST_F(RunScene, PixelMmDrawsTheCutsFromTheLazyEngineFinerThanTheVoxels) {
  // material.pixel_mm (synth/lazy.h): the ellipsoid's cuts at 0.2 mm per pixel show
  // texture that changes from pixel to pixel, where the 2 mm voxel texture is smooth
  // over several pixels; the report holds what the lazy engine computed.
  makeData();
  json s = goodScene();
  s["render"]["cut_pixel_mm"] = 0.2;
  s["render"]["cutaway"] = {{"clip", {{{"structure", "ell"}, {"kind", "along"}}}}, {"zoom", 3}};
  s["structures"].erase(0);
  // one exemplar per region: the lazy engine keeps the material's transition field
  s["structures"][0]["material"]["regions"]["exemplars"] = {"generated:blobs", "generated:stripes"};
  s["structures"][0]["material"].erase("exemplar");
  s["structures"][0]["material"].erase("exemplar_across");
  writeScene(s, "voxels.json");
  s["structures"][0]["material"]["pixel_mm"] = 0.25;
  s["exports"] = {"vdb"};
  writeScene(s);
  const RunResult v = anatex({"run", "voxels.json", "--out", "voxels", "--quiet"});
  ASSERT_EQ(v.rc, 0) << v.describe();
  const RunResult r = anatex({"run", "scene.json", "--out", "out", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  // mean absolute difference of horizontally neighbouring pixels inside the structure
  auto detail = [](const anatex::Image2D& im) {
    double sum = 0;
    std::size_t n = 0;
    for (int y = im.height / 3; y < 2 * im.height / 3; ++y)
      for (int x = im.width / 3; x < 2 * im.width / 3; ++x)
        for (int c = 0; c < 3; ++c) {
          sum += std::abs(int(im.at(x + 1, y, c)) - int(im.at(x, y, c)));
          ++n;
        }
    return sum / n;
  };
  const auto lazy = anatex::readImage2D(dir_ / "out" / "ell" / "cut-along.png", 3);
  const auto voxels = anatex::readImage2D(dir_ / "voxels" / "ell" / "cut-along.png", 3);
  ASSERT_EQ(lazy.width, voxels.width);
  std::printf("neighbour difference in the cut: lazy %.2f, voxel texture %.2f\n", detail(lazy), detail(voxels));
  EXPECT_GT(detail(lazy), 2 * detail(voxels));
  const json rep = anatex::readJson(dir_ / "out" / "report.json");
  const json& lz = rep["figures"]["ell"]["lazy"];
  EXPECT_EQ(lz["pixel_mm"], 0.25);
  EXPECT_GT(lz["requested_points"].get<double>(), 1000);
  EXPECT_GT(lz["cache_mb"].get<double>(), 0);
  // its regions' fidelity, and exports "vdb": the texels the pictures looked at
  // (both regions' generated exemplars share the default colour here, so the fidelity
  // figure itself is not a test of this scene: the demo's mandible is, tests/pipeline)
  ASSERT_EQ(lz["regions"].size(), 2u);
  for (const json& reg : lz["regions"]) {
    EXPECT_GT(reg["voxels"].get<int>(), 0);
    EXPECT_GE(reg["fidelity"].get<double>(), 0.0);
    EXPECT_LE(reg["fidelity"].get<double>(), 1.0);
  }
  const anatex::SparseColours vdb = anatex::readVdb(dir_ / "out" / "ell" / "texels.vdb");
  EXPECT_EQ(static_cast<double>(vdb.texels.size()), lz["vdb_texels"].get<double>());
  EXPECT_GT(vdb.texels.size(), 1000u);
  EXPECT_FALSE(fs::exists(dir_ / "voxels" / "ell" / "texels.vdb"));  // no pixel_mm, no lazy texels
  // the cutaway too: the same geometry, another texture (render/raycast.h, TextureSource)
  const auto cutaway = anatex::readImage2D(dir_ / "out" / "cutaway.png", 3);
  const auto cutawayVoxels = anatex::readImage2D(dir_ / "voxels" / "cutaway.png", 3);
  ASSERT_EQ(cutaway.pixels.size(), cutawayVoxels.pixels.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < cutaway.pixels.size(); i += 3)
    differ += std::abs(int(cutaway.pixels[i]) - int(cutawayVoxels.pixels[i])) > 8;
  EXPECT_GT(differ, 200u) << "the cutaway should draw the lazy texture";
  // the memory guard counts the lazy engine: its exemplars at full size and its cache
  auto stageMb = [](const json& report, const std::string& stage) {
    for (const auto& st : report["memory"]["stages"])
      if (st["stage"] == stage) return st["mb"].get<double>();
    return 0.0;
  };
  const json voxelRep = anatex::readJson(dir_ / "voxels" / "report.json");
  // (what the engine holds, at least 100 MB, and one request's peak, 1.25 x the pipeline's
  // cache budget)
  EXPECT_GE(stageMb(rep, "cuts"), stageMb(voxelRep, "cuts") + 100 + 1.25 * anatex::pipeline::kLazyCacheMb)
      << rep["memory"].dump();
#if !defined(__SANITIZE_ADDRESS__)  // ASan's shadow memory inflates the measured peak
  EXPECT_GE(rep["memory"]["estimated_peak_mb"].get<double>(), rep["peak_memory_mb"].get<double>());
#endif
  s["structures"][0]["material"]["pixel_mm"] = 0;
  expectRefused(s, {"structures[0].material.pixel_mm", "[0.01, 10]"});
}

TEST_F(RunScene, SecondRunReusesUnchangedStructures) {
  makeData();
  json scene = goodScene();
  writeScene(scene);
  ASSERT_EQ(anatex({"run", "scene.json", "--out", "out", "--quiet"}).rc, 0);
  const fs::path out = dir_ / "out";
  const std::string blobTexture = slurp(out / "blob" / "texture.nii.gz");
  // Only the other structure's material and the render settings change.
  scene["structures"][1]["material"]["colour"] = {90, 80, 190};
  scene["render"]["cutaway"]["azimuth"] = 60;
  writeScene(scene);
  const RunResult r = anatex({"run", "scene.json", "--out", "out", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  const json rep = anatex::readJson(out / "report.json");
  std::set<std::string> stages;
  for (const auto& s : rep["stages"]) stages.insert(s["name"].get<std::string>());
  EXPECT_TRUE(stages.count("blob: cached")) << rep["stages"].dump();
  EXPECT_FALSE(stages.count("blob: texture")) << rep["stages"].dump();
  EXPECT_TRUE(stages.count("ell: texture")) << rep["stages"].dump();
  EXPECT_EQ(rep["figures"]["blob"].value("cached", false), true);
  EXPECT_GE(rep["figures"]["blob"]["texture_coverage"].get<double>(), 0.99);
  EXPECT_EQ(slurp(out / "blob" / "texture.nii.gz"), blobTexture);
  EXPECT_GE(checkExports(out / "blob"), 0.99);
  EXPECT_GE(checkExports(out / "ell"), 0.99);
  // --no-cache recomputes, and gives the same bytes (same seed).
  ASSERT_EQ(anatex({"run", "scene.json", "--out", "out", "--quiet", "--no-cache"}).rc, 0);
  const json rep2 = anatex::readJson(out / "report.json");
  bool textured = false;
  for (const auto& s : rep2["stages"]) textured |= s["name"] == "blob: texture";
  EXPECT_TRUE(textured);
  EXPECT_EQ(slurp(out / "blob" / "texture.nii.gz"), blobTexture);
}

// "exports" adds the frames, the transition field and the streamlines; an exemplar given
// as an object has its own look and seed: exemplar.png is exactly the generated exemplar
// of that seed, whatever the run's seed.
TEST_F(RunScene, ExportsAndExemplarsWithTheirOwnSeed) {
  makeData();
  json scene = goodScene();
  scene["exports"] = {"frames", "transition", "streamlines"};
  scene["structures"][0]["material"]["exemplar"] = {
      {"exemplar", "generated:blobs"}, {"colour", {30, 160, 90}}, {"period", 6}, {"seed", 5}};
  writeScene(scene);
  ASSERT_EQ(anatex({"run", "scene.json", "--out", "out", "--quiet", "--seed", "11"}).rc, 0);
  const fs::path out = dir_ / "out";
  for (const char* s : {"blob", "ell"})
    for (const char* f : {"du.nii.gz", "dv.nii.gz", "dtau.nii.gz", "transition.nii.gz", "streamlines.vtk"})
      EXPECT_TRUE(fs::exists(out / s / f)) << s << "/" << f;
  const anatex::Image2D ex = anatex::readImage2D(out / "blob" / "exemplar.png");
  const anatex::Image2D want = anatex::synth::blobExemplar(32, 6, {30, 160, 90}, 5);
  EXPECT_EQ(ex.width, want.width);
  EXPECT_EQ(ex.pixels, want.pixels);
  EXPECT_EQ(anatex::readJson(out / "scene.json")["structures"][0]["material"]["exemplar"]["seed"], 5);
  // another exemplar seed, another texture
  const std::string before = slurp(out / "blob" / "texture.nii.gz");
  scene["structures"][0]["material"]["exemplar"]["seed"] = 6;
  writeScene(scene);
  ASSERT_EQ(anatex({"run", "scene.json", "--out", "out", "--quiet", "--seed", "11"}).rc, 0);
  EXPECT_NE(slurp(out / "blob" / "texture.nii.gz"), before);
  EXPECT_NE(anatex::readImage2D(out / "blob" / "exemplar.png").pixels, want.pixels);
}

// ------------------------------------------------------------------ bad scenes

TEST_F(RunScene, MissingExemplarIsRefusedNamingTheField) {
  makeData();
  json s = goodScene();
  s["structures"][0]["material"]["exemplar"] = "data/nope.png";
  expectRefused(s, {"scene.json: structures[0].material.exemplar: no such file", "nope.png"});
}

TEST_F(RunScene, MissingCtIsRefused) {
  makeData();
  json s = goodScene();
  s["ct"] = "data/missing_ct.nii.gz";
  expectRefused(s, {"scene.json: ct: no such file", "missing_ct.nii.gz"});
}

TEST_F(RunScene, WrongTypeIsRefusedNamingTheField) {
  makeData();
  json s = goodScene();
  s["structures"][0]["label"] = 5;
  expectRefused(s, {"scene.json: structures[0].label: expected a string"});
  s = goodScene();
  s["structures"][1]["material"]["regions"]["thresholds"] = "0.5";
  expectRefused(s, {"structures[1].material.regions.thresholds: expected a list"});
  s = goodScene();
  s["render"]["size"] = {96, "x"};
  expectRefused(s, {"render.size[1]: expected an integer"});
  s = goodScene();
  s["render"]["cut_size"] = 20;
  expectRefused(s, {"render.cut_size: must be in 64..4096 pixels"});
  s = goodScene();
  s["structures"][0]["material"]["orient"] = "sideways";
  expectRefused(s, {"structures[0].material.orient", "sideways"});
  s = goodScene();
  s["structures"][0]["colour"] = {1, 2, 3};
  expectRefused(s, {"structures[0].colour: unknown field"});
  s = goodScene();
  s["structures"][1]["material"]["exemplar_sheet"] = "generated:waves";
  expectRefused(s, {"structures[1].material.exemplar_sheet", "generated:waves", "generated:ribbons"});
  s = goodScene();
  s["structures"][0]["material"]["exemplar"] = {{"exemplar", "generated:blobs"}, {"rotate", 45}};
  expectRefused(s, {"structures[0].material.exemplar.rotate", "0, 90, 180 or 270"});
  s = goodScene();
  s["structures"][1]["material"]["across_weight"] = 2;
  expectRefused(s, {"structures[1].material.across_weight", "[0, 1]"});
  s = goodScene();
  s["exports"] = {"frames", "frame"};
  expectRefused(s, {"scene.json: exports[1]", "\"frame\""});
  s = goodScene();
  s["structures"][0]["material"]["exemplar"] = {{"exemplar", "data/ct.png"}, {"seed", 3}};
  expectRefused(s, {"structures[0].material.exemplar.seed: only generated exemplars take a seed"});
  s = goodScene();
  s["structures"][0]["material"]["exemplar"] = {{"exemplar", "generated:blobs"}, {"seed", -3}};
  expectRefused(s, {"structures[0].material.exemplar.seed: expected a non-negative integer"});
  s = goodScene();
  s["structures"][1]["material"]["exemplar_across"] = {{"exemplar", "generated:blobs"}, {"size", 3}};
  expectRefused(s, {"structures[1].material.exemplar_across.size: unknown field"});
}

TEST_F(RunScene, AbsentLabelValueIsRefusedListingTheValuesPresent) {
  makeData();
  json s = goodScene();
  s["structures"][0]["value"] = 7;
  expectRefused(s, {"scene.json: structures[0].value: label 7 is not in data/seg.nii.gz", "values present: 0, 3"});
}

TEST_F(RunScene, StructureOutsideTheCtIsRefused) {
  makeData();
  json s = goodScene();
  s["structures"][0]["label"] = "data/far.nii.gz";
  expectRefused(s, {"scene.json: structures[0].label: the structure", "does not overlap the CT data/ct.nii.gz"});
}

TEST_F(RunScene, UnknownClipStructureAndBadJsonAreRefused) {
  makeData();
  json s = goodScene();
  s["render"]["cutaway"]["clip"][0]["structure"] = "spleen";
  expectRefused(s, {"render.cutaway.clip[0].structure", "spleen"});
  // Malformed JSON: names the file.
  std::ofstream(dir_ / "broken.json") << "{\"structures\": [";
  const RunResult r = anatex({"run", "broken.json", "--out", "out2", "--quiet"});
  EXPECT_EQ(r.rc, 1) << r.describe();
  EXPECT_NE(r.err.find("broken.json"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "out2"));
}

TEST_F(RunScene, UnwritableOutIsRefusedBeforeAnyWork) {
  makeData();
  writeScene(goodScene());
  std::ofstream(dir_ / "afile") << "x";
  const RunResult r = anatex({"run", "scene.json", "--out", "afile/out", "--quiet"});
  EXPECT_EQ(r.rc, 1) << r.describe();
  EXPECT_NE(r.err.find("afile/out"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(dir_ / "afile"), "x");
}

// ------------------------------------------------------------------ memory guard

// Issue 20, item 4: a 0.1 mm grid over the whole CT is refused before any work, in well
// under the time any stage would take, with one line naming the stage, the estimate and
// the fix (pipeline/memory.h).
TEST_F(RunScene, MemoryGuardRefusesAFineGridOverTheWholeCt) {
  makeData();
  {  // a label that covers the whole CT
    anatex::Grid g = anatex::readImageInfo(dir_ / "data" / "ct.nii.gz").grid;
    anatex::writeImage(dir_ / "data" / "all.nii.gz", anatex::Volume<std::int32_t>(g, 1));
  }
  json scene = goodScene();
  scene["structures"] = json::parse(R"([{"name": "all", "label": "data/all.nii.gz", "value": 1, "spacing_mm": 0.1,
                                         "material": {"exemplar": "generated:blobs"}}])");
  scene["render"].erase("cutaway");
  const auto t0 = std::chrono::steady_clock::now();
  // --max-memory 8G: the same refusal on any machine (96 mm at 0.1 mm: 960^3 voxels, ~110 GB)
  writeScene(scene);
  const fs::path out = dir_ / "out";
  fs::create_directories(out);
  std::ofstream(out / "old.txt") << "keep me";
  const RunResult r = anatex({"run", "scene.json", "--out", "out", "--quiet", "--max-memory", "8G"});
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.rc, 1) << r.describe();
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.describe();
  for (const char* n : {"scene.json: stage \"all: coordinates\"", "GB of memory", "960 x 960 x 960 grid at 0.1 mm",
                        "8.0 GB of --max-memory", "use a larger structures[0].spacing_mm (about 0.2", " mm fits)"})
    EXPECT_NE(r.err.find(n), std::string::npos) << "missing \"" << n << "\" in " << r.err;
  EXPECT_EQ(tree(out), std::set<std::string>{"old.txt"});
  EXPECT_LT(seconds, 10.0) << "the guard must refuse before the work starts";
  std::cout << "memory guard refused the 0.1 mm scene in " << seconds << " s\n";
  // Without --max-memory the limit is the memory available now.
  const RunResult r2 = anatex({"run", "scene.json", "--out", "out", "--quiet"});
  EXPECT_EQ(r2.rc, 1) << r2.describe();
  EXPECT_NE(r2.err.find("available (--max-memory sets the limit)"), std::string::npos) << r2.err;
  // A bad --max-memory is refused naming the flag.
  const RunResult r3 = anatex({"run", "scene.json", "--out", "out", "--quiet", "--max-memory", "8 apples"});
  EXPECT_EQ(r3.rc, 1) << r3.describe();
  EXPECT_NE(r3.err.find("--max-memory 8 apples"), std::string::npos) << r3.err;
  EXPECT_EQ(tree(out), std::set<std::string>{"old.txt"});
}

// The estimate of a run that fits is in report.json, and it is not below the measured
// peak by more than a little: a guard that underestimates lets a run die late.
TEST_F(RunScene, MemoryEstimateIsInTheReportAndCoversTheMeasuredPeak) {
  makeData();
  json scene = goodScene();
  scene["spacing_mm"] = 0.5;  // the m-rep structure: about 0.3 M voxels
  writeScene(scene);
  const RunResult r = anatex({"run", "scene.json", "--out", "out", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  const json rep = anatex::readJson(dir_ / "out" / "report.json");
  ASSERT_TRUE(rep.contains("memory")) << rep.dump();
  const double estimate = rep["memory"]["estimated_peak_mb"].get<double>();
  std::map<std::string, double> measured;
  for (const auto& s : rep["stages"]) measured[s["name"].get<std::string>()] = s.value("peak_mb", 0.0);
  for (const auto& s : rep["memory"]["stages"]) EXPECT_TRUE(measured.count(s["stage"].get<std::string>())) << s.dump();
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "ASan's shadow memory inflates the measured peaks";
#endif
  const double peak = rep["peak_memory_mb"].get<double>();
  EXPECT_GE(estimate, 0.8 * peak) << rep["memory"].dump() << " vs " << rep["stages"].dump();
  EXPECT_LE(estimate, 4.0 * peak) << rep["memory"].dump() << " vs " << rep["stages"].dump();
}

// ------------------------------------------------------------------ interruption

// Issue 20, item 6: SIGINT or SIGTERM during a stage stops `anatex run` within about a
// second (apps/anatex/signals.cpp), exits 130 and leaves --out as it was.
class Interrupt : public RunScene {
 protected:
  struct Outcome {
    int status = -1;       // exit status, or 128 + signal
    double seconds = -1;   // from the signal to the exit
    std::string err;
  };
  // Starts `anatex run scene.json --out OUT`, waits until its stderr shows `stageLine`,
  // sends `sig` and waits for the exit.
  Outcome interruptAt(const std::string& out, const std::string& stageLine, int sig) {
    const fs::path errFile = dir_ / "run-stderr.txt";
    const std::string cmd = "cd " + testutil::shellQuote(dir_.string()) + " && exec " +
                            testutil::shellQuote(ANATEX_CLI) + " run scene.json --out " + testutil::shellQuote(out) +
                            " --threads 1 >/dev/null 2>" + testutil::shellQuote(errFile.string()) + " </dev/null";
    const pid_t pid = fork();
    if (pid == 0) {
      execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    Outcome o;
    const auto start = std::chrono::steady_clock::now();
    bool seen = false;
    while (std::chrono::steady_clock::now() - start < std::chrono::seconds(120)) {
      if (slurp(errFile).find(stageLine) != std::string::npos) {
        seen = true;
        break;
      }
      int st = 0;
      if (waitpid(pid, &st, WNOHANG) == pid) {
        ADD_FAILURE() << "anatex ended before \"" << stageLine << "\": " << slurp(errFile);
        return o;
      }
      usleep(20000);
    }
    EXPECT_TRUE(seen) << "no \"" << stageLine << "\" in " << slurp(errFile);
    usleep(300000);  // well inside the stage
    const auto t0 = std::chrono::steady_clock::now();
    kill(pid, sig);
    int st = 0;
    waitpid(pid, &st, 0);
    o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    o.status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    o.err = slurp(errFile);
    return o;
  }
  json slowScene() const {
    json s = goodScene();
    s["spacing_mm"] = 0.4;  // the m-rep structure's texture takes a few seconds
    return s;
  }
};

TEST_F(Interrupt, SigintDuringTheTextureLeavesOutAsItWas) {
  makeData();
  writeScene(slowScene());
  const fs::path out = dir_ / "out";
  fs::create_directories(out / "ell");
  std::ofstream(out / "old.txt") << "keep me";
  std::ofstream(out / "ell" / "texture.nii.gz") << "an earlier run's file";
  const auto before = tree(out);
  const Outcome o = interruptAt("out", "ell: texture", SIGINT);
  EXPECT_EQ(o.status, 130) << o.err;
  EXPECT_NE(o.err.find("anatex: cancelled"), std::string::npos) << o.err;
  EXPECT_LT(o.seconds, 3.0) << "stopped " << o.seconds << " s after the signal";
  std::cout << "SIGINT during the texture: stopped in " << o.seconds << " s\n";
  EXPECT_EQ(tree(out), before);
  EXPECT_EQ(slurp(out / "old.txt"), "keep me");
  EXPECT_EQ(slurp(out / "ell" / "texture.nii.gz"), "an earlier run's file");
}

TEST_F(Interrupt, SigtermDuringTheCoordinatesRemovesTheOutFolderItCreated) {
  makeData();
  writeScene(slowScene());
  const Outcome o = interruptAt("new-out", "ell: coordinates", SIGTERM);
  EXPECT_EQ(o.status, 130) << o.err;
  EXPECT_LT(o.seconds, 3.0) << "stopped " << o.seconds << " s after the signal";
  std::cout << "SIGTERM during the coordinates: stopped in " << o.seconds << " s\n";
  EXPECT_FALSE(fs::exists(dir_ / "new-out"));
}

// Issue 20: "strict": true (scene-wide or per structure) refuses an illegal m-rep with the
// coords error naming the file; without it the structure converts with one warning line.
TEST_F(RunScene, StrictRefusesAnIllegalMRepOtherwiseItWarns) {
  makeData();
  anatex::writeSRepJson(dir_ / "data" / "crossed.srep.json",
                        testutil::heldInLps(testutil::crossedEllipticalSRep(), "RAS"), "RAS");
  const std::string summary = anatex::checkLegality(anatex::readMRep(dir_ / "data" / "crossed.srep.json")).summary();
  json s = goodScene();
  s["structures"] = json::array({{{"name", "srep"},
                                  {"mrep", "data/crossed.srep.json"},
                                  {"material", {{"exemplar", "generated:stripes"}, {"orient", "none"}}}}});
  s["render"] = {{"size", {64, 64}}, {"cuts", json::array()}, {"cutaway", false}};
  s["strict"] = true;
  expectRefused(s, {"data/crossed.srep.json: illegal m-rep: " + summary});
  json t = s;
  t.erase("strict");
  t["structures"][0]["strict"] = true;
  expectRefused(t, {"data/crossed.srep.json: illegal m-rep: " + summary});
  // the structure's own "strict": false wins over the scene's
  json u = s;
  u["structures"][0]["strict"] = false;
  writeScene(u);
  const RunResult r = anatex({"run", "scene.json", "--out", "lenient", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  EXPECT_EQ(r.err, "anatex: warning: data/crossed.srep.json: illegal m-rep: " + summary +
                       "; converted anyway (overlapping voxels take the smallest tau)\n");
  const json rep = anatex::readJson(dir_ / "lenient" / "report.json");
  const std::string dump = rep.dump();
  EXPECT_NE(dump.find("\"triangles_checked\""), std::string::npos) << "legality figures in the report";
  EXPECT_TRUE(fs::exists(dir_ / "lenient" / "srep" / "x2u.nii.gz"));
}

TEST(SceneFile, StrictIsABooleanForMRepStructures) {
  const json j = json::parse(R"({"strict": true, "structures": [
      {"name": "a", "mrep": "a.srep.json", "material": {"exemplar": "x.png"}},
      {"name": "b", "mrep": "b.srep.json", "strict": false, "material": {"exemplar": "x.png"}}]})");
  const anatex::Scene s = anatex::parseScene(j, "/d/scene.json");
  EXPECT_TRUE(s.strict);
  EXPECT_TRUE(s.strictFor(s.structures[0]));
  EXPECT_FALSE(s.strictFor(s.structures[1]));
  const json d = json::parse(R"({"structures": [{"name": "a", "mrep": "a.m3d", "material": {"exemplar": "x.png"}}]})");
  EXPECT_FALSE(anatex::parseScene(d, "/d/scene.json").strictFor(anatex::parseScene(d, "/d/scene.json").structures[0]));
  json bad = j;
  bad["strict"] = "yes";
  testutil::expectError([&] { anatex::parseScene(bad, "scene.json"); }, "scene.json: strict");
  json label = json::parse(R"({"structures": [{"name": "a", "label": "l.nii.gz", "value": 1, "strict": true,
                                               "material": {"exemplar": "x.png"}}]})");
  testutil::expectError([&] { anatex::parseScene(label, "scene.json"); }, "scene.json: structures[0].strict: only with");
}

TEST(SceneFile, DefaultsAndResolvedPaths) {
  const json j = json::parse(R"({"structures": [{"name": "a", "label": "s/l.nii.gz", "value": 1,
                                                  "material": {"exemplar": "x.png"}}]})");
  const anatex::Scene s = anatex::parseScene(j, "/some/dir/scene.json");
  ASSERT_EQ(s.structures.size(), 1u);
  EXPECT_EQ(s.structures[0].label, fs::path("/some/dir/s/l.nii.gz"));
  EXPECT_EQ(s.structures[0].material.exemplar.path, fs::path("/some/dir/x.png"));
  EXPECT_EQ(s.structures[0].material.orient, "full");
  EXPECT_FALSE(s.structures[0].material.regions.has_value());
  EXPECT_EQ(s.render.cuts, (std::vector<std::string>{"along", "through"}));
  EXPECT_TRUE(s.render.cutaway);
  EXPECT_EQ(s.render.width, 2048);  // print size by default (issue 19)
  EXPECT_EQ(s.render.cutSize, 2048);
  EXPECT_EQ(s.exemplarSize, 64);
  EXPECT_TRUE(s.ct.empty());
  EXPECT_FALSE(s.structures[0].material.exemplarSheet.has_value());
  EXPECT_DOUBLE_EQ(s.structures[0].material.acrossWeight, 1.0);
  // per-plane exemplars: exemplar_sheet resolved like the others; generated:ribbons
  const json k = json::parse(R"({"structures": [{"name": "a", "label": "l.nii.gz", "value": 1,
      "material": {"exemplar": "generated:stripes", "exemplar_across": "generated:ribbons",
                   "exemplar_sheet": "ex/sheet.png", "across_weight": 0.7}}]})");
  const anatex::Scene t = anatex::parseScene(k, "/d/scene.json");
  ASSERT_TRUE(t.structures[0].material.exemplarSheet.has_value());
  EXPECT_EQ(t.structures[0].material.exemplarSheet->path, fs::path("/d/ex/sheet.png"));
  EXPECT_EQ(t.structures[0].material.exemplarAcross->generated, "ribbons");
  EXPECT_DOUBLE_EQ(t.structures[0].material.acrossWeight, 0.7);
}

// ------------------------------------------------------------------ TotalSegmentator

TEST_F(RunScene, TotalSegmentatorExample) {
  if (testutil::sharedData("totalsegmentator/example_seg.nii.gz").empty() ||
      testutil::sharedData("totalsegmentator/example_ct_sm.nii.gz").empty() ||
      testutil::sharedData("exemplars/gravel.png").empty() || testutil::sharedData("exemplars/ihc.png").empty())
    GTEST_SKIP() << "../shared/data (totalsegmentator, exemplars) is absent: the example is not run";
  const fs::path scene = fs::path(ANATEX_SOURCE_DIR) / "examples" / "totalsegmentator.json";
  const auto t0 = std::chrono::steady_clock::now();
  const RunResult r = anatex({"run", scene.string(), "--out", "ts", "--quiet"});
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.rc, 0) << r.describe();
  std::printf("[ info ] TotalSegmentator example: %.1f s\n", secs);
  const fs::path out = dir_ / "ts";
  const json rep = anatex::readJson(out / "report.json");
  EXPECT_EQ(rep["command"], "run");
  EXPECT_TRUE(fs::exists(out / "cutaway.png"));
  EXPECT_TRUE(fs::exists(out / "ct.nii.gz"));
  for (const char* name : {"autochthon_left", "autochthon_right", "vertebra_L1", "liver"}) {
    SCOPED_TRACE(name);
    for (const char* f : {"cut-along.png", "cut-through.png", "texture.nii.gz", "texture.nrrd", "texture_rgba.nii.gz",
                          "texture_rgba.nrrd", "texture_rgba.mha", "label.nii.gz"})
      EXPECT_TRUE(fs::exists(out / name / f)) << f;
    EXPECT_GE(checkExports(out / name), 0.99);
    ASSERT_TRUE(rep["figures"].contains(name));
    EXPECT_GE(rep["figures"][name]["texture_coverage"].get<double>(), 0.99);
    EXPECT_GT(rep["figures"][name]["mask_voxels"].get<int>(), 100);
    // material.pixel_mm: the cuts and the cutaway asked the lazy engine
    EXPECT_GT(rep["figures"][name]["lazy"]["requested_points"].get<double>(), 10000);
  }
  // The autochthon muscles' fibres follow them (issue 4: median error <= 15 degrees), as
  // the run reports it.
  for (const char* name : {"autochthon_left", "autochthon_right"}) {
    const json& o = rep["figures"][name]["orientation"];
    std::printf("[ measured ] %s: fibre orientation error median %.1f deg over %d voxels\n", name,
                o["median_deg"].get<double>(), o["voxels"].get<int>());
    EXPECT_LE(o["median_deg"].get<double>(), 15.0) << name;
    EXPECT_GT(o["voxels"].get<int>(), 1000) << name;
  }
  // L1 has the three layers of its regions (tau 0.5, 0.7).
  EXPECT_EQ(rep["figures"]["vertebra_L1"]["voxels_per_region"].size(), 3u);
}

}  // namespace
