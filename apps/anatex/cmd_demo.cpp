// anatex demo [--out DIR]: the job `make demo` runs. Builds the neck phantoms (a
// sternocleidomastoid with tendon ends, a layered mandible, a thyroid), computes their
// model coordinates, frames, regions and streamlines, synthesises a guided solid texture
// in each (generated exemplars: muscle fibres along the scm with round fibre bundles
// across it, cancellous bone in the mandible, gland cells in the thyroid), and writes per
// structure the label, CT, coordinate volumes, texture and preview pictures, plus
// DIR/report.json.
#include <memory>

#include "anatex/coords/model_coordinates.h"
#include "anatex/core/error.h"
#include "anatex/io/image_io.h"
#include "anatex/io/mesh_io.h"
#include "anatex/io/output_dir.h"
#include "anatex/io/png_io.h"
#include "anatex/io/report.h"
#include "anatex/medial/interpolate.h"
#include "anatex/medial/mrep_io.h"
#include "anatex/phantom/phantoms.h"
#include "anatex/render/slices.h"
#include "anatex/synth/exemplars.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/guided_metrics.h"
#include "common.h"

namespace anatex::cli {

namespace {
struct DemoArgs {
  CommonOptions common;
  double spacing = 1.0;
};

void runDemo(const DemoArgs& a) {
  applyCommon(a.common);
  if (!(a.spacing >= 0.25 && a.spacing <= 4)) fail("--spacing: must be in [0.25, 4] mm (got {})", a.spacing);
  OutputDir out(a.common.out);
  Report report("demo");
  report.setSeed(a.common.seed);
  report.parameters() = {{"spacing_mm", a.spacing}, {"structures", {"scm", "mandible", "thyroid"}}};
  Progress progress = makeProgress(a.common);
  for (const std::string shape : {"scm", "mandible", "thyroid"}) {
    PhantomOptions po;
    po.shape = shape;
    po.spacing = a.spacing;
    po.seed = a.common.seed;
    Phantom P = report.stage(shape + ": phantom", [&] { return makePhantom(po, progress); });
    ModelCoordinates mc = report.stage(shape + ": coordinates", [&] {
      return coordinatesFromMRep(P.model, shape, P.label.grid, &P.label, {}, progress);
    });
    report.stage(shape + ": write", [&] {
      const std::string d = shape + "/";
      writeMRepJson(out.path(d + "model.mrep.json"), P.model);
      writeImage(out.path(d + "label.nii.gz"), P.label);
      writeImage(out.path(d + "ct.nii.gz"), P.ct);
      writeImage(out.path(d + "x2u.nii.gz"), mc.field.x2u);
      writeImage(out.path(d + "du.nii.gz"), mc.frames.du);
      writeImage(out.path(d + "dv.nii.gz"), mc.frames.dv);
      writeImage(out.path(d + "dtau.nii.gz"), mc.frames.dtau);
      writeImage(out.path(d + "regions.nii.gz"), mc.regions.regions);
      writeImage(out.path(d + "transition.nii.gz"), mc.regions.transition);
      writeVtk(out.path(d + "streamlines.vtk"), mc.streamlines);
      writeObj(out.path(d + "boundary.obj"), impliedBoundary(P.model, 4, 8));
      writePng(out.path(d + "coords-preview.png"), coordinatePreview(mc.field, mc.regions.regions));
    });
    // guided texture
    synth::GuidedMaterial mat;
    synth::GuidedOptions go;
    go.synth.seed = a.common.seed;
    go.synth.exemplarSize = 64;
    if (shape == "scm") {
      mat.along = synth::stripeExemplar(64, 8, {196, 84, 74}, a.common.seed);
      mat.across = synth::blobExemplar(64, 9, {205, 95, 85}, a.common.seed + 1);
      go.orient = synth::Orient::Full;
    } else if (shape == "mandible") {
      mat.along = synth::blobExemplar(64, 9, {236, 222, 196}, a.common.seed + 2);
      go.orient = synth::Orient::Full;
    } else {
      mat.along = synth::blobExemplar(64, 10, {200, 120, 130}, a.common.seed + 3);
      go.orient = synth::Orient::None;
    }
    synth::GuidedResult tex = report.stage(shape + ": texture", [&] {
      return synth::synthesizeGuided(mc.field, mc.frames, nullptr, mat, go, progress);
    });
    report.stage(shape + ": write texture", [&] {
      const std::string d = shape + "/";
      writeImage(out.path(d + "texture.nii.gz"), tex.texture);
      writePng(out.path(d + "texture-preview.png"), texturePreview(tex.texture, mc.field.mask));
      writePng(out.path(d + "exemplar.png"), mat.along);
    });
    mc.figures["texture_seconds"] = tex.engine.stages;
    if (shape == "scm") {
      auto of = synth::orientationError(tex.texture, mc.field.mask, mc.frames.du, mc.frames.dv);
      mc.figures["fibre_orientation_error_median_deg"] = of.medianDegrees;
    }
    report.figures()[shape] = mc.figures;
  }
  report.write(out.path("report.json"));
  out.commit();
  info(a.common, fmt::format("demo written to {} (pictures: */coords-preview.png, */texture-preview.png)", a.common.out));
}
}  // namespace

void registerDemo(CLI::App& app) {
  auto a = std::make_shared<DemoArgs>();
  auto* sub = app.add_subcommand("demo", "Run the neck-phantom demo (what `make demo` runs)");
  sub->add_option("--spacing", a->spacing, "Voxel size of the phantoms in mm")->capture_default_str();
  addCommonOptions(sub, a->common);
  sub->get_option("--out")->required(false)->default_val("out/demo");
  sub->callback([a] { runDemo(*a); });
}

}  // namespace anatex::cli
