#pragma once
// The figures a guided texture reports (report.json "figures"), shared by `anatex run`,
// `anatex demo`, `anatex synth --coords` and `anatex metrics --coords`.
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/core/volume.h"
#include "anatex/synth/guided_metrics.h"
#include "anatex/synth/material.h"

namespace anatex::pipeline {

// The "orientation" figures (synth/guided_metrics.h frameOrientation): the fibre figure
// at the top level (median_deg, p25_deg, p75_deg, voxels), "cross_section" as an object
// of the same fields, and "continuity" (along_difference, across_difference, ratio).
nlohmann::json orientationJson(const synth::FrameOrientation& f);

// The figures of a material with one exemplar per region (pipeline/material.h), added
// to `figures`:
//   "regions": per region r (1..R): region, name, exemplar, exemplar_across (as written;
//     the along one when none), voxels (of `regions` == r), fidelity and
//     fidelity_outside_bands (synth::regionFidelity of the texture against the region's
//     atlas tile colours, over the whole region and over the region without its
//     transition bands, synth::regionsOutsideBands), tile {x, width} (atlas columns);
//   "region_atlas": width, height, sentinel_columns_per_border, transition_threshold.
// exemplars: the material's region entries, region 1 first (as many as the atlas has
// regions); regions, st: the coordinates' regions and transition field, on the
// texture's grid.
void addRegionFigures(nlohmann::json& figures, const synth::RegionAtlas& atlas,
                      const std::vector<synth::RegionExemplar>& exemplars, const Volume<RGB8>& texture,
                      const MaskVolume& regions, const Volume<float>& st);

}  // namespace anatex::pipeline
