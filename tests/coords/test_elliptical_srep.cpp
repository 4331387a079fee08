// SlicerSALT's elliptical s-rep layout (issue 20, item 1): the analytic ellipsoid s-rep
// whose lines i and L - i share their spine points, read from .srep.json in LPS and in
// RAS, checked for legality and scan-converted against the ellipsoid oracle; a slightly
// illegal copy converts with a warning, and is refused under strict legality.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "anatex/coords/coordinate_field.h"
#include "anatex/coords/model_coordinates.h"
#include "anatex/core/log.h"
#include "anatex/medial/interpolate.h"
#include "anatex/medial/legality.h"
#include "anatex/medial/mrep_io.h"
#include "anatex/phantom/ellipsoid.h"
#include "srep_fixtures.h"
#include "test_util.h"

using namespace anatex;

namespace {

const EllipsoidAxes kAxes{40, 25, 15};

// Writes the user's model as FILE.srep.json with every value tagged `cs` and reads it back.
MRep throughFile(const MRep& analytic, const std::string& cs, const std::string& name) {
  const auto path = testutil::tempDir("srep-ell-" + name) / (name + ".srep.json");
  writeSRepJson(path, testutil::heldInLps(analytic, cs), cs);
  return readMRep(path);
}

struct Figures {
  double tauMedian = 0, tauP95 = 0;
  double vMedian = 0, uMedian = 0, uP99 = 0;
  double spineUMedian = 0, spineUMax = 0;
  std::size_t inside = 0, missing = 0, spineVoxels = 0, spineSeam = 0;
};

// Converts `m` (read from a file tagged `cs`) on a 1 mm grid and compares with the oracle:
// tau for every voxel inside the ellipsoid, (u, v) of the layout (ellipsoidEllipticalUV,
// in the file's frame) for sheet voxels; "spine" voxels are those within analytic v < 0.25
// of the spine and more than 0.75 mm off its plane y = 0 (there u is the line's, not its
// mirror's), the "seam" those among them whose u is off by more than 0.05.
Figures measure(const MRep& m, const std::string& cs, const ModelCoordinates& mc) {
  const Grid& g = mc.field.x2u.grid;
  std::vector<double> tauErr, uErr, vErr, spineErr;
  Figures f;
  for (std::size_t n = 0; n < g.voxelCount(); ++n) {
    auto [i, j, k] = g.unlinear(n);
    const Vec3 x = g.indexToWorld(i, j, k);
    const double q = x[0] * x[0] / 1600 + x[1] * x[1] / 625 + x[2] * x[2] / 225;
    if (q > 0.97) continue;  // a voxel off the boundary: the lattice's chords cut inside it
    ++f.inside;
    if (!mc.field.mask[n]) {
      ++f.missing;
      continue;
    }
    const EllipsoidCoords t = ellipsoidInverse(kAxes, x);
    tauErr.push_back(std::abs(mc.field.x2u[n][2] - t.tau));
    if (mc.field.part[n] != PartSide0 && mc.field.part[n] != PartSide1) continue;
    // the layout's (u, v) in the file's frame
    const double xm = cs == "RAS" ? -t.xm : t.xm, ym = cs == "RAS" ? -t.ym : t.ym;
    const Vec2 uv = ellipsoidEllipticalUV(kAxes, xm, ym);
    double du = std::abs(mc.field.x2u[n][0] - uv[0]);
    du = std::min(du, 1.0 - du);  // u wraps
    vErr.push_back(std::abs(mc.field.x2u[n][1] - uv[1]));
    if (std::abs(x[1]) < 0.75) continue;  // on the spine's plane u is the line's or its mirror's
    uErr.push_back(du);
    if (uv[1] < 0.25) {
      spineErr.push_back(du);
      f.spineSeam += du > 0.05;
    }
  }
  (void)m;
  f.tauMedian = testutil::quantile(tauErr, 0.5);
  f.tauP95 = testutil::quantile(tauErr, 0.95);
  f.vMedian = testutil::quantile(vErr, 0.5);
  f.uMedian = testutil::quantile(uErr, 0.5);
  f.uP99 = testutil::quantile(uErr, 0.99);
  f.spineVoxels = spineErr.size();
  f.spineUMedian = testutil::quantile(spineErr, 0.5);
  f.spineUMax = spineErr.empty() ? 0 : *std::max_element(spineErr.begin(), spineErr.end());
  return f;
}

Grid oneMillimetreGrid(const MRep& m) {
  const Box3 box = boundingBox(m, 3.0);
  return Grid::covering(box.lo, box.hi, 1.0);
}

}  // namespace

TEST(EllipticalSRep, AnalyticLayoutSharesSpinePointsInPairs) {
  const MRep m = testutil::userEllipticalSRep();
  ASSERT_EQ(m.rows, 24);
  ASSERT_EQ(m.cols, 5);
  EXPECT_EQ(m.topology, GridTopology::Elliptical);
  EXPECT_NO_THROW(m.validate("analytic"));
  const double ma = kAxes.ma(), mb = kAxes.mb(), k = (ma * ma - mb * mb) / ma;
  for (int i = 0; i < m.rows; ++i) {
    const int mirror = (m.rows - i) % m.rows;
    EXPECT_EQ(m.atom(i, 0).x, m.atom(mirror, 0).x) << "line " << i << " and its mirror " << mirror;
    EXPECT_NEAR(m.atom(i, 0).x[1], 0.0, 1e-12);
    EXPECT_LE(std::abs(m.atom(i, 0).x[0]), k + 1e-9);
    const Vec3& rim = m.atom(i, m.cols - 1).x;
    EXPECT_NEAR(rim[0] * rim[0] / (ma * ma) + rim[1] * rim[1] / (mb * mb), 1.0, 1e-12);
    ASSERT_TRUE(m.atom(i, m.cols - 1).crest.has_value());
    // the layout's inverse gives every atom back its own (u, v)
    for (int j = 1; j < m.cols; ++j) {
      const Vec2 uv = ellipsoidEllipticalUV(kAxes, m.atom(i, j).x[0], m.atom(i, j).x[1]);
      double du = std::abs(uv[0] - double(i) / m.rows);
      EXPECT_LE(std::min(du, 1 - du), 1e-9) << i << "," << j;
      EXPECT_NEAR(uv[1], double(j) / (m.cols - 1), 1e-9) << i << "," << j;
    }
  }
}

// The user's report: the analytic 40 x 25 x 15 mm s-rep, 24 lines x 4 steps, was refused
// ("spoke on the wrong side of the sheet at u=0.330 v=0.021 ... 2 failing lattice
// triangles"): two collinear lattice triangles at the spine's end (lines 23 to 0, where line
// 0 runs along the spine) were judged on the sign of rounding noise.
TEST(EllipticalSRep, UserModelIsLegalInLpsAndRas) {
  for (const std::string cs : {"LPS", "RAS"}) {
    const MRep m = throughFile(testutil::userEllipticalSRep(), cs, "user-" + cs);
    const LegalityReport r = checkLegality(m);
    std::printf("%s: %s, %zu degenerate\n", cs.c_str(), r.summary().c_str(), r.trianglesDegenerate);
    EXPECT_TRUE(r.legal) << cs << ": " << r.summary();
    EXPECT_EQ(r.failures, 0u);
    EXPECT_GT(r.trianglesChecked, 6000u);
    EXPECT_GT(r.trianglesDegenerate, 0u) << "the spine's collinear triangles are counted";
    EXPECT_LT(r.trianglesDegenerate, 20u);
  }
}

TEST(EllipticalSRep, ConvertsWithTheAnalyticTauAndUvAcrossTheSpine) {
  for (const std::string cs : {"LPS", "RAS"}) {
    const MRep m = throughFile(testutil::userEllipticalSRep(), cs, "conv-" + cs);
    CoordsOptions opt;
    opt.computeStreamlines = false;
    opt.strictLegality = true;  // the analytic model is legal: strict must not refuse it
    const ModelCoordinates mc = coordinatesFromMRep(m, "user.srep.json", oneMillimetreGrid(m), nullptr, opt);
    ASSERT_TRUE(mc.figures["legality"]["legal"].get<bool>()) << mc.figures["legality"].dump();
    const Figures f = measure(m, cs, mc);
    std::printf("%s: inside %zu (missing %zu), tau error median %.4f p95 %.4f; v error median %.4f; "
                "u error median %.4f p99 %.4f; near the spine %zu voxels, u error median %.4f max %.4f, "
                "%zu off by > 0.05; overlapping %zu\n",
                cs.c_str(), f.inside, f.missing, f.tauMedian, f.tauP95, f.vMedian, f.uMedian, f.uP99, f.spineVoxels,
                f.spineUMedian, f.spineUMax, f.spineSeam, mc.figures["overlapping_voxels"].get<std::size_t>());
    RecordProperty("tau_error_median_" + cs, std::to_string(f.tauMedian));
    EXPECT_EQ(f.missing, 0u);
    EXPECT_LE(f.tauMedian, 0.01) << cs;
    // 4 steps from spine to rim are coarse: the tail is the radial interpolation's (p95 0.037
    // here, 0.016 for the same ellipsoid at 48 lines x 8 steps), not the spine's
    EXPECT_LE(f.tauP95, 0.05) << cs;
    EXPECT_LE(f.vMedian, 0.02) << cs;
    EXPECT_LE(f.uMedian, 0.005) << cs;
    EXPECT_LE(f.uP99, 0.02) << cs;
    EXPECT_GT(f.spineVoxels, 500u);
    EXPECT_LE(f.spineUMedian, 0.005) << cs;
    EXPECT_EQ(f.spineSeam, 0u) << cs << ": voxels near the spine with their mirror line's u";
    EXPECT_EQ(mc.figures["overlapping_voxels"].get<std::size_t>(), 0u) << cs;
  }
}

TEST(EllipticalSRep, CrossedSpokesWarnAndConvertOrAreRefusedWhenStrict) {
  const MRep m = throughFile(testutil::crossedEllipticalSRep(), "RAS", "crossed");
  const LegalityReport r = checkLegality(m);
  std::printf("crossed: %s (%zu checked, %zu degenerate)\n", r.summary().c_str(), r.trianglesChecked,
              r.trianglesDegenerate);
  ASSERT_FALSE(r.legal);
  EXPECT_GT(r.failures, 0u);
  EXPECT_LT(r.failures, r.trianglesChecked / 20) << "slightly illegal";
  ASSERT_FALSE(r.issues.empty());
  EXPECT_EQ(r.issues.front().what, "spokes cross");
  EXPECT_EQ(r.issues.front().side, 0);
  // near the tilted atoms: lines 6 and 7 (u = 0.25 .. 0.29), step 2 (v = 0.5)
  EXPECT_NEAR(r.issues.front().u, 0.27, 0.05);
  EXPECT_NEAR(r.issues.front().v, 0.5, 0.3);

  CoordsOptions opt;
  opt.computeStreamlines = false;
  const Grid grid = oneMillimetreGrid(m);
  // lenient (default): one warning naming the file, coordinates, the figures in the report
  const std::size_t before = warningCount();
  testing::internal::CaptureStderr();
  const ModelCoordinates mc = coordinatesFromMRep(m, "crossed.srep.json", grid, nullptr, opt);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(warningCount(), before + 1);
  EXPECT_EQ(err, "anatex: warning: crossed.srep.json: illegal m-rep: " + r.summary() +
                     "; converted anyway (overlapping voxels take the smallest tau)\n");
  const auto& L = mc.figures["legality"];
  EXPECT_FALSE(L["legal"].get<bool>());
  EXPECT_EQ(L["failures"].get<std::size_t>(), r.failures);
  EXPECT_EQ(L["triangles_checked"].get<std::size_t>(), r.trianglesChecked);
  EXPECT_EQ(L["triangles_degenerate"].get<std::size_t>(), r.trianglesDegenerate);
  EXPECT_EQ(L["summary"].get<std::string>(), r.summary());
  EXPECT_EQ(L["first"]["what"].get<std::string>(), "spokes cross");
  EXPECT_DOUBLE_EQ(L["first"]["u"].get<double>(), r.issues.front().u);
  EXPECT_GT(mc.figures["voxels_with_coordinates"].get<std::size_t>(), 40000u);
  EXPECT_GT(mc.figures["overlapping_voxels"].get<std::size_t>(), 0u) << "the crossed spokes fold the field";
  // away from the crossing tau is still the analytic one
  const Figures f = measure(m, "RAS", mc);
  std::printf("crossed: tau error median %.4f p95 %.4f, overlapping %zu\n", f.tauMedian, f.tauP95,
              mc.figures["overlapping_voxels"].get<std::size_t>());
  EXPECT_LE(f.tauMedian, 0.01);
  // strict: refused with the one-line error naming the file, nothing logged
  opt.strictLegality = true;
  const std::size_t before2 = warningCount();
  const std::string msg = testutil::expectError(
      [&] { coordinatesFromMRep(m, "crossed.srep.json", grid, nullptr, opt); }, "crossed.srep.json: illegal m-rep: ");
  EXPECT_EQ(msg, "crossed.srep.json: illegal m-rep: " + r.summary());
  EXPECT_EQ(warningCount(), before2);
}
