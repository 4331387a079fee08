// Colour transfer, generated exemplars and the guided-texture figures.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "anatex/core/error.h"
#include "anatex/core/random.h"
#include "anatex/synth/colour_transfer.h"
#include "anatex/synth/exemplars.h"
#include "anatex/synth/guided_metrics.h"

using namespace anatex;
using namespace anatex::synth;

namespace {
Grid cube(int n) {
  Grid g;
  g.size = {n, n, n};
  return g;
}
// stripes whose luminance varies along `across` (so the fibres run orthogonal to it)
Volume<RGB8> stripes(const Grid& g, const Vec3& across, double period) {
  Volume<RGB8> v(g);
  for (std::size_t n = 0; n < g.voxelCount(); ++n) {
    auto [i, j, k] = g.unlinear(n);
    double s = Vec3(i, j, k).dot(across);
    auto l = static_cast<std::uint8_t>(128 + 100 * std::sin(6.283185307 * s / period));
    v[n] = {l, l, l};
  }
  return v;
}
Volume<Vec3f> constant(const Grid& g, Vec3f x) { return Volume<Vec3f>(g, x); }
}  // namespace

TEST(Orientation, StripesAlongDuScoreNearZeroAndAcrossNearNinety) {
  Grid g = cube(24);
  MaskVolume mask(g, 1);
  // fibres along x: luminance varies along y
  Volume<RGB8> tex = stripes(g, Vec3(0, 1, 0), 6.0);
  OrientationFigures good = orientationError(tex, mask, constant(g, {1, 0, 0}), constant(g, {0, 1, 0}));
  OrientationFigures bad = orientationError(tex, mask, constant(g, {0, 1, 0}), constant(g, {1, 0, 0}));
  EXPECT_GT(good.voxels, 1000u);
  EXPECT_LT(good.medianDegrees, 3.0);
  EXPECT_GT(bad.medianDegrees, 85.0);
  // fibres at 30 degrees from du in the (du, dv) plane
  double a = 30 * M_PI / 180;
  Volume<RGB8> tilted = stripes(g, Vec3(-std::sin(a), std::cos(a), 0), 6.0);
  OrientationFigures t = orientationError(tilted, mask, constant(g, {1, 0, 0}), constant(g, {0, 1, 0}));
  EXPECT_NEAR(t.medianDegrees, 30.0, 3.0);
}

// Flattened bundles along du = x: luminance varies strongly along z (period 5) and weakly
// along y (period 13), so the fibres run along x and the cross-section's structure is long
// along y. With dv = y the frame fits (cross-section error ~0); turning dv about du turns
// the expected cross-section direction, and the figure follows the roll.
TEST(Orientation, CrossSectionFigureMeasuresTheRollAboutDu) {
  Grid g = cube(24);
  MaskVolume mask(g, 1);
  Volume<RGB8> tex(g);
  for (std::size_t n = 0; n < g.voxelCount(); ++n) {
    auto [i, j, k] = g.unlinear(n);
    double l = 128 + 60 * std::sin(6.283185307 * k / 5.0) + 40 * std::sin(6.283185307 * j / 13.0);
    auto b = static_cast<std::uint8_t>(std::clamp(l, 0.0, 255.0));
    tex[n] = {b, b, b};
  }
  const Volume<Vec3f> du = constant(g, {1, 0, 0});
  FrameOrientation fit = frameOrientation(tex, mask, du, constant(g, {0, 1, 0}));
  EXPECT_GT(fit.cross.voxels, 1000u);
  EXPECT_LT(fit.fibre.medianDegrees, 3.0);
  EXPECT_LT(fit.cross.medianDegrees, 3.0);
  // continuity: constant along du, changing along e_v (period 13, amplitude 40)
  EXPECT_LT(fit.alongDifference, 0.5);
  EXPECT_GT(fit.acrossDifference, 5.0);
  // the fibre figure is the same function
  EXPECT_DOUBLE_EQ(orientationError(tex, mask, du, constant(g, {0, 1, 0})).medianDegrees, fit.fibre.medianDegrees);
  // rolled by 90 degrees: the fibres still run along du, the cross-section is across
  FrameOrientation rolled = frameOrientation(tex, mask, du, constant(g, {0, 0, 1}));
  EXPECT_LT(rolled.fibre.medianDegrees, 3.0);
  EXPECT_GT(rolled.cross.medianDegrees, 85.0);
  // rolled by 30 degrees (dv need not be orthogonal to du: it is made so)
  const double a = 30 * M_PI / 180;
  FrameOrientation r30 = frameOrientation(
      tex, mask, du, constant(g, {0.3f, static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a))}));
  EXPECT_NEAR(r30.cross.medianDegrees, 30.0, 4.0);
}

TEST(Orientation, GridMismatchIsRefused) {
  Grid g = cube(8), h = cube(9);
  EXPECT_THROW(orientationError(Volume<RGB8>(g), MaskVolume(h, 1), constant(g, {1, 0, 0}), constant(g, {0, 1, 0})),
               anatex::Error);
}

TEST(Correspondence, IdenticalModelTexturesCorrelateAndIndependentOnesDoNot) {
  Grid g = cube(16);
  CoordinateField f;
  f.x2u = Volume<Vec3f>(g);
  f.mask = MaskVolume(g, 1);
  f.part = MaskVolume(g, PartLabelMap);
  for (std::size_t n = 0; n < g.voxelCount(); ++n) {
    auto [i, j, k] = g.unlinear(n);
    f.x2u[n] = {i / 15.f, j / 15.f, k / 15.f};
  }
  Volume<RGB8> a(g), b(g);
  for (std::size_t n = 0; n < g.voxelCount(); ++n) {
    auto l = static_cast<std::uint8_t>(uniformInt(256, 1, n));
    a[n] = {l, l, l};
    auto m = static_cast<std::uint8_t>(uniformInt(256, 2, n));
    b[n] = {m, m, m};
  }
  EXPECT_NEAR(textureCorrespondence(a, f, a, f, 1), 1.0, 1e-9);
  EXPECT_LT(std::abs(textureCorrespondence(a, f, b, f, 1)), 0.1);
}

namespace {
// Regions by x index (regionOfX(i) in 1..means.size()) on an n^3 cube, each voxel its
// region's colour plus +-5 of seeded noise; expect gets the colours (sd 10).
struct PaintedRegions {
  MaskVolume regions;
  Volume<RGB8> texture;
  std::vector<ColourStats> expect;
};
template <class F>
PaintedRegions paintRegions(int n, const std::vector<Vec3>& means, F regionOfX, std::uint64_t seed) {
  const Grid g = cube(n);
  PaintedRegions p{MaskVolume(g, 0), Volume<RGB8>(g), std::vector<ColourStats>(means.size())};
  for (std::size_t r = 0; r < means.size(); ++r) {
    p.expect[r].mean = means[r];
    p.expect[r].sd = Vec3::Constant(10);
  }
  for (std::size_t v = 0; v < g.voxelCount(); ++v) {
    const int r = regionOfX(g.unlinear(v)[0]);
    p.regions[v] = static_cast<std::uint8_t>(r);
    const Vec3 c = means[r - 1] + Vec3::Constant(10 * (uniform01(seed, v) - 0.5));
    p.texture[v] = {static_cast<std::uint8_t>(c[0]), static_cast<std::uint8_t>(c[1]), static_cast<std::uint8_t>(c[2])};
  }
  return p;
}
}  // namespace

TEST(RegionFidelity, EachRegionDrawnFromItsOwnColourScoresOne) {
  PaintedRegions p = paintRegions(12, {Vec3(200, 60, 60), Vec3(60, 60, 200)}, [](int i) { return i < 6 ? 1 : 2; }, 3);
  auto f = regionFidelity(p.texture, p.regions, p.expect);
  EXPECT_DOUBLE_EQ(f[0], 1.0);
  EXPECT_DOUBLE_EQ(f[1], 1.0);
  // swap the expectations: nothing matches
  std::swap(p.expect[0], p.expect[1]);
  f = regionFidelity(p.texture, p.regions, p.expect);
  EXPECT_LT(f[0], 0.05);
}

// A layer one voxel thick between two others: a texture that switches colours exactly at
// the region borders draws every region from its own colour. The block mean takes only
// the region's own voxels; over all voxels it would mix the three colours in the layer.
TEST(RegionFidelity, ThinLayerWithExactBordersScoresOne) {
  const PaintedRegions p = paintRegions(13, {Vec3(200, 60, 60), Vec3(60, 60, 200), Vec3(60, 200, 60)},
                                        [](int i) { return i < 6 ? 1 : i == 6 ? 2 : 3; }, 4);
  const auto f = regionFidelity(p.texture, p.regions, p.expect);
  for (int r = 0; r < 3; ++r) EXPECT_DOUBLE_EQ(f[r], 1.0) << "region " << r + 1;
}

TEST(ColourTransfer, MatchesTheTargetsStatisticsAndKeepsTheSourcesStructure) {
  Image2D src = stripeExemplar(64, 8, {220, 120, 110}, 1);
  Image2D dst = blobExemplar(64, 12, {110, 130, 230}, 2);
  Image2D out = transferColours(src, dst);
  auto mean = [](const Image2D& im, int c) {
    double m = 0;
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x) m += im.at(x, y, c);
    return m / (im.width * im.height);
  };
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(mean(out, c), mean(dst, c), 8.0) << "channel " << c;
  // structure kept: luminance of output correlates with the source's
  double sxy = 0, sxx = 0, syy = 0, mx = mean(src, 0), my = mean(out, 0);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      double a = src.at(x, y, 0) - mx, b = out.at(x, y, 0) - my;
      sxy += a * b;
      sxx += a * a;
      syy += b * b;
    }
  EXPECT_GT(sxy / std::sqrt(sxx * syy), 0.9);
  Image2D gray(8, 8, 1, 100);
  EXPECT_THROW(transferColours(gray, dst), anatex::Error);
}

TEST(Exemplars, RibbonsAreLongAlongXAndAreDeterministic) {
  Image2D a = ribbonExemplar(64, 5, 3, {255, 255, 255}, 5), b = ribbonExemplar(64, 5, 3, {255, 255, 255}, 5);
  EXPECT_EQ(a.pixels, b.pixels);
  EXPECT_NE(a.pixels, ribbonExemplar(64, 5, 3, {255, 255, 255}, 6).pixels);
  double vx = 0, vy = 0;
  for (int y = 0; y + 1 < 64; ++y)
    for (int x = 0; x + 1 < 64; ++x) {
      vx += std::pow(a.at(x + 1, y, 0) - a.at(x, y, 0), 2);
      vy += std::pow(a.at(x, y + 1, 0) - a.at(x, y, 0), 2);
    }
  EXPECT_GT(vy, 2 * vx);  // cells 3x longer than wide: the luminance changes faster across them
  EXPECT_THROW(ribbonExemplar(64, 5, 0.5, {1, 1, 1}, 1), anatex::Error);
  EXPECT_THROW(ribbonExemplar(64, 5, 20, {1, 1, 1}, 1), anatex::Error);
}

TEST(Exemplars, StripesRunAlongXAndAreDeterministic) {
  Image2D a = stripeExemplar(64, 8, {255, 255, 255}, 5), b = stripeExemplar(64, 8, {255, 255, 255}, 5);
  EXPECT_EQ(a.pixels, b.pixels);
  // variation along y (across fibres) is much larger than along x
  double vx = 0, vy = 0;
  for (int y = 0; y + 1 < 64; ++y)
    for (int x = 0; x + 1 < 64; ++x) {
      vx += std::pow(a.at(x + 1, y, 0) - a.at(x, y, 0), 2);
      vy += std::pow(a.at(x, y + 1, 0) - a.at(x, y, 0), 2);
    }
  EXPECT_GT(vy, 4 * vx);
  EXPECT_THROW(stripeExemplar(4, 8, {1, 1, 1}, 1), anatex::Error);
}
