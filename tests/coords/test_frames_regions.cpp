// Frames, material regions and streamlines on the ellipsoid oracle and phantoms.
#include <gtest/gtest.h>

#include <cmath>

#include "anatex/coords/frames.h"
#include "anatex/coords/model_coordinates.h"
#include "anatex/coords/regions.h"
#include "anatex/coords/scan_convert.h"
#include "anatex/coords/streamlines.h"
#include "anatex/phantom/phantoms.h"
#include "test_util.h"

using namespace anatex;

namespace {
struct Case {
  Phantom phantom;
  CoordinateField field;
  Frames frames;
};
const Case& ellipsoid() {
  static Case c = [] {
    Case e;
    PhantomOptions o;
    o.axes = {40, 25, 15};
    e.phantom = makePhantom(o);
    e.field = scanConvert(e.phantom.model, e.phantom.label.grid, {}, &e.phantom.label).field;
    e.frames = computeFrames(e.field);
    return e;
  }();
  return c;
}
}  // namespace

TEST(Frames, AreOrthonormalAndRightHanded) {
  const auto& c = ellipsoid();
  std::size_t n = 0;
  for (std::size_t q = 0; q < c.field.mask.size(); ++q) {
    if (!c.field.mask[q]) continue;
    Vec3 du = toVec3(c.frames.du[q]), dv = toVec3(c.frames.dv[q]), dt = toVec3(c.frames.dtau[q]);
    ASSERT_NEAR(du.norm(), 1.0, 1e-5);
    ASSERT_NEAR(dv.norm(), 1.0, 1e-5);
    ASSERT_NEAR(dt.norm(), 1.0, 1e-5);
    ASSERT_NEAR(du.dot(dv), 0.0, 1e-5);
    ASSERT_NEAR(du.dot(dt), 0.0, 1e-5);
    ASSERT_LT((du.cross(dv) - dt).norm(), 1e-5);
    ++n;
  }
  EXPECT_GT(n, 50000u);
  // outside the mask the vectors are zero
  for (std::size_t q = 0; q < c.field.mask.size(); ++q)
    if (!c.field.mask[q]) ASSERT_EQ(c.frames.du[q], (Vec3f{0, 0, 0}));
}

TEST(Frames, EllipsoidDtauFollowsTheAnalyticDepthGradient) {
  // The oracle's grad(tau) by central differences of the analytic inverse.
  const auto& c = ellipsoid();
  const EllipsoidAxes ax{40, 25, 15};
  const Grid& g = c.field.mask.grid;
  std::vector<double> cosines, alongX;
  for (std::size_t q = 0; q < g.voxelCount(); q += 7) {
    if (!c.field.mask[q]) continue;
    auto [i, j, k] = g.unlinear(q);
    Vec3 x = g.indexToWorld(i, j, k);
    if (std::abs(x[2]) < 2.0) continue;  // tau's gradient flips across the medial sheet
    const double h = 0.25;
    Vec3 grad;
    for (int a = 0; a < 3; ++a) {
      Vec3 e = Vec3::Zero();
      e[a] = h;
      grad[a] = (ellipsoidInverse(ax, x + e).tau - ellipsoidInverse(ax, x - e).tau) / (2 * h);
    }
    Vec3 du = toVec3(c.frames.du[q]);
    Vec3 expect = (grad - grad.dot(du) * du).normalized();
    cosines.push_back(expect.dot(toVec3(c.frames.dtau[q])));
    if (std::abs(x[1]) < 5 && std::abs(x[0]) < 25) alongX.push_back(std::abs(du[0]));
  }
  double med = testutil::quantile(cosines, 0.5);
  std::printf("median cos(dtau, oracle) = %.4f over %zu voxels; median |du.x| near y=0: %.4f\n", med,
              cosines.size(), testutil::quantile(alongX, 0.5));
  EXPECT_GE(med, 0.98);
  EXPECT_GE(testutil::quantile(cosines, 0.1), 0.9);
  EXPECT_GE(testutil::quantile(alongX, 0.5), 0.9);
}

TEST(Frames, SmoothingOptionIsValidated) {
  FrameOptions o;
  o.smoothingIterations = -1;
  try {
    o.validate();
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--smoothing"), std::string::npos);
  }
}

TEST(Regions, TauShellVolumesMatchTheOracle) {
  const auto& c = ellipsoid();
  const EllipsoidAxes ax{40, 25, 15};
  RegionOptions ro;  // tau 0.5, 0.7
  Regions R = computeRegions(c.field, ro);
  const Grid& g = c.field.mask.grid;
  std::size_t truth[3] = {0, 0, 0};
  for (std::size_t q = 0; q < g.voxelCount(); ++q) {
    if (!c.phantom.label[q]) continue;
    auto [i, j, k] = g.unlinear(q);
    double t = ellipsoidInverse(ax, g.indexToWorld(i, j, k)).tau;
    truth[t < 0.5 ? 0 : t < 0.7 ? 1 : 2]++;
  }
  ASSERT_EQ(R.voxelsPerRegion.size(), 3u);
  for (int r = 0; r < 3; ++r) {
    std::printf("region %d: %zu voxels, oracle %zu\n", r + 1, R.voxelsPerRegion[r], truth[r]);
    EXPECT_NEAR(static_cast<double>(R.voxelsPerRegion[r]), static_cast<double>(truth[r]), 0.01 * truth[r]);
  }
}

TEST(Regions, TransitionIsSmoothMonotoneAndPiecewiseConstantInside) {
  CoordinateField F;
  Grid g;
  g.size = {101, 1, 1};
  F.x2u = Volume<Vec3f>(g);
  F.mask = MaskVolume(g, 1);
  F.part = MaskVolume(g, PartSide0);
  for (int i = 0; i <= 100; ++i) F.x2u.at(i, 0, 0) = {0.f, 0.f, i / 100.f};
  RegionOptions ro;
  ro.thresholds = {0.5, 0.7};
  ro.transitionWidth = 0.1;
  Regions R = computeRegions(F, ro);
  EXPECT_EQ(R.regions.at(10, 0, 0), 1);
  EXPECT_EQ(R.regions.at(60, 0, 0), 2);
  EXPECT_EQ(R.regions.at(90, 0, 0), 3);
  EXPECT_FLOAT_EQ(R.transition.at(10, 0, 0), 0.f);
  EXPECT_FLOAT_EQ(R.transition.at(60, 0, 0), 0.5f);
  EXPECT_FLOAT_EQ(R.transition.at(100, 0, 0), 1.f);
  float prev = -1;
  float maxStep = 0;
  for (int i = 0; i <= 100; ++i) {
    float s = R.transition.at(i, 0, 0);
    EXPECT_GE(s, prev);
    if (i) maxStep = std::max(maxStep, s - prev);
    prev = s;
  }
  // a width-0.1 smoothstep over 0.5/2 of s_t per threshold: steps stay below 0.5 * 1.5 * 0.01/0.1
  EXPECT_LT(maxStep, 0.08f) << "no seam: the transition is spread over several voxels";
}

TEST(Regions, BadOptionsNameTheFlag) {
  RegionOptions ro;
  ro.axis = "w";
  EXPECT_THROW(ro.validate(), Error);
  ro.axis = "u";
  ro.thresholds = {0.7, 0.5};
  try {
    ro.validate();
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--thresholds"), std::string::npos);
  }
}

TEST(Streamlines, FollowTheScmFromEndToEnd) {
  PhantomOptions o;
  o.shape = "scm";
  Phantom P = makePhantom(o);
  ModelCoordinates mc = coordinatesFromMRep(P.model, "scm", P.label.grid, &P.label);
  ASSERT_GT(mc.streamlines.lines.size(), 10u);
  // streamlines stay inside and run along u: u increases along each line
  const Grid& g = P.label.grid;
  std::size_t increasing = 0, total = 0;
  double longest = 0;
  for (const auto& line : mc.streamlines.lines) {
    double len = 0;
    for (std::size_t q = 1; q < line.size(); ++q) len += (line[q] - line[q - 1]).norm();
    longest = std::max(longest, len);
    Vec3 a = g.worldToIndex(line.front()), b = g.worldToIndex(line.back());
    auto uAt = [&](const Vec3& p) {
      return mc.field.x2u.at(static_cast<int>(std::lround(p[0])), static_cast<int>(std::lround(p[1])),
                             static_cast<int>(std::lround(p[2])))[0];
    };
    ++total;
    increasing += uAt(b) > uAt(a);
  }
  std::printf("%zu streamlines, longest %.1f mm\n", total, longest);
  EXPECT_EQ(increasing, total) << "streamlines are ordered from u = 0 to u = 1";
  EXPECT_GT(longest, 100.0) << "the scm is 140 mm long";
  EXPECT_EQ(mc.figures["overlapping_voxels"].get<std::size_t>(), 0u);
}

TEST(ModelCoordinates, RegionHintOfTheModelIsUsed) {
  PhantomOptions o;
  o.shape = "scm";
  o.spacing = 2.0;
  Phantom P = makePhantom(o);
  ModelCoordinates mc = coordinatesFromMRep(P.model, "scm", P.label.grid, &P.label);
  EXPECT_EQ(mc.regionsUsed.axis, "u");
  ASSERT_EQ(mc.regions.voxelsPerRegion.size(), 3u);
  // tendon ends are about 15% of the length each, but thinner than the belly
  EXPECT_GT(mc.regions.voxelsPerRegion[1], mc.regions.voxelsPerRegion[0]);
  EXPECT_GT(mc.regions.voxelsPerRegion[0], 0u);
  EXPECT_GT(mc.regions.voxelsPerRegion[2], 0u);
}
