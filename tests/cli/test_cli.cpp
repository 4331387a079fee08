// The anatex command line (build/bin/anatex), driven as a user drives it: through the
// shell, with its exit status and stderr captured. Covers --help, `phantom`, `coords`,
// the bad inputs of issue 2 (one "anatex: error:" line naming the file or flag, a non-zero
// exit and no new files in --out), determinism across runs and thread counts, `metrics`
// on guided textures (issue 4), and the TotalSegmentator example from ../shared/data.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/core/grid.h"
#include "anatex/core/random.h"
#include "anatex/io/image_io.h"
#include "anatex/io/report.h"
#include "anatex/io/png_io.h"
#include "anatex/io/vdb_io.h"
#include "anatex/medial/legality.h"
#include "anatex/medial/mrep_io.h"
#include "anatex/phantom/ellipsoid.h"
#include "anatex/synth/exemplars.h"
#include "anatex/synth/material.h"
#include "anatex/synth/synth.h"
#include "srep_fixtures.h"
#include "test_util.h"

namespace fs = std::filesystem;
using nlohmann::json;


namespace {

// ------------------------------------------------------------------ helpers

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string readText(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}
void writeText(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

struct Result {
  int rc = -1;
  std::string out, err;
  std::string describe() const { return "exit " + std::to_string(rc) + "\n--- stderr:\n" + err + "--- stdout:\n" + out; }
};

// Every entry under dir, hidden ones included (a staging folder would show).
std::set<std::string> listing(const fs::path& dir) {
  std::set<std::string> s;
  for (const auto& e : fs::recursive_directory_iterator(dir)) s.insert(fs::relative(e.path(), dir).string());
  return s;
}

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> v;
  std::size_t start = 0;
  while (start < s.size()) {
    std::size_t end = s.find('\n', start);
    if (end == std::string::npos) end = s.size();
    v.push_back(s.substr(start, end - start));
    start = end + 1;
  }
  return v;
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string name = std::string("cli-") + ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::replace(name.begin(), name.end(), '/', '_');
    dir_ = testutil::tempDir(name);
    fs::create_directories(dir_ / ".logs");
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  // Runs `anatex ARGS...` (arguments quoted for the shell) in dir_.
  Result anatex(const std::vector<std::string>& args) {
    std::string cmd = "cd " + quote(dir_.string()) + " && " + quote(ANATEX_CLI);
    for (const auto& a : args) cmd += " " + quote(a);
    const fs::path o = dir_ / ".logs" / "stdout", e = dir_ / ".logs" / "stderr";
    cmd += " >" + quote(o.string()) + " 2>" + quote(e.string()) + " </dev/null";
    const int status = std::system(cmd.c_str());
    Result r;
    r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    r.out = readText(o);
    r.err = readText(e);
    return r;
  }

  // A phantom at 2 mm (fast), written once per test into dir_/name.
  fs::path phantom(const std::string& shape, const std::string& name, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"phantom", shape, "--out", name, "--spacing", "2", "--quiet"};
    args.insert(args.end(), extra.begin(), extra.end());
    const Result r = anatex(args);
    EXPECT_EQ(r.rc, 0) << r.describe();
    return dir_ / name;
  }

  // The scm phantom at 1.5 mm in dir_/p (about 4600 voxels with coordinates, 3 regions
  // along u: the tendons at both ends and the muscle between), its coordinates in dir_/c.
  void guidedCoords() {
    Result r = anatex({"phantom", "scm", "--out", "p", "--spacing", "1.5", "--quiet"});
    ASSERT_EQ(r.rc, 0) << r.describe();
    r = anatex({"coords", "--mrep", "p/model.mrep.json", "--reference", "p/ct.nii.gz", "--out", "c", "--quiet",
                "--no-streamlines"});
    ASSERT_EQ(r.rc, 0) << r.describe();
  }

  // An --out folder that already holds one old file.
  fs::path preparedOut(const std::string& name = "out") {
    const fs::path out = dir_ / name;
    fs::create_directories(out);
    writeText(out / "old.txt", "an older result");
    return out;
  }

  // The contract for bad input: non-zero exit, exactly one stderr line that starts
  // "anatex: error:" and contains every `names`, and --out exactly as before.
  void expectCleanFailure(const Result& r, const std::vector<std::string>& names, const fs::path& out) {
    EXPECT_NE(r.rc, 0) << r.describe();
    const auto ls = lines(r.err);
    EXPECT_EQ(ls.size(), 1u) << "stderr should be exactly one line\n" << r.describe();
    EXPECT_TRUE(!r.err.empty() && r.err.back() == '\n') << "stderr line should end with a newline\n" << r.describe();
    if (!ls.empty()) {
      EXPECT_EQ(ls[0].rfind("anatex: error:", 0), 0u) << r.describe();
      for (const auto& n : names) EXPECT_NE(ls[0].find(n), std::string::npos) << "does not name " << n << "\n" << r.describe();
    }
    if (!out.empty()) {
      EXPECT_EQ(listing(out), std::set<std::string>{"old.txt"}) << "--out gained files (or a staging folder)";
      EXPECT_EQ(readText(out / "old.txt"), "an older result");
    }
  }

  // An illegal m-rep (issue 20): without --strict, exit 0, one warning line naming the
  // file and every needle, the legality figures in the report; with --strict, the clean
  // one-line failure naming them, --out untouched.
  void expectWarnsThenStrictRefuses(const std::string& file, const std::vector<std::string>& needles) {
    const Result w = anatex({"coords", "--mrep", file, "--out", "lenient", "--spacing", "2", "--quiet",
                             "--no-streamlines"});
    ASSERT_EQ(w.rc, 0) << w.describe();
    const auto ls = lines(w.err);
    ASSERT_EQ(ls.size(), 1u) << w.describe();
    EXPECT_EQ(ls[0].rfind("anatex: warning: " + file + ": illegal m-rep: ", 0), 0u) << w.describe();
    for (const auto& n : needles) EXPECT_NE(ls[0].find(n), std::string::npos) << "does not name " << n << "\n" << w.describe();
    const json rep = anatex::readJson(dir_ / "lenient" / "report.json");
    EXPECT_FALSE(rep["figures"]["legality"]["legal"].get<bool>());
    EXPECT_GT(rep["figures"]["legality"]["failures"].get<std::size_t>(), 0u);
    EXPECT_TRUE(fs::exists(dir_ / "lenient" / "x2u.nii.gz"));
    const fs::path out = preparedOut();
    std::vector<std::string> names = needles;
    names.push_back(file + ": illegal m-rep: ");
    expectCleanFailure(anatex({"coords", "--mrep", file, "--out", "out", "--spacing", "2", "--strict"}), names, out);
  }

  fs::path dir_;
};

json readReport(const fs::path& p) { return anatex::readJson(p); }

void expectWellFormedReport(const json& j, const std::string& command, std::uint64_t seed) {
  EXPECT_EQ(j.value("command", ""), command);
  ASSERT_TRUE(j.contains("seed"));
  EXPECT_EQ(j["seed"].get<std::uint64_t>(), seed);
  ASSERT_TRUE(j.contains("stages") && j["stages"].is_array());
  EXPECT_FALSE(j["stages"].empty());
  for (const auto& s : j["stages"]) {
    EXPECT_TRUE(s.contains("name") && s["name"].is_string()) << s.dump();
    ASSERT_TRUE(s.contains("seconds") && s["seconds"].is_number()) << s.dump();
    EXPECT_GE(s["seconds"].get<double>(), 0.0);
  }
  ASSERT_TRUE(j.contains("peak_memory_mb") && j["peak_memory_mb"].is_number());
  EXPECT_GT(j["peak_memory_mb"].get<double>(), 0.0);
  EXPECT_TRUE(j.contains("parameters") && j["parameters"].is_object());
  ASSERT_TRUE(j.contains("figures") && j["figures"].is_object());
  EXPECT_FALSE(j["figures"].empty());
}

// Modifies a model.mrep.json atom by atom.
template <class F>
fs::path editedMRep(const fs::path& from, const fs::path& to, F&& edit) {
  json j = anatex::readJson(from);
  for (auto& a : j["atoms"]) edit(a, j["rows"].get<int>(), j["cols"].get<int>());
  writeText(to, j.dump());
  return to;
}

// ------------------------------------------------------------------ help

TEST_F(Cli, HelpExitsZeroAndListsTheCommands) {
  const Result r = anatex({"--help"});
  EXPECT_EQ(r.rc, 0) << r.describe();
  const std::string all = r.out + r.err;
  for (const char* c : {"phantom", "coords", "synth", "metrics"}) EXPECT_NE(all.find(c), std::string::npos) << c;
}

TEST_F(Cli, SubcommandHelpListsTheCommonOptions) {
  // synth and metrics are being rewritten elsewhere; their help is not tested here.
  for (const char* c : {"phantom", "coords"}) {
    const Result r = anatex({c, "--help"});
    EXPECT_EQ(r.rc, 0) << c << "\n" << r.describe();
    const std::string all = r.out + r.err;
    for (const char* opt : {"--out", "--seed", "--threads", "--quiet"})
      EXPECT_NE(all.find(opt), std::string::npos) << c << " --help does not list " << opt;
  }
}

TEST_F(Cli, MetricsHelpListsTheGuidedFlags) {
  const Result r = anatex({"metrics", "--help"});
  EXPECT_EQ(r.rc, 0) << r.describe();
  const std::string all = r.out + r.err;
  for (const char* opt : {"--out", "--seed", "--volume", "--exemplar", "--mask", "--frame", "--coords", "--material",
                          "--region-exemplar", "--volume-b", "--coords-b"})
    EXPECT_NE(all.find(opt), std::string::npos) << "metrics --help does not list " << opt;
}

TEST_F(Cli, NoSubcommandFails) {
  const Result r = anatex({});
  EXPECT_NE(r.rc, 0) << r.describe();
}

// ------------------------------------------------------------------ phantom

class PhantomShape : public Cli, public ::testing::WithParamInterface<std::string> {};

TEST_P(PhantomShape, WritesItsFilesAndAReport) {
  const std::string shape = GetParam();
  const fs::path out = preparedOut();
  const Result r = anatex({"phantom", shape, "--out", "out", "--spacing", "2", "--seed", "11"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  EXPECT_EQ(listing(out), (std::set<std::string>{"old.txt", "model.mrep.json", "label.nii.gz", "ct.nii.gz",
                                                  "boundary.obj", "report.json"}));
  EXPECT_EQ(readText(out / "old.txt"), "an older result");

  const json rep = readReport(out / "report.json");
  expectWellFormedReport(rep, "phantom", 11);
  EXPECT_EQ(rep["parameters"].value("shape", ""), shape);
  EXPECT_EQ(rep["parameters"].value("spacing_mm", 0.0), 2.0);

  // The files are what they say: a valid m-rep, a label map and a CT on one 2 mm grid.
  const anatex::MRep m = anatex::readMRep(out / "model.mrep.json");
  EXPECT_GE(m.rows, 2);
  const auto label = anatex::readImage<std::uint8_t>(out / "label.nii.gz");
  const auto ct = anatex::readImage<std::int16_t>(out / "ct.nii.gz");
  EXPECT_TRUE(anatex::sameGrid(label.grid, ct.grid)) << label.grid.toString() << " vs " << ct.grid.toString();
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(label.grid.spacing[a], 2.0, 1e-6);
  std::size_t inside = 0;
  for (auto v : label.data) inside += v != 0;
  EXPECT_GT(inside, 100u);
  EXPECT_EQ(rep["figures"].value("label_voxels", std::size_t(0)), inside);
}

INSTANTIATE_TEST_SUITE_P(AllShapes, PhantomShape, ::testing::Values("ellipsoid", "scm", "mandible", "thyroid"));

TEST_F(Cli, PhantomEllipsoidAxesAreHonoured) {
  const fs::path p = phantom("ellipsoid", "e", {"--axes", "30,20,10"});
  const json rep = readReport(p / "report.json");
  EXPECT_EQ(rep["parameters"]["axes_mm"], json({30.0, 20.0, 10.0}));
  // The label's extent along x is about 2 A = 60 mm.
  const auto label = anatex::readImage<std::uint8_t>(p / "label.nii.gz");
  double lo = 1e9, hi = -1e9;
  for (std::size_t n = 0; n < label.size(); ++n)
    if (label[n]) {
      const auto ijk = label.grid.unlinear(n);
      const double x = label.grid.indexToWorld(ijk[0], ijk[1], ijk[2])[0];
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
  EXPECT_NEAR(hi - lo, 60.0, 4.1);
}

TEST_F(Cli, PhantomBadArgumentsFailCleanly) {
  const fs::path out = preparedOut();
  expectCleanFailure(anatex({"phantom", "scm", "--out", "out", "--spacing", "0"}), {"--spacing"}, out);
  expectCleanFailure(anatex({"phantom", "ellipsoid", "--out", "out", "--axes", "10,20,30"}), {"--axes"}, out);
}

// ------------------------------------------------------------------ coords: success

TEST_F(Cli, CoordsOnAPhantomModelWritesEveryOutput) {
  const fs::path p = phantom("scm", "p");
  const fs::path out = preparedOut();
  const Result r = anatex({"coords", "--mrep", "p/model.mrep.json", "--reference", "p/ct.nii.gz", "--out", "out",
                           "--seed", "3", "--part", "--streamlines"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  std::set<std::string> expect = {"old.txt"};
  for (const char* f : {"x2u.nii.gz", "mask.nii.gz", "part.nii.gz", "du.nii.gz", "dv.nii.gz", "dtau.nii.gz",
                        "regions.nii.gz", "transition.nii.gz", "streamlines.vtk", "preview.png", "boundary.obj",
                        "boundary.vtk", "report.json"})
    expect.insert(f);
  EXPECT_EQ(listing(out), expect);
  expectWellFormedReport(readReport(out / "report.json"), "coords", 3);
  // Outputs are on the reference grid; x2u and du are 3-vector images.
  const anatex::Grid ref = anatex::readImageInfo(p / "ct.nii.gz").grid;
  for (const char* f : {"x2u.nii.gz", "du.nii.gz", "mask.nii.gz"})
    EXPECT_TRUE(anatex::sameGrid(anatex::readImageInfo(out / f).grid, ref)) << f;
  EXPECT_EQ(anatex::readImageInfo(out / "x2u.nii.gz").components, 3);
  EXPECT_EQ(anatex::readImageInfo(out / "du.nii.gz").components, 3);
}

// `make demo`'s job (README, "The demo"): every output the README lists, textures that
// are coloured exactly inside their structure, and the figures of the report (the run's,
// pipeline/run_scene.h): the scm fibres follow du, each mandible region is drawn from its
// own exemplar.
TEST_F(Cli, DemoWritesEveryOutputTheReadmeLists) {
#if defined(__SANITIZE_ADDRESS__)
  // under ASan (10x slower; at 1024 px this test took 576 s of the 600 s limit on a busy
  // 2-core machine, at 512 px 257 s alone) the same outputs at a quarter of the print
  // size; the plain suite checks the default 2048 px
  const int size = 512;
  const Result r = anatex({"demo", "--out", "demo", "--size", "512", "--quiet"});
#else
  const int size = 2048;
  const Result r = anatex({"demo", "--out", "demo", "--quiet"});
#endif
  ASSERT_EQ(r.rc, 0) << r.describe();
  const fs::path d = dir_ / "demo";
  std::set<std::string> expect = {"ct.nii.gz", "cutaway.png", "plate.png", "report.json", "scene.json"};
  for (const char* s : {"mandible", "scm_left", "scm_right", "thyroid"}) {
    expect.insert(s);
    for (const char* f : {"model.mrep.json", "label.nii.gz", "x2u.nii.gz", "du.nii.gz", "dv.nii.gz", "dtau.nii.gz",
                          "regions.nii.gz", "transition.nii.gz", "texture.nii.gz", "texture.nrrd",
                          "texture_rgba.nii.gz", "texture_rgba.nrrd", "texture_rgba.mha", "streamlines.vtk",
                          "boundary.obj", "coords-preview.png", "exemplar.png", "cut-along.png", "cut-through.png",
                          "cache.json", "texels.vdb"})
      expect.insert(std::string(s) + "/" + f);
    const auto label = anatex::readImage<std::uint8_t>(d / s / "label.nii.gz");
    const auto tex = anatex::readImage<anatex::RGB8>(d / s / "texture.nii.gz");
    ASSERT_EQ(tex.data.size(), label.data.size()) << s;
    std::size_t inside = 0, coloured = 0, outsideColoured = 0;
    for (std::size_t v = 0; v < label.data.size(); ++v) {
      const bool any = tex.data[v][0] || tex.data[v][1] || tex.data[v][2];
      if (label.data[v]) ++inside, coloured += any;
      else outsideColoured += any;
    }
    EXPECT_GT(inside, 1000u) << s;
    EXPECT_EQ(coloured, inside) << s;
    EXPECT_EQ(outsideColoured, 0u) << s;
  }
  EXPECT_EQ(listing(d), expect);
  const anatex::Image2D cutaway = anatex::readImage2D(d / "cutaway.png");
  EXPECT_EQ(cutaway.width, size);  // print size (issue 19)
  EXPECT_EQ(cutaway.height, size);
  for (const char* s : {"scm_left", "mandible", "thyroid"})
    for (const char* kind : {"along", "through"}) {
      const anatex::Image2D cut = anatex::readImage2D(d / s / (std::string("cut-") + kind + ".png"));
      EXPECT_EQ(std::max(cut.width, cut.height), size) << s << " " << kind;
    }
  const json rep = readReport(d / "report.json");
  expectWellFormedReport(rep, "demo", 1);
  EXPECT_EQ(rep["parameters"]["spacing_mm"], 0.75);
  const json& fig = rep["figures"];
  EXPECT_EQ(fig["cutaway"]["clip_planes"], 2);
  // the scm at 1 mm is 5-8 voxels thick: its figure varies with the seed (README, Status)
  for (const char* s : {"scm_left", "scm_right"})
    EXPECT_LT(fig[s]["orientation"]["median_deg"].get<double>(), 30.0) << s;
  const json& regions = fig["mandible"]["regions"];
  ASSERT_EQ(regions.size(), 3u) << fig["mandible"].dump();
  EXPECT_GT(regions[0]["fidelity_outside_bands"].get<double>(), 0.95);  // marrow
  EXPECT_GT(regions[1]["fidelity_outside_bands"].get<double>(), 0.75);  // inner bone, 1-2 voxels thick at 1 mm
  EXPECT_GT(regions[2]["fidelity_outside_bands"].get<double>(), 0.9);   // cortex
  EXPECT_EQ(fig["thyroid"]["orient"], "none");
}

// A bad --spacing is refused before anything is written.
TEST_F(Cli, DemoBadSpacingFailsCleanly) {
  const fs::path out = preparedOut();
  expectCleanFailure(anatex({"demo", "--out", "out", "--spacing", "9"}), {"--spacing", "[0.25, 4]"}, out);
  expectCleanFailure(anatex({"demo", "--out", "out", "--size", "9"}), {"--size", "64..4096"}, out);
}

// ------------------------------------------------------------------ coords: bad input

TEST_F(Cli, MissingMRepFileFailsCleanly) {
  const fs::path out = preparedOut();
  const Result r = anatex({"coords", "--mrep", "no-such.mrep.json", "--out", "out"});
  expectCleanFailure(r, {"no-such.mrep.json"}, out);
}

TEST_F(Cli, TruncatedMRepJsonFailsCleanly) {
  const fs::path p = phantom("ellipsoid", "p");
  const std::string text = readText(p / "model.mrep.json");
  writeText(dir_ / "cut.mrep.json", text.substr(0, text.size() / 2));
  const fs::path out = preparedOut();
  expectCleanFailure(anatex({"coords", "--mrep", "cut.mrep.json", "--out", "out"}), {"cut.mrep.json"}, out);
}

TEST_F(Cli, MRepWithAMissingFieldFailsCleanly) {
  const fs::path p = phantom("ellipsoid", "p");
  json j = anatex::readJson(p / "model.mrep.json");
  j["atoms"][5]["spokes"][1].erase("r");
  writeText(dir_ / "nor.mrep.json", j.dump());
  const fs::path out = preparedOut();
  expectCleanFailure(anatex({"coords", "--mrep", "nor.mrep.json", "--out", "out"}), {"nor.mrep.json", "r"}, out);
}

TEST_F(Cli, LabelValueNotInTheImageFailsCleanly) {
  phantom("scm", "p");
  const fs::path out = preparedOut();
  const Result r = anatex({"coords", "--label", "p/label.nii.gz", "--value", "7", "--out", "out"});
  expectCleanFailure(r, {"p/label.nii.gz", "7"}, out);
}

TEST_F(Cli, MissingOrCorruptLabelFileFailsCleanly) {
  const fs::path out = preparedOut();
  expectCleanFailure(anatex({"coords", "--label", "none.nii.gz", "--value", "1", "--out", "out"}), {"none.nii.gz"},
                     out);
  std::string junk(3000, '\0');
  for (std::size_t i = 0; i < junk.size(); ++i) junk[i] = static_cast<char>((i * 7919 + 13) % 251);
  writeText(dir_ / "junk.nii.gz", junk);
  expectCleanFailure(anatex({"coords", "--label", "junk.nii.gz", "--value", "1", "--out", "out"}), {"junk.nii.gz"},
                     out);
  writeText(dir_ / "empty.nrrd", "");
  expectCleanFailure(anatex({"coords", "--label", "empty.nrrd", "--value", "1", "--out", "out"}), {"empty.nrrd"}, out);
}

// Regression (fixed): a label map cut short (.nii.gz truncated in its voxel data) is read without an
// error by src/io/image_io_itk.cpp (see tests/io ImageIo.NiftiGzCutInTheDataNamesTheFile
// for the cause and the fix), so `coords` succeeds on the surviving part of the label:
// the ellipsoid's 7788 label voxels come out as ~2234 voxels with coordinates, exit 0.
TEST_F(Cli, TruncatedLabelFailsCleanly) {
  const fs::path p = phantom("ellipsoid", "p");
  const std::string bytes = readText(p / "label.nii.gz");
  writeText(dir_ / "cut.nii.gz", bytes.substr(0, bytes.size() / 2));
  const fs::path out = preparedOut();
  expectCleanFailure(anatex({"coords", "--label", "cut.nii.gz", "--value", "1", "--out", "out"}), {"cut.nii.gz"}, out);
}

// Interior atoms of a quad m-rep: not on the grid border.
bool interior(const json& a, int rows, int cols) {
  const int r = a["row"], c = a["col"];
  return r > 0 && c > 0 && r < rows - 1 && c < cols - 1;
}

TEST_F(Cli, MRepWithASpokeThroughTheSheetWarnsAndStrictRefusesIt) {
  const fs::path p = phantom("ellipsoid", "p");
  // The centre atom's side-0 spoke turned round to point into side 1.
  editedMRep(p / "model.mrep.json", dir_ / "flipped.mrep.json", [](json& a, int rows, int cols) {
    if (a["row"] == rows / 2 && a["col"] == cols / 2) a["spokes"][0]["U"] = a["spokes"][1]["U"];
  });
  expectWarnsThenStrictRefuses("flipped.mrep.json", {"illegal"});
}

TEST_F(Cli, MRepWithASpokeAlongTheSheetWarnsAndStrictRefusesIt) {
  const fs::path p = phantom("ellipsoid", "p");
  // The ellipsoid's medial sheet is the z = 0 plane; point one interior spoke along +x.
  editedMRep(p / "model.mrep.json", dir_ / "along.mrep.json", [](json& a, int rows, int cols) {
    if (a["row"] == rows / 2 && a["col"] == cols / 2) a["spokes"][0]["U"] = json::array({1.0, 0.0, 0.0});
  });
  expectWarnsThenStrictRefuses("along.mrep.json", {"illegal"});
}

TEST_F(Cli, MRepWhoseNeighbouringSpokesCrossWarnsAndStrictRefusesIt) {
  const fs::path p = phantom("ellipsoid", "p");
  // Every other row of interior atoms: spokes 4x longer and tilted 50 degrees along x,
  // so the long spokes run over their short neighbours.
  editedMRep(p / "model.mrep.json", dir_ / "crossing.mrep.json", [](json& a, int rows, int cols) {
    if (!interior(a, rows, cols) || a["row"].get<int>() % 2) return;
    const double t = 0.9;
    a["spokes"][0]["U"] = json::array({std::sin(t), 0.0, std::cos(t)});
    a["spokes"][1]["U"] = json::array({std::sin(t), 0.0, -std::cos(t)});
    for (auto& s : a["spokes"]) s["r"] = s["r"].get<double>() * 4;
  });
  expectWarnsThenStrictRefuses("crossing.mrep.json", {"spokes cross"});
}

TEST_F(Cli, TheUneditedModelIsLegal) {
  // The control for the three tests above: the same phantom model, unedited, passes.
  const fs::path p = phantom("ellipsoid", "p");
  const Result r = anatex({"coords", "--mrep", "p/model.mrep.json", "--out", "out", "--spacing", "2", "--quiet",
                           "--no-streamlines"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  EXPECT_TRUE(fs::exists(dir_ / "out" / "x2u.nii.gz"));
}

TEST_F(Cli, ReferenceGridThatDoesNotMatchTheLabelFailsCleanly) {
  phantom("scm", "a");
  phantom("ellipsoid", "b");
  const fs::path out = preparedOut();
  const Result r =
      anatex({"coords", "--label", "a/label.nii.gz", "--value", "1", "--reference", "b/ct.nii.gz", "--out", "out"});
  expectCleanFailure(r, {"--reference", "b/ct.nii.gz", "a/label.nii.gz"}, out);
}

TEST_F(Cli, ReferenceGridThatDiffersOnlyInSpacingFailsCleanly) {
  phantom("scm", "a");
  // The same phantom at another spacing: same region of space, a different grid.
  const Result r0 = anatex({"phantom", "scm", "--out", "b", "--spacing", "2.5", "--quiet"});
  ASSERT_EQ(r0.rc, 0) << r0.describe();
  const fs::path out = preparedOut();
  const Result r =
      anatex({"coords", "--label", "a/label.nii.gz", "--value", "1", "--reference", "b/ct.nii.gz", "--out", "out"});
  expectCleanFailure(r, {"--reference", "b/ct.nii.gz"}, out);
}

TEST_F(Cli, MissingReferenceFailsCleanly) {
  phantom("scm", "a");
  const fs::path out = preparedOut();
  const Result r =
      anatex({"coords", "--label", "a/label.nii.gz", "--value", "1", "--reference", "gone.nii.gz", "--out", "out"});
  expectCleanFailure(r, {"gone.nii.gz"}, out);
  writeText(dir_ / "empty.nii.gz", "");
  const Result q =
      anatex({"coords", "--label", "a/label.nii.gz", "--value", "1", "--reference", "empty.nii.gz", "--out", "out"});
  expectCleanFailure(q, {"empty.nii.gz"}, out);
}

// Regression (fixed): a corrupt NRRD header makes ITK throw a 7-line description ("[nrrd] nrrdLoad:
// trouble reading ..."), which src/io/image_io_itk.cpp:121 pastes into the message, so the
// CLI prints 7 lines. Cause and fix as in tests/io ImageIo.TruncatedNrrdErrorIsOneLine
// (flatten e.GetDescription() to one line).
TEST_F(Cli, CorruptNrrdReferenceFailsWithOneLine) {
  phantom("scm", "a");
  const fs::path out = preparedOut();
  writeText(dir_ / "junk.nrrd", "NRRD0004\nthis is not a header\n");
  const Result q =
      anatex({"coords", "--label", "a/label.nii.gz", "--value", "1", "--reference", "junk.nrrd", "--out", "out"});
  expectCleanFailure(q, {"junk.nrrd"}, out);
}

TEST_F(Cli, OutUnderARegularFileFailsCleanly) {
  phantom("scm", "p");
  writeText(dir_ / "plain", "not a folder");
  for (const std::string& bad : {std::string("plain/out"), std::string("plain")}) {
    const Result r = anatex({"coords", "--label", "p/label.nii.gz", "--value", "1", "--out", bad});
    expectCleanFailure(r, {"--out", bad}, {});
    EXPECT_EQ(readText(dir_ / "plain"), "not a folder");
    const Result q = anatex({"phantom", "thyroid", "--out", bad, "--spacing", "2"});
    expectCleanFailure(q, {"--out", bad}, {});
  }
  EXPECT_EQ(readText(dir_ / "plain"), "not a folder");
}

// Issue 20: the user's SlicerSALT s-rep (the analytic ellipsoid 40 x 25 x 15 mm in
// SlicerSALT's elliptical layout, 24 lines x 4 steps, lines sharing spine points in pairs)
// converts from RAS and LPS values, with tau of the analytic inverse.
TEST_F(Cli, CoordsOfAnEllipticalSRepInRasAndLps) {
  const anatex::EllipsoidAxes ax{40, 25, 15};
  for (const std::string cs : {"RAS", "LPS"}) {
    const std::string file = "user-" + cs + ".srep.json";
    anatex::writeSRepJson(dir_ / file, testutil::heldInLps(testutil::userEllipticalSRep(), cs), cs);
    const std::string out = "out-" + cs;
    const Result r = anatex({"coords", "--mrep", file, "--spacing", "1", "--out", out, "--no-streamlines"});
    ASSERT_EQ(r.rc, 0) << r.describe();
    EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.describe();
    const json rep = readReport(dir_ / out / "report.json");
    EXPECT_TRUE(rep["figures"]["legality"]["legal"].get<bool>()) << rep["figures"]["legality"].dump();
    EXPECT_EQ(rep["figures"]["legality"]["failures"].get<std::size_t>(), 0u);
    EXPECT_FALSE(rep["parameters"]["strict"].get<bool>());
    const auto x2u = anatex::readImage<anatex::Vec3f>(dir_ / out / "x2u.nii.gz");
    const auto mask = anatex::readImage<std::uint8_t>(dir_ / out / "mask.nii.gz");
    std::vector<double> err;
    std::size_t missing = 0;
    for (std::size_t n = 0; n < x2u.size(); ++n) {
      auto [i, j, k] = x2u.grid.unlinear(n);
      const anatex::Vec3 x = x2u.grid.indexToWorld(i, j, k);
      if (x[0] * x[0] / 1600 + x[1] * x[1] / 625 + x[2] * x[2] / 225 > 0.97) continue;
      if (!mask[n]) {
        ++missing;
        continue;
      }
      err.push_back(std::abs(x2u[n][2] - anatex::ellipsoidInverse(ax, x).tau));
    }
    const double med = testutil::quantile(err, 0.5);
    std::printf("%s: %zu voxels inside, tau error median %.4f\n", cs.c_str(), err.size(), med);
    EXPECT_EQ(missing, 0u) << cs;
    EXPECT_GT(err.size(), 50000u) << cs;
    EXPECT_LE(med, 0.01) << cs;
  }
}

// An s-rep whose spokes cross (two tilted spokes): a warning naming the file and the
// figures in the report, conversion goes on; --strict refuses it with the one-line error.
TEST_F(Cli, CoordsWarnsOfAnIllegalSRepAndStrictRefusesIt) {
  anatex::writeSRepJson(dir_ / "crossed.srep.json", testutil::heldInLps(testutil::crossedEllipticalSRep(), "RAS"), "RAS");
  const anatex::LegalityReport lr = anatex::checkLegality(anatex::readMRep(dir_ / "crossed.srep.json"));
  ASSERT_FALSE(lr.legal);
  Result r = anatex({"coords", "--mrep", "crossed.srep.json", "--spacing", "2", "--out", "lenient", "--quiet",
                     "--no-streamlines"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  EXPECT_EQ(lines(r.err), std::vector<std::string>{"anatex: warning: crossed.srep.json: illegal m-rep: " +
                                                   lr.summary() +
                                                   "; converted anyway (overlapping voxels take the smallest tau)"})
      << r.describe();
  const json rep = readReport(dir_ / "lenient" / "report.json");
  const json& L = rep["figures"]["legality"];
  EXPECT_FALSE(L["legal"].get<bool>());
  EXPECT_EQ(L["failures"].get<std::size_t>(), lr.failures);
  EXPECT_EQ(L["triangles_checked"].get<std::size_t>(), lr.trianglesChecked);
  EXPECT_EQ(L["first"]["what"].get<std::string>(), "spokes cross");
  EXPECT_GT(rep["figures"]["voxels_with_coordinates"].get<std::size_t>(), 5000u);
  EXPECT_TRUE(fs::exists(dir_ / "lenient" / "x2u.nii.gz"));

  const fs::path out = preparedOut();
  r = anatex({"coords", "--mrep", "crossed.srep.json", "--spacing", "2", "--out", "out", "--strict"});
  expectCleanFailure(r, {"anatex: error: crossed.srep.json: illegal m-rep: " + lr.summary()}, out);
}

TEST_F(Cli, CoordsWithoutAnInputNamesTheFlags) {
  const fs::path out = preparedOut();
  expectCleanFailure(anatex({"coords", "--out", "out"}), {"--mrep", "--label"}, out);
}

// --spacing with --label: the label is resampled first (coords/label_coords.h), so the
// outputs are on a finer grid over the same extent; with --reference it is refused.
TEST_F(Cli, CoordsOfALabelAtAnotherSpacing) {
  phantom("scm", "p");  // 2 mm
  Result r = anatex({"coords", "--label", "p/label.nii.gz", "--value", "1", "--spacing", "1", "--out", "fine",
                     "--no-streamlines", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  const auto label = anatex::readImage<std::uint8_t>(dir_ / "p" / "label.nii.gz");
  const auto mask = anatex::readImage<std::uint8_t>(dir_ / "fine" / "mask.nii.gz");
  EXPECT_NEAR(mask.grid.spacing[0], 1.0, 1e-9);
  std::size_t coarse = 0, fine = 0;
  for (auto v : label.data) coarse += v != 0;
  for (auto v : mask.data) fine += v != 0;
  EXPECT_NEAR(double(fine) / 8.0, double(coarse), 0.25 * coarse);  // the same volume at 8 voxels per voxel
  EXPECT_DOUBLE_EQ(readReport(dir_ / "fine" / "report.json")["parameters"].value("spacing_mm", 0.0), 1.0);
  const fs::path out = preparedOut();
  expectCleanFailure(anatex({"coords", "--label", "p/label.nii.gz", "--value", "1", "--spacing", "1", "--reference",
                             "p/ct.nii.gz", "--out", "out"}),
                     {"--spacing", "--reference"}, out);
  expectCleanFailure(anatex({"coords", "--label", "p/label.nii.gz", "--value", "1", "--spacing", "-1", "--out", "out"}),
                     {"--spacing"}, out);
}

TEST_F(Cli, FailedRunLeavesAnEarlierResultInPlace) {
  // A good run, then a failing run into the same folder: the good files survive as they were.
  const fs::path p = phantom("ellipsoid", "p");
  ASSERT_EQ(anatex({"coords", "--mrep", "p/model.mrep.json", "--out", "out", "--spacing", "2", "--quiet"}).rc, 0);
  const auto before = listing(dir_ / "out");
  const std::string x2u = readText(dir_ / "out" / "x2u.nii.gz"), report = readText(dir_ / "out" / "report.json");
  editedMRep(p / "model.mrep.json", dir_ / "flipped.mrep.json", [](json& a, int rows, int cols) {
    if (a["row"] == rows / 2 && a["col"] == cols / 2) a["spokes"][0]["U"] = a["spokes"][1]["U"];
  });
  // an illegal model under --strict: refused (without it, it converts with a warning)
  const Result r = anatex({"coords", "--mrep", "flipped.mrep.json", "--out", "out", "--spacing", "2", "--strict"});
  EXPECT_NE(r.rc, 0) << r.describe();
  EXPECT_EQ(listing(dir_ / "out"), before);
  EXPECT_EQ(readText(dir_ / "out" / "x2u.nii.gz"), x2u);
  EXPECT_EQ(readText(dir_ / "out" / "report.json"), report);
}

// Regression (fixed): command-line parse errors (an unknown phantom shape, --threads -1, an unknown
// flag) are printed by CLI11's app.exit(): two lines ("... Run with --help for more
// information."), without the "anatex: error:" prefix, exit 105/109, and --threads -1
// prints the range "0.000000 to 1797693134862315708...000.000000". Fix in
// apps/anatex/main.cpp (the `catch (const CLI::ParseError& e)` at line ~19): when
// e.get_exit_code() != 0 print `anatex: error: <e.what()> (see --help)` as one line and
// return 2; keep app.exit(e) for --help/--version (exit code 0). In apps/anatex/common.cpp
// (addCommonOptions) replace CLI::NonNegativeNumber by CLI::Range(0, 1024) or a lambda
// check with a short message.
TEST_F(Cli, ParseErrorsAreOneAnatexErrorLine) {
  const fs::path out = preparedOut();
  expectCleanFailure(anatex({"phantom", "cube", "--out", "out"}), {"cube"}, out);
  expectCleanFailure(anatex({"phantom", "scm", "--out", "out", "--threads", "-1"}), {"--threads"}, out);
  expectCleanFailure(anatex({"coords", "--out", "out", "--no-such-flag"}), {"--no-such-flag"}, out);
}

// ------------------------------------------------------------------ determinism

void expectSameBytes(const fs::path& a, const fs::path& b) {
  ASSERT_TRUE(fs::exists(a)) << a;
  ASSERT_TRUE(fs::exists(b)) << b;
  const std::string x = readText(a), y = readText(b);
  EXPECT_GT(x.size(), 0u) << a;
  EXPECT_TRUE(x == y) << a << " and " << b << " differ (" << x.size() << " vs " << y.size() << " bytes)";
}

TEST_F(Cli, PhantomIsByteIdenticalAcrossRunsAndThreadCounts) {
  phantom("scm", "run1", {"--seed", "5"});
  phantom("scm", "run2", {"--seed", "5"});
  phantom("scm", "t1", {"--seed", "5", "--threads", "1"});
  phantom("scm", "t2", {"--seed", "5", "--threads", "2"});
  for (const char* f : {"ct.nii.gz", "label.nii.gz", "model.mrep.json"}) {
    expectSameBytes(dir_ / "run1" / f, dir_ / "run2" / f);
    expectSameBytes(dir_ / "t1" / f, dir_ / "t2" / f);
    expectSameBytes(dir_ / "run1" / f, dir_ / "t1" / f);
  }
  // The seed is used: another seed gives another CT (its noise) on the same label.
  phantom("scm", "s6", {"--seed", "6"});
  EXPECT_NE(readText(dir_ / "run1" / "ct.nii.gz"), readText(dir_ / "s6" / "ct.nii.gz"));
  EXPECT_EQ(readText(dir_ / "run1" / "label.nii.gz"), readText(dir_ / "s6" / "label.nii.gz"));
  EXPECT_EQ(readReport(dir_ / "t1" / "report.json")["threads"], 1);
  EXPECT_EQ(readReport(dir_ / "t2" / "report.json")["threads"], 2);
}

TEST_F(Cli, CoordsIsByteIdenticalAcrossThreadCounts) {
  phantom("scm", "p", {"--seed", "5"});
  for (const char* t : {"1", "2"}) {
    const Result r = anatex({"coords", "--mrep", "p/model.mrep.json", "--reference", "p/ct.nii.gz", "--out",
                             std::string("c") + t, "--threads", t, "--quiet", "--streamlines"});
    ASSERT_EQ(r.rc, 0) << r.describe();
    const Result l = anatex({"coords", "--label", "p/label.nii.gz", "--value", "1", "--out", std::string("l") + t,
                             "--threads", t, "--quiet", "--streamlines"});
    ASSERT_EQ(l.rc, 0) << l.describe();
  }
  for (const char* f : {"x2u.nii.gz", "du.nii.gz", "dv.nii.gz", "dtau.nii.gz", "mask.nii.gz", "regions.nii.gz",
                        "streamlines.vtk"}) {
    expectSameBytes(dir_ / "c1" / f, dir_ / "c2" / f);
    expectSameBytes(dir_ / "l1" / f, dir_ / "l2" / f);
  }
}

TEST_F(Cli, RasMRepGivesTheSameCoordinatesAsItsLpsTwin) {
  // The phantom's LPS model rewritten in RAS (x and y negated everywhere) must land on the
  // same voxels: coords on both, on the same reference grid, gives the same bytes.
  const fs::path p = phantom("thyroid", "p");
  json j = anatex::readJson(p / "model.mrep.json");
  ASSERT_EQ(j.value("coordinateSystem", "LPS"), "LPS");
  auto flip = [](json& v) {
    v[0] = -v[0].get<double>();
    v[1] = -v[1].get<double>();
  };
  for (auto& a : j["atoms"]) {
    flip(a["x"]);
    for (auto& sp : a["spokes"]) flip(sp["U"]);
    if (a.contains("crest")) {
      flip(a["crest"]["U"]);
      if (a["crest"].contains("base")) flip(a["crest"]["base"]);
    }
  }
  j["coordinateSystem"] = "RAS";
  writeText(dir_ / "ras.mrep.json", j.dump());
  for (const auto& [model, out] : {std::pair{"p/model.mrep.json", "lps"}, std::pair{"ras.mrep.json", "ras"}}) {
    const Result r = anatex({"coords", "--mrep", model, "--reference", "p/ct.nii.gz", "--out", out, "--quiet",
                             "--no-streamlines", "--threads", "1"});
    ASSERT_EQ(r.rc, 0) << r.describe();
  }
  for (const char* f : {"x2u.nii.gz", "mask.nii.gz", "du.nii.gz"}) expectSameBytes(dir_ / "lps" / f, dir_ / "ras" / f);
  // And the model coordinates cover the phantom's own label.
  const auto label = anatex::readImage<std::uint8_t>(p / "label.nii.gz");
  const auto mask = anatex::readImage<std::uint8_t>(dir_ / "ras" / "mask.nii.gz");
  ASSERT_EQ(mask.size(), label.size());
  std::size_t both = 0, inLabel = 0;
  for (std::size_t n = 0; n < label.size(); ++n) {
    inLabel += label[n] != 0;
    both += label[n] != 0 && mask[n] != 0;
  }
  EXPECT_GT(double(both), 0.9 * double(inLabel));
}

// ------------------------------------------------------------------ metrics of guided textures

// Generated exemplars (synth/exemplars.h) and flat colours, written as PNG into dir.
void writeGuidedExemplars(const fs::path& dir) {
  anatex::writePng(dir / "stripes.png", anatex::synth::stripeExemplar(64, 4, {200, 90, 80}, 1));
  anatex::Image2D blue(32, 32, 3, 40), white(32, 32, 3, 235);
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) blue.at(x, y, 2) = 210;
  anatex::writePng(dir / "blue.png", blue);
  anatex::writePng(dir / "white.png", white);
}

// Issue 4: `anatex metrics --coords` on textures written by `anatex synth --coords`.
// Measured (scm at 1.5 mm, stripes of period 4 px, seeds 1-3; 1002 voxels in the eroded
// mask): orientation median 7.9-11.5 degrees with --orient full, 86-88 with none;
// correspondence of two seeds of the full texture -0.015..0.015, of a texture with itself 1.
TEST_F(Cli, MetricsOfGuidedTexturesReportOrientationRegionsAndCorrespondence) {
  guidedCoords();
  writeGuidedExemplars(dir_);
  for (const auto& [orient, seed, out] : {std::tuple{"full", "1", "a"}, std::tuple{"full", "2", "b"},
                                          std::tuple{"none", "1", "n"}}) {
    const Result r = anatex({"synth", "--coords", "c", "--exemplar", "stripes.png", "--orient", orient, "--seed", seed,
                             "--out", out, "--quiet"});
    ASSERT_EQ(r.rc, 0) << r.describe();
  }
  const std::vector<std::string> fast = {"--samples", "300", "--exemplar-samples", "300", "--spacings", "1", "--quiet"};
  auto metrics = [&](std::vector<std::string> args) {
    args.insert(args.begin(), "metrics");
    args.insert(args.end(), fast.begin(), fast.end());
    const Result r = anatex(args);
    EXPECT_EQ(r.rc, 0) << r.describe();
    const std::string out = *(std::find(args.begin(), args.end(), "--out") + 1);
    return fs::exists(dir_ / out / "report.json") ? readReport(dir_ / out / "report.json") : json::object();
  };

  // Orientation, the exemplar figures over the mask, the regions and self-correspondence.
  const json ma = metrics({"--volume", "a/texture.nii.gz", "--coords", "c", "--exemplar", "stripes.png",
                           "--region-exemplar", "blue.png", "--region-exemplar", "stripes.png", "--region-exemplar",
                           "white.png", "--volume-b", "a/texture.nii.gz", "--coords-b", "c", "--out", "ma"});
  expectWellFormedReport(ma, "metrics", 1);
  const json& F = ma["figures"];
  ASSERT_TRUE(F.contains("orientation")) << F.dump();
  for (const char* k : {"median_deg", "p25_deg", "p75_deg", "voxels"}) {
    EXPECT_TRUE(F["orientation"].contains(k)) << k;
    EXPECT_TRUE(F["orientation"].contains("cross_section") && F["orientation"]["cross_section"].contains(k)) << k;
  }
  const double full = F["orientation"]["median_deg"].get<double>();
  EXPECT_GT(F["orientation"]["voxels"].get<int>(), 500);
  EXPECT_LE(F["orientation"]["p25_deg"].get<double>(), full);
  EXPECT_LE(full, F["orientation"]["p75_deg"].get<double>());
  // The figure of one seed on this small phantom (about 1000 voxels) varies by tens of
  // degrees between engine versions and seeds; the CLI is checked, not the synthesis.
  EXPECT_LT(full, 45.0);
  // With --exemplar also the figures of synth/metrics.h, over the coordinates' mask and frames.
  for (const char* k : {"energy", "histogram", "completeness", "spectrum", "coverage"})
    EXPECT_TRUE(F.contains(k)) << k << " missing: " << F.dump();
  EXPECT_EQ(ma["parameters"].value("mask", ""), (fs::path("c") / "mask.nii.gz").string());
  EXPECT_EQ(ma["parameters"].value("frame", ""), "c");
  ASSERT_TRUE(F.contains("regions") && F["regions"].is_array()) << F.dump();
  ASSERT_EQ(F["regions"].size(), 3u) << F["regions"].dump();
  const auto regions = anatex::readImage<std::uint8_t>(dir_ / "c" / "regions.nii.gz");
  for (int r = 1; r <= 3; ++r) {
    const json& e = F["regions"][r - 1];
    EXPECT_EQ(e.value("region", 0), r);
    const double f = e.value("fidelity", -1.0);
    EXPECT_GE(f, 0.0);
    EXPECT_LE(f, 1.0);
    EXPECT_EQ(e.value("voxels", std::size_t(0)),
              static_cast<std::size_t>(std::count(regions.data.begin(), regions.data.end(), r)));
    EXPECT_GT(e.value("voxels", 0), 100);
  }
  // The texture is drawn from the stripes everywhere: the muscle region (2, given the
  // stripes) matches, the tendons (given blue and white) do not.
  EXPECT_GT(F["regions"][1]["fidelity"].get<double>(), 0.9);
  EXPECT_LT(F["regions"][0]["fidelity"].get<double>(), 0.1);
  EXPECT_LT(F["regions"][2]["fidelity"].get<double>(), 0.1);
  ASSERT_TRUE(F.contains("correspondence")) << F.dump();
  EXPECT_NEAR(F["correspondence"].get<double>(), 1.0, 1e-6);

  // --orient none: the fibres do not follow du. No exemplar: only the guided figures.
  const json mn = metrics({"--volume", "n/texture.nii.gz", "--coords", "c", "--out", "mn"});
  ASSERT_TRUE(mn.contains("figures") && mn["figures"].contains("orientation")) << mn.dump();
  const double none = mn["figures"]["orientation"]["median_deg"].get<double>();
  EXPECT_GT(none, 45.0);
  EXPECT_LT(full, none - 30.0);
  EXPECT_FALSE(mn["figures"].contains("energy"));
  EXPECT_FALSE(mn["figures"].contains("correspondence"));
  EXPECT_FALSE(mn["figures"].contains("regions"));

  // Two instances of the model with independent seeds: far from 1 (0.0-0.25 measured; a
  // thin muscle's boundary partly locks the fibres' phase).
  const json mab = metrics({"--volume", "a/texture.nii.gz", "--coords", "c", "--volume-b", "b/texture.nii.gz",
                            "--coords-b", "c", "--out", "mab"});
  ASSERT_TRUE(mab.contains("figures") && mab["figures"].contains("correspondence")) << mab.dump();
  EXPECT_LT(std::abs(mab["figures"]["correspondence"].get<double>()), 0.4);

  // --material gives the same region exemplars as the three --region-exemplar: the same figure.
  writeText(dir_ / "mat.json", R"({"regions": [{"name": "tendon", "exemplar": "blue.png"},
                                               {"name": "muscle", "exemplar": "stripes.png"},
                                               {"exemplar": "white.png"}]})");
  const json mm = metrics({"--volume", "a/texture.nii.gz", "--coords", "c", "--material", "mat.json", "--out", "mm"});
  ASSERT_TRUE(mm.contains("figures") && mm["figures"].contains("regions")) << mm.dump();
  ASSERT_EQ(mm["figures"]["regions"].size(), 3u);
  EXPECT_EQ(mm["figures"]["regions"][0].value("name", ""), "tendon");
  EXPECT_EQ(mm["figures"]["regions"][1].value("name", ""), "muscle");
  for (int r = 0; r < 3; ++r)
    EXPECT_DOUBLE_EQ(mm["figures"]["regions"][r]["fidelity"].get<double>(), F["regions"][r]["fidelity"].get<double>());
  std::printf("[ measured ] orientation median full %.2f, none %.2f deg (%d voxels); correspondence a-b %.3f; "
              "region fidelity %.3f %.3f %.3f\n",
              full, none, F["orientation"]["voxels"].get<int>(), mab["figures"]["correspondence"].get<double>(),
              F["regions"][0]["fidelity"].get<double>(), F["regions"][1]["fidelity"].get<double>(),
              F["regions"][2]["fidelity"].get<double>());
}

// The sheet planes' exemplar (--exemplar-sheet) is taken, recorded and used: the texture
// differs from the one with --exemplar on all along planes. The per-plane exemplars are
// guided-mode flags: a cube refuses them with one line naming the flag, and the guided
// mode refuses the cube's flags.
TEST_F(Cli, SynthExemplarSheetIsAGuidedModeFlag) {
  guidedCoords();
  writeGuidedExemplars(dir_);
  anatex::writePng(dir_ / "ribbons.png", anatex::synth::ribbonExemplar(64, 4, 3, {210, 100, 90}, 2));
  anatex::writePng(dir_ / "wide.png", anatex::synth::stripeExemplar(64, 12, {200, 90, 80}, 3));
  const std::vector<std::string> base = {"synth", "--coords", "c", "--exemplar", "stripes.png", "--exemplar-across",
                                         "ribbons.png", "--quiet"};
  auto run = [&](std::vector<std::string> extra, const std::string& out) {
    std::vector<std::string> args = base;
    args.insert(args.end(), extra.begin(), extra.end());
    args.insert(args.end(), {"--out", out});
    return anatex(args);
  };
  Result r = run({"--exemplar-sheet", "wide.png"}, "s");
  ASSERT_EQ(r.rc, 0) << r.describe();
  ASSERT_EQ(run({}, "p").rc, 0);
  EXPECT_EQ(readReport(dir_ / "s" / "report.json")["parameters"].value("exemplar_sheet", ""), "wide.png");
  EXPECT_NE(readText(dir_ / "s" / "texture.nii.gz"), readText(dir_ / "p" / "texture.nii.gz"));
  const fs::path out = preparedOut();
  expectCleanFailure(run({"--exemplar-sheet", "missing.png"}, "bad"), {"--exemplar-sheet", "missing.png"}, {});
  expectCleanFailure(anatex({"synth", "--exemplar", "stripes.png", "--exemplar-across", "ribbons.png", "--size",
                             "16", "--out", out.string(), "--quiet"}),
                     {"--exemplar-across", "--coords"}, out);
  // and the cube-only flags are refused in guided mode (they would be ignored)
  for (const auto& [flag, value] : {std::pair{"--axes", "xy"}, std::pair{"--size", "32"},
                                    std::pair{"--exemplar-x", "stripes.png"}}) {
    std::vector<std::string> args = base;
    args.insert(args.end(), {flag, value, "--out", out.string()});
    expectCleanFailure(anatex(args), {flag, "cube mode"}, out);
  }
  std::vector<std::string> periodic = base;
  periodic.insert(periodic.end(), {"--periodic", "--out", out.string()});
  expectCleanFailure(anatex(periodic), {"--periodic"}, out);
  // guided mode honours the engine's flags and records them
  r = run({"--solver", "average", "--across-weight", "0.5"}, "avg");
  ASSERT_EQ(r.rc, 0) << r.describe();
  const json pa = readReport(dir_ / "avg" / "report.json")["parameters"];
  EXPECT_EQ(pa.value("solver", ""), "average");
  EXPECT_DOUBLE_EQ(pa.value("across_weight", 0.0), 0.5);
  EXPECT_NE(readText(dir_ / "avg" / "texture.nii.gz"), readText(dir_ / "p" / "texture.nii.gz"));
}

// `--schedule average` (cube mode) runs synth::useAverageSchedule with the levels that
// the exemplar's correlation asks for, and records it; a flag given with it keeps its
// value; `auto`, the default, is the average unless an engine flag is given; a bad value,
// or the guided mode, is refused naming the flag and leaves the output folder as it was.
// The stripes' luminance varies across rows only: with one exemplar on all three
// orientations, solid axis y needs the rows' contrast (z slices) and the columns' (x
// slices) at once. `anatex synth` says so on stderr (even with --quiet), records
// synth::axisConsistency in the report and still writes the solid; per-direction
// exemplars that agree (x and y slices only: the stripes' rows are z on both) give no
// warning. `anatex metrics` reports the figure of the exemplars it is given.
TEST_F(Cli, SynthWarnsWhenTheExemplarsContradictAlongAnAxis) {
  writeGuidedExemplars(dir_);
  Result r = anatex({"synth", "--exemplar", "stripes.png", "--size", "16", "--periodic", "--levels", "1",
                     "--iterations", "1", "--exemplar-size", "0", "--out", "all", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  EXPECT_NE(r.err.find("warning: along y"), std::string::npos) << r.describe();
  EXPECT_NE(r.err.find("--axes"), std::string::npos) << r.describe();
  EXPECT_EQ(lines(r.err).size(), 1u) << r.describe();
  json c = readReport(dir_ / "all" / "report.json")["parameters"]["axis_consistency"];
  EXPECT_GT(c.value("y", 0.0), anatex::synth::kInconsistentAxis);
  EXPECT_DOUBLE_EQ(c.value("x", 0.0), 1.0);
  EXPECT_TRUE(fs::exists(dir_ / "all" / "solid.nii.gz"));
  // `anatex metrics` reports the same figure for the exemplars it judges by
  r = anatex({"metrics", "--volume", "all/solid.nii.gz", "--exemplar", "stripes.png", "--exemplar-size", "0",
              "--periodic", "--samples", "200", "--exemplar-samples", "200", "--out", "m", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  json mc = readReport(dir_ / "m" / "report.json")["figures"]["axis_consistency"];
  EXPECT_DOUBLE_EQ(mc.value("y", 0.0), c.value("y", -1.0));
  EXPECT_DOUBLE_EQ(mc.value("z", 0.0), 1.0);
  r = anatex({"synth", "--exemplar-x", "stripes.png", "--exemplar-y", "stripes.png", "--axes", "xy", "--size", "16",
              "--periodic", "--levels", "1", "--iterations", "1", "--exemplar-size", "0", "--out", "xy", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  EXPECT_EQ(r.err, "") << r.describe();
  c = readReport(dir_ / "xy" / "report.json")["parameters"]["axis_consistency"];
  for (const char* ax : {"x", "y", "z"}) EXPECT_DOUBLE_EQ(c.value(ax, 0.0), 1.0) << ax;
  // `anatex metrics --axes xy` judges the xy solid by its two exemplars and leaves z free
  r = anatex({"metrics", "--volume", "xy/solid.nii.gz", "--exemplar-x", "stripes.png", "--exemplar-y", "stripes.png",
              "--axes", "xy", "--exemplar-size", "0", "--periodic", "--samples", "200", "--exemplar-samples", "200",
              "--out", "mxy", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  json rep = readReport(dir_ / "mxy" / "report.json");
  EXPECT_EQ(rep["parameters"].value("axes", ""), "xy");
  EXPECT_TRUE(rep["figures"]["energy"]["1"].contains("x"));
  EXPECT_FALSE(rep["figures"]["energy"]["1"].contains("z"));
  EXPECT_FALSE(rep["figures"]["axis_aligned_edges"]["1"].contains("z"));
  EXPECT_TRUE(rep["figures"]["lines"]["1"].contains("x"));
  EXPECT_FALSE(rep["figures"]["lines"]["1"].contains("z"));
  EXPECT_TRUE(rep["figures"]["gradient"]["z"].contains("sharpness"));  // z lies in the x and y slices
  for (const char* ax : {"x", "y", "z"}) EXPECT_DOUBLE_EQ(rep["figures"]["axis_consistency"].value(ax, 0.0), 1.0) << ax;
  // without --axes the free z still needs an exemplar, and the error says how to free it
  r = anatex({"metrics", "--volume", "xy/solid.nii.gz", "--exemplar-x", "stripes.png", "--exemplar-y", "stripes.png",
              "--out", "bad1", "--quiet"});
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.err.find("--axes"), std::string::npos) << r.describe();
  // an exemplar for an orientation that --axes leaves free, or a letter outside xyz: one line naming the flag
  r = anatex({"metrics", "--volume", "xy/solid.nii.gz", "--exemplar", "stripes.png", "--exemplar-z", "stripes.png",
              "--axes", "xy", "--out", "bad2", "--quiet"});
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.err.find("--exemplar-z"), std::string::npos) << r.describe();
  EXPECT_EQ(lines(r.err).size(), 1u) << r.describe();
  r = anatex({"metrics", "--volume", "xy/solid.nii.gz", "--exemplar", "stripes.png", "--axes", "xw", "--out", "bad3",
              "--quiet"});
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.err.find("--axes"), std::string::npos) << r.describe();
  for (const char* d : {"bad1", "bad2", "bad3"}) EXPECT_FALSE(fs::exists(dir_ / d)) << d;
}

TEST_F(Cli, SynthScheduleSetsTheAverage) {
  writeGuidedExemplars(dir_);
  // White noise has no structure beyond a pixel (one level); stripes 4 px apart correlate
  // at taps / 2 = 4 px (three levels).
  anatex::Image2D noise(48, 48, 1);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 48; ++x) noise.at(x, y, 0) = static_cast<std::uint8_t>(40 + 170 * anatex::uniform01(9, x, y));
  anatex::writePng(dir_ / "noise.png", noise);
  auto synth = [&](const std::string& png, std::vector<std::string> extra, const std::string& outName) {
    std::vector<std::string> args = {"synth", "--exemplar", png, "--size", "16", "--periodic", "--exemplar-size", "0",
                                     "--out", outName, "--quiet"};
    args.insert(args.end(), extra.begin(), extra.end());
    Result rr = anatex(args);
    EXPECT_EQ(rr.rc, 0) << rr.describe();
    return readReport(dir_ / outName / "report.json")["parameters"];
  };
  json p = synth("noise.png", {"--schedule", "average"}, "n");
  for (const char* f : {"solid.nii.gz", "slices.png", "report.json"}) EXPECT_TRUE(fs::exists(dir_ / "n" / f)) << f;
  EXPECT_EQ(p.value("schedule", ""), "average");
  EXPECT_EQ(p.value("solver", ""), "average");
  EXPECT_EQ(p.value("levels", 0), 1);
  EXPECT_EQ(p["iterations"], json::array({6}));
  EXPECT_FALSE(p.value("symmetric_footprint", true));
  EXPECT_DOUBLE_EQ(p.value("r", 0.0), 0.3);
  EXPECT_EQ(p.value("ann_levels", -1), 0);
  EXPECT_TRUE(p.value("band_transfer", false));
  EXPECT_LT(std::abs(p.value("exemplar_correlation", 1.0)), 0.2);
  p = synth("stripes.png", {"--schedule", "average"}, "s");
  EXPECT_EQ(p.value("levels", 0), 3);
  EXPECT_EQ(p["iterations"], json::array({6, 4, 8}));
  EXPECT_TRUE(p.value("symmetric_footprint", false));
  // --no-symmetric-footprint keeps the plain footprint within the average schedule
  p = synth("stripes.png", {"--schedule", "average", "--no-symmetric-footprint"}, "sp");
  EXPECT_FALSE(p.value("symmetric_footprint", true));
  EXPECT_EQ(p["iterations"], json::array({6, 4, 8}));
  EXPECT_NE(readText(dir_ / "sp" / "solid.nii.gz"), readText(dir_ / "s" / "solid.nii.gz"));
  EXPECT_GT(p.value("exemplar_correlation", 0.0), 0.2);
  // --no-histograms: no re-weighting and no CDF transfer change the solid
  p = synth("stripes.png", {"--schedule", "average", "--no-histograms"}, "snh");
  EXPECT_FALSE(p.value("histograms", true));
  EXPECT_NE(readText(dir_ / "snh" / "solid.nii.gz"), readText(dir_ / "s" / "solid.nii.gz"));
  p = synth("stripes.png", {"--schedule", "average", "--r", "0.5", "--levels", "2"}, "s2");
  EXPECT_DOUBLE_EQ(p.value("r", 0.0), 0.5);
  EXPECT_EQ(p.value("levels", 0), 2);
  EXPECT_EQ(p["iterations"], json::array({6, 8}));
  EXPECT_EQ(p.value("solver", ""), "average");
  p = synth("stripes.png", {"--schedule", "levels"}, "d");
  EXPECT_EQ(p.value("solver", ""), "best");
  EXPECT_FALSE(p.value("band_transfer", true));
  EXPECT_EQ(p.count("exemplar_correlation"), 0u);
  EXPECT_NE(readText(dir_ / "d" / "solid.nii.gz"), readText(dir_ / "s" / "solid.nii.gz"));
  // auto: the average, byte for byte, unless an engine flag is given
  p = synth("stripes.png", {}, "a");
  EXPECT_EQ(p.value("schedule_requested", ""), "auto");
  EXPECT_EQ(p.value("schedule", ""), "average");
  EXPECT_EQ(readText(dir_ / "a" / "solid.nii.gz"), readText(dir_ / "s" / "solid.nii.gz"));
  p = synth("noise.png", {"--levels", "2"}, "al");
  EXPECT_EQ(p.value("schedule", ""), "levels");
  EXPECT_EQ(p.value("solver", ""), "best");
  const fs::path out = preparedOut();
  expectCleanFailure(anatex({"synth", "--exemplar", "stripes.png", "--size", "16", "--schedule", "fast", "--out",
                             out.string(), "--quiet"}),
                     {"--schedule", "fast"}, out);
  expectCleanFailure(anatex({"synth", "--exemplar", "stripes.png", "--size", "16", "--periodic", "--falloff", "-1",
                             "--out", out.string(), "--quiet"}),
                     {"--falloff"}, out);
  expectCleanFailure(anatex({"synth", "--exemplar", "stripes.png", "--size", "16", "--solver", "vote", "--out",
                             out.string(), "--quiet"}),
                     {"--solver", "vote"}, out);
  guidedCoords();
  expectCleanFailure(anatex({"synth", "--coords", "c", "--exemplar", "stripes.png", "--schedule", "average", "--out",
                             out.string(), "--quiet"}),
                     {"--schedule", "cube mode"}, out);
}

TEST_F(Cli, MetricsOfGuidedTexturesBadInputsFailCleanly) {
  guidedCoords();
  writeGuidedExemplars(dir_);
  // A texture stand-in on the coordinates' grid (the phantom's label), and one on another grid.
  ASSERT_EQ(anatex({"phantom", "scm", "--out", "q", "--spacing", "2", "--quiet"}).rc, 0);
  const fs::path out = preparedOut();
  auto copyWithout = [&](const std::string& name, const char* missing) {
    fs::create_directories(dir_ / name);
    for (const auto& e : fs::directory_iterator(dir_ / "c"))
      if (e.path().filename() != missing) fs::copy_file(e.path(), dir_ / name / e.path().filename());
  };
  copyWithout("nox2u", "x2u.nii.gz");
  copyWithout("noregions", "regions.nii.gz");
  const std::vector<std::string> m = {"metrics", "--out", "out", "--volume"};
  auto with = [&](std::vector<std::string> rest) {
    std::vector<std::string> args = m;
    args.insert(args.end(), rest.begin(), rest.end());
    return anatex(args);
  };
  expectCleanFailure(with({"p/label.nii.gz", "--coords", "nox2u"}), {"--coords", "nox2u", "x2u.nii.gz"}, out);
  expectCleanFailure(with({"p/label.nii.gz", "--coords", "no-such-dir"}), {"--coords", "no-such-dir"}, out);
  expectCleanFailure(with({"q/label.nii.gz", "--coords", "c"}), {"--volume", "--coords", "different grids"}, out);
  expectCleanFailure(with({"p/label.nii.gz", "--coords", "c", "--volume-b", "q/label.nii.gz", "--coords-b", "c"}),
                     {"--volume-b", "--coords-b", "different grids"}, out);
  expectCleanFailure(with({"p/label.nii.gz", "--coords", "c", "--volume-b", "p/label.nii.gz"}),
                     {"--volume-b", "--coords-b"}, out);
  expectCleanFailure(with({"p/label.nii.gz", "--coords", "c", "--region-exemplar", "blue.png"}),
                     {"--region-exemplar", "3 regions"}, out);
  expectCleanFailure(with({"p/label.nii.gz", "--coords", "noregions", "--region-exemplar", "blue.png"}),
                     {"--coords", "regions.nii.gz"}, out);
  expectCleanFailure(with({"p/label.nii.gz", "--coords", "c", "--region-exemplar", "blue.png", "--region-exemplar",
                           "gone.png", "--region-exemplar", "white.png"}),
                     {"--region-exemplar", "gone.png"}, out);
  expectCleanFailure(with({"p/label.nii.gz", "--coords", "c", "--material", "gone.json"}), {"--material", "gone.json"},
                     out);
  expectCleanFailure(with({"p/label.nii.gz", "--region-exemplar", "blue.png"}), {"--region-exemplar", "--coords"}, out);
  expectCleanFailure(with({"gone.nii.gz", "--coords", "c"}), {"--volume", "gone.nii.gz"}, out);
  // The same inputs, well formed, succeed (the control).
  const Result ok = with({"p/label.nii.gz", "--coords", "c", "--quiet"});
  EXPECT_EQ(ok.rc, 0) << ok.describe();
}

// ------------------------------------------------------------------ shared data

TEST_F(Cli, TotalSegmentatorAutochthonCoordsCoverTheLabel) {
  const fs::path seg = testutil::sharedData("totalsegmentator/example_seg.nii.gz");
  const fs::path ct = testutil::sharedData("totalsegmentator/example_ct_sm.nii.gz");
  if (seg.empty() || ct.empty()) GTEST_SKIP() << "../shared/data/totalsegmentator example files are absent";
  const Result r = anatex({"coords", "--label", seg.string(), "--value", "86", "--reference", ct.string(), "--out",
                           "ts", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  const json rep = readReport(dir_ / "ts" / "report.json");
  expectWellFormedReport(rep, "coords", 1);
  ASSERT_TRUE(rep["figures"].contains("label_coverage")) << rep["figures"].dump();
  EXPECT_GE(rep["figures"]["label_coverage"].get<double>(), 0.995);
  EXPECT_GT(rep["figures"].value("voxels_with_coordinates", 0), 1000);
  // The outputs are on the CT's grid, which is the CT header's after RAS -> LPS.
  EXPECT_TRUE(anatex::sameGrid(anatex::readImageInfo(dir_ / "ts" / "x2u.nii.gz").grid, anatex::readImageInfo(ct).grid));
  // And value 86's mask is exactly the label's voxels of value 86.
  const auto labels = anatex::readImage<std::int32_t>(seg);
  const auto mask = anatex::readImage<std::uint8_t>(dir_ / "ts" / "mask.nii.gz");
  ASSERT_EQ(mask.size(), labels.size());
  std::size_t in86 = 0, masked86 = 0;
  for (std::size_t n = 0; n < labels.size(); ++n)
    if (labels[n] == 86) {
      ++in86;
      masked86 += mask[n] != 0;
    }
  EXPECT_GT(in86, 0u);
  EXPECT_GE(double(masked86), 0.995 * double(in86));
}

TEST_F(Cli, TotalSegmentatorAbsentLabelListsTheValuesPresent) {
  const fs::path seg = testutil::sharedData("totalsegmentator/example_seg.nii.gz");
  if (seg.empty()) GTEST_SKIP() << "../shared/data/totalsegmentator/example_seg.nii.gz is absent";
  const fs::path out = preparedOut();
  // 12 is the smallest value the example does not hold (it holds 0-11, 13, 14, ...).
  const Result r = anatex({"coords", "--label", seg.string(), "--value", "12", "--out", "out"});
  expectCleanFailure(r, {"example_seg.nii.gz", "12", "values present: 0, 1, 2"}, out);
}

// ------------------------------------------------------------------ byte identity (issue 17)
// The safety net of the engine's split into passes: the SHA-256 of the voxels of the
// default commands' textures, recorded before the split (session 11). The payload is
// hashed as ITK reads it back (not the .nii.gz bytes), so that a change of the writer
// (compression, header) does not count as a change of the texture. A difference here is
// either a bug or a change of the defaults; the latter must be explained where the
// figure is updated.
namespace golden {

std::string sha256(const fs::path& file) {
  const std::string cmd = "sha256sum " + quote(file.string());
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return "popen failed";
  char buf[65] = {0};
  const std::size_t n = std::fread(buf, 1, 64, p);
  ::pclose(p);
  return std::string(buf, n);
}

template <class T>
std::string payloadSha256(const fs::path& image, const fs::path& scratch) {
  const auto v = anatex::readImage<T>(image);
  std::ofstream(scratch, std::ios::binary)
      .write(reinterpret_cast<const char*>(v.data.data()), static_cast<std::streamsize>(v.data.size() * sizeof(T)));
  return sha256(scratch);
}

}  // namespace golden

// The guided defaults: the scm phantom with `--orient full`, the mandible with one
// generated exemplar per region (a material file), and the demo's four textures.
TEST_F(Cli, DefaultGuidedOutputsAreByteIdenticalToTheRecordedOnes) {
  guidedCoords();
  writeGuidedExemplars(dir_);
  Result r = anatex({"synth", "--coords", "c", "--exemplar", "stripes.png", "--out", "scm", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  r = anatex({"phantom", "mandible", "--out", "pm", "--spacing", "1", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  r = anatex({"coords", "--mrep", "pm/model.mrep.json", "--reference", "pm/ct.nii.gz", "--out", "cm", "--quiet",
              "--no-streamlines"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  writeText(dir_ / "bone.json", R"({"regions": [
      {"name": "marrow", "exemplar": "generated:blobs", "colour": [186, 72, 60], "period": 9},
      {"name": "inner", "exemplar": "generated:blobs", "colour": [222, 176, 142], "period": 5},
      {"name": "cortex", "exemplar": "generated:stripes", "colour": [238, 226, 198], "period": 4}]})");
  r = anatex({"synth", "--coords", "cm", "--material", "bone.json", "--out", "mandible", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  r = anatex({"demo", "--out", "demo", "--spacing", "1", "--size", "256", "--quiet"});  // recorded at 1 mm (the default before issue 19); pictures small
  ASSERT_EQ(r.rc, 0) << r.describe();
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"scm/texture.nii.gz", "aad73335e43f060a79d1302a7656b849ae424d5498daeae1a37d49ab0273f8e6"},
      {"mandible/texture.nii.gz", "a6d6b276bb8526c5a38ad6bf03fcb5f6413e6d66141fff544d47c88de40dbc59"},
      {"demo/mandible/texture.nii.gz", "8b1521c786475eabdc04cd09177a5d48f348c5e1c6b784d4345c050da0a59d98"},
      {"demo/scm_left/texture.nii.gz", "8813661d1bcd66c00cc0760f3144ecd88618123634e6216acea9a1a637c374b3"},
      {"demo/scm_right/texture.nii.gz", "bd2638448fac44dd7cf31fcc0c08cf7de03813f5d57c65fa3227ba040b8c8f25"},
      {"demo/thyroid/texture.nii.gz", "64654b2b75516fb35f8978a2e194eeed56213ffbc1f568c6a13736b86d408cd5"}};
  for (const auto& [file, sha] : expected)
    EXPECT_EQ(golden::payloadSha256<anatex::RGB8>(dir_ / file, dir_ / "payload.raw"), sha) << file;
}

// The cube defaults (`--schedule auto`, the average schedule): gravel (one level) and ihc
// (three levels), from the shared exemplars.
TEST_F(Cli, DefaultCubesAreByteIdenticalToTheRecordedOnes) {
  const fs::path gravel = testutil::sharedData("exemplars/gravel.png"), ihc = testutil::sharedData("exemplars/ihc.png");
  if (gravel.empty() || ihc.empty()) GTEST_SKIP() << "../shared/data/exemplars is absent";
  for (const auto& [ex, out] : {std::pair{gravel, "gravel"}, std::pair{ihc, "ihc"}}) {
    const Result r = anatex({"synth", "--exemplar", ex.string(), "--size", "32", "--out", out, "--quiet"});
    ASSERT_EQ(r.rc, 0) << r.describe();
  }
  EXPECT_EQ(golden::payloadSha256<std::uint8_t>(dir_ / "gravel/solid.nii.gz", dir_ / "payload.raw"),
            "6172f9c6845d4a3a31822ea6cfd47339f36d6dca23c930eb93f809e0001ad2bf");
  EXPECT_EQ(golden::payloadSha256<anatex::RGB8>(dir_ / "ihc/solid.nii.gz", dir_ / "payload.raw"),
            "30b3c32e66ea2fe886354f94787caad78e02198520105c1584ce1991e2368066");
}

}  // namespace

TEST_F(Cli, SynthLazyDrawsTheStructuresCutsAtTheTexturesOwnScale) {
  // --lazy (synth/lazy.h): cut-along.png and cut-through.png at --pixel-mm; an exemplar
  // whose stripes run along its columns, turned back by --exemplar-rotate 90, gives the
  // same bytes as the stripes along image x
  guidedCoords();
  writeGuidedExemplars(dir_);
  anatex::writePng(dir_ / "columns.png",
                   anatex::synth::rotated(anatex::synth::stripeExemplar(64, 4, {200, 90, 80}, 1), 270));
  Result r = anatex({"synth", "--coords", "c", "--exemplar", "stripes.png", "--lazy", "--pixel-mm", "0.25",
                     "--cut-size", "256", "--out", "a", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  r = anatex({"synth", "--coords", "c", "--exemplar", "columns.png", "--exemplar-rotate", "90", "--lazy", "--pixel-mm",
              "0.25", "--cut-size", "256", "--out", "b", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  for (const char* f : {"cut-along.png", "cut-through.png"}) {
    ASSERT_TRUE(fs::exists(dir_ / "a" / f)) << f;
    EXPECT_EQ(readText(dir_ / "a" / f), readText(dir_ / "b" / f)) << f;
  }
  const anatex::Image2D along = anatex::readImage2D(dir_ / "a" / "cut-along.png", 3);
  EXPECT_EQ(std::max(along.width, along.height), 256);
  std::set<int> reds;
  for (std::size_t i = 0; i < along.pixels.size(); i += 3) reds.insert(along.pixels[i]);
  EXPECT_GT(reds.size(), 30u) << "the cut should show texture";
  const json rep = readReport(dir_ / "a" / "report.json");
  EXPECT_GT(rep["figures"]["lazy"]["requested_points"].get<double>(), 1000);
  // --vdb: the texels the cuts computed, inside the structure, as a sparse OpenVDB volume
  r = anatex({"synth", "--coords", "c", "--exemplar", "stripes.png", "--lazy", "--pixel-mm", "0.25", "--cut-size",
              "256", "--vdb", "--out", "v", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  EXPECT_EQ(readText(dir_ / "a" / "cut-along.png"), readText(dir_ / "v" / "cut-along.png"));
  const anatex::SparseColours vdb = anatex::readVdb(dir_ / "v" / "texels.vdb");
  EXPECT_NEAR(vdb.spacing, 0.25, 1e-9);
  EXPECT_EQ(static_cast<double>(vdb.texels.size()),
            readReport(dir_ / "v" / "report.json")["figures"]["lazy"]["vdb_texels"].get<double>());
  EXPECT_GT(vdb.texels.size(), 1000u);
  const auto mask = anatex::readImage<std::uint8_t>(dir_ / "c" / "mask.nii.gz");
  std::size_t outside = 0;
  for (const anatex::Index3& t : vdb.texels) {
    const anatex::Vec3 ijk = mask.grid.worldToIndex(anatex::Vec3(t[0], t[1], t[2]) * vdb.spacing);
    const int i = int(std::lround(ijk[0])), j = int(std::lround(ijk[1])), k = int(std::lround(ijk[2]));
    outside += !mask.grid.contains(i, j, k) || !mask.at(i, j, k);
  }
  EXPECT_EQ(outside, 0u);
  const fs::path out = preparedOut();
  expectCleanFailure(anatex({"synth", "--coords", "c", "--exemplar", "stripes.png", "--lazy", "--pixel-mm", "0",
                             "--out", out.string(), "--quiet"}),
                     {"--pixel-mm"}, out);
  expectCleanFailure(anatex({"synth", "--coords", "c", "--exemplar", "stripes.png", "--exemplar-rotate", "45",
                             "--lazy", "--out", out.string(), "--quiet"}),
                     {"--exemplar-rotate"}, out);
  expectCleanFailure(anatex({"synth", "--coords", "c", "--exemplar", "stripes.png", "--cut-size", "300", "--out",
                             out.string(), "--quiet"}),
                     {"--cut-size", "--lazy"}, out);
}

TEST_F(Cli, SynthLazyWithoutCoordsWritesACubeFromTheLazyEngine) {
  // --lazy without --coords: a --size cube of finest-level texels (synth::lazyCube), on a
  // grid of --pixel-mm voxels; the same seed gives the same bytes at 1 and 2 threads; the
  // stripes of an exemplar given for the slices orthogonal to z run along x there
  writeGuidedExemplars(dir_);
  Result r = anatex({"synth", "--lazy", "--exemplar", "stripes.png", "--size", "24", "--pixel-mm", "0.5", "--threads",
                     "1", "--out", "a", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  r = anatex({"synth", "--lazy", "--exemplar", "stripes.png", "--size", "24", "--pixel-mm", "0.5", "--threads", "2",
              "--out", "b", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  EXPECT_EQ(readText(dir_ / "a" / "solid.nii.gz"), readText(dir_ / "b" / "solid.nii.gz"));
  const anatex::Volume<anatex::RGB8> v = anatex::readImage<anatex::RGB8>(dir_ / "a" / "solid.nii.gz");
  EXPECT_EQ(v.grid.size, (anatex::Index3{24, 24, 24}));
  EXPECT_NEAR(v.grid.spacing[0], 0.5, 1e-6);
  // stripes along image x: in a z slice, neighbours along x differ less than along y
  double dx = 0, dy = 0;
  const int k = 12;
  for (int j = 0; j + 1 < 24; ++j)
    for (int i = 0; i + 1 < 24; ++i) {
      dx += std::abs(int(v.at(i + 1, j, k)[0]) - int(v.at(i, j, k)[0]));
      dy += std::abs(int(v.at(i, j + 1, k)[0]) - int(v.at(i, j, k)[0]));
    }
  EXPECT_LT(dx, 0.6 * dy) << "stripes should run along x in the z slices";
  const json rep = readReport(dir_ / "a" / "report.json");
  EXPECT_TRUE(rep["parameters"]["lazy"].get<bool>());
  EXPECT_EQ(rep["parameters"]["candidates_3d"].get<int>(), -1);
  // 3-D candidates forced on stripes (the default leaves them off there): other bytes
  r = anatex({"synth", "--lazy", "--exemplar", "stripes.png", "--size", "24", "--pixel-mm", "0.5",
              "--candidates-3d", "2", "--out", "c", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.describe();
  EXPECT_NE(readText(dir_ / "a" / "solid.nii.gz"), readText(dir_ / "c" / "solid.nii.gz"));
  const fs::path out = preparedOut();
  expectCleanFailure(anatex({"synth", "--lazy", "--exemplar", "stripes.png", "--candidates-3d", "17", "--out",
                             out.string(), "--quiet"}),
                     {"--candidates-3d"}, out);
  expectCleanFailure(anatex({"synth", "--exemplar", "stripes.png", "--candidates-3d", "2", "--out", out.string(),
                             "--quiet"}),
                     {"--candidates-3d", "--lazy"}, out);
  expectCleanFailure(anatex({"synth", "--lazy", "--exemplar", "stripes.png", "--size", "4", "--out", out.string(),
                             "--quiet"}),
                     {"--size"}, out);
  expectCleanFailure(anatex({"synth", "--lazy", "--exemplar", "stripes.png", "--periodic", "--out", out.string(),
                             "--quiet"}),
                     {"--periodic"}, out);
  expectCleanFailure(anatex({"synth", "--lazy", "--exemplar-x", "stripes.png", "--out", out.string(), "--quiet"}),
                     {"--exemplar", "y"}, out);
}
