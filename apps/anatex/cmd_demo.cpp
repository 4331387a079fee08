// anatex demo [--out DIR]: the job `make demo` runs.
//
// Builds the neck scene of the phantoms (phantom/phantoms.h makeNeckScene: mandible,
// left and right sternocleidomastoid, thyroid, in a CT-like context volume). For each
// structure it computes the model coordinates, frames, regions and streamlines on the
// structure's own grid, and synthesises a guided solid texture in place. The exemplars
// are generated, so no data files are needed: muscle fibres along the scm, with round
// fibre bundles across it; gland cells in the thyroid; and in the mandible one exemplar
// per material region (synth/material.h, a region atlas switched by the transition field,
// paper section 5.3), coloured like a textbook: reddish marrow (large cells, tau < 0.5),
// inner bone (finer, paler cells, 0.5..0.7) and ivory cortical bone (dense lamellae along
// the bone, tau >= 0.7).
// It then renders a cut along and a cut through every structure over the CT, and a 3-D
// cutaway of the whole scene with the CT as context.
//
// Output: DIR/ct.nii.gz; per structure DIR/<name>/ with the model, label, coordinates,
// frames, regions, texture (RGB NIfTI) and pictures; DIR/cutaway.png; DIR/report.json.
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
#include "anatex/render/cut.h"
#include "anatex/render/raycast.h"
#include "anatex/render/slices.h"
#include "anatex/synth/exemplars.h"
#include "anatex/synth/guided.h"
#include "anatex/synth/guided_metrics.h"
#include "anatex/synth/material.h"
#include "common.h"

namespace anatex::cli {

namespace {
struct DemoArgs {
  CommonOptions common;
  double spacing = 1.0;
};

struct DemoStructure {
  std::string name, shape;
  ModelCoordinates coords;
  Volume<RGB8> texture;
};

void runDemo(const DemoArgs& a) {
  applyCommon(a.common);
  if (!(a.spacing >= 0.25 && a.spacing <= 4)) fail("--spacing: must be in [0.25, 4] mm (got {})", a.spacing);
  OutputDir out(a.common.out);
  Report report("demo");
  report.setSeed(a.common.seed);
  report.parameters() = {{"spacing_mm", a.spacing}};
  Progress progress = makeProgress(a.common);
  NeckScene scene = report.stage("neck scene", [&] { return makeNeckScene(a.spacing, a.common.seed, progress); });
  std::vector<std::unique_ptr<DemoStructure>> done;
  for (std::size_t s = 0; s < scene.structures.size(); ++s) {
    auto D = std::make_unique<DemoStructure>();
    D->name = scene.structures[s].first;
    D->shape = scene.shapes[s];
    const MRep& model = scene.structures[s].second;
    Box3 box = boundingBox(model, 5.0);
    Grid grid = Grid::covering(box.lo, box.hi, a.spacing);
    D->coords = report.stage(D->name + ": coordinates",
                             [&] { return coordinatesFromMRep(model, D->name, grid, nullptr, {}, progress); });
    synth::GuidedMaterial mat;
    synth::GuidedOptions go;
    go.synth.seed = a.common.seed + s;
    go.synth.exemplarSize = 64;
    std::optional<synth::RegionAtlas> atlas;
    Volume<float> transition;
    if (D->shape == "scm") {
      mat.along = synth::stripeExemplar(64, 8, {196, 84, 74}, a.common.seed);
      mat.across = synth::blobExemplar(64, 9, {205, 95, 85}, a.common.seed + 1);
    } else if (D->shape == "mandible") {
      const std::vector<Image2D> bone = {
          synth::blobExemplar(64, 9, {186, 72, 60}, a.common.seed + 2),       // marrow
          synth::blobExemplar(64, 5, {222, 176, 142}, a.common.seed + 4),     // inner bone
          synth::stripeExemplar(64, 4, {238, 226, 198}, a.common.seed + 5)};  // cortical lamellae
      synth::RegionAtlasOptions ao;
      ao.exemplarSize = go.synth.exemplarSize;
      atlas = synth::regionAtlas(bone, {}, ao);
      if (atlas->regions != static_cast<int>(D->coords.regions.voxelsPerRegion.size()))
        fail("demo: the mandible has {} regions, expected 3", D->coords.regions.voxelsPerRegion.size());
      atlas->configure(go);
      mat = atlas->material;
      transition = atlas->transitionField(D->coords.regions.transition, D->coords.field.mask, a.common.seed + s);
    } else {
      mat.along = synth::blobExemplar(64, 10, {200, 120, 130}, a.common.seed + 3);
      go.orient = synth::Orient::None;
    }
    synth::GuidedResult tex = report.stage(D->name + ": texture", [&] {
      return synth::synthesizeGuided(D->coords.field, D->coords.frames, atlas ? &transition : nullptr, mat, go,
                                     progress);
    });
    D->texture = std::move(tex.texture);
    auto& fig = report.figures()[D->name];
    fig = D->coords.figures;
    if (D->shape == "scm") {
      auto of = synth::orientationError(D->texture, D->coords.field.mask, D->coords.frames.du, D->coords.frames.dv);
      fig["fibre_orientation_error_median_deg"] = of.medianDegrees;
    }
    if (atlas) {
      const auto expected = atlas->expectedColours();
      fig["region_fidelity"] = synth::regionFidelity(D->texture, D->coords.regions.regions, expected);
      fig["region_fidelity_outside_bands"] = synth::regionFidelity(
          D->texture, synth::regionsOutsideBands(D->coords.regions.regions, D->coords.regions.transition, atlas->regions),
          expected);
    }
    report.stage(D->name + ": write", [&] {
      const std::string d = D->name + "/";
      const auto& mc = D->coords;
      writeMRepJson(out.path(d + "model.mrep.json"), model);
      writeImage(out.path(d + "label.nii.gz"), mc.field.mask);
      writeImage(out.path(d + "x2u.nii.gz"), mc.field.x2u);
      writeImage(out.path(d + "du.nii.gz"), mc.frames.du);
      writeImage(out.path(d + "dv.nii.gz"), mc.frames.dv);
      writeImage(out.path(d + "dtau.nii.gz"), mc.frames.dtau);
      writeImage(out.path(d + "regions.nii.gz"), mc.regions.regions);
      writeImage(out.path(d + "transition.nii.gz"), mc.regions.transition);
      writeImage(out.path(d + "texture.nii.gz"), D->texture);
      writeVtk(out.path(d + "streamlines.vtk"), mc.streamlines);
      writeObj(out.path(d + "boundary.obj"), impliedBoundary(model, 4, 8));
      writePng(out.path(d + "coords-preview.png"), coordinatePreview(mc.field, mc.regions.regions));
      writePng(out.path(d + "exemplar.png"), mat.along);
    });
    done.push_back(std::move(D));
  }
  RenderScene rs;
  rs.ct = &scene.ct;
  for (const auto& D : done) rs.structures.push_back({D->name, &D->texture, &D->coords.field.mask});
  report.stage("cuts", [&] {
    for (const auto& D : done) {
      PrincipalAxes ax = principalAxes(D->coords.field.mask);
      for (const char* kind : {"along", "through"}) {
        CutOptions co;
        co.plane = structurePlane(ax, kind, "demo");
        co.pixelSize = 0.25 * a.spacing;
        fitCutToMask(co, D->coords.field.mask, 12.0);
        writePng(out.path(D->name + "/cut-" + kind + ".png"), renderCut(rs, co));
      }
    }
  });
  report.stage("cutaway", [&] {
    CutawayOptions ca;
    ca.width = ca.height = 512;
    ca.camera.azimuth = 25;
    ca.camera.elevation = 20;
    ca.camera.zoom = 1.3;
    // cut away the front-left quarter of the neck, through the left scm and the thyroid
    const Vec3 centre(0, -6, -10);
    ca.clipPlanes = {Plane{centre, Vec3(0, -1, 0)}, Plane{centre, Vec3(1, 0, 0)}};
    ca.wedge = true;
    ca.ctFaceOpacity = 0.35;
    writePng(out.path("cutaway.png"), renderCutaway(rs, ca, progress));
  });
  report.stage("write ct", [&] { writeImage(out.path("ct.nii.gz"), scene.ct); });
  report.write(out.path("report.json"));
  out.commit();
  info(a.common, fmt::format("demo written to {}: cutaway.png, */cut-along.png, */cut-through.png, */texture.nii.gz",
                             a.common.out));
}
}  // namespace

void registerDemo(CLI::App& app) {
  auto a = std::make_shared<DemoArgs>();
  auto* sub = app.add_subcommand("demo", "Run the neck-phantom demo (what `make demo` runs)");
  sub->add_option("--spacing", a->spacing, "Voxel size of the structures and the CT in mm")->capture_default_str();
  addCommonOptions(sub, a->common);
  sub->get_option("--out")->required(false)->default_val("out/demo");
  sub->callback([a] { runDemo(*a); });
}

}  // namespace anatex::cli
