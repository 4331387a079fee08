// PNG (io/png_io.h), OBJ/VTK meshes (io/mesh_io.h), OutputDir (io/output_dir.h) and
// JSON reading (io/report.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "anatex/core/error.h"
#include "anatex/io/mesh_io.h"
#include "anatex/io/output_dir.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace anatex;


namespace {

using testutil::expectError;

void writeText(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }
std::string readText(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

// Every entry under dir (hidden ones included), as relative paths.
std::set<std::string> listing(const fs::path& dir) {
  std::set<std::string> s;
  for (const auto& e : fs::recursive_directory_iterator(dir)) s.insert(fs::relative(e.path(), dir).string());
  return s;
}

class Files : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string("io-") + info->test_suite_name() + "-" + info->name();
    std::replace(name.begin(), name.end(), '/', '_');
    dir_ = testutil::tempDir(name);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dir_;
};

// ------------------------------------------------------------------ PNG

TEST_F(Files, PngRoundTripKeepsOneThreeAndFourChannels) {
  for (int c : {1, 3, 4}) {
    Image2D img(7, 5, c);
    for (std::size_t n = 0; n < img.pixels.size(); ++n) img.pixels[n] = static_cast<std::uint8_t>((n * 53 + c) % 256);
    const fs::path p = dir_ / ("img" + std::to_string(c) + ".png");
    writePng(p, img);
    const Image2D back = readImage2D(p);
    EXPECT_EQ(back.width, 7);
    EXPECT_EQ(back.height, 5);
    EXPECT_EQ(back.channels, c);
    EXPECT_EQ(back.pixels, img.pixels) << c << " channels";
  }
}

TEST_F(Files, PngRowZeroIsTheTopRow) {
  Image2D img(2, 2, 1, 0);
  img.at(1, 0, 0) = 200;  // top right
  writePng(dir_ / "top.png", img);
  const Image2D back = readImage2D(dir_ / "top.png");
  EXPECT_EQ(back.at(1, 0, 0), 200);
  EXPECT_EQ(back.at(1, 1, 0), 0);
}

TEST_F(Files, PngChannelConversionOnRead) {
  Image2D rgb(3, 2, 3, 0);
  for (int x = 0; x < 3; ++x) rgb.at(x, 0, 0) = 255;  // red top row
  writePng(dir_ / "rgb.png", rgb);
  const Image2D rgba = readImage2D(dir_ / "rgb.png", 4);
  ASSERT_EQ(rgba.channels, 4);
  EXPECT_EQ(rgba.at(0, 0, 0), 255);
  EXPECT_EQ(rgba.at(0, 0, 3), 255) << "alpha added opaque";
  const Image2D gray = readImage2D(dir_ / "rgb.png", 1);
  EXPECT_EQ(gray.channels, 1);
  EXPECT_GT(gray.at(0, 0, 0), 0);
  EXPECT_EQ(gray.at(0, 1, 0), 0);
}

TEST_F(Files, CorruptOrMissingPngNamesTheFile) {
  std::mt19937 rng(9);
  std::string junk(2000, '\0');
  for (char& c : junk) c = static_cast<char>(rng() & 0xff);
  writeText(dir_ / "junk.png", junk);
  expectError([&] { readImage2D(dir_ / "junk.png"); }, (dir_ / "junk.png").string());
  writeText(dir_ / "empty.png", "");
  expectError([&] { readImage2D(dir_ / "empty.png"); }, (dir_ / "empty.png").string());
  expectError([&] { readImage2D(dir_ / "missing.png"); }, (dir_ / "missing.png").string());

  // A real PNG cut in half.
  Image2D img(64, 64, 3);
  for (auto& p : img.pixels) p = static_cast<std::uint8_t>(rng() & 0xff);
  writePng(dir_ / "full.png", img);
  const std::string bytes = readText(dir_ / "full.png");
  writeText(dir_ / "cut.png", bytes.substr(0, bytes.size() / 2));
  expectError([&] { readImage2D(dir_ / "cut.png"); }, (dir_ / "cut.png").string());
}

TEST_F(Files, WritingABadPngNamesTheFile) {
  expectError([&] { writePng(dir_ / "none.png", Image2D()); }, (dir_ / "none.png").string());
  expectError([&] { writePng(dir_ / "five.png", Image2D(2, 2, 5)); }, (dir_ / "five.png").string());
  const fs::path nowhere = dir_ / "missing-folder" / "x.png";
  expectError([&] { writePng(nowhere, Image2D(2, 2, 1)); }, nowhere.string());
}

// ------------------------------------------------------------------ OBJ / VTK

TriMesh tetra(bool withUv) {
  TriMesh m;
  m.vertices = {{0.125, -3.5, 12.0}, {10.25, 0.5, -7.75}, {-4.0, 8.0625, 1.5}, {2.5, 2.5, 100.375}};
  m.faces = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {2, 0, 3}};
  if (withUv) m.uv = {{0, 0}, {1, 0}, {0.5, 0.25}, {0.75, 1}};
  return m;
}

TEST_F(Files, ObjRoundTripWithAndWithoutUv) {
  for (bool uv : {false, true}) {
    const TriMesh m = tetra(uv);
    const fs::path p = dir_ / (uv ? "uv.obj" : "plain.obj");
    writeObj(p, m);
    const TriMesh back = readObj(p);
    ASSERT_EQ(back.vertices.size(), m.vertices.size());
    for (std::size_t i = 0; i < m.vertices.size(); ++i)
      EXPECT_LT((back.vertices[i] - m.vertices[i]).norm(), 1e-9) << "vertex " << i;
    EXPECT_EQ(back.faces, m.faces);
    ASSERT_EQ(back.uv.size(), m.uv.size());
    for (std::size_t i = 0; i < m.uv.size(); ++i) EXPECT_LT((back.uv[i] - m.uv[i]).norm(), 1e-9) << "uv " << i;
  }
}

TEST_F(Files, ObjKeepsSevenSignificantDigits) {
  TriMesh m;
  m.vertices = {{123.456789, -0.001234567, 98765.4321}, {1, 2, 3}, {4, 5, 6}};
  m.faces = {{0, 1, 2}};
  writeObj(dir_ / "p.obj", m);
  const TriMesh back = readObj(dir_ / "p.obj");
  for (int a = 0; a < 3; ++a)
    EXPECT_NEAR(back.vertices[0][a], m.vertices[0][a], 1e-6 * std::abs(m.vertices[0][a])) << a;
}

TEST_F(Files, MalformedObjNamesTheFileAndLine) {
  writeText(dir_ / "v.obj", "v 1 2 3\nv 1 two 3\nf 1 1 1\n");
  expectError([&] { readObj(dir_ / "v.obj"); }, (dir_ / "v.obj").string() + ":2");
  writeText(dir_ / "f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  expectError([&] { readObj(dir_ / "f.obj"); }, (dir_ / "f.obj").string());
  writeText(dir_ / "short.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n");
  expectError([&] { readObj(dir_ / "short.obj"); }, (dir_ / "short.obj").string() + ":3");
  writeText(dir_ / "zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
  expectError([&] { readObj(dir_ / "zero.obj"); }, (dir_ / "zero.obj").string() + ":4");
  expectError([&] { readObj(dir_ / "missing.obj"); }, (dir_ / "missing.obj").string());
}

// Regression (fixed): src/io/mesh_io.cpp readObj (line 103) parses face indices with std::stoi, which
// throws std::invalid_argument("stoi") / std::out_of_range for "f one 2 3" or a huge
// index: not an anatex::Error, no file name (the CLI would print "internal error: stoi").
// Fix: parse with std::from_chars on tok.substr(0, tok.find('/')) and
// fail("{}:{}: bad vertex index", path.string(), lineNo) when it does not consume a number.
TEST_F(Files, ObjFaceWithAWordForAnIndexNamesTheFile) {
  writeText(dir_ / "word.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf one 2 3\n");
  expectError([&] { readObj(dir_ / "word.obj"); }, (dir_ / "word.obj").string());
}

TEST_F(Files, VtkPolydataCountsAgreeWithTheMesh) {
  writeVtk(dir_ / "m.vtk", tetra(true));
  const std::string t = readText(dir_ / "m.vtk");
  EXPECT_EQ(t.rfind("# vtk DataFile Version", 0), 0u);
  EXPECT_NE(t.find("POINTS 4 float"), std::string::npos);
  EXPECT_NE(t.find("POLYGONS 4 16"), std::string::npos);
  EXPECT_NE(t.find("TEXTURE_COORDINATES uv 2 float"), std::string::npos);

  Polylines pl;
  pl.lines = {{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {}, {{5, 5, 5}, {6, 6, 6}}};
  writeVtk(dir_ / "l.vtk", pl);
  const std::string l = readText(dir_ / "l.vtk");
  // polylines are legacy VTK BINARY: big-endian float32 points, int32 cells
  ASSERT_NE(l.find("BINARY\nDATASET POLYDATA\nPOINTS 5 float\n"), std::string::npos);
  auto be = [&](std::size_t at) {
    const auto* b = reinterpret_cast<const unsigned char*>(l.data() + at);
    return (std::uint32_t(b[0]) << 24) | (std::uint32_t(b[1]) << 16) | (std::uint32_t(b[2]) << 8) | b[3];
  };
  const std::size_t pts = l.find("POINTS 5 float\n") + 15;
  float x;
  const std::uint32_t u = be(pts + 3 * 4);  // the second point's x
  std::memcpy(&x, &u, 4);
  EXPECT_EQ(x, 1.0f);
  const std::size_t cells = l.find("\nLINES 2 7\n", pts + 60);
  ASSERT_EQ(cells, pts + 60) << "5 points of 3 floats, then the cells";
  const std::size_t c0 = cells + 11;
  const std::vector<std::uint32_t> want = {3, 0, 1, 2, 2, 3, 4};
  for (std::size_t i = 0; i < want.size(); ++i) EXPECT_EQ(be(c0 + 4 * i), want[i]) << i;
  EXPECT_EQ(l.size(), c0 + 4 * want.size() + 1);
  const fs::path nowhere = dir_ / "missing-folder" / "x.vtk";
  expectError([&] { writeVtk(nowhere, pl); }, nowhere.string());
}

// ------------------------------------------------------------------ OutputDir

TEST_F(Files, OutputDirCommitMovesFilesAndReplacesOldOnes) {
  const fs::path out = dir_ / "out";
  fs::create_directories(out);
  writeText(out / "a.txt", "old a");
  writeText(out / "keep.txt", "untouched");
  {
    OutputDir o(out);
    const fs::path a = o.path("a.txt");
    EXPECT_NE(a.parent_path(), out) << "outputs must be staged, not written in place";
    EXPECT_EQ(a.parent_path().parent_path(), out);
    writeText(a, "new a");
    writeText(o.path("sub/b.txt"), "new b");
    o.path("never-written.txt");  // an optional output that was not produced
    // Before commit the old file is still the old one.
    EXPECT_EQ(readText(out / "a.txt"), "old a");
    EXPECT_FALSE(fs::exists(out / "sub" / "b.txt"));
    EXPECT_EQ(o.finalPath("a.txt"), out / "a.txt");
    o.commit();
  }
  EXPECT_EQ(readText(out / "a.txt"), "new a");
  EXPECT_EQ(readText(out / "sub" / "b.txt"), "new b");
  EXPECT_EQ(readText(out / "keep.txt"), "untouched");
  EXPECT_EQ(listing(out), (std::set<std::string>{"a.txt", "keep.txt", "sub", "sub/b.txt"}))
      << "staging folder or stray files left behind";
}

TEST_F(Files, OutputDirCreatesAMissingFolder) {
  const fs::path out = dir_ / "new" / "nested";
  {
    OutputDir o(out);
    writeText(o.path("x.txt"), "x");
    o.commit();
  }
  EXPECT_EQ(readText(out / "x.txt"), "x");
  EXPECT_EQ(listing(out), (std::set<std::string>{"x.txt"}));
}

TEST_F(Files, OutputDirExceptionBeforeCommitLeavesTheFolderAsItWas) {
  const fs::path out = dir_ / "out";
  fs::create_directories(out);
  writeText(out / "a.txt", "old a");
  const auto before = listing(out);
  try {
    OutputDir o(out);
    writeText(o.path("a.txt"), "half-written new a");
    writeText(o.path("b.txt"), "new b");
    throw Error("something failed");
  } catch (const Error&) {
  }
  EXPECT_EQ(listing(out), before) << "new or staging files left behind";
  EXPECT_EQ(readText(out / "a.txt"), "old a");
}

// What the signal watchdog does (apps/anatex/signals.cpp) before it ends the process:
// every live OutputDir's staging folder goes, a folder one of them created goes, and the
// files already in a folder stay. A committed OutputDir is not touched.
TEST_F(Files, OutputDirAbandonAllLeavesEveryFolderAsItWas) {
  const fs::path old = dir_ / "old", fresh = dir_ / "fresh", done = dir_ / "done";
  fs::create_directories(old);
  writeText(old / "a.txt", "old a");
  const auto before = listing(old);
  OutputDir a(old), b(fresh), c(done);
  writeText(a.path("a.txt"), "half-written new a");
  writeText(a.path("sub/b.txt"), "new b");
  writeText(b.path("c.txt"), "new c");
  writeText(c.path("d.txt"), "committed d");
  c.commit();
  OutputDir::abandonAll();
  EXPECT_EQ(listing(old), before) << "new or staging files left behind";
  EXPECT_EQ(readText(old / "a.txt"), "old a");
  EXPECT_FALSE(fs::exists(fresh)) << "the folder OutputDir b created is still there";
  EXPECT_EQ(readText(done / "d.txt"), "committed d");
}

TEST_F(Files, OutputDirThatIsAFileOrUnderAFileFailsNamingIt) {
  writeText(dir_ / "plain", "I am a file");
  std::string msg = expectError([&] { OutputDir o(dir_ / "plain"); }, (dir_ / "plain").string());
  EXPECT_NE(msg.find("--out"), std::string::npos) << msg;
  EXPECT_EQ(readText(dir_ / "plain"), "I am a file");
  msg = expectError([&] { OutputDir o(dir_ / "plain" / "sub"); }, (dir_ / "plain" / "sub").string());
  EXPECT_NE(msg.find("--out"), std::string::npos) << msg;
  expectError([&] { OutputDir o(""); }, "--out");
}

TEST_F(Files, OutputDirOnAReadOnlyFileSystemFailsNamingIt) {
  // /proc is read-only even for root; creating a folder there fails.
  if (!fs::exists("/proc/self")) GTEST_SKIP() << "no /proc";
  const fs::path out = "/proc/self/anatex-cannot-be-here";
  expectError([&] { OutputDir o(out); }, out.string());
}

// ------------------------------------------------------------------ JSON

TEST_F(Files, ReadJsonOnMalformedJsonNamesTheFile) {
  writeText(dir_ / "bad.json", "{\"a\": [1, 2,\n  \"b\" }");
  std::string msg = expectError([&] { readJson(dir_ / "bad.json"); }, (dir_ / "bad.json").string());
  EXPECT_NE(msg.find("JSON"), std::string::npos) << msg;
  writeText(dir_ / "cut.json", "{\"format\": \"anatex-mrep\", \"rows\": 3, \"at");
  expectError([&] { readJson(dir_ / "cut.json"); }, (dir_ / "cut.json").string());
  writeText(dir_ / "empty.json", "");
  expectError([&] { readJson(dir_ / "empty.json"); }, (dir_ / "empty.json").string());
  expectError([&] { readJson(dir_ / "missing.json"); }, (dir_ / "missing.json").string());
}

TEST_F(Files, JsonWriteReadRoundTrip) {
  const nlohmann::json j = {{"seed", 5}, {"x", 0.1}, {"list", {1, 2, 3}}, {"name", "caf\xc3\xa9"}};
  writeJson(dir_ / "j.json", j);
  EXPECT_EQ(readJson(dir_ / "j.json"), j);
  expectError([&] { writeJson(dir_ / "nope" / "j.json", j); }, (dir_ / "nope" / "j.json").string());
}

TEST_F(Files, ReportRecordsSeedStagesMemoryAndFigures) {
  Report r("test");
  r.setSeed(42);
  r.parameters()["p"] = 1;
  int v = r.stage("first", [] { return 3; });
  EXPECT_EQ(v, 3);
  r.stage("second", [] {});
  r.figures()["f"] = 2.5;
  r.write(dir_ / "report.json");
  const auto j = readJson(dir_ / "report.json");
  EXPECT_EQ(j["command"], "test");
  EXPECT_EQ(j["seed"], 42);
  EXPECT_EQ(j["parameters"]["p"], 1);
  ASSERT_EQ(j["stages"].size(), 2u);
  EXPECT_EQ(j["stages"][0]["name"], "first");
  EXPECT_EQ(j["stages"][1]["name"], "second");
  EXPECT_GE(j["stages"][0]["seconds"].get<double>(), 0.0);
  EXPECT_GT(j["peak_memory_mb"].get<double>(), 0.0);
  EXPECT_EQ(j["figures"]["f"], 2.5);
  EXPECT_TRUE(j.contains("anatex_version"));
  EXPECT_TRUE(j.contains("threads"));
}

}  // namespace
