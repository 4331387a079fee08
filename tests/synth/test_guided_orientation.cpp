// Guided synthesis follows an oblique frame (issue 4): fibres along du.
#include <gtest/gtest.h>

#include <cmath>

#include "anatex/synth/exemplars.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/guided_metrics.h"

using namespace anatex;

namespace {
double fibreError(const Vec3& du, const Vec3& dv, synth::Orient orient, int thin = 0) {
  Grid g;
  g.size = {40, 40, 40};
  CoordinateField f;
  f.x2u = Volume<Vec3f>(g, Vec3f{0.5f, 0.5f, 0.5f});
  f.mask = MaskVolume(g, 0);
  f.part = MaskVolume(g, PartLabelMap);
  for (int k = 6; k < 34; ++k)
    for (int j = 6; j < 34; ++j)
      for (int i = 6; i < 34; ++i) {
        Vec3 p(i - 20, j - 20, k - 20);
        if (thin == 0 || std::abs(p.dot(du.cross(dv))) < thin) f.mask.at(i, j, k) = 1;
      }
  Frames fr;
  Vec3 dt = du.cross(dv);
  fr.du = Volume<Vec3f>(g, toVec3f(du));
  fr.dv = Volume<Vec3f>(g, toVec3f(dv));
  fr.dtau = Volume<Vec3f>(g, toVec3f(dt));
  synth::GuidedMaterial mat;
  mat.along = synth::stripeExemplar(64, 8, {220, 220, 220}, 1);
  mat.across = synth::blobExemplar(64, 8, {220, 220, 220}, 2);
  synth::GuidedOptions go;
  go.orient = orient;
  go.synth.exemplarSize = 64;
  synth::GuidedResult r = synth::synthesizeGuided(f, fr, nullptr, mat, go);
  return synth::orientationError(r.texture, f.mask, fr.du, fr.dv).medianDegrees;
}
}  // namespace

TEST(GuidedOrientation, FibresFollowAnObliqueFrame) {
  const double s = std::sqrt(0.5);
  Vec3 du(s, s, 0), dv(-s, s, 0);
  double full = fibreError(du, dv, synth::Orient::Full);
  double none = fibreError(du, dv, synth::Orient::None);
  std::printf("oblique frame: full %.1f deg, none %.1f deg\n", full, none);
  EXPECT_LT(full, 15.0);
  EXPECT_GT(none, 30.0);
}

TEST(GuidedOrientation, FibresFollowAFrameOutOfThePlanes) {
  Vec3 du = Vec3(1, 1, 1).normalized(), dv = Vec3(-1, 1, 0).normalized();
  double full = fibreError(du, dv, synth::Orient::Full);
  double thin = fibreError(du, dv, synth::Orient::Full, 5);
  double duOnly = fibreError(du, dv, synth::Orient::Du);
  std::printf("3-D oblique frame: full %.1f deg, du %.1f deg; in a 10-voxel slab %.1f deg\n", full, duOnly, thin);
  EXPECT_LT(full, 15.0);
}
