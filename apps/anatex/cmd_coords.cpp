// anatex coords (--mrep FILE [--strict] | --label FILE --value N) [--reference IMAGE | --spacing MM] --out DIR
#include <filesystem>
#include <functional>
#include <memory>
#include <vector>

#include "anatex/coords/label_coords.h"
#include "anatex/coords/model_coordinates.h"
#include "anatex/core/error.h"
#include "anatex/core/parallel.h"
#include "anatex/io/image_io.h"
#include "anatex/io/mesh_io.h"
#include "anatex/io/output_dir.h"
#include "anatex/io/report.h"
#include "anatex/medial/interpolate.h"
#include "anatex/medial/mrep_io.h"
#include "anatex/pipeline/memory.h"
#include "anatex/io/png_io.h"
#include "anatex/render/slices.h"
#include "common.h"

namespace anatex::cli {

namespace {
struct CoordsArgs {
  CommonOptions common;
  std::string mrep, label, reference;
  int value = 1;
  bool valueGiven = false;
  double spacing = 1.0, margin = 5.0;
  CoordsOptions opt;
  std::string regionAxis;
  std::vector<double> thresholds;
  bool thresholdsGiven = false;
  bool noStreamlines = false;  // the default; kept so that older command lines still run
  bool streamlines = false;    // --streamlines
  bool writePart = false;  // --part: part.nii.gz (nothing downstream reads it)
  bool spacingGiven = false;  // --spacing on the command line
};

void runCoords(CoordsArgs& a) {
  applyCommon(a.common);
  if (a.mrep.empty() && a.label.empty()) fail("coords: give --mrep FILE or --label FILE --value N");
  if (!a.regionAxis.empty() || a.thresholdsGiven) {
    a.opt.regionsFromModel = false;
    if (!a.regionAxis.empty()) a.opt.regions.axis = a.regionAxis;
    if (a.thresholdsGiven) a.opt.regions.thresholds = a.thresholds;
  }
  // streamlines.vtk (the largest output, read by nothing downstream) only on request,
  // as a scene's "exports": ["streamlines"]
  if (a.streamlines && a.noStreamlines) fail("--streamlines and --no-streamlines: give one");
  a.opt.computeStreamlines = a.streamlines;
  a.opt.validate();

  // Read and check every input before any work starts.
  std::optional<MRep> model;
  if (!a.mrep.empty()) model = readMRep(a.mrep);
  std::optional<MaskVolume> target;
  if (!a.label.empty()) {
    auto labels = readImage<std::int32_t>(a.label);
    target = selectLabel(labels, a.value, a.label);
  }
  Grid grid;
  if (!a.reference.empty()) {
    if (a.spacingGiven) fail("--spacing: not with --reference {} (its grid is used)", a.reference);
    grid = readImageInfo(a.reference).grid;
    if (target && !sameGrid(target->grid, grid))
      fail("--reference {}: grid ({}) does not match --label {} ({})", a.reference, grid.toString(), a.label,
           target->grid.toString());
  } else if (target) {
    grid = target->grid;
    if (a.spacingGiven) {  // resample the label first (coords/label_coords.h, resampleLabel)
      if (!(a.spacing > 0)) fail("--spacing: must be > 0 mm (got {})", a.spacing);
      grid = resampledLabelGrid(target->grid, a.spacing);
    }
  } else {
    if (!(a.spacing > 0)) fail("--spacing: must be > 0 mm (got {})", a.spacing);
    Box3 box = boundingBox(*model, a.margin);
    grid = Grid::covering(box.lo, box.hi, a.spacing);
  }
  // The memory guard (pipeline/memory.h), before any work.
  const pipeline::MemoryEstimate memory =
      pipeline::estimateCoordinatesMemory(grid, a.reference.empty() ? "--spacing" : "--reference grid's spacing");
  pipeline::checkMemory(memory, model ? a.mrep : a.label, maxMemoryBytes(a.common));
  if (target && a.spacingGiven) target = resampleLabel(*target, a.spacing);

  OutputDir out(a.common.out);
  Report report("coords");
  report.json()["memory"] = memory.toJson();
  report.setSeed(a.common.seed);
  auto& P = report.parameters();
  P["mrep"] = a.mrep;
  P["label"] = a.label;
  if (!a.label.empty()) P["value"] = a.value;
  P["reference"] = a.reference;
  P["grid"] = grid.toString();
  if (a.spacingGiven || (!target && a.reference.empty())) P["spacing_mm"] = a.spacing;
  P["tip_spacing_mm"] = a.opt.scan.tipSpacing;
  P["slab_thickness_mm"] = a.opt.scan.slabThickness;
  P["newton_polish"] = a.opt.scan.newtonPolish;
  if (!a.mrep.empty()) P["strict"] = a.opt.strictLegality;
  P["smoothing_iterations"] = a.opt.frames.smoothingIterations;
  P["streamline_seed_spacing_mm"] = a.opt.streamlines.seedSpacing;

  Progress progress = makeProgress(a.common);
  ModelCoordinates mc = model ? coordinatesFromMRep(*model, a.mrep, grid, target ? &*target : nullptr, a.opt, progress)
                              : coordinatesFromLabel(*target, a.opt, progress);
  for (const auto& [name, s] : mc.stageSeconds) report.addStage(name, s);
  report.stage("write", [&] {
    // the files at the same time (core/parallel.h parallelTasks): their writing is mostly
    // single-threaded; the staging paths are taken here, in this thread
    std::vector<std::function<void()>> files;
    auto add = [&](const std::string& name, auto&& write) {
      files.push_back([p = out.path(name), write] { write(p); });
    };
    add("x2u.nii.gz", [&](const std::filesystem::path& p) { writeImage(p, mc.field.x2u); });
    add("du.nii.gz", [&](const std::filesystem::path& p) { writeImage(p, mc.frames.du); });
    add("dv.nii.gz", [&](const std::filesystem::path& p) { writeImage(p, mc.frames.dv); });
    add("dtau.nii.gz", [&](const std::filesystem::path& p) { writeImage(p, mc.frames.dtau); });
    if (a.opt.computeStreamlines) add("streamlines.vtk", [&](const std::filesystem::path& p) { writeVtk(p, mc.streamlines); });
    add("mask.nii.gz", [&](const std::filesystem::path& p) { writeImage(p, mc.field.mask); });
    if (a.writePart) add("part.nii.gz", [&](const std::filesystem::path& p) { writeImage(p, mc.field.part); });
    add("regions.nii.gz", [&](const std::filesystem::path& p) { writeImage(p, mc.regions.regions); });
    add("transition.nii.gz", [&](const std::filesystem::path& p) { writeImage(p, mc.regions.transition); });
    add("preview.png", [&](const std::filesystem::path& p) { writePng(p, coordinatePreview(mc.field, mc.regions.regions)); });
    if (model) {
      const TriMesh b = impliedBoundary(*model, 4, 8);
      add("boundary.obj", [b](const std::filesystem::path& p) { writeObj(p, b); });
      add("boundary.vtk", [b](const std::filesystem::path& p) { writeVtk(p, b); });
    }
    parallelTasks(files);
  });
  P["region_axis"] = mc.regionsUsed.axis;
  P["thresholds"] = mc.regionsUsed.thresholds;
  report.figures() = mc.figures;
  report.write(out.path("report.json"));
  out.commit();
  info(a.common, fmt::format("coords: {} voxels with coordinates -> {}", mc.figures["voxels_with_coordinates"].get<std::size_t>(),
                             a.common.out));
}
}  // namespace

void registerCoords(CLI::App& app) {
  auto a = std::make_shared<CoordsArgs>();
  auto* sub = app.add_subcommand(
      "coords", "Model coordinates (u, v, tau), frames, regions and streamlines from an m-rep or a label map");
  sub->add_option("--mrep", a->mrep, "M-rep file (.mrep.json, .srep.json or .m3d)");
  sub->add_option("--label", a->label, "Label map (NIfTI, NRRD, MHA or a DICOM folder)");
  sub->add_option("--value", a->value, "Label value of the structure in --label")->capture_default_str();
  sub->add_option("--reference", a->reference, "Image whose grid the outputs use (default: the label's grid, "
                                              "or the m-rep's bounding box at --spacing)");
  sub->add_option("--spacing", a->spacing,
                  "Voxel size in mm: of the m-rep's grid without --reference; with --label, the label is "
                  "resampled to it first (default: the label's own grid)")
      ->capture_default_str()
      ->each([a](const std::string&) { a->spacingGiven = true; });
  sub->add_option("--margin", a->margin, "Margin in mm around the m-rep when there is no reference or label")
      ->capture_default_str();
  sub->add_option("--tip-spacing", a->opt.scan.tipSpacing, "Lattice spoke-tip spacing in mm (0: automatic)");
  sub->add_option("--slab-thickness", a->opt.scan.slabThickness, "Onion-skin thickness in mm (0: automatic)");
  sub->add_flag("--newton", a->opt.scan.newtonPolish, "Polish the scan-converted coordinates with Newton's method");
  sub->add_option("--smoothing", a->opt.frames.smoothingIterations, "Laplacian smoothing iterations of the frames")
      ->capture_default_str();
  sub->add_option("--region-axis", a->regionAxis, "Coordinate the regions threshold: u, v or tau "
                                                  "(default: the m-rep's hint, else tau)");
  sub->add_option("--thresholds", a->thresholds, "Region thresholds, increasing, e.g. 0.5,0.7")->delimiter(',')
      ->each([a](const std::string&) { a->thresholdsGiven = true; });
  sub->add_option("--transition-width", a->opt.regions.transitionWidth, "Width of the smooth region transitions")
      ->capture_default_str();
  sub->add_option("--seed-spacing", a->opt.streamlines.seedSpacing, "Streamline seed spacing in mm")
      ->capture_default_str();
  sub->add_flag("--streamlines", a->streamlines, "Also trace the du streamlines and write streamlines.vtk");
  sub->add_flag("--no-streamlines", a->noStreamlines, "No streamlines (the default)");
  sub->add_flag("--strict", a->opt.strictLegality,
                "Refuse an illegal m-rep (spokes that cross or point through the sheet) instead of warning "
                "and converting it");
  sub->add_flag("--part", a->writePart, "Also write part.nii.gz (side 0 / side 1 / crest of every voxel)");
  addCommonOptions(sub, a->common);
  addMemoryOption(sub, a->common);
  sub->callback([a] { runCoords(*a); });
}

}  // namespace anatex::cli
