#pragma once
// The whole model-coordinates stage in one call (what `anatex coords` and `anatex run`
// use): X2U map (from an m-rep by scan conversion, or from a label map), frames,
// material regions with the transition field, and du streamlines.
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/coords/frames.h"
#include "anatex/coords/label_coords.h"
#include "anatex/coords/regions.h"
#include "anatex/coords/scan_convert.h"
#include "anatex/coords/streamlines.h"
#include "anatex/core/mesh.h"
#include "anatex/medial/legality.h"
#include "anatex/medial/mrep.h"

namespace anatex {

struct CoordsOptions {
  ScanOptions scan;
  LabelCoordsOptions label;
  FrameOptions frames;
  RegionOptions regions;
  bool regionsFromModel = true;  // use the m-rep's RegionHint when it has one
  StreamlineOptions streamlines;
  bool computeStreamlines = true;
  // An illegal m-rep (medial/legality.h): false (default) logs one warning naming the file
  // (core/log.h) and converts it anyway, the overlapping voxels resolved by the scan
  // conversion's smallest-tau rule; true refuses it (`anatex coords --strict`, scene
  // field "strict": true).
  bool strictLegality = false;
  void validate() const;
};

struct ModelCoordinates {
  CoordinateField field;
  Frames frames;
  Regions regions;
  RegionOptions regionsUsed;
  Polylines streamlines;
  nlohmann::json figures;  // coverage, overlap and hole counts, tau range, frame and region figures
  std::vector<std::pair<std::string, double>> stageSeconds;
};

// Memory (the guard of pipeline/memory.h): the peak resident bytes that computing the
// coordinates on `grid` takes (an m-rep's scan conversion or a label's distance maps,
// frames, regions and streamlines), and the bytes the result holds afterwards. Linear
// fits of measured per-stage peaks (report.json "peak_mb"; docs/hardening.md, Memory):
// 115-120 B per voxel from 0.25 to 3.8 M voxels, about 60 B held.
double coordinatesPeakBytes(const Grid& grid);
double coordinatesHeldBytes(const Grid& grid);

// From an m-rep on `grid`. `target` (optional, on `grid`): the voxels that must get
// coordinates (e.g. the structure's label). Throws anatex::Error (naming `source`) when
// the model does not meet the grid, and when it is illegal (medial/legality.h) under
// options.strictLegality: "SOURCE: illegal m-rep: <LegalityReport::summary()>". Otherwise
// an illegal model is a warning (core/log.h) and converts. figures["legality"] holds
// legalityJson() of the check either way.
ModelCoordinates coordinatesFromMRep(const MRep& model, const std::string& source, const Grid& grid,
                                     const MaskVolume* target, const CoordsOptions& options = {},
                                     const Progress& progress = {});

// The legality check's figures for a report: {"legal", "summary", "failures",
// "triangles_checked", "triangles_degenerate", and "first": {"what", "u", "v", "tau", "side"}
// (the first failing place) when it failed}.
nlohmann::json legalityJson(const LegalityReport& report);

// From a binary label map (coords/label_coords.h).
ModelCoordinates coordinatesFromLabel(const MaskVolume& mask, const CoordsOptions& options = {},
                                      const Progress& progress = {});

}  // namespace anatex
