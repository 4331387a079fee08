// Phantoms: the analytic oracle, the shapes' geometry and the CT.
#include <gtest/gtest.h>

#include <cmath>

#include "anatex/core/parallel.h"
#include "anatex/phantom/ellipsoid.h"
#include "anatex/phantom/phantoms.h"

using namespace anatex;

TEST(EllipsoidOracle, ForwardAndInverseAgree) {
  const EllipsoidAxes ax{40, 25, 15};
  for (double xm : {-30.0, -10.0, 0.0, 12.0, 33.0})
    for (double ym : {-15.0, 0.0, 7.0})
      for (double tau : {0.0, 0.3, 0.8, 1.0})
        for (int side : {0, 1}) {
          double q = xm * xm / (ax.ma() * ax.ma()) + ym * ym / (ax.mb() * ax.mb());
          if (q >= 0.98) continue;
          Vec3 x = Vec3(xm, ym, 0) + tau * ellipsoidSpoke(ax, xm, ym, side);
          EllipsoidCoords c = ellipsoidInverse(ax, x);
          EXPECT_NEAR(c.tau, tau, 1e-9);
          EXPECT_NEAR(c.xm, xm, 1e-7);
          EXPECT_NEAR(c.ym, ym, 1e-7);
          if (tau > 0) EXPECT_EQ(c.side, side);
        }
}

TEST(EllipsoidOracle, SpokeTipsLieOnTheSurfaceAlongItsNormal) {
  const EllipsoidAxes ax{40, 25, 15};
  for (double xm : {-20.0, 5.0, 30.0})
    for (double ym : {-10.0, 3.0}) {
      if (xm * xm / (ax.ma() * ax.ma()) + ym * ym / (ax.mb() * ax.mb()) >= 1) continue;  // off the sheet
      Vec3 S = ellipsoidSpoke(ax, xm, ym, 0);
      Vec3 tip = Vec3(xm, ym, 0) + S;
      double F = tip[0] * tip[0] / (ax.a * ax.a) + tip[1] * tip[1] / (ax.b * ax.b) + tip[2] * tip[2] / (ax.c * ax.c);
      EXPECT_NEAR(F, 1.0, 1e-12);
      Vec3 n(tip[0] / (ax.a * ax.a), tip[1] / (ax.b * ax.b), tip[2] / (ax.c * ax.c));
      EXPECT_NEAR(std::abs(n.normalized().dot(S.normalized())), 1.0, 1e-12);
    }
}

TEST(EllipsoidOracle, AxesAreValidated) {
  EllipsoidAxes bad{20, 25, 15};
  try {
    bad.validate("--axes");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--axes"), std::string::npos);
  }
  EXPECT_THROW((EllipsoidAxes{30, 15, 15}.validate()), Error);  // b == c: no medial sheet
}

TEST(Phantoms, EllipsoidLabelIsTheAnalyticInterior) {
  PhantomOptions o;
  o.axes = {40, 25, 15};
  o.spacing = 2.0;
  Phantom P = makePhantom(o);
  std::size_t inside = 0;
  for (auto v : P.label.data) inside += v;
  double expected = 4.0 / 3.0 * M_PI * 40 * 25 * 15 / 8.0;  // voxels of 2 mm
  EXPECT_NEAR(static_cast<double>(inside), expected, 0.03 * expected);
  // centred at the world origin
  Vec3 c = Vec3::Zero();
  for (std::size_t n = 0; n < P.label.size(); ++n)
    if (P.label[n]) {
      auto [i, j, k] = P.label.grid.unlinear(n);
      c += P.label.grid.indexToWorld(i, j, k);
    }
  c /= static_cast<double>(inside);
  EXPECT_LT(c.norm(), 0.5);
}

TEST(Phantoms, ShapesHavePlausibleSizesAndTissue) {
  struct Expect {
    const char* shape;
    double minVol, maxVol;  // mm^3
    int minHU, maxHU;       // median CT inside the label
  };
  for (const Expect& e : {Expect{"scm", 8e3, 4e4, 40, 80}, Expect{"mandible", 2e4, 8e4, 200, 1400},
                          Expect{"thyroid", 5e3, 3e4, 70, 110}}) {
    PhantomOptions o;
    o.shape = e.shape;
    Phantom P = makePhantom(o);
    std::size_t inside = 0;
    std::vector<int> hu;
    for (std::size_t n = 0; n < P.label.size(); ++n)
      if (P.label[n]) {
        ++inside;
        hu.push_back(P.ct[n]);
      }
    double vol = static_cast<double>(inside);  // 1 mm voxels
    EXPECT_GT(vol, e.minVol) << e.shape;
    EXPECT_LT(vol, e.maxVol) << e.shape;
    std::nth_element(hu.begin(), hu.begin() + hu.size() / 2, hu.end());
    EXPECT_GE(hu[hu.size() / 2], e.minHU) << e.shape;
    EXPECT_LE(hu[hu.size() / 2], e.maxHU) << e.shape;
    // air at the grid corner, soft tissue around the structure
    EXPECT_LT(P.ct[0], -900) << e.shape;
  }
}

TEST(Phantoms, SameSeedSameCtAnyThreadCount) {
  PhantomOptions o;
  o.shape = "thyroid";
  o.seed = 9;
  setThreadCount(1);
  Phantom a = makePhantom(o);
  setThreadCount(2);
  Phantom b = makePhantom(o);
  o.seed = 10;
  Phantom c = makePhantom(o);
  setThreadCount(0);
  EXPECT_EQ(a.ct.data, b.ct.data);
  EXPECT_EQ(a.label.data, b.label.data);
  EXPECT_NE(a.ct.data, c.ct.data) << "the seed drives the CT noise";
}

TEST(Phantoms, UnknownShapeAndBadSpacingAreRefused) {
  PhantomOptions o;
  o.shape = "liver";
  EXPECT_THROW(o.validate(), Error);
  o.shape = "scm";
  o.spacing = 0;
  try {
    o.validate();
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--spacing"), std::string::npos);
  }
}
