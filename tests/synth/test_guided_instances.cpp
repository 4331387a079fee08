// Guided synthesis across instances and threads (issue 4): two scm phantoms of different
// shape correspond at the same (u, v, tau) when initialised in model coordinates
// (synth/guided.h, Init::Model), and not when initialised at random; the guided result
// (rotated neighbourhoods, scatter optimisation, model initialisation) is the same bytes
// at one and two threads.
#include <gtest/gtest.h>

#include "anatex/coords/model_coordinates.h"
#include "anatex/core/parallel.h"
#include "anatex/medial/interpolate.h"
#include "anatex/phantom/phantoms.h"
#include "anatex/synth/exemplars.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/guided_metrics.h"

using namespace anatex;

namespace {
ModelCoordinates scm(double bend, double belly, double spacing) {
  return phantomCoordinates(scmInstance(bend, belly, spacing));
}

synth::GuidedMaterial fibres() { return synth::referenceFibres(); }
}  // namespace

TEST(GuidedInstances, ModelInitialisationMakesTwoShapesCorrespond) {
  // A: the default phantom; B: half the arc's curvature, belly 15% wider and thicker.
  ModelCoordinates A = scm(1.0, 1.0, 1.5), B = scm(0.5, 1.15, 1.5);
  synth::GuidedMaterial mat = fibres();
  synth::GuidedOptions go;
  go.orient = synth::Orient::Full;
  go.synth.exemplarSize = 64;
  go.synth.seed = 7;
  go.init = synth::Init::Model;
  synth::GuidedResult ra = synth::synthesizeGuided(A.field, A.frames, nullptr, mat, go);
  go.modelScale = ra.modelScale;  // B maps the exemplar as A does
  synth::GuidedResult rb = synth::synthesizeGuided(B.field, B.frames, nullptr, mat, go);
  const double model = synth::textureCorrespondence(ra.texture, A.field, rb.texture, B.field);
  // the fibres still follow the muscle
  const double orient = synth::orientationError(rb.texture, B.field.mask, B.frames.du, B.frames.dv).medianDegrees;
  // random initialisation, independent seeds
  go.init = synth::Init::Random;
  go.modelScale.reset();
  synth::GuidedResult qa = synth::synthesizeGuided(A.field, A.frames, nullptr, mat, go);
  go.synth.seed = 8;
  synth::GuidedResult qb = synth::synthesizeGuided(B.field, B.frames, nullptr, mat, go);
  const double independent = synth::textureCorrespondence(qa.texture, A.field, qb.texture, B.field);
  std::printf("correspondence: model init %.3f, independent %.3f; B orientation %.1f deg\n", model, independent, orient);
  // Independent textures of a thin structure are not quite uncorrelated: the boundary
  // locks the phase of fibres across the muscle (measured 0.01-0.2 over seed pairs).
  EXPECT_GE(model, 0.5);
  EXPECT_LT(std::abs(independent), 0.3);
  EXPECT_GT(model - independent, 0.3);
  EXPECT_LT(orient, 15.0);
  for (float s : ra.modelScale) EXPECT_GT(s, 1.f);
}

TEST(GuidedInstances, SameBytesAtOneAndTwoThreads) {
  ModelCoordinates A = scm(1.0, 1.0, 2.0);
  synth::GuidedMaterial mat = fibres();
  for (synth::Init init : {synth::Init::Random, synth::Init::Model}) {
    synth::GuidedOptions go;
    go.orient = synth::Orient::Full;
    go.init = init;
    go.synth.exemplarSize = 32;
    setThreadCount(1);
    synth::GuidedResult one = synth::synthesizeGuided(A.field, A.frames, nullptr, mat, go);
    setThreadCount(2);
    synth::GuidedResult two = synth::synthesizeGuided(A.field, A.frames, nullptr, mat, go);
    setThreadCount(0);
    ASSERT_EQ(one.texture.data.size(), two.texture.data.size());
    EXPECT_TRUE(one.texture.data == two.texture.data) << "init " << (init == synth::Init::Model ? "model" : "random");
    std::size_t nonBlack = 0;
    for (const auto& c : one.texture.data) nonBlack += (c[0] | c[1] | c[2]) != 0;
    EXPECT_GT(nonBlack, 1000u);
  }
}

TEST(GuidedInstances, OptionsNameTheirFlags) {
  EXPECT_THROW(synth::parseInit("mapped"), Error);
  synth::GuidedOptions go;
  go.modelScale = std::array<float, 3>{10.f, -1.f, 3.f};
  try {
    go.validate();
    FAIL() << "negative model scale accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--model-scale"), std::string::npos);
  }
}
