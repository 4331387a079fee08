// anatex phantom SHAPE --out DIR [--spacing MM] [--axes A,B,C] [--seed S]
#include <memory>

#include "anatex/core/error.h"
#include "anatex/io/image_io.h"
#include "anatex/io/mesh_io.h"
#include "anatex/io/output_dir.h"
#include "anatex/io/report.h"
#include "anatex/medial/interpolate.h"
#include "anatex/medial/mrep_io.h"
#include "anatex/phantom/phantoms.h"
#include "common.h"

namespace anatex::cli {

namespace {
struct PhantomArgs {
  CommonOptions common;
  std::string shape;
  std::vector<double> axes{40, 25, 15};
  double spacing = 1.0;
  double margin = 10.0;
};

void runPhantom(const PhantomArgs& a) {
  applyCommon(a.common);
  PhantomOptions o;
  o.shape = a.shape;
  if (a.axes.size() != 3) fail("--axes: expected three numbers A,B,C (got {})", a.axes.size());
  o.axes = {a.axes[0], a.axes[1], a.axes[2]};
  o.spacing = a.spacing;
  o.margin = a.margin;
  o.seed = a.common.seed;
  o.validate();
  OutputDir out(a.common.out);
  Report report("phantom");
  report.setSeed(a.common.seed);
  report.parameters() = {{"shape", o.shape}, {"spacing_mm", o.spacing}, {"margin_mm", o.margin}};
  if (o.shape == "ellipsoid") report.parameters()["axes_mm"] = a.axes;
  Progress progress = makeProgress(a.common);
  Phantom P = report.stage("build", [&] { return makePhantom(o, progress); });
  report.stage("write", [&] {
    writeMRepJson(out.path("model.mrep.json"), P.model);
    writeImage(out.path("label.nii.gz"), P.label);
    writeImage(out.path("ct.nii.gz"), P.ct);
    writeObj(out.path("boundary.obj"), impliedBoundary(P.model, 4, 8));
  });
  std::size_t inside = 0;
  for (auto v : P.label.data) inside += v;
  report.figures() = {{"grid", P.label.grid.toString()},
                      {"label_voxels", inside},
                      {"atoms", {P.model.rows, P.model.cols}}};
  report.write(out.path("report.json"));
  out.commit();
  info(a.common, fmt::format("phantom {}: {} label voxels on {} -> {}", o.shape, inside, P.label.grid.toString(),
                             a.common.out));
}
}  // namespace

void registerPhantom(CLI::App& app) {
  auto args = std::make_shared<PhantomArgs>();
  auto* sub = app.add_subcommand("phantom", "Write a phantom: model.mrep.json, label.nii.gz, ct.nii.gz");
  sub->add_option("shape", args->shape, "ellipsoid, scm, mandible or thyroid")->required()
      ->check(CLI::IsMember(phantomShapes()));
  sub->add_option("--axes", args->axes, "Ellipsoid semi-axes A,B,C in mm (A >= B > C)")->delimiter(',')
      ->expected(3);
  sub->add_option("--spacing", args->spacing, "Voxel size in mm")->capture_default_str();
  sub->add_option("--margin", args->margin, "Margin around the structure in mm")->capture_default_str();
  addCommonOptions(sub, args->common);
  sub->callback([args] { runPhantom(*args); });
}

}  // namespace anatex::cli
