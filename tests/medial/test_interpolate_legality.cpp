// Spoke interpolation and the legality check.
#include <gtest/gtest.h>

#include <map>

#include "anatex/medial/interpolate.h"
#include "anatex/medial/legality.h"
#include "anatex/phantom/ellipsoid.h"
#include "anatex/phantom/phantoms.h"

using namespace anatex;

TEST(Interpolate, ReproducesTheAtomsAtGridPoints) {
  MRep m = ellipsoidMRep({40, 25, 15}, 9, 11);
  MedialInterpolator I(m);
  for (int i = 0; i < m.rows; ++i)
    for (int j = 0; j < m.cols; ++j) {
      SheetSample s = I.sheet(i, j);
      EXPECT_LT((s.x - m.atom(i, j).x).norm(), 1e-9);
      for (int k = 0; k < 2; ++k) {
        EXPECT_NEAR(s.r[k], m.atom(i, j).spokes[k].r, 1e-9);
        EXPECT_LT((s.U[k] - m.atom(i, j).spokes[k].U).norm(), 1e-9);
      }
    }
}

TEST(Interpolate, BetweenAtomsFollowsTheAnalyticEllipsoid) {
  const EllipsoidAxes ax{40, 25, 15};
  MRep m = ellipsoidMRep(ax, 17, 17);
  MedialInterpolator I(m);
  double worst = 0;
  for (double s = 0.5; s < 16; s += 1.0)
    for (double t = 0.5; t < 16; t += 1.0) {
      SheetSample sm = I.sheet(s, t);
      // the interpolated side-0 spoke tip lies on the ellipsoid
      Vec3 tip = sm.x + sm.r[0] * sm.U[0];
      double q = std::sqrt(tip[0] * tip[0] / (ax.a * ax.a) + tip[1] * tip[1] / (ax.b * ax.b) +
                           tip[2] * tip[2] / (ax.c * ax.c));
      worst = std::max(worst, std::abs(q - 1.0));
    }
  EXPECT_LT(worst, 0.01) << "mid-cell spoke tips stay within 1% (of the radius) of the surface";
}

TEST(Interpolate, SlerpIsUnitAndInterpolatesItsEnds) {
  Vec3 a = Vec3(1, 0, 0), b = Vec3(0, 1, 0);
  EXPECT_LT((slerp(a, b, 0) - a).norm(), 1e-12);
  EXPECT_LT((slerp(a, b, 1) - b).norm(), 1e-12);
  Vec3 m = slerp(a, b, 0.5);
  EXPECT_NEAR(m.norm(), 1.0, 1e-12);
  EXPECT_NEAR(m[0], std::sqrt(0.5), 1e-12);
  EXPECT_LT((slerp(a, a, 0.3) - a).norm(), 1e-12);
}

TEST(Legality, AnalyticEllipsoidAndPhantomsAreLegal) {
  EXPECT_TRUE(checkLegality(ellipsoidMRep({40, 25, 15}, 17, 17), 8).legal);
  for (const auto& shape : {"scm", "mandible", "thyroid"}) {
    PhantomOptions o;
    o.shape = shape;
    LegalityReport r = checkLegality(phantomModel(o), 4);
    EXPECT_TRUE(r.legal) << shape << ": " << r.summary();
  }
}

TEST(Legality, CrossingSpokesAreFoundAndLocated) {
  MRep m = ellipsoidMRep({40, 25, 15}, 9, 9);
  // make the side-0 spokes of one interior atom lean hard along the sheet, so that they
  // cross their neighbours' before reaching the boundary
  MedialAtom& at = m.atom(4, 2);
  at.spokes[0].U = Vec3(1, 0, 0.15).normalized();
  at.spokes[0].r *= 3;
  LegalityReport r = checkLegality(m, 4);
  ASSERT_FALSE(r.legal);
  ASSERT_FALSE(r.issues.empty());
  EXPECT_EQ(r.issues.front().side, 0);
  // located near the modified atom (u = 4/8, v = 2/8)
  EXPECT_NEAR(r.issues.front().u, 0.5, 0.2);
  EXPECT_NEAR(r.issues.front().v, 0.25, 0.2);
  EXPECT_NE(r.summary().find("u="), std::string::npos);
}

TEST(Legality, SpokeThroughTheSheetIsFound) {
  MRep m = ellipsoidMRep({40, 25, 15}, 9, 9);
  m.atom(4, 4).spokes[0].U = -m.atom(4, 4).spokes[0].U;  // side-0 spoke points to side 1
  LegalityReport r = checkLegality(m, 4);
  ASSERT_FALSE(r.legal);
  // the flipped spokes cross their neighbours' (or point through the sheet) next to the atom
  EXPECT_NEAR(r.issues.front().u, 0.5, 0.2) << r.summary();
  EXPECT_NEAR(r.issues.front().v, 0.5, 0.2) << r.summary();
}

TEST(ImpliedBoundary, PhantomMeshesAreClosedAndOutwardFacing) {
  for (const auto& shape : {"scm", "mandible", "thyroid"}) {
    PhantomOptions o;
    o.shape = shape;
    TriMesh mesh = impliedBoundary(phantomModel(o), 4, 8);
    std::map<std::pair<int, int>, int> edges;
    for (const auto& f : mesh.faces)
      for (int e = 0; e < 3; ++e) {
        int a = f[e], b = f[(e + 1) % 3];
        edges[{std::min(a, b), std::max(a, b)}]++;
      }
    std::size_t open = 0;
    for (const auto& [e, n] : edges) open += n != 2;
    EXPECT_EQ(open, 0u) << shape << ": the implied boundary is a closed surface";
    double vol = 0;
    for (const auto& f : mesh.faces)
      vol += mesh.vertices[f[0]].dot(mesh.vertices[f[1]].cross(mesh.vertices[f[2]])) / 6.0;
    EXPECT_GT(vol, 0) << shape << ": faces point outwards";
  }
}
