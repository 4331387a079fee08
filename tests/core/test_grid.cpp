#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "anatex/core/grid.h"
#include "anatex/core/random.h"

using namespace anatex;

TEST(Grid, IndexWorldRoundTripWithRotatedDirection) {
  Grid g;
  g.size = {10, 20, 30};
  g.origin = Vec3(-5, 7, 11);
  g.spacing = Vec3(0.5, 1.5, 3.0);
  g.direction = Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  Vec3 ijk(3.25, 17.5, 2.0);
  Vec3 w = g.indexToWorld(ijk);
  EXPECT_LT((g.worldToIndex(w) - ijk).norm(), 1e-12);
  // the first voxel sits at the origin
  EXPECT_LT((g.indexToWorld(0, 0, 0) - g.origin).norm(), 1e-12);
  // one step along i moves spacing[0] mm along the first direction column
  EXPECT_NEAR((g.indexToWorld(1, 0, 0) - g.origin).norm(), 0.5, 1e-12);
}

TEST(Grid, LinearIndexIsIFastest) {
  Grid g;
  g.size = {4, 5, 6};
  EXPECT_EQ(g.linear(1, 0, 0), 1u);
  EXPECT_EQ(g.linear(0, 1, 0), 4u);
  EXPECT_EQ(g.linear(0, 0, 1), 20u);
  auto ijk = g.unlinear(g.linear(3, 2, 5));
  EXPECT_EQ(ijk, (Index3{3, 2, 5}));
}

TEST(Grid, LpsRasConversionIsAnInvolutionThatFlipsXY) {
  Vec3 p(1, -2, 3);
  EXPECT_EQ(lpsToRas(p), Vec3(-1, 2, 3));
  EXPECT_EQ(rasToLps(lpsToRas(p)), p);
}

TEST(Grid, CoveringContainsTheBox) {
  Grid g = Grid::covering(Vec3(-10, -5, -2), Vec3(10, 5, 2), 1.0);
  EXPECT_EQ(g.size, (Index3{21, 11, 5}));
  EXPECT_NEAR(g.indexToWorld(0, 0, 0)[0], -10, 1e-12);
  EXPECT_NEAR(g.indexToWorld(20, 10, 4)[2], 2, 1e-12);
}

TEST(Grid, SameGridDetectsEachDifference) {
  Grid a;
  a.size = {3, 3, 3};
  Grid b = a;
  EXPECT_TRUE(sameGrid(a, b));
  b.origin[1] += 0.1;
  EXPECT_FALSE(sameGrid(a, b));
  b = a;
  b.size[2] = 4;
  EXPECT_FALSE(sameGrid(a, b));
  b = a;
  b.direction(0, 0) = -1;
  EXPECT_FALSE(sameGrid(a, b));
}

TEST(Random, CounterBasedDrawsArePureFunctionsOfTheirKeys) {
  EXPECT_EQ(hashKeys(7, 1, 2, 3), hashKeys(7, 1, 2, 3));
  EXPECT_NE(hashKeys(7, 1, 2, 3), hashKeys(7, 1, 3, 2));
  EXPECT_NE(hashKeys(7, 1, 2, 3), hashKeys(8, 1, 2, 3));
  double mean = 0;
  for (int i = 0; i < 10000; ++i) mean += uniform01(42, i);
  EXPECT_NEAR(mean / 10000, 0.5, 0.02);
}
