// Label-map coordinates (include/anatex/coords/label_coords.h) and distance maps.
#include <gtest/gtest.h>

#include "test_util.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <vector>

#include "anatex/coords/distance_map.h"
#include "anatex/coords/frames.h"
#include "anatex/coords/label_coords.h"
#include "anatex/core/error.h"
#include "anatex/io/image_io.h"


namespace anatex {
namespace {

// ---------------------------------------------------------------- helpers

using testutil::spearman;  // rank correlation (tests/test_util.h)

double median(std::vector<double> x) {
  std::nth_element(x.begin(), x.begin() + x.size() / 2, x.end());
  return x[x.size() / 2];
}

// Unit world gradient of channel c of x2u at a mask voxel (central differences in index
// space, one-sided where a neighbour is undefined), or zero.
Vec3 unitGradient(const CoordinateField& f, int c, int i, int j, int k) {
  const Grid& g = f.mask.grid;
  Vec3 gi = Vec3::Zero();
  for (int a = 0; a < 3; ++a) {
    int p[3] = {i, j, k}, m[3] = {i, j, k};
    ++p[a];
    --m[a];
    bool hp = g.contains(p[0], p[1], p[2]) && f.mask.at(p[0], p[1], p[2]);
    bool hm = g.contains(m[0], m[1], m[2]) && f.mask.at(m[0], m[1], m[2]);
    double x0 = f.x2u.at(i, j, k)[c];
    if (hp && hm)
      gi[a] = 0.5 * (f.x2u.at(p[0], p[1], p[2])[c] - f.x2u.at(m[0], m[1], m[2])[c]);
    else if (hp)
      gi[a] = f.x2u.at(p[0], p[1], p[2])[c] - x0;
    else if (hm)
      gi[a] = x0 - f.x2u.at(m[0], m[1], m[2])[c];
  }
  Vec3 gw = g.indexToWorldMatrix().inverse().transpose() * gi;
  double n = gw.norm();
  return n > 1e-12 ? Vec3(gw / n) : Vec3::Zero();
}

// Median over the mask of |unit grad u . axis|.
double medianAlongAxis(const CoordinateField& f, const Vec3& axis) {
  std::vector<double> dots;
  const Grid& g = f.mask.grid;
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i)
        if (f.mask.at(i, j, k)) {
          Vec3 du = unitGradient(f, 0, i, j, k);
          if (du.squaredNorm() > 0) dots.push_back(std::abs(du.dot(axis)));
        }
  return dots.empty() ? 0.0 : median(dots);
}

// Median over the mask of |du . axis| with du from computeFrames (coords/frames.h).
double medianFrameAlongAxis(const CoordinateField& f, const Vec3& axis) {
  Frames fr = computeFrames(f);
  std::vector<double> dots;
  for (std::size_t n = 0; n < f.mask.size(); ++n)
    if (f.mask[n]) dots.push_back(std::abs(toVec3(fr.du[n]).dot(axis)));
  return dots.empty() ? 0.0 : median(dots);
}

// A mask from a predicate on world positions.
template <class F>
MaskVolume makeMask(const Grid& g, F inside) {
  MaskVolume m(g, 0);
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i) m.at(i, j, k) = inside(g.indexToWorld(i, j, k)) ? 1 : 0;
  return m;
}

Grid centredGrid(Index3 size, Vec3 spacing) {
  Grid g;
  g.size = size;
  g.spacing = spacing;
  g.origin = -0.5 * Vec3((size[0] - 1) * spacing[0], (size[1] - 1) * spacing[1], (size[2] - 1) * spacing[2]);
  return g;
}

struct Samples {
  std::vector<double> x, y, z, u, v, tau;
};
Samples samples(const CoordinateField& f) {
  Samples s;
  const Grid& g = f.mask.grid;
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i)
        if (f.mask.at(i, j, k)) {
          Vec3 p = g.indexToWorld(i, j, k);
          s.x.push_back(p[0]);
          s.y.push_back(p[1]);
          s.z.push_back(p[2]);
          s.u.push_back(f.x2u.at(i, j, k)[0]);
          s.v.push_back(f.x2u.at(i, j, k)[1]);
          s.tau.push_back(f.x2u.at(i, j, k)[2]);
        }
  return s;
}

// ---------------------------------------------------------------- distance maps

TEST(DistanceMap, MatchesBruteForceWithAnisotropicSpacing) {
  Grid g;
  g.size = {13, 9, 7};
  g.spacing = Vec3(0.7, 1.3, 2.9);
  MaskVolume seeds(g, 0);
  seeds.at(2, 3, 1) = 1;
  seeds.at(10, 1, 5) = 1;
  seeds.at(6, 8, 3) = 1;
  Volume<float> d = distanceToSeeds(seeds);
  Volume<float> dPad = distanceToSeeds(seeds, /*outsideIsSeed=*/true);
  double worst = 0, worstPad = 0;
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i) {
        double best = 1e300, bestPad;
        for (int kk = 0; kk < g.size[2]; ++kk)
          for (int jj = 0; jj < g.size[1]; ++jj)
            for (int ii = 0; ii < g.size[0]; ++ii)
              if (seeds.at(ii, jj, kk))
                best = std::min(best, (g.indexToWorld(i, j, k) - g.indexToWorld(ii, jj, kk)).norm());
        // the frame just outside the grid: nearest along an axis
        bestPad = std::min({best, (i + 1) * g.spacing[0], (g.size[0] - i) * g.spacing[0], (j + 1) * g.spacing[1],
                            (g.size[1] - j) * g.spacing[1], (k + 1) * g.spacing[2], (g.size[2] - k) * g.spacing[2]});
        worst = std::max(worst, std::abs(d.at(i, j, k) - best));
        worstPad = std::max(worstPad, std::abs(dPad.at(i, j, k) - bestPad));
      }
  EXPECT_LT(worst, 1e-4);
  EXPECT_LT(worstPad, 1e-4);
}

TEST(DistanceMap, NoSeedsIsInfinite) {
  Grid g;
  g.size = {4, 4, 4};
  Volume<float> d = distanceToSeeds(MaskVolume(g, 0));
  EXPECT_TRUE(std::isinf(d.at(1, 2, 3)));
}

// ---------------------------------------------------------------- label selection, options

TEST(SelectLabel, SelectsExactlyTheValue) {
  Grid g;
  g.size = {5, 4, 3};
  Volume<std::int32_t> labels(g, 0);
  labels.at(1, 1, 1) = 5;
  labels.at(2, 1, 1) = 5;
  labels.at(3, 3, 2) = 86;
  MaskVolume m = selectLabel(labels, 5, "seg.nii.gz");
  EXPECT_EQ(std::count(m.data.begin(), m.data.end(), 1), 2);
  EXPECT_EQ(m.at(1, 1, 1), 1);
  EXPECT_EQ(m.at(3, 3, 2), 0);
}

TEST(SelectLabel, AbsentValueNamesSourceAndValuesPresent) {
  Grid g;
  g.size = {5, 4, 3};
  Volume<std::int32_t> labels(g, 0);
  labels.at(1, 1, 1) = 5;
  labels.at(3, 3, 2) = 86;
  try {
    selectLabel(labels, 7, "/data/seg.nii.gz");
    FAIL() << "expected anatex::Error";
  } catch (const Error& e) {
    std::string msg = e.what();
    EXPECT_NE(msg.find("/data/seg.nii.gz"), std::string::npos) << msg;
    EXPECT_NE(msg.find("label value 7 is not in the image"), std::string::npos) << msg;
    EXPECT_NE(msg.find("values present: 0, 5, 86"), std::string::npos) << msg;
  }
}

TEST(LabelCoords, OptionsValidateNamesTheOption) {
  auto expectNamed = [](LabelCoordsOptions o, const std::string& name) {
    try {
      o.validate();
      ADD_FAILURE() << "expected an error for " << name;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  LabelCoordsOptions o;
  EXPECT_NO_THROW(o.validate());
  o.capFraction = 0.6;
  expectNamed(o, "capFraction");
  o = {};
  o.rimFraction = 0;
  expectNamed(o, "rimFraction");
  o = {};
  o.slabs = 1;
  expectNamed(o, "slabs");
  o = {};
  o.ridgeSharpness = -1;
  expectNamed(o, "ridgeSharpness");
  o = {};
  o.minComponentVoxels = 0;
  expectNamed(o, "minComponentVoxels");
  o = {};
  o.solverTolerance = 0;
  expectNamed(o, "solverTolerance");
  o = {};
  o.maxSolverIterations = 0;
  expectNamed(o, "maxSolverIterations");
}

TEST(LabelCoords, EmptyMaskThrows) {
  Grid g;
  g.size = {6, 6, 6};
  EXPECT_THROW(labelMapCoordinates(MaskVolume(g, 0)), Error);
}

TEST(LabelCoords, SingleVoxelGetsCoordinates) {
  Grid g;
  g.size = {5, 5, 5};
  MaskVolume m(g, 0);
  m.at(2, 2, 2) = 1;
  LabelCoordsResult r = labelMapCoordinates(m);
  EXPECT_EQ(r.definedVoxels, 1u);
  EXPECT_EQ(r.fallbackVoxels, 1u);
  EXPECT_EQ(r.field.part.at(2, 2, 2), PartLabelMap);
  EXPECT_FLOAT_EQ(r.field.x2u.at(2, 2, 2)[0], 0.5f);
  EXPECT_FLOAT_EQ(r.field.x2u.at(2, 2, 2)[2], 1.0f);
  EXPECT_EQ(r.field.x2u.at(0, 0, 0), kUndefinedCoords);
}

// ---------------------------------------------------------------- resampling

std::size_t countInside(const MaskVolume& m) {
  return static_cast<std::size_t>(std::count_if(m.data.begin(), m.data.end(), [](auto v) { return v != 0; }));
}

TEST(ResampleLabel, RefiningByTwoTilesTheOldCells) {
  Grid g;
  g.size = {12, 9, 8};
  g.spacing = Vec3(3, 3, 3);
  g.origin = Vec3(10, -20, 5);
  MaskVolume m(g, 0);
  for (int k = 2; k < 6; ++k)
    for (int j = 1; j < 7; ++j)
      for (int i = 3; i < 10; ++i) m.at(i, j, k) = 7;  // any non-zero value is inside
  MaskVolume f = resampleLabel(m, 1.5);
  EXPECT_EQ(f.grid.size, (Index3{24, 18, 16}));
  EXPECT_EQ(f.grid.spacing, Vec3(1.5, 1.5, 1.5));
  // the same extent: the first fine centre a quarter of a coarse voxel inside its cell
  EXPECT_LT((f.grid.origin - (g.origin - Vec3(0.75, 0.75, 0.75))).norm(), 1e-9);
  // every coarse voxel keeps its 8 fine voxels, but for one at each convex corner
  EXPECT_EQ(countInside(f), 8 * countInside(m) - 8);
  for (int k = 0; k < f.grid.size[2]; ++k)
    for (int j = 0; j < f.grid.size[1]; ++j)
      for (int i = 0; i < f.grid.size[0]; ++i) {
        Vec3 c = g.worldToIndex(f.grid.indexToWorld(i, j, k)).array().round();
        bool coarse = m.at(int(c[0]), int(c[1]), int(c[2])) != 0;
        bool corner = (i == 6 || i == 19) && (j == 2 || j == 13) && (k == 4 || k == 11);
        ASSERT_EQ(f.at(i, j, k) != 0, coarse && !corner) << i << " " << j << " " << k;
      }
}

TEST(ResampleLabel, AnisotropicToIsotropicAndIdentity) {
  Grid g;
  g.size = {10, 8, 5};
  g.spacing = Vec3(1, 1, 3);
  g.direction = Eigen::AngleAxisd(0.3, Vec3(0, 0, 1)).toRotationMatrix();
  MaskVolume m(g, 0);
  for (int k = 1; k < 4; ++k)
    for (int j = 2; j < 6; ++j)
      for (int i = 0; i < 7; ++i) m.at(i, j, k) = 1;  // touches the grid's x = 0 edge
  MaskVolume f = resampleLabel(m, 1.0);
  EXPECT_EQ(f.grid.size, (Index3{10, 8, 15}));
  EXPECT_TRUE(f.grid.direction.isApprox(g.direction));
  // only z is refined (by 3, centres at -1/3, 0, +1/3 of a coarse voxel): no corner loss
  EXPECT_EQ(countInside(f), 3 * countInside(m));
  EXPECT_LT((f.grid.indexToWorld(0, 0, 1) - g.indexToWorld(0, 0, 0)).norm(), 1e-9);
  EXPECT_EQ(f.at(0, 4, 7), 1);  // still cut by the grid's edge
  MaskVolume identity = resampleLabel(f, 1.0);  // at its own spacing: unchanged
  EXPECT_TRUE(sameGrid(identity.grid, f.grid));
  EXPECT_EQ(identity.data, f.data);
  testutil::expectError([&] { resampleLabel(m, 0.0); }, "spacing");
}

// ---------------------------------------------------------------- analytic shapes

// A box 80 x 30 x 12 mm, x the long axis, y the second, z the thin one; optionally on an
// anisotropic grid (real CT: thick slices).
void checkBox(const Vec3& spacing) {
  const Vec3 half(40, 15, 6);
  Grid g = centredGrid({static_cast<int>(std::lround(100 / spacing[0])), static_cast<int>(std::lround(44 / spacing[1])),
                        static_cast<int>(std::lround(24 / spacing[2]))},
                       spacing);
  MaskVolume m = makeMask(g, [&](const Vec3& p) {
    return std::abs(p[0]) < half[0] && std::abs(p[1]) < half[1] && std::abs(p[2]) < half[2];
  });
  LabelCoordsResult r = labelMapCoordinates(m);
  const CoordinateField& f = r.field;
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.coverage, 1.0);
  EXPECT_EQ(r.fallbackVoxels, 0u);
  EXPECT_LE(r.tauMin, 0.05);
  EXPECT_GE(r.tauMax, 0.95);
  EXPECT_GT(r.capU0Voxels, 0u);
  EXPECT_GT(r.capU1Voxels, 0u);
  EXPECT_GT(std::abs(r.axis[0][0]), 0.99);  // principal axis = x
  EXPECT_GT(std::abs(r.axis[1][1]), 0.99);  // second = y
  EXPECT_LT(r.uResidual, 1e-6);

  Samples s = samples(f);
  EXPECT_GE(std::abs(spearman(s.u, s.x)), 0.95);
  EXPECT_GE(std::abs(spearman(s.v, s.y)), 0.95);
  // u along the box (a uniform bar): close to linear in x after arc-length re-parameterisation.
  double uErr = 0;
  double xmin = *std::min_element(s.x.begin(), s.x.end()), xmax = *std::max_element(s.x.begin(), s.x.end());
  for (std::size_t n = 0; n < s.u.size(); ++n) {
    double lin = (s.x[n] - xmin) / (xmax - xmin);
    uErr = std::max(uErr, std::min(std::abs(s.u[n] - lin), std::abs(s.u[n] - (1 - lin))));
  }
  EXPECT_LT(uErr, 0.06);

  // tau: 0 on the mid-plane, 1 on the faces, and |z|-proportional in the central region
  // (away from the edges, where the medial surface is the plane z = 0).
  const double zFace = half[2] - 0.5 * spacing[2];  // boundary voxel centres
  std::vector<double> midTau, faceTau, err;
  for (std::size_t n = 0; n < s.tau.size(); ++n) {
    if (std::abs(s.x[n]) > half[0] - 10 || std::abs(s.y[n]) > half[1] - 8) continue;
    double az = std::abs(s.z[n]);
    if (az <= 0.5 * spacing[2] + 1e-9) midTau.push_back(s.tau[n]);
    if (az >= zFace - 1e-9) faceTau.push_back(s.tau[n]);
    double zRidge = std::fmod(std::round(half[2] * 2 / spacing[2]), 2.0) == 0 ? 0.5 * spacing[2] : 0.0;
    double expected = std::clamp((az - zRidge) / (zFace - zRidge), 0.0, 1.0);
    err.push_back(std::abs(s.tau[n] - expected));
  }
  ASSERT_FALSE(midTau.empty());
  ASSERT_FALSE(faceTau.empty());
  EXPECT_LE(*std::max_element(midTau.begin(), midTau.end()), 0.05);
  EXPECT_GE(*std::min_element(faceTau.begin(), faceTau.end()), 0.95);
  EXPECT_LE(*std::max_element(err.begin(), err.end()), 0.02);
  // du along the long axis.
  EXPECT_GE(medianAlongAxis(f, Vec3::UnitX()), 0.95);
}

TEST(LabelCoords, BoxIsotropic) { checkBox(Vec3(1, 1, 1)); }
TEST(LabelCoords, BoxAnisotropicSlices) { checkBox(Vec3(0.8, 0.8, 2.0)); }

TEST(LabelCoords, EllipsoidMatchesAnalyticDepthNearCentre) {
  const double a = 40, b = 25, c = 15;
  Grid g = centredGrid({86, 56, 36}, Vec3(1, 1, 1));
  MaskVolume m = makeMask(g, [&](const Vec3& p) {
    return p[0] * p[0] / (a * a) + p[1] * p[1] / (b * b) + p[2] * p[2] / (c * c) <= 1.0;
  });
  LabelCoordsResult r = labelMapCoordinates(m);
  EXPECT_GE(r.coverage, 0.995);
  EXPECT_EQ(r.fallbackVoxels, 0u);
  EXPECT_LE(r.tauMin, 0.05);
  EXPECT_GE(r.tauMax, 0.95);
  Samples s = samples(r.field);
  EXPECT_GE(std::abs(spearman(s.u, s.x)), 0.95);
  EXPECT_GE(std::abs(spearman(s.v, s.y)), 0.95);
  // Near the centre the medial sheet is the plane z = 0 and the boundary is at
  // zb = c sqrt(1 - x^2/a^2 - y^2/b^2): tau ~ |z| / (zb - 0.5) (voxel-centre normalisation).
  std::vector<double> err;
  for (std::size_t n = 0; n < s.tau.size(); ++n) {
    if (std::abs(s.x[n]) > a / 3 || std::abs(s.y[n]) > b / 3) continue;
    double zb = c * std::sqrt(1 - s.x[n] * s.x[n] / (a * a) - s.y[n] * s.y[n] / (b * b));
    err.push_back(std::abs(s.tau[n] - std::min(1.0, std::abs(s.z[n]) / (zb - 0.5))));
  }
  ASSERT_GT(err.size(), 100u);
  EXPECT_LE(median(err), 0.03);
  EXPECT_GE(medianAlongAxis(r.field, Vec3::UnitX()), 0.9);
}

TEST(LabelCoords, CurvedTubeFollowsCentreline) {
  // A quarter torus (centreline radius 40 mm, tube radius 6 mm) in the xy-plane: u must
  // follow the arc (the angle), not the straight principal axis.
  const double R = 40, rt = 6;
  Grid g = centredGrid({110, 110, 20}, Vec3(1, 1, 1));
  g.origin += Vec3(20, 20, 0);
  MaskVolume m = makeMask(g, [&](const Vec3& p) {
    if (p[0] < 0 || p[1] < 0) return false;
    double q = std::hypot(p[0], p[1]) - R;
    return q * q + p[2] * p[2] <= rt * rt;
  });
  LabelCoordsResult r = labelMapCoordinates(m);
  EXPECT_EQ(r.coverage, 1.0);
  Samples s = samples(r.field);
  std::vector<double> angle(s.x.size());
  for (std::size_t n = 0; n < angle.size(); ++n) angle[n] = std::atan2(s.y[n], s.x[n]);
  EXPECT_GE(std::abs(spearman(s.u, angle)), 0.98);
  // Arc-length parameterisation: u ~ angle / (pi/2) (or its reverse) within a few percent.
  double e1 = 0, e2 = 0;
  for (std::size_t n = 0; n < angle.size(); ++n) {
    double t = angle[n] / (M_PI / 2);
    e1 += std::abs(s.u[n] - t);
    e2 += std::abs(s.u[n] - (1 - t));
  }
  EXPECT_LE(std::min(e1, e2) / angle.size(), 0.03);
}

TEST(LabelCoords, SeveralComponentsAndFallback) {
  Grid g = centredGrid({90, 30, 20}, Vec3(1, 1, 1));
  MaskVolume m = makeMask(g, [&](const Vec3& p) {
    bool boxA = p[0] > -40 && p[0] < -5 && std::abs(p[1]) < 8 && std::abs(p[2]) < 5;
    bool boxB = p[0] > 5 && p[0] < 40 && std::abs(p[1]) < 8 && std::abs(p[2]) < 5;
    return boxA || boxB;
  });
  m.at(45, 2, 2) = 1;  // an isolated voxel pair far from both boxes
  m.at(45, 2, 3) = 1;
  LabelCoordsResult r = labelMapCoordinates(m);
  EXPECT_EQ(r.components, 3);
  EXPECT_EQ(r.solvedComponents, 2);
  EXPECT_EQ(r.fallbackVoxels, 2u);
  EXPECT_EQ(r.coverage, 1.0);
  Samples s = samples(r.field);
  EXPECT_GE(std::abs(spearman(s.u, s.x)), 0.95);  // both boxes placed on the common axis
  // Each box spans its own, disjoint part of u.
  double loA = 1, hiA = 0, loB = 1, hiB = 0;
  for (std::size_t n = 0; n < s.x.size(); ++n) {
    if (s.x[n] > 42) continue;  // the fallback pair
    double& lo = s.x[n] < 0 ? loA : loB;
    double& hi = s.x[n] < 0 ? hiA : hiB;
    lo = std::min(lo, s.u[n]);
    hi = std::max(hi, s.u[n]);
  }
  EXPECT_TRUE(hiA < loB || hiB < loA) << "A [" << loA << ", " << hiA << "] B [" << loB << ", " << hiB << "]";
}

TEST(LabelCoords, ArcLengthMakesUUniformOnAnUnevenBar) {
  // A bar whose cross-section is 8 x 8 mm for x < 0 and 24 x 24 mm for x > 0: by flux
  // conservation the raw Laplace u changes about 9 times faster in the thin half;
  // re-parameterised by arc length it is linear in x again.
  Grid g = centredGrid({90, 30, 30}, Vec3(1, 1, 1));
  MaskVolume m = makeMask(g, [&](const Vec3& p) {
    double hw = p[0] < 0 ? 4 : 12;
    return std::abs(p[0]) < 40 && std::abs(p[1]) < hw && std::abs(p[2]) < hw;
  });
  auto worstLinearError = [&](bool arc) {
    LabelCoordsOptions o;
    o.arcLengthU = arc;
    Samples s = samples(labelMapCoordinates(m, o).field);
    double xmin = *std::min_element(s.x.begin(), s.x.end()), xmax = *std::max_element(s.x.begin(), s.x.end());
    double e0 = 0, e1 = 0;
    for (std::size_t n = 0; n < s.u.size(); ++n) {
      double lin = (s.x[n] - xmin) / (xmax - xmin);
      e0 += std::abs(s.u[n] - lin);
      e1 += std::abs(s.u[n] - (1 - lin));
    }
    return std::min(e0, e1) / s.u.size();
  };
  const double raw = worstLinearError(false), arc = worstLinearError(true);
  EXPECT_GT(raw, 0.1);
  EXPECT_LT(arc, 0.04);
}

TEST(LabelCoords, GridEdgeIsOpenByDefault) {
  // A slab cut by both x-ends of the grid (a muscle cut by the field of view).
  Grid g = centredGrid({40, 24, 14}, Vec3(1, 1, 1));
  MaskVolume m = makeMask(g, [&](const Vec3& p) { return std::abs(p[1]) < 9 && std::abs(p[2]) < 5; });
  auto endTau = [&](bool edgeIsBoundary) {
    LabelCoordsOptions o;
    o.gridEdgeIsBoundary = edgeIsBoundary;
    LabelCoordsResult r = labelMapCoordinates(m, o);
    EXPECT_EQ(r.gridEdgeUsedAsBoundary, edgeIsBoundary);
    EXPECT_EQ(r.coverage, 1.0);
    // tau at the centre of the end face and of the middle slice (mid-plane: z = +-0.5)
    return std::make_pair(r.field.x2u.at(0, 12, 6)[2], r.field.x2u.at(20, 12, 6)[2]);
  };
  auto [openEnd, openMid] = endTau(false);
  EXPECT_LE(openEnd, 0.05);  // the cut face continues the interior
  EXPECT_LE(openMid, 0.05);
  auto [closedEnd, closedMid] = endTau(true);
  EXPECT_GE(closedEnd, 0.95);  // the cut face is boundary
  EXPECT_LE(closedMid, 0.05);
}

TEST(LabelCoords, FullGridUsesItsEdgeAsBoundary) {
  Grid g;
  g.size = {20, 10, 6};
  LabelCoordsResult r = labelMapCoordinates(MaskVolume(g, 1));
  EXPECT_TRUE(r.gridEdgeUsedAsBoundary);
  EXPECT_EQ(r.coverage, 1.0);
  EXPECT_LE(r.tauMin, 0.05);
  EXPECT_GE(r.tauMax, 0.95);
}

TEST(LabelCoords, ProgressCanCancel) {
  Grid g = centredGrid({30, 12, 12}, Vec3(1, 1, 1));
  MaskVolume m = makeMask(g, [&](const Vec3& p) { return std::abs(p[0]) < 12 && p.tail<2>().norm() < 5; });
  int calls = 0;
  Progress stop([&](std::string_view, double) { return ++calls < 3; });
  EXPECT_THROW(labelMapCoordinates(m, {}, stop), Cancelled);
  double last = -1;
  bool monotone = true;
  Progress watch([&](std::string_view, double f) {
    monotone = monotone && f >= last;
    last = f;
    return true;
  });
  labelMapCoordinates(m, {}, watch);
  EXPECT_TRUE(monotone);
  EXPECT_EQ(last, 1.0);
}

// ---------------------------------------------------------------- TotalSegmentator

const std::filesystem::path kSeg = testutil::sharedData("totalsegmentator/example_seg.nii.gz");

struct RealCase {
  int label;
  const char* name;
  bool muscle;  // assert that du follows the principal axis
};

class TotalSegmentator : public ::testing::TestWithParam<RealCase> {};

TEST_P(TotalSegmentator, DoneWhenCriteria) {
  if (kSeg.empty()) GTEST_SKIP() << "../shared/data/totalsegmentator/example_seg.nii.gz is absent";
  static const Volume<std::int32_t> labels = readImage<std::int32_t>(kSeg);
  const RealCase c = GetParam();
  MaskVolume m = selectLabel(labels, c.label, kSeg.string());
  LabelCoordsResult r = labelMapCoordinates(m);
  const double along = medianFrameAlongAxis(r.field, r.axis[0]);
  const double alongRaw = medianAlongAxis(r.field, r.axis[0]);
  const double alongZ = medianFrameAlongAxis(r.field, Vec3::UnitZ());
  std::printf("[ label %d %s ] voxels %zu components %d coverage %.4f fallback %zu tau [%.3f, %.3f] "
              "ridge %zu thin %zu caps u %zu/%zu v %zu/%zu cg u %d (%.1e) v %d (%.1e) extent %.0f/%.0f/%.0f mm "
              "median|du.axis| frames %.3f raw grad %.3f median|du.z| %.3f axis (%.2f %.2f %.2f)\n",
              c.label, c.name, r.maskVoxels, r.components, r.coverage, r.fallbackVoxels, r.tauMin, r.tauMax,
              r.ridgeVoxels, r.thinVoxels, r.capU0Voxels, r.capU1Voxels, r.capV0Voxels, r.capV1Voxels,
              r.uIterations, r.uResidual, r.vIterations, r.vResidual, r.extentMm[0], r.extentMm[1], r.extentMm[2],
              along, alongRaw, alongZ, r.axis[0][0], r.axis[0][1], r.axis[0][2]);
  EXPECT_GE(r.coverage, 0.995);
  EXPECT_LE(r.tauMin, 0.05);
  EXPECT_GE(r.tauMax, 0.95);
  EXPECT_TRUE(sameGrid(r.field.x2u.grid, labels.grid));
  if (c.muscle) {
    EXPECT_GE(along, 0.9);
    // Sanity on a muscle only ~5-9 voxels thick in-plane and cut by the scan at both
    // ends: u runs cranio-caudally, v medio-laterally, tau has a real interior, and the
    // cut faces (open grid edges) are not boundary.
    Samples s = samples(r.field);
    EXPECT_GE(std::abs(spearman(s.u, s.z)), 0.95);
    EXPECT_GE(std::abs(spearman(s.v, s.x)), 0.9);
    const double inner = std::count_if(s.tau.begin(), s.tau.end(), [](double t) { return t < 0.5; }) /
                         static_cast<double>(s.tau.size());
    EXPECT_GT(inner, 0.1);
    EXPECT_LT(inner, 0.9);
    const double zCut = labels.grid.indexToWorld(0, 0, 0)[2];
    double endMin = 1;
    for (std::size_t n = 0; n < s.z.size(); ++n)
      if (std::abs(s.z[n] - zCut) < 1e-3) endMin = std::min(endMin, s.tau[n]);
    EXPECT_LE(endMin, 0.1);
    std::printf("[ label %d ] Spearman(u, z) %.3f Spearman(v, x) %.3f fraction tau < 0.5: %.2f\n", c.label,
                spearman(s.u, s.z), spearman(s.v, s.x), inner);
  }
}

INSTANTIATE_TEST_SUITE_P(Labels, TotalSegmentator,
                         ::testing::Values(RealCase{86, "autochthon_left", true},
                                           RealCase{87, "autochthon_right", true}, RealCase{5, "liver", false},
                                           RealCase{31, "vertebrae_L1", false},
                                           RealCase{79, "spinal_cord", false}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace anatex
