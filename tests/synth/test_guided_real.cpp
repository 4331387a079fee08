// Guided synthesis on real data (issue 4 done-when item): on the autochthon muscles of the
// TotalSegmentator example (../shared/data/totalsegmentator/, labels 86 and 87), with
// label-map coordinates, the fibres of a stripe exemplar follow the muscle: median
// orientation error (synth/guided_metrics.h) at most 15 degrees with --orient full, and
// clearly worse with --orient none (the exemplar's fibres then run along the grid's x
// axis, across the cranio-caudal muscle).
//
// The label map is a 3 mm CT's: per slice the muscles are only 9-16 voxels deep
// (antero-posterior) and 18-29 wide, and at the engine's coarsest pyramid level (12 mm
// voxels) the 8-tap neighbourhoods have almost no room. On that grid full mode usually meets the bound (median 2-11 degrees) but, with
// some seeds, a part of the right muscle locks into fibres across it (seeds 1-10: 2 above
// 15 degrees, 28.5 and 30.8, with stripe period 5; 1, 16.6, with period 6). So the label
// is first resampled to 1.5 mm (coords/label_coords.h resampleLabel), as a user making a
// texture finer than the CT would: there full mode stays at or below 9.5 degrees for
// every seed 1-10 at periods 5 and 6, on both muscles. bench/bench_guided_label.cpp
// measures both grids (its default exemplars are the ones used here).

#include <gtest/gtest.h>

#include "test_util.h"

#include <cstdio>

#include "anatex/coords/model_coordinates.h"
#include "anatex/core/system.h"
#include "anatex/io/image_io.h"
#include "anatex/render/scene_file.h"
#include "anatex/synth/exemplars.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/guided_metrics.h"

using namespace anatex;

namespace {

struct Muscle {
  int label;
  const char* name;
};

class GuidedRealMuscle : public ::testing::TestWithParam<Muscle> {};

TEST_P(GuidedRealMuscle, FibresFollowTheAutochthonMuscle) {
  const std::filesystem::path seg = testutil::sharedData("totalsegmentator/example_seg.nii.gz");
  if (seg.empty()) GTEST_SKIP() << "../shared/data/totalsegmentator/example_seg.nii.gz is absent";
  static const Volume<std::int32_t> labels = readImage<std::int32_t>(seg);
  const Muscle m = GetParam();
  Stopwatch sw;
  // as `anatex run` crops a label structure (bounding box + 6 mm), then 1.5 mm voxels
  const MaskVolume mask = resampleLabel(cropLabel(labels, m.label, 6.0, seg.string()), 1.5);
  const ModelCoordinates mc = coordinatesFromLabel(mask);
  const double coordSeconds = sw.seconds();

  const synth::GuidedMaterial mat = synth::referenceFibres();  // fibres along image x, bundles across
  auto error = [&](synth::Orient orient, double& seconds) {
    synth::GuidedOptions go;
    go.orient = orient;
    go.synth.exemplarSize = 64;
    Stopwatch t;
    const synth::GuidedResult r = synth::synthesizeGuided(mc.field, mc.frames, nullptr, mat, go);
    seconds = t.seconds();
    return synth::orientationError(r.texture, mc.field.mask, mc.frames.du, mc.frames.dv);
  };
  double tFull = 0, tNone = 0;
  const synth::OrientationFigures full = error(synth::Orient::Full, tFull);
  const synth::OrientationFigures none = error(synth::Orient::None, tNone);
  std::size_t voxels = 0;
  for (auto v : mc.field.mask.data) voxels += v != 0;
  std::printf("[ %s (label %d) ] %zu voxels at 1.5 mm (%zu in the metric), coordinates %.1f s; "
              "full %.1f deg (p25 %.1f, p75 %.1f) %.1f s; none %.1f deg %.1f s\n",
              m.name, m.label, voxels, full.voxels, coordSeconds, full.medianDegrees, full.p25Degrees,
              full.p75Degrees, tFull, none.medianDegrees, tNone);
  ASSERT_GT(full.voxels, 10000u);  // the metric sees the muscle's inside, not a sliver
  EXPECT_LE(full.medianDegrees, 15.0);
  EXPECT_GE(none.medianDegrees, 45.0);
  EXPECT_GE(none.medianDegrees, 3 * full.medianDegrees);
}

INSTANTIATE_TEST_SUITE_P(TotalSegmentator, GuidedRealMuscle,
                         ::testing::Values(Muscle{86, "autochthon_left"}, Muscle{87, "autochthon_right"}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
