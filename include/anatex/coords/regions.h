#pragma once
// Material regions and the smooth transition field s_t (Kabul et al. 2010 section 4.2
// item 2): thresholds on one model coordinate classify the voxels, e.g. tau < 0.5 marrow,
// 0.5 <= tau < 0.7 inner bone, tau >= 0.7 outer bone (the paper's mandible), or
// u < 0.15 and u >= 0.85 the tendon ends of a muscle.
//
// regions: 0 outside the mask, 1 + (number of thresholds below the coordinate) inside.
// transition s_t in [0, 1]: the sum over thresholds t_k of smoothstep((c - t_k)/w + 1/2)
// divided by the number of thresholds, w = transitionWidth; so s_t is k/n deep inside
// region k+1, changes smoothly (C1) across a band of width w around each threshold, and
// is monotone in the coordinate. Outside the mask s_t = 0. With no thresholds, one
// region and s_t = 0.
#include <string>
#include <vector>

#include "anatex/coords/coordinate_field.h"

namespace anatex {

struct RegionOptions {
  std::string axis = "tau";                // "u", "v" or "tau"
  std::vector<double> thresholds{0.5, 0.7};// increasing, in (0, 1)
  double transitionWidth = 0.1;            // width of each smooth band, in coordinate units
  void validate() const;                   // errors name --region-axis, --thresholds, --transition-width
};

struct Regions {
  MaskVolume regions;
  Volume<float> transition;
  std::vector<std::size_t> voxelsPerRegion;  // index r-1 for region r
};

Regions computeRegions(const CoordinateField& field, const RegionOptions& options = {});

}  // namespace anatex
