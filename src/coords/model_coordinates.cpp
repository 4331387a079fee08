#include "anatex/coords/model_coordinates.h"

#include <algorithm>

#include <fmt/format.h>

#include "anatex/core/error.h"
#include "anatex/core/log.h"
#include "anatex/core/system.h"
#include "anatex/medial/legality.h"

namespace anatex {

double coordinatesPeakBytes(const Grid& grid) { return 125.0 * static_cast<double>(grid.voxelCount()); }
double coordinatesHeldBytes(const Grid& grid) { return 60.0 * static_cast<double>(grid.voxelCount()); }

void CoordsOptions::validate() const {
  scan.validate();
  label.validate();
  frames.validate();
  regions.validate();
  streamlines.validate();
}

namespace {

void finish(ModelCoordinates& out, const CoordsOptions& opt, const RegionOptions& regionOpt, const Progress& progress) {
  Stopwatch sw;
  out.frames = computeFrames(out.field, opt.frames, progress);
  out.stageSeconds.emplace_back("frames", sw.seconds());
  sw.reset();
  out.regionsUsed = regionOpt;
  out.regions = computeRegions(out.field, regionOpt);
  out.stageSeconds.emplace_back("regions", sw.seconds());
  if (opt.computeStreamlines) {
    sw.reset();
    out.streamlines = traceStreamlines(out.frames.du, out.field.mask, opt.streamlines);
    out.stageSeconds.emplace_back("streamlines", sw.seconds());
  }
  // figures common to both paths
  std::size_t defined = 0;
  double tmin = 1e9, tmax = -1e9;
  std::vector<std::size_t> hist(10, 0);
  for (std::size_t n = 0; n < out.field.mask.size(); ++n) {
    if (!out.field.mask[n]) continue;
    ++defined;
    float t = out.field.x2u[n][2];
    tmin = std::min<double>(tmin, t);
    tmax = std::max<double>(tmax, t);
    hist[std::min<std::size_t>(9, static_cast<std::size_t>(t * 10))]++;
  }
  auto& f = out.figures;
  f["voxels_with_coordinates"] = defined;
  f["tau_min"] = defined ? tmin : 0.0;
  f["tau_max"] = defined ? tmax : 0.0;
  f["tau_histogram_10_bins"] = hist;
  f["frames_degenerate_voxels"] = out.frames.degenerate;
  f["regions"] = {{"axis", regionOpt.axis},
                  {"thresholds", regionOpt.thresholds},
                  {"transition_width", regionOpt.transitionWidth},
                  {"voxels_per_region", out.regions.voxelsPerRegion}};
  f["streamlines"] = out.streamlines.lines.size();
}

}  // namespace

nlohmann::json legalityJson(const LegalityReport& r) {
  nlohmann::json j{{"legal", r.legal},
                   {"summary", r.summary()},
                   {"failures", r.failures},
                   {"triangles_checked", r.trianglesChecked},
                   {"triangles_degenerate", r.trianglesDegenerate}};
  if (!r.issues.empty()) {
    const auto& q = r.issues.front();
    j["first"] = {{"what", q.what}, {"u", q.u}, {"v", q.v}, {"tau", q.tau}, {"side", q.side}};
  }
  return j;
}

ModelCoordinates coordinatesFromMRep(const MRep& model, const std::string& source, const Grid& grid,
                                     const MaskVolume* target, const CoordsOptions& opt, const Progress& progress) {
  opt.validate();
  model.validate(source);
  ModelCoordinates out;
  Stopwatch sw;
  LegalityReport legal = checkLegality(model);
  out.stageSeconds.emplace_back("legality", sw.seconds());
  if (!legal.legal) {
    if (opt.strictLegality) fail("{}: illegal m-rep: {}", source, legal.summary());
    logWarning(fmt::format("{}: illegal m-rep: {}; converted anyway (overlapping voxels take the smallest tau)",
                           source, legal.summary()));
  }
  sw.reset();
  ScanResult sc = scanConvert(model, grid, opt.scan, target, progress);
  out.stageSeconds.emplace_back("scan_conversion", sw.seconds());
  out.field = std::move(sc.field);
  auto& f = out.figures;
  f["method"] = "m-rep onion-skin scan conversion";
  f["covered_voxels"] = sc.covered;
  f["overlapping_voxels"] = sc.overlapping;
  f["hole_filled_voxels"] = sc.holesFilled;
  f["tetrahedra"] = sc.tetrahedra;
  f["lattice"] = {{"cell_subdivision", sc.cellSubdivision}, {"fold_samples", sc.foldSamples}, {"tau_slabs", sc.tauSlabs}};
  f["newton_polished_voxels"] = sc.newtonPolished;
  f["legality"] = legalityJson(legal);
  if (target) {
    f["label_voxels"] = sc.labelVoxels;
    f["label_coverage_before_fill"] = sc.labelVoxels ? static_cast<double>(sc.labelCovered) / sc.labelVoxels : 0.0;
    std::size_t have = 0;
    for (std::size_t n = 0; n < target->size(); ++n) have += target->data[n] && out.field.mask[n];
    f["label_coverage"] = sc.labelVoxels ? static_cast<double>(have) / sc.labelVoxels : 0.0;
  }
  RegionOptions ro = opt.regions;
  if (opt.regionsFromModel && !model.regions.axis.empty()) {
    ro.axis = model.regions.axis;
    ro.thresholds = model.regions.thresholds;
  }
  finish(out, opt, ro, progress);
  return out;
}

ModelCoordinates coordinatesFromLabel(const MaskVolume& mask, const CoordsOptions& opt, const Progress& progress) {
  opt.validate();
  ModelCoordinates out;
  Stopwatch sw;
  LabelCoordsResult r = labelMapCoordinates(mask, opt.label, progress);
  out.stageSeconds.emplace_back("label_coordinates", sw.seconds());
  out.field = std::move(r.field);
  auto& f = out.figures;
  f["method"] = "label map: distance-ratio tau, Laplace u and v";
  f["label_voxels"] = r.maskVoxels;
  f["label_coverage"] = r.coverage;
  f["fallback_voxels"] = r.fallbackVoxels;
  f["components"] = r.components;
  f["solved_components"] = r.solvedComponents;
  f["ridge_voxels"] = r.ridgeVoxels;
  f["solver"] = {{"u_iterations", r.uIterations}, {"v_iterations", r.vIterations},
                 {"u_residual", r.uResidual}, {"v_residual", r.vResidual}};
  f["principal_axis"] = {r.axis[0][0], r.axis[0][1], r.axis[0][2]};
  f["extent_mm"] = {r.extentMm[0], r.extentMm[1], r.extentMm[2]};
  finish(out, opt, opt.regions, progress);
  return out;
}

}  // namespace anatex
