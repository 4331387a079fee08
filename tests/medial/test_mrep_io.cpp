// Tests of MRep topology/validation and the m-rep readers and writer
// (.mrep.json, SlicerSALT .srep.json, Pablo .m3d). All fixtures are written here.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include <unistd.h>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "anatex/core/error.h"
#include "anatex/medial/mrep.h"
#include "anatex/medial/mrep_io.h"

using namespace anatex;
using nlohmann::json;

namespace {

// Asserts that f throws anatex::Error whose message contains every string in `parts`.
void expectError(const std::function<void()>& f, const std::vector<std::string>& parts) {
  try {
    f();
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "message is not one line: " << msg;
    for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
    return;
  }
  ADD_FAILURE() << "no anatex::Error thrown";
}

// A gently curved quad slab: atoms on a grid in the xy plane, spokes tilted out of it.
MRep makeQuad(int R, int C) {
  MRep m;
  m.rows = R;
  m.cols = C;
  m.topology = GridTopology::Quad;
  m.name = "slab";
  m.atoms.resize(static_cast<std::size_t>(R) * C);
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) {
      MedialAtom& a = m.atom(i, j);
      a.x = Vec3(10.0 * i, 5.0 * j, 0.3 * i * j);
      const Vec3 tilt(0.1 * (i - R / 2.0), 0.05 * (j - C / 2.0), 0.0);
      a.spokes[0] = {(Vec3(0, 0, -1) + tilt).normalized(), 2.0 + 0.1 * i};
      a.spokes[1] = {(Vec3(0, 0, 1) + tilt).normalized(), 2.5 + 0.1 * j};
      if (m.isCrestAtom(i, j)) {
        const Vec3 out = Vec3(i == 0 ? -1 : (i == R - 1 ? 1 : 0), j == 0 ? -1 : (j == C - 1 ? 1 : 0), 0.05);
        a.crest = Spoke{out.normalized(), 1.5};
      }
    }
  return m;
}

MRep makeElliptical(int lines, int steps) {
  MRep m;
  m.rows = lines;
  m.cols = steps + 1;
  m.topology = GridTopology::Elliptical;
  m.name = "ell";
  m.atoms.resize(static_cast<std::size_t>(m.rows) * m.cols);
  for (int i = 0; i < m.rows; ++i)
    for (int j = 0; j < m.cols; ++j) {
      const double phi = 2 * std::numbers::pi * i / lines;
      const double rad = 4.0 * j / steps;
      MedialAtom& a = m.atom(i, j);
      a.x = Vec3(rad * std::cos(phi), rad * std::sin(phi), 0);
      a.spokes[0] = {Vec3(0, 0, -1), 3.0 - 0.5 * j};
      a.spokes[1] = {Vec3(0, 0, 1), 3.0 - 0.5 * j};
      if (j == steps) {
        a.crest = Spoke{Vec3(std::cos(phi), std::sin(phi), 0), 1.0};
        a.crestBase = a.x + 0.1 * Vec3(std::cos(phi), std::sin(phi), 0);
      }
    }
  return m;
}

void expectNear(const Vec3& a, const Vec3& b, double tol, const std::string& what) {
  EXPECT_LE((a - b).norm(), tol) << what << ": (" << a.transpose() << ") vs (" << b.transpose() << ")";
}

void expectSameMRep(const MRep& a, const MRep& b, double tol) {
  ASSERT_EQ(a.rows, b.rows);
  ASSERT_EQ(a.cols, b.cols);
  EXPECT_EQ(a.topology, b.topology);
  ASSERT_EQ(a.atoms.size(), b.atoms.size());
  for (int i = 0; i < a.rows; ++i)
    for (int j = 0; j < a.cols; ++j) {
      const std::string w = fmt::format("atom[{}][{}]", i, j);
      const MedialAtom &p = a.atom(i, j), &q = b.atom(i, j);
      expectNear(p.x, q.x, tol, w + ".x");
      for (int s = 0; s < 2; ++s) {
        expectNear(p.spokes[s].U, q.spokes[s].U, tol, w + ".U" + std::to_string(s));
        EXPECT_NEAR(p.spokes[s].r, q.spokes[s].r, tol) << w;
      }
      ASSERT_EQ(p.crest.has_value(), q.crest.has_value()) << w;
      if (p.crest) {
        expectNear(p.crest->U, q.crest->U, tol, w + ".crest.U");
        EXPECT_NEAR(p.crest->r, q.crest->r, tol) << w;
      }
      ASSERT_EQ(p.crestBase.has_value(), q.crestBase.has_value()) << w;
      if (p.crestBase) expectNear(*p.crestBase, *q.crestBase, tol, w + ".crestBase");
    }
}

std::filesystem::path tempDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  auto d = std::filesystem::temp_directory_path() /
           fmt::format("anatex_mrepio_{}_{}_{}", info->test_suite_name(), info->name(), ::getpid());
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

void writeText(const std::filesystem::path& p, const std::string& s) {
  std::ofstream f(p, std::ios::binary);
  f << s;
}

}  // namespace

// ======================================================================= topology

TEST(MRepTopology, QuadCrestLoopIsClosedBorderWalk) {
  for (auto [R, C] : std::vector<std::pair<int, int>>{{2, 2}, {2, 5}, {3, 9}, {5, 3}, {4, 4}}) {
    const MRep m = makeQuad(R, C);
    const auto loop = m.crestLoop();
    ASSERT_EQ(static_cast<int>(loop.size()), 2 * (R + C) - 4) << R << "x" << C;
    std::set<std::pair<int, int>> unique(loop.begin(), loop.end());
    EXPECT_EQ(unique.size(), loop.size()) << "duplicates in " << R << "x" << C;
    for (std::size_t k = 0; k < loop.size(); ++k) {
      const auto [i0, j0] = loop[k];
      const auto [i1, j1] = loop[(k + 1) % loop.size()];  // includes last -> first
      EXPECT_TRUE(m.isCrestAtom(i0, j0));
      EXPECT_EQ(std::abs(i0 - i1) + std::abs(j0 - j1), 1) << "entries " << k << " and next not adjacent";
    }
  }
}

TEST(MRepTopology, EllipticalCrestLoopIsLastColumnInLineOrder) {
  const MRep m = makeElliptical(6, 3);
  const auto loop = m.crestLoop();
  ASSERT_EQ(loop.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(loop[i], std::make_pair(i, 3));
  }
  EXPECT_TRUE(m.isCrestAtom(2, 3));
  EXPECT_FALSE(m.isCrestAtom(0, 0));
  EXPECT_FALSE(m.isCrestAtom(0, 2));
  EXPECT_TRUE(m.wrapsRows());
}

TEST(MRepTopology, QuadCrestAtomsAreTheBorder) {
  const MRep m = makeQuad(4, 5);
  EXPECT_TRUE(m.isCrestAtom(0, 2));
  EXPECT_TRUE(m.isCrestAtom(3, 2));
  EXPECT_TRUE(m.isCrestAtom(1, 0));
  EXPECT_TRUE(m.isCrestAtom(2, 4));
  EXPECT_FALSE(m.isCrestAtom(1, 1));
  EXPECT_FALSE(m.isCrestAtom(2, 3));
  EXPECT_FALSE(m.isCrestAtom(-1, 0));
  EXPECT_FALSE(m.wrapsRows());
}

TEST(MRepValidate, AcceptsWellFormedGrids) {
  EXPECT_NO_THROW(makeQuad(3, 4).validate("q"));
  EXPECT_NO_THROW(makeElliptical(5, 2).validate("e"));
}

TEST(MRepValidate, RejectsEachProblemNamingTheAtom) {
  {
    MRep m = makeQuad(1, 4);
    expectError([&] { m.validate("small.mrep.json"); }, {"small.mrep.json", "1 x 4"});
  }
  {
    MRep m = makeElliptical(2, 2);
    expectError([&] { m.validate("e.srep.json"); }, {"e.srep.json", "3 lines"});
  }
  {
    MRep m = makeQuad(3, 3);
    m.atom(1, 2).spokes[1].U = Vec3(0, 0, 1.1);
    expectError([&] { m.validate("m"); }, {"m: atom[1][2]", "side-1", "not unit"});
  }
  {
    MRep m = makeQuad(3, 3);
    m.atom(1, 1).spokes[0].r = 0.0;
    expectError([&] { m.validate("m"); }, {"atom[1][1]", "r = 0"});
  }
  {
    MRep m = makeQuad(3, 3);
    m.atom(2, 1).crest.reset();
    expectError([&] { m.validate("m"); }, {"atom[2][1]", "no crest spoke"});
  }
  {
    MRep m = makeQuad(3, 3);
    m.atom(0, 0).x[1] = std::nan("");
    expectError([&] { m.validate("m"); }, {"atom[0][0]", "non-finite"});
  }
  {
    MRep m = makeQuad(3, 3);
    m.atoms.pop_back();
    expectError([&] { m.validate("m"); }, {"m:", "8 atoms"});
  }
}

// ======================================================================= .mrep.json

TEST(MRepJson, WriteReadRoundTripQuadAndElliptical) {
  const auto dir = tempDir();
  MRep q = makeQuad(3, 5);
  q.atom(0, 2).crestBase = Vec3(1, 2, 3);
  q.regions = {"tau", {0.5, 0.7}};
  writeMRepJson(dir / "q.mrep.json", q);
  const MRep q2 = readMRep(dir / "q.mrep.json");
  expectSameMRep(q, q2, 0.0);  // doubles round-trip exactly through JSON
  EXPECT_EQ(q2.name, "slab");
  EXPECT_EQ(q2.regions.axis, "tau");
  EXPECT_EQ(q2.regions.thresholds, (std::vector<double>{0.5, 0.7}));

  const MRep e = makeElliptical(8, 3);
  writeMRepJson(dir / "e.mrep.json", e);
  const MRep e2 = readMRep(dir / "e.mrep.json");
  expectSameMRep(e, e2, 0.0);
  EXPECT_EQ(e2.topology, GridTopology::Elliptical);
  EXPECT_TRUE(e2.regions.axis.empty());

  // The written file is in LPS and says so.
  const json j = toMRepJson(q);
  EXPECT_EQ(j["format"], "anatex-mrep");
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(j["coordinateSystem"], "LPS");
  EXPECT_EQ(j["atoms"].size(), 15u);
  std::filesystem::remove_all(dir);
}

TEST(MRepJson, RasInputIsConvertedToLps) {
  const MRep q = makeQuad(3, 3);
  json j = toMRepJson(q);
  // Re-express every vector in RAS: (x, y, z)_LPS = (-x, -y, z)_RAS.
  j["coordinateSystem"] = "RAS";
  auto flip = [](json& v) {
    v[0] = -v[0].get<double>();
    v[1] = -v[1].get<double>();
  };
  for (auto& a : j["atoms"]) {
    flip(a["x"]);
    for (auto& s : a["spokes"]) flip(s["U"]);
    if (a.contains("crest")) flip(a["crest"]["U"]);
  }
  j["atoms"][1]["crest"]["base"] = json::array({-4.0, -5.0, 6.0});  // atom (0, 1), RAS
  const MRep m = parseMRepJson(j, "ras.mrep.json");
  MRep expected = q;
  expected.atom(0, 1).crestBase = Vec3(4, 5, 6);
  expectSameMRep(expected, m, 0.0);
  // And writing it again gives LPS.
  EXPECT_EQ(toMRepJson(m)["coordinateSystem"], "LPS");
  EXPECT_DOUBLE_EQ(toMRepJson(m)["atoms"][4]["x"][0].get<double>(), q.atom(1, 1).x[0]);
}

TEST(MRepJson, AtomsMayComeInAnyOrder) {
  const MRep q = makeQuad(3, 4);
  json j = toMRepJson(q);
  std::reverse(j["atoms"].begin(), j["atoms"].end());
  expectSameMRep(q, parseMRepJson(j, "rev.mrep.json"), 0.0);
}

TEST(MRepJson, MalformedFilesNameTheFileAndField) {
  const json good = toMRepJson(makeQuad(3, 3));
  const std::string f = "bad.mrep.json";
  auto parse = [&](const json& j) { return [j, f] { parseMRepJson(j, f); }; };
  {
    json j = good;
    j.erase("rows");
    expectError(parse(j), {f, "missing field \"rows\""});
  }
  {
    json j = good;
    j["atoms"][4]["x"] = "origin";
    expectError(parse(j), {f, "atoms[4] (row 1, col 1).x", "expected 3 numbers"});
  }
  {
    json j = good;
    j["atoms"][4]["spokes"][0]["r"] = "2";
    expectError(parse(j), {f, "atoms[4] (row 1, col 1).spokes[0].r", "expected a number"});
  }
  {
    json j = good;
    j["atoms"][3]["spokes"][1]["U"] = json::array({0.0, 0.0, 2.0});
    expectError(parse(j), {f, "atoms[3] (row 1, col 0).spokes[1].U", "not unit"});
  }
  {
    json j = good;
    j["atoms"][4]["spokes"][1]["r"] = -1.0;
    expectError(parse(j), {f, "atoms[4] (row 1, col 1).spokes[1].r", "must be > 0"});
  }
  {
    json j = good;
    j["atoms"][5].erase("crest");
    expectError(parse(j), {f, "atoms[5] (row 1, col 2)", "missing field \"crest\""});
  }
  {
    json j = good;
    j["atoms"][4]["crest"] = j["atoms"][5]["crest"];
    expectError(parse(j), {f, "atoms[4] (row 1, col 1).crest", "not on the crest"});
  }
  {
    json j = good;
    j["atoms"].erase(j["atoms"].begin());
    expectError(parse(j), {f, "atoms", "8 entries"});
  }
  {
    json j = good;
    j["atoms"][1]["row"] = 0;
    j["atoms"][1]["col"] = 0;
    expectError(parse(j), {f, "atoms[1]", "appears twice"});
  }
  {
    json j = good;
    j["format"] = "something-else";
    expectError(parse(j), {f, "format"});
  }
  {
    json j = good;
    j["coordinateSystem"] = "XYZ";
    expectError(parse(j), {f, "coordinateSystem"});
  }
  {
    json j = good;
    j["topology"] = "tube";
    expectError(parse(j), {f, "topology"});
  }
  {
    json j = good;
    j["regions"] = json{{"axis", "depth"}, {"thresholds", {0.5}}};
    expectError(parse(j), {f, "regions.axis"});
  }
}

TEST(MRepJson, TruncatedFileNamesTheFile) {
  const auto dir = tempDir();
  std::string text = toMRepJson(makeQuad(2, 2)).dump(2);
  writeText(dir / "cut.mrep.json", text.substr(0, text.size() / 2));
  expectError([&] { readMRep(dir / "cut.mrep.json"); }, {"cut.mrep.json", "not valid JSON"});
  std::filesystem::remove_all(dir);
}

TEST(MRepJson, DocumentedExampleParses) {
  // docs/formats.md carries a complete example; keep it valid.
  std::ifstream f(std::string(ANATEX_SOURCE_DIR) + "/docs/formats.md");
  ASSERT_TRUE(f) << "docs/formats.md not found";
  const std::string doc((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const auto b = doc.find("```json\n");
  ASSERT_NE(b, std::string::npos);
  const auto e = doc.find("```", b + 8);
  ASSERT_NE(e, std::string::npos);
  const MRep m = parseMRepJson(json::parse(doc.substr(b + 8, e - b - 8)), "formats.md");
  EXPECT_EQ(m.name, "tiny-slab");
  EXPECT_EQ(m.rows, 2);
  EXPECT_EQ(m.cols, 2);
  EXPECT_EQ(m.crestLoop().size(), 4u);
  ASSERT_TRUE(m.atom(1, 1).crestBase.has_value());
  expectNear(*m.atom(1, 1).crestBase, Vec3(20.6, 10.8, 0), 1e-12, "crest base");
  EXPECT_EQ(m.regions.thresholds, (std::vector<double>{0.5, 0.7}));
}

// ======================================================================= .srep.json

namespace {

json tagged(const char* cs, const Vec3& v) {
  return json{{"CoordinateSystem", cs}, {"Value", {v[0], v[1], v[2]}}};
}
// A SlicerSALT spoke from an LPS base and direction, written in the coordinate system cs.
json srepSpoke(const Vec3& baseLps, const Vec3& dirLps, const char* csBase, const char* csDir) {
  auto conv = [](const Vec3& v, const char* cs) { return std::string(cs) == "RAS" ? Vec3(-v[0], -v[1], v[2]) : v; };
  return json{{"SkeletalPoint", tagged(csBase, conv(baseLps, csBase))}, {"Direction", tagged(csDir, conv(dirLps, csDir))}};
}

// Writes `m` (elliptical, LPS) as SlicerSALT JSON, alternating LPS and RAS tags value by value.
json toSRep(const MRep& m) {
  json skel = json::array();
  int k = 0;
  auto cs = [&k] { return (k++ % 3 == 1) ? "RAS" : "LPS"; };
  for (int i = 0; i < m.rows; ++i) {
    json line = json::array();
    for (int j = 0; j < m.cols; ++j) {
      const MedialAtom& a = m.atom(i, j);
      json e;
      e["UpSpoke"] = srepSpoke(a.x, a.spokes[0].r * a.spokes[0].U, cs(), cs());
      e["DownSpoke"] = srepSpoke(a.x, a.spokes[1].r * a.spokes[1].U, cs(), cs());
      if (a.crest) e["CrestSpoke"] = srepSpoke(a.crestOrigin(), a.crest->r * a.crest->U, cs(), cs());
      line.push_back(e);
    }
    skel.push_back(line);
  }
  return json{{"EllipticalSRep", {{"CrestPoints", m.rows}, {"Steps", m.cols - 1}, {"Skeleton", skel}}},
              {"Display", {{"Visibility", true}}}};
}

}  // namespace

TEST(SRepJson, MixedTagsAndShiftedCrestBase) {
  MRep e = makeElliptical(6, 2);
  e.atom(2, 2).crestBase.reset();  // one crest spoke based at the atom itself
  const MRep m = parseSRepJson(toSRep(e), "a.srep.json");
  EXPECT_EQ(m.topology, GridTopology::Elliptical);
  EXPECT_EQ(m.rows, 6);
  EXPECT_EQ(m.cols, 3);
  expectSameMRep(e, m, 1e-12);
  ASSERT_TRUE(m.atom(0, 2).crestBase.has_value());
  expectNear(*m.atom(0, 2).crestBase, Vec3(4.1, 0, 0), 1e-12, "shifted crest base");
  EXPECT_FALSE(m.atom(2, 2).crestBase.has_value());
}

TEST(SRepJson, RasValuesAreNegatedInXAndY) {
  MRep e = makeElliptical(3, 1);
  json j = toSRep(e);
  // Atom (1, 0): state its skeletal point and Up direction explicitly in RAS.
  j["EllipticalSRep"]["Skeleton"][1][0]["UpSpoke"] =
      json{{"SkeletalPoint", tagged("RAS", Vec3(1, 2, 3))}, {"Direction", tagged("RAS", Vec3(0, 0, -2))}};
  j["EllipticalSRep"]["Skeleton"][1][0]["DownSpoke"] =
      json{{"SkeletalPoint", tagged("LPS", Vec3(-1, -2, 3))}, {"Direction", tagged("RAS", Vec3(0, 0, 4))}};
  const MRep m = parseSRepJson(j, "ras.srep.json");
  expectNear(m.atom(1, 0).x, Vec3(-1, -2, 3), 1e-15, "x");
  expectNear(m.atom(1, 0).spokes[0].U, Vec3(0, 0, -1), 1e-15, "U0");
  EXPECT_DOUBLE_EQ(m.atom(1, 0).spokes[0].r, 2.0);
  EXPECT_DOUBLE_EQ(m.atom(1, 0).spokes[1].r, 4.0);
}

TEST(SRepJson, RectangularGridIsReadAsQuad) {
  const MRep q = makeQuad(3, 4);
  json skel = json::array();
  for (int i = 0; i < q.rows; ++i) {
    json row = json::array();
    for (int j = 0; j < q.cols; ++j) {
      const MedialAtom& a = q.atom(i, j);
      json e{{"UpSpoke", srepSpoke(a.x, a.spokes[0].r * a.spokes[0].U, "LPS", "LPS")},
             {"DownSpoke", srepSpoke(a.x, a.spokes[1].r * a.spokes[1].U, "LPS", "LPS")}};
      if (a.crest) e["CrestSpoke"] = srepSpoke(a.x, a.crest->r * a.crest->U, "LPS", "LPS");
      row.push_back(e);
    }
    skel.push_back(row);
  }
  const json j{{"RectangularGridSRep", {{"Rows", 3}, {"Cols", 4}, {"Skeleton", skel}}}};
  const MRep m = parseSRepJson(j, "rect.srep.json");
  EXPECT_EQ(m.topology, GridTopology::Quad);
  expectSameMRep(q, m, 1e-12);
}

TEST(SRepJson, MalformedFilesNameTheFileAndField) {
  const json good = toSRep(makeElliptical(4, 2));
  const std::string f = "a.srep.json";
  auto parse = [&](const json& j) { return [j, f] { parseSRepJson(j, f); }; };
  {
    json j = good;
    j["EllipticalSRep"]["Skeleton"][2][0]["UpSpoke"]["Direction"]["Value"] = json::array({1.0, 0.0});
    expectError(parse(j), {f, "Skeleton[2][0].UpSpoke.Direction.Value", "expected 3 numbers"});
  }
  {
    json j = good;
    j["EllipticalSRep"]["Skeleton"][1][2].erase("CrestSpoke");
    expectError(parse(j), {f, "Skeleton[1][2]", "CrestSpoke"});
  }
  {
    json j = good;
    j["EllipticalSRep"]["Skeleton"][1][1]["CrestSpoke"] = j["EllipticalSRep"]["Skeleton"][1][2]["CrestSpoke"];
    expectError(parse(j), {f, "Skeleton[1][1].CrestSpoke", "not on the crest"});
  }
  {
    json j = good;
    j["EllipticalSRep"]["Skeleton"][0][1]["DownSpoke"]["Direction"]["CoordinateSystem"] = "IJK";
    expectError(parse(j), {f, "Skeleton[0][1].DownSpoke.Direction.CoordinateSystem", "IJK"});
  }
  {
    json j = good;
    j["EllipticalSRep"]["Skeleton"][0][1]["DownSpoke"]["Direction"]["Value"] = json::array({0.0, 0.0, 0.0});
    expectError(parse(j), {f, "Skeleton[0][1].DownSpoke.Direction", "r must be > 0"});
  }
  {
    json j = good;
    j["EllipticalSRep"]["Skeleton"][3][0].erase("DownSpoke");
    expectError(parse(j), {f, "Skeleton[3][0]", "missing field \"DownSpoke\""});
  }
  {
    json j = good;
    j["EllipticalSRep"]["Skeleton"][3].erase(0);
    expectError(parse(j), {f, "Skeleton[3]", "2 entries, expected 3"});
  }
  {
    json j = good;
    j["EllipticalSRep"]["Steps"] = 5;
    expectError(parse(j), {f, "EllipticalSRep.Steps"});
  }
  {
    json j = good;
    j["EllipticalSRep"]["Skeleton"][1][1]["DownSpoke"]["SkeletalPoint"]["Value"] = json::array({9.0, 9.0, 9.0});
    expectError(parse(j), {f, "Skeleton[1][1].DownSpoke.SkeletalPoint", "differs"});
  }
  expectError(parse(json{{"Something", 1}}), {f, "EllipticalSRep"});
}

// ======================================================================= .m3d

namespace {

// One atom in both Pablo dialects, built from an explicit frame (b = bisector, n = normal).
struct AtomSpec {
  Vec3 x;
  Mat3 frame;  // columns b, n, b x n
  double r, thetaDeg, eta;
};

std::string num(double v) { return fmt::format("{:.17g}", v); }

// Writes a quad figure; `lie` picks the dialect. Adds the noise keys real Pablo files carry.
std::string writeM3d(const std::vector<AtomSpec>& atoms, int R, int C, bool lie, const std::string& transformation,
                     int figureCount = 1) {
  std::string s = "# written by the anatex tests\nmodel {\n\tfigureCount = " + std::to_string(figureCount) +
                  ";\n\tname = testmodel;\n\tfigureTrees {\n\t\tcount = 1;\n\t\ttree[0] {\n\t\t\tfigureId = 0;\n\t\t}\n\t}\n";
  s += "\tfigure[0] {\n\t\tnumColumns = " + std::to_string(C) + ";\n\t\tnumRows = " + std::to_string(R) +
       ";\n\t\tpositivePolarity = 1;\n\t\ttype = QuadFigure;\n\t\tcolor {\n\t\t\tblue = 0;\n\t\t\tgreen = 1;\n\t\t\tred = 0;\n\t\t}\n";
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) {
      const AtomSpec& a = atoms[i * C + j];
      const bool end = i == 0 || j == 0 || i == R - 1 || j == C - 1;
      s += fmt::format("\t\tprimitive[{}][{}] {{\n\t\t\tselected = 1;\n\t\t\ttype = {};\n", i, j,
                       end ? "EndPrimitive" : "StandardPrimitive");
      s += fmt::format("\t\t\tx = {};\n\t\t\ty = {};\n\t\t\tz = {};\n", num(a.x[0]), num(a.x[1]), num(a.x[2]));
      const Vec3 b = a.frame.col(0), n = a.frame.col(1);
      const double th = a.thetaDeg * std::numbers::pi / 180.0;
      if (lie) {
        const Eigen::Quaterniond q(a.frame);
        // keys deliberately out of the usual order
        s += fmt::format("\t\t\tr = {};\n\t\t\tqx = {};\n\t\t\tqw = {};\n\t\t\tqz = {};\n\t\t\tqy = {};\n", num(a.r),
                         num(q.x()), num(q.w()), num(q.z()), num(q.y()));
        s += fmt::format("\t\t\ttheta = {};\n", num(a.thetaDeg));
        if (end) s += fmt::format("\t\t\telongation = {};\n", num(a.eta));
      } else {
        const Vec3 U[3] = {std::cos(th) * b - std::sin(th) * n, std::cos(th) * b + std::sin(th) * n, b};
        const double r[3] = {a.r, a.r, a.eta * a.r};
        const char* comp[3] = {"ux", "uy", "uz"};
        for (int c = 0; c < 3; ++c)
          for (int k = 0; k < 3; ++k) s += fmt::format("\t\t\t{}[{}] = {};\n", comp[c], k, num(U[k][c]));
        for (int k = 0; k < (end ? 3 : 2); ++k) s += fmt::format("\t\t\tr[{}] = {};\n", k, num(r[k]));
      }
      s += "\t\t}\n";
    }
  s += "\t}\n" + transformation + "}\n";
  return s;
}

std::vector<AtomSpec> specGrid(int R, int C) {
  std::vector<AtomSpec> v;
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) {
      AtomSpec a;
      a.x = Vec3(0.3 + 0.05 * j, 0.4 + 0.04 * i, 0.5 + 0.01 * i * j);
      const Mat3 rot = (Eigen::AngleAxisd(0.2 * i - 0.1 * j, Vec3(0.3, 0.2, 1).normalized()) *
                        Eigen::AngleAxisd(0.3, Vec3::UnitX()))
                           .toRotationMatrix();
      a.frame = rot;
      a.r = 0.08 + 0.01 * j;
      a.thetaDeg = 60 + 5 * i;
      a.eta = 1.1 + 0.05 * j;
      v.push_back(a);
    }
  return v;
}

const std::string kIdentity =
    "\ttransformation {\n\t\tscale = 1;\n\t\trotation {\n\t\t\tw = 1;\n\t\t\tx = 0;\n\t\t\ty = 0;\n\t\t\tz = 0;\n\t\t}\n"
    "\t\ttranslation {\n\t\t\tx = 0;\n\t\t\ty = 0;\n\t\t\tz = 0;\n\t\t}\n\t}\n";

}  // namespace

TEST(M3d, SpokeAndLieDialectsGiveTheSameSpokes) {
  const int R = 3, C = 4;
  const auto spec = specGrid(R, C);
  const MRep s = parseM3d(writeM3d(spec, R, C, false, kIdentity), "spokes.m3d");
  const MRep l = parseM3d(writeM3d(spec, R, C, true, kIdentity), "lie.m3d");
  EXPECT_EQ(s.topology, GridTopology::Quad);
  EXPECT_EQ(s.rows, R);
  EXPECT_EQ(s.cols, C);
  EXPECT_EQ(s.name, "testmodel");
  expectSameMRep(s, l, 1e-12);
  // And both match the frame they were built from: U0 = cos(th) b - sin(th) n, crest along b.
  const AtomSpec& a = spec[0 * C + 1];
  const double th = a.thetaDeg * std::numbers::pi / 180.0;
  expectNear(l.atom(0, 1).spokes[0].U, std::cos(th) * a.frame.col(0) - std::sin(th) * a.frame.col(1), 1e-12, "U0");
  expectNear(l.atom(0, 1).crest->U, a.frame.col(0), 1e-12, "Ucrest");
  EXPECT_NEAR(l.atom(0, 1).crest->r, a.eta * a.r, 1e-12);
  EXPECT_FALSE(l.atom(1, 1).crest.has_value());
}

TEST(M3d, TransformationIsApplied) {
  const int R = 3, C = 3;
  const auto spec = specGrid(R, C);
  // 90 degrees about z: w = cos 45, z = sin 45; scale 2; translation (10, 20, 30).
  const double h = std::sqrt(0.5);
  const std::string tf = fmt::format(
      "\ttransformation {{\n\t\ttranslation {{\n\t\t\tz = 30;\n\t\t\tx = 10;\n\t\t\ty = 20;\n\t\t}}\n"
      "\t\trotation {{\n\t\t\tw = {};\n\t\t\tx = 0;\n\t\t\ty = 0;\n\t\t\tz = {};\n\t\t}}\n\t\tscale = 2;\n\t}}\n",
      num(h), num(h));
  for (bool lie : {false, true}) {
    const MRep base = parseM3d(writeM3d(spec, R, C, lie, kIdentity), "id.m3d");
    const MRep m = parseM3d(writeM3d(spec, R, C, lie, tf), "tf.m3d");
    const Mat3 Rz = Eigen::AngleAxisd(std::numbers::pi / 2, Vec3::UnitZ()).toRotationMatrix();
    for (int i = 0; i < R; ++i)
      for (int j = 0; j < C; ++j) {
        const MedialAtom &p = base.atom(i, j), &q = m.atom(i, j);
        const Vec3 px = p.x;
        expectNear(q.x, Vec3(-2 * px[1] + 10, 2 * px[0] + 20, 2 * px[2] + 30), 1e-12, "x");
        for (int s = 0; s < 2; ++s) {
          expectNear(q.spokes[s].U, Rz * p.spokes[s].U, 1e-12, "U");
          EXPECT_NEAR(q.spokes[s].r, 2 * p.spokes[s].r, 1e-12);
        }
        if (p.crest) {
          expectNear(q.crest->U, Rz * p.crest->U, 1e-12, "Ucrest");
          EXPECT_NEAR(q.crest->r, 2 * p.crest->r, 1e-12);
        }
      }
  }
}

TEST(M3d, RealSyntaxDetailsAreAccepted) {
  // Pablo's own files: tabs, blocks we do not use, a StandardPrimitive that lists ux[2]
  // without r[2], 6-digit values (|U| = 1 only to ~1e-6), no transformation block.
  const std::string text = R"(model {
	figureCount = 1;
	name = default;
	figure[0] {
		numRows = 2; numColumns = 2;
		smoothness = 50;
		type = QuadFigure;
		primitive[0][0] { type = EndPrimitive; x = 0.365; y = 0.46; z = 0.5;
			ux[0] = -0.517664; uy[0] = -0.582372; uz[0] = -0.626791; r[0] = 0.0869289;
			ux[1] = -0.517664; uy[1] = -0.582372; uz[1] = 0.626791; r[1] = 0.0869289;
			ux[2] = -0.731289; uy[2] = -0.682068; uz[2] = 0; r[2] = 0.0888841; }
		primitive[0][1] { type = EndPrimitive; x = 0.4; y = 0.46; z = 0.5;
			ux[0] = 0; uy[0] = 0; uz[0] = -1; r[0] = 0.1;
			ux[1] = 0; uy[1] = 0; uz[1] = 1; r[1] = 0.1;
			ux[2] = 1; uy[2] = 0; uz[2] = 0; r[2] = 0.1; }
		primitive[1][1] { type = EndPrimitive; x = 0.4; y = 0.5; z = 0.5;
			ux[0] = 0; uy[0] = 0; uz[0] = -1; r[0] = 0.1;
			ux[1] = 0; uy[1] = 0; uz[1] = 1; r[1] = 0.1;
			ux[2] = 0; uy[2] = 1; uz[2] = 0; r[2] = 0.1; }
		primitive[1][0] { type = EndPrimitive; x = 0.365; y = 0.5; z = 0.5;
			ux [0] = 0; uy[0] = 0; uz[0] = -1; r[0] = 0.1;  // spaces in a key
			ux[1] = 0; uy[1] = 0; uz[1] = 1; r[1] = 0.1;
			ux[2] = -1; uy[2] = 0; uz[2] = 0; r[2] = 0.1; }
	}
	landmarkNames { }
}
)";
  const MRep m = parseM3d(text, "real.m3d");
  EXPECT_EQ(m.name, "default");
  EXPECT_NEAR(m.atom(0, 0).spokes[0].U.norm(), 1.0, 1e-12);  // renormalised
  EXPECT_NEAR(m.atom(0, 0).crest->r, 0.0888841, 1e-12);
  expectNear(m.atom(1, 0).crest->U, Vec3(-1, 0, 0), 1e-15, "crest");
  expectNear(m.atom(1, 0).x, Vec3(0.365, 0.5, 0.5), 1e-15, "x");
}

TEST(M3d, MalformedFilesNameTheFileAndField) {
  const int R = 3, C = 3;
  const auto spec = specGrid(R, C);
  const std::string good = writeM3d(spec, R, C, false, kIdentity);
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const auto p = s.find(from);
    EXPECT_NE(p, std::string::npos) << from;
    s.replace(p, from.size(), to);
    return s;
  };
  auto parse = [](const std::string& t) { return [t] { parseM3d(t, "model.m3d"); }; };
  // Leaf `key` of block `prim` in text t: set its value, or drop the whole line.
  auto setField = [](std::string t, const std::string& prim, const std::string& key, const std::string& value) {
    const auto p = t.find(prim + " {");
    const auto q = t.find("\t" + key + " =", p);
    EXPECT_NE(q, std::string::npos) << prim << " " << key;
    t.replace(q + 1, t.find(';', q) - q - 1, key + " = " + value);
    return t;
  };
  auto dropField = [](std::string t, const std::string& prim, const std::string& key) {
    const auto p = t.find(prim + " {");
    const auto q = t.find("\t" + key + " =", p);
    EXPECT_NE(q, std::string::npos) << prim << " " << key;
    t.erase(q, t.find('\n', q) - q);
    return t;
  };
  expectError(parse(dropField(good, "primitive[1][1]", "r[0]")), {"model.m3d", "primitive[1][1]", "missing r[0]"});
  expectError(parse(setField(good, "primitive[0][1]", "x", "abc")),
              {"model.m3d", "primitive[0][1]", "x = 'abc' is not a number"});
  expectError(parse(setField(good, "primitive[1][2]", "uz[0]", "5")), {"model.m3d", "primitive[1][2]", "not unit"});
  expectError(parse(setField(good, "primitive[2][0]", "r[1]", "-0.5")),
              {"model.m3d", "primitive[2][0]: r[1]", "must be > 0"});
  // a border atom without its crest spoke, or declared as a StandardPrimitive
  expectError(parse(dropField(good, "primitive[0][2]", "r[2]")), {"model.m3d", "primitive[0][2]", "missing r[2]"});
  expectError(parse(setField(good, "primitive[0][2]", "type", "StandardPrimitive")),
              {"model.m3d", "primitive[0][2]", "StandardPrimitive"});
  expectError(parse(dropField(writeM3d(spec, R, C, true, kIdentity), "primitive[0][0]", "elongation")),
              {"model.m3d", "primitive[0][0]", "missing elongation"});
  // truncated text, cut anywhere (mid-key, mid-value, between blocks)
  for (std::size_t cut = 35; cut + 3 < good.size(); cut += 97)
    expectError(parse(good.substr(0, cut)), {"model.m3d", "unexpected end of file"});
  expectError(parse(writeM3d(spec, R, C, false, kIdentity, 2)), {"model.m3d", "figureCount", "2 figures"});
  expectError(parse(replace("numRows = 3", "numRows = 4")), {"model.m3d", "missing primitive[3][0]"});
  expectError(parse(replace("numRows = 3", "numRows = 2")), {"model.m3d", "primitive[2][0]", "outside the 2 x 3 grid"});
  expectError(parse(replace("type = QuadFigure", "type = TubeFigure")), {"model.m3d", "figure[0].type", "TubeFigure"});
  expectError(parse(replace("\tname = testmodel;", "\tname = testmodel")), {"model.m3d", "expected ';'"});
  expectError(parse("figure { }"), {"model.m3d", "no 'model"});
}

// ======================================================================= dispatch

TEST(ReadMRep, DispatchesOnTheFileName) {
  const auto dir = tempDir();
  const auto spec = specGrid(3, 3);
  writeText(dir / "model.m3d", writeM3d(spec, 3, 3, true, kIdentity));
  EXPECT_EQ(readMRep(dir / "model.m3d").rows, 3);
  {
    std::ofstream f(dir / "e.srep.json");
    f << toSRep(makeElliptical(5, 2)).dump();
  }
  EXPECT_EQ(readMRep(dir / "e.srep.json").topology, GridTopology::Elliptical);
  {
    std::ofstream f(dir / "plain.json");
    f << toMRepJson(makeQuad(2, 3)).dump();
  }
  EXPECT_EQ(readMRep(dir / "plain.json").cols, 3);
  writeText(dir / "model.vtk", "# vtk DataFile Version 3.0\n");
  expectError([&] { readMRep(dir / "model.vtk"); }, {"model.vtk", "unknown m-rep file format"});
  expectError([&] { readMRep(dir / "absent.m3d"); }, {"absent.m3d", "no such file"});
  expectError([&] { readMRep(dir / "absent.mrep.json"); }, {"absent.mrep.json", "no such file"});
  std::filesystem::remove_all(dir);
}
