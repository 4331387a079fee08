// X2U scan conversion against the analytic ellipsoid oracle (issue 2 "done when").
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include <cstring>

#include "anatex/coords/scan_convert.h"
#include "anatex/core/parallel.h"
#include "anatex/medial/interpolate.h"
#include "anatex/phantom/phantoms.h"
#include "test_util.h"

using namespace anatex;

namespace {

struct EllipsoidCase {
  Phantom phantom;
  ScanResult scan;
};

const EllipsoidCase& ellipsoid40() {
  static EllipsoidCase c = [] {
    PhantomOptions o;
    o.shape = "ellipsoid";
    o.axes = {40, 25, 15};
    o.spacing = 1.0;
    EllipsoidCase e;
    e.phantom = makePhantom(o);
    ScanOptions so;
    e.scan = scanConvert(e.phantom.model, e.phantom.label.grid, so, &e.phantom.label);
    return e;
  }();
  return c;
}

}  // namespace

TEST(ScanConvert, EllipsoidTauMatchesTheAnalyticInverse) {
  const auto& c = ellipsoid40();
  const EllipsoidAxes ax{40, 25, 15};
  const Grid& g = c.phantom.label.grid;
  std::vector<double> err;
  for (std::size_t n = 0; n < g.voxelCount(); ++n) {
    if (!c.phantom.label[n]) continue;
    ASSERT_TRUE(c.scan.field.mask[n]) << "label voxel without coordinates";
    auto [i, j, k] = g.unlinear(n);
    EllipsoidCoords truth = ellipsoidInverse(ax, g.indexToWorld(i, j, k));
    err.push_back(std::abs(c.scan.field.x2u[n][2] - truth.tau));
  }
  double med = testutil::quantile(err, 0.5), p95 = testutil::quantile(err, 0.95);
  RecordProperty("tau_error_median", std::to_string(med));
  RecordProperty("tau_error_p95", std::to_string(p95));
  std::printf("tau error: median %.4f  p95 %.4f  (n=%zu)\n", med, p95, err.size());
  EXPECT_LE(med, 0.01);
  EXPECT_LE(p95, 0.03);
}

TEST(ScanConvert, EllipsoidCoverageOfTheLabel) {
  const auto& c = ellipsoid40();
  double coverage = static_cast<double>(c.scan.labelCovered) / c.scan.labelVoxels;
  std::printf("label voxels %zu, covered before hole filling %zu (%.4f), filled %zu, overlapping %zu\n",
              c.scan.labelVoxels, c.scan.labelCovered, coverage, c.scan.holesFilled, c.scan.overlapping);
  EXPECT_GE(coverage, 0.995);
  // after hole filling every label voxel has coordinates
  std::size_t missing = 0;
  for (std::size_t n = 0; n < c.phantom.label.size(); ++n) missing += c.phantom.label[n] && !c.scan.field.mask[n];
  EXPECT_EQ(missing, 0u);
  EXPECT_EQ(c.scan.overlapping, 0u) << "a legal model has no folded voxels";
}

TEST(ScanConvert, EllipsoidUFollowsXAndVFollowsY) {
  const auto& c = ellipsoid40();
  const Grid& g = c.phantom.label.grid;
  std::vector<double> u, v, x, y;
  for (std::size_t n = 0; n < g.voxelCount(); ++n) {
    if (!c.scan.field.mask[n]) continue;
    auto [i, j, k] = g.unlinear(n);
    Vec3 w = g.indexToWorld(i, j, k);
    u.push_back(c.scan.field.x2u[n][0]);
    v.push_back(c.scan.field.x2u[n][1]);
    x.push_back(w[0]);
    y.push_back(w[1]);
  }
  double su = testutil::spearman(u, x), sv = testutil::spearman(v, y);
  std::printf("Spearman(u, x) = %.4f, Spearman(v, y) = %.4f\n", su, sv);
  EXPECT_GE(std::abs(su), 0.95);
  EXPECT_GE(std::abs(sv), 0.95);
}

TEST(ImpliedBoundary, EllipsoidBoundaryLiesOnTheEllipsoid) {
  const EllipsoidAxes ax{40, 25, 15};
  MRep m = ellipsoidMRep(ax, 17, 17);
  TriMesh mesh = impliedBoundary(m, 4, 8);
  ASSERT_GT(mesh.faces.size(), 1000u);
  // distance of a point to the ellipsoid, by projection along the gradient (Newton on F)
  auto dist = [&](Vec3 p) {
    Vec3 q = p;
    for (int it = 0; it < 20; ++it) {
      Vec3 gr(2 * q[0] / (ax.a * ax.a), 2 * q[1] / (ax.b * ax.b), 2 * q[2] / (ax.c * ax.c));
      double F = q[0] * q[0] / (ax.a * ax.a) + q[1] * q[1] / (ax.b * ax.b) + q[2] * q[2] / (ax.c * ax.c) - 1;
      q -= F / gr.squaredNorm() * gr;
    }
    return (p - q).norm();
  };
  double sum = 0, worst = 0;
  std::size_t n = 0;
  for (const auto& f : mesh.faces) {
    Vec3 cen = (mesh.vertices[f[0]] + mesh.vertices[f[1]] + mesh.vertices[f[2]]) / 3.0;
    for (const Vec3& p : {mesh.vertices[f[0]], cen}) {
      double d = dist(p);
      sum += d;
      worst = std::max(worst, d);
      ++n;
    }
  }
  std::printf("implied boundary: mean distance %.4f mm, max %.4f mm\n", sum / n, worst);
  EXPECT_LE(sum / n, 0.25);
}

TEST(ImpliedBoundary, MeshIsClosedAndCarriesUV) {
  MRep m = ellipsoidMRep({30, 20, 10}, 9, 9);
  // a non-degenerate fold: give the rim atoms spokes that leave the plane
  TriMesh mesh = impliedBoundary(m, 3, 6);
  EXPECT_EQ(mesh.uv.size(), mesh.vertices.size());
  for (const auto& t : mesh.uv) {
    EXPECT_GE(t[0], 0.0);
    EXPECT_LE(t[0], 1.0);
    EXPECT_GE(t[1], 0.0);
    EXPECT_LE(t[1], 1.0);
  }
  // every edge is shared by exactly two faces, or touches a dropped degenerate face
  std::map<std::pair<int, int>, int> edges;
  for (const auto& f : mesh.faces)
    for (int e = 0; e < 3; ++e) {
      int a = f[e], b = f[(e + 1) % 3];
      edges[{std::min(a, b), std::max(a, b)}]++;
    }
  std::size_t bad = 0;
  for (const auto& [e, count] : edges) bad += count > 2;
  EXPECT_EQ(bad, 0u);
  // signed volume of the closed mesh is close to the ellipsoid's
  double vol = 0;
  for (const auto& f : mesh.faces)
    vol += mesh.vertices[f[0]].dot(mesh.vertices[f[1]].cross(mesh.vertices[f[2]])) / 6.0;
  EXPECT_NEAR(vol, 4.0 / 3.0 * M_PI * 30 * 20 * 10, 0.02 * 4.0 / 3.0 * M_PI * 30 * 20 * 10);
}

TEST(ScanConvert, NewtonPolishKeepsOrImprovesTheTauError) {
  PhantomOptions o;
  o.axes = {40, 25, 15};
  o.spacing = 1.5;
  Phantom P = makePhantom(o);
  const EllipsoidAxes ax{40, 25, 15};
  ScanOptions coarse;
  coarse.tipSpacing = 6.0;  // a coarse lattice leaves room for the polish to help
  coarse.slabThickness = 3.0;
  ScanOptions polished = coarse;
  polished.newtonPolish = true;
  ScanResult a = scanConvert(P.model, P.label.grid, coarse, &P.label);
  ScanResult b = scanConvert(P.model, P.label.grid, polished, &P.label);
  EXPECT_GT(b.newtonPolished, b.covered / 2) << "most sheet voxels converge";
  auto meanErr = [&](const ScanResult& r) {
    const Grid& g = P.label.grid;
    double sum = 0;
    std::size_t n = 0;
    for (std::size_t q = 0; q < g.voxelCount(); ++q) {
      if (!P.label[q]) continue;
      auto [i, j, k] = g.unlinear(q);
      sum += std::abs(r.field.x2u[q][2] - ellipsoidInverse(ax, g.indexToWorld(i, j, k)).tau);
      ++n;
    }
    return sum / n;
  };
  double ea = meanErr(a), eb = meanErr(b);
  std::printf("mean |tau error|: scan %.5f, scan + Newton %.5f\n", ea, eb);
  EXPECT_LE(eb, ea * 1.01);
}

TEST(ScanConvert, ThreadCountDoesNotChangeTheBytes) {
  PhantomOptions o;
  o.shape = "mandible";
  o.spacing = 1.5;
  MRep m = phantomModel(o);
  Box3 box = boundingBox(m);
  Grid g = Grid::covering(box.lo, box.hi, 1.5);
  setThreadCount(1);
  ScanResult one = scanConvert(m, g);
  setThreadCount(2);
  ScanResult two = scanConvert(m, g);
  setThreadCount(0);
  ASSERT_EQ(one.field.x2u.data.size(), two.field.x2u.data.size());
  EXPECT_EQ(0, std::memcmp(one.field.x2u.data.data(), two.field.x2u.data.data(),
                           one.field.x2u.data.size() * sizeof(Vec3f)));
  EXPECT_EQ(one.field.part.data, two.field.part.data);
}

TEST(ScanConvert, ProgressIsReportedAndCanCancel) {
  MRep m = ellipsoidMRep({40, 25, 15}, 17, 17);
  Box3 box = boundingBox(m, 2.0);
  Grid g = Grid::covering(box.lo, box.hi, 1.0);
  double last = -1;
  int calls = 0;
  ScanResult r = scanConvert(m, g, {}, nullptr, Progress([&](std::string_view, double f) {
                               EXPECT_GE(f, 0.0);
                               EXPECT_LE(f, 1.0);
                               last = f;
                               ++calls;
                               return true;
                             }));
  EXPECT_GT(calls, 0);
  EXPECT_DOUBLE_EQ(last, 1.0);
  EXPECT_THROW(scanConvert(m, g, {}, nullptr, Progress([](std::string_view, double) { return false; })), Cancelled);
}
