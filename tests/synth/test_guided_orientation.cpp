// Guided synthesis follows the model frame (issue 4): fibres of a stripe exemplar run
// along du, for in-plane and 3-D oblique frames, in a box and in a thin tube whose
// frames (as from coords/frames.h) are zero outside the structure.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "anatex/core/error.h"
#include "anatex/phantom/phantoms.h"
#include "anatex/synth/exemplars.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/guided_metrics.h"

using namespace anatex;

namespace {
// tubeHalf > 0: the mask is the tube |p.dtau| < tubeHalf/2, |p.dv| < tubeHalf along du.
// ribbons: the across exemplar is oriented (flattened bundles long along its image x)
// instead of round blobs, and the sheet planes (du, e_v) see the bundles' length.
synth::FrameOrientation frameError(const Vec3& du, const Vec3& dv, synth::Orient orient, double tubeHalf = 0,
                                   bool ribbons = false, std::uint64_t seed = 1) {
  Grid g;
  g.size = {40, 40, 40};
  CoordinateField f;
  f.x2u = Volume<Vec3f>(g, kUndefinedCoords);
  f.mask = MaskVolume(g, 0);
  f.part = MaskVolume(g, PartLabelMap);
  Frames fr;
  fr.du = Volume<Vec3f>(g, Vec3f{0, 0, 0});
  fr.dv = Volume<Vec3f>(g, Vec3f{0, 0, 0});
  fr.dtau = Volume<Vec3f>(g, Vec3f{0, 0, 0});
  const Vec3 dt = du.cross(dv);
  for (int k = 4; k < 36; ++k)
    for (int j = 4; j < 36; ++j)
      for (int i = 4; i < 36; ++i) {
        Vec3 p(i - 20, j - 20, k - 20);
        bool in = tubeHalf <= 0 || (std::abs(p.dot(dt)) < tubeHalf / 2 && std::abs(p.dot(dv)) < tubeHalf);
        if (!in) continue;
        std::size_t n = g.linear(i, j, k);
        f.mask[n] = 1;
        // model coordinates whose gradients are the frame (v across, tau through)
        f.x2u[n] = {static_cast<float>(0.5 + p.dot(du) / 80), static_cast<float>(0.5 + p.dot(dv) / 80),
                    static_cast<float>(std::min(1.0, std::abs(p.dot(dt)) / 10))};
        fr.du[n] = toVec3f(du);
        fr.dv[n] = toVec3f(dv);
        fr.dtau[n] = toVec3f(dt);
      }
  synth::GuidedMaterial mat;
  mat.along = synth::stripeExemplar(64, 8, {220, 220, 220}, 1);
  mat.across = ribbons ? synth::ribbonExemplar(64, 6, 3, {220, 220, 220}, 2)
                       : synth::blobExemplar(64, 8, {220, 220, 220}, 2);
  // the ribbons' profile along e_v: their length, 3 x 6 px
  if (ribbons) mat.sheet = synth::stripeExemplar(64, 18, {220, 220, 220}, 3);
  synth::GuidedOptions go;
  go.orient = orient;
  go.synth.exemplarSize = 64;
  go.synth.seed = seed;
  synth::GuidedResult r = synth::synthesizeGuided(f, fr, nullptr, mat, go);
  return synth::frameOrientation(r.texture, f.mask, fr.du, fr.dv);
}
double fibreError(const Vec3& du, const Vec3& dv, synth::Orient orient, double tubeHalf = 0, std::uint64_t seed = 1) {
  return frameError(du, dv, orient, tubeHalf, false, seed).fibre.medianDegrees;
}
}  // namespace

TEST(GuidedOrientation, FibresFollowAnInPlaneObliqueFrame) {
  const double s = std::sqrt(0.5);
  Vec3 du(s, s, 0), dv(-s, s, 0);
  double full = fibreError(du, dv, synth::Orient::Full);
  double none = fibreError(du, dv, synth::Orient::None);
  std::printf("in-plane oblique frame: full %.1f deg, none %.1f deg\n", full, none);
  EXPECT_LT(full, 15.0);
  EXPECT_GT(none, 30.0);
}

TEST(GuidedOrientation, FibresFollowAThinObliqueTube) {
  // the margin the engine synthesises around the tube has no frame of its own: it must
  // take the tube's, or thin tilted structures lose their orientation. A tube 3 voxels
  // thick varies with the seed (seeds 1-9: full 3.4-11.1 degrees, none 48-57), so the
  // figures are medians over three seeds.
  Vec3 du = Vec3(1, 1, 1).normalized(), dv = Vec3(-1, 1, 0).normalized();
  std::vector<double> full, none;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    full.push_back(fibreError(du, dv, synth::Orient::Full, 6, seed));
    none.push_back(fibreError(du, dv, synth::Orient::None, 6, seed));
    std::printf("thin 3-D oblique tube, seed %d: full %.1f deg, none %.1f deg\n", static_cast<int>(seed), full.back(),
                none.back());
  }
  std::sort(full.begin(), full.end());
  std::sort(none.begin(), none.end());
  EXPECT_LT(full[1], 15.0);
  EXPECT_LT(full[1], 0.5 * none[1]);
  EXPECT_GT(none[1], 30.0);
}

// What `full` adds to `du` (paper fig. 6a): the roll about du. With an oriented
// cross-section (ribbons long along e_v = dv), `full` lays the ribbons along dv, while
// `du`'s smallest rotation from the grid's x axis leaves them at an arbitrary roll: here
// about 75 degrees from dv (du = (1, 1, 1)/sqrt 3 takes the grid's y axis to
// (-0.58, 0.79, -0.21)). Both set the fibres along du.
TEST(GuidedOrientation, FullAlsoOrientsTheCrossSectionAndDuDoesNot) {
  const Vec3 du = Vec3(1, 1, 1).normalized(), dv = Vec3(-1, 0, 1).normalized();
  const synth::FrameOrientation full = frameError(du, dv, synth::Orient::Full, 0, true);
  const synth::FrameOrientation onlyDu = frameError(du, dv, synth::Orient::Du, 0, true);
  std::printf("oblique frame, ribbons across: median fibre / cross-section error: full %.1f / %.1f deg, du %.1f / %.1f "
              "deg\n",
              full.fibre.medianDegrees, full.cross.medianDegrees, onlyDu.fibre.medianDegrees, onlyDu.cross.medianDegrees);
  EXPECT_LT(full.fibre.medianDegrees, 20.0);
  EXPECT_LT(onlyDu.fibre.medianDegrees, 15.0);
  EXPECT_LT(full.cross.medianDegrees, 25.0);
  EXPECT_GT(onlyDu.cross.medianDegrees, 45.0);
  EXPECT_LT(full.cross.medianDegrees, onlyDu.cross.medianDegrees - 30.0);
}

// --across-weight (GuidedOptions::acrossWeight): with the default solver each voxel copies
// one proposal, and cross-section windows (one voxel thick along du) that win voxels
// leave dashes across the fibres. A lower weight lets the along planes carry the fibres:
// the luminance changes less along du (continuity), at the cost of the cross-section's
// likeness to `across` (docs/synthesis.md, "Cross-section weight").
TEST(GuidedOrientation, LowerCrossSectionWeightMakesFibresContinuous) {
  const ModelCoordinates mc = phantomCoordinates(scmInstance(1.0, 1.0, 1.0));
  synth::GuidedMaterial mat;
  mat.along = synth::stripeExemplar(64, 6, {220, 220, 220}, 1);
  mat.across = synth::blobExemplar(64, 8, {220, 220, 220}, 2);
  auto run = [&](double w) {
    synth::GuidedOptions go;
    go.synth.exemplarSize = 64;
    go.acrossWeight = w;
    const synth::GuidedResult r = synth::synthesizeGuided(mc.field, mc.frames, nullptr, mat, go);
    return synth::frameOrientation(r.texture, mc.field.mask, mc.frames.du, mc.frames.dv);
  };
  const synth::FrameOrientation equal = run(1.0), low = run(0.5);
  std::printf("scm 1 mm: along / across change, fibre error: weight 1: %.1f / %.1f, %.1f deg; weight 0.5: %.1f / "
              "%.1f, %.1f deg\n",
              equal.alongDifference, equal.acrossDifference, equal.fibre.medianDegrees, low.alongDifference,
              low.acrossDifference, low.fibre.medianDegrees);
  EXPECT_LT(low.alongDifference, 0.8 * equal.alongDifference);
  EXPECT_LT(low.alongDifference / low.acrossDifference, equal.alongDifference / equal.acrossDifference);
  EXPECT_LT(low.fibre.medianDegrees, 10.0);
  synth::GuidedOptions bad;
  bad.acrossWeight = 1.5;
  EXPECT_THROW(bad.validate(), anatex::Error);
}
