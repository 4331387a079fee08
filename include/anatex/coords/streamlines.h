#pragma once
// Streamlines of the along-object field du (Kabul et al. 2010 section 5.2: the synthesis
// visits voxels along streamlines, after Zhang et al. 2003).
//
// Seeds: the mask voxels on a regular sub-lattice with one seed per `seedSpacing` mm
// along each grid axis, in grid order. Each streamline is traced from its seed both ways
// with second-order Runge-Kutta (midpoint) steps of `step` mm through the trilinearly
// interpolated du, whose sign is aligned with the previous step (du is an axis near
// sign flips), and stops where it leaves the mask, where |du| < 0.1 or after `maxSteps`
// steps each way. Lines shorter than `minLength` mm are dropped. Points are world LPS mm,
// ordered from the u = 0 end to the u = 1 end. Deterministic (no random seeding).
#include "anatex/core/mesh.h"
#include "anatex/core/volume.h"

namespace anatex {

struct StreamlineOptions {
  double seedSpacing = 6.0;  // mm
  double step = 0.5;         // mm
  int maxSteps = 4000;
  double minLength = 2.0;    // mm
  void validate() const;     // errors name --seed-spacing, --step
};

Polylines traceStreamlines(const Volume<Vec3f>& du, const MaskVolume& mask, const StreamlineOptions& options = {});

// Trilinear interpolation of a vector volume at a continuous voxel index (clamped).
Vec3 sampleTrilinear(const Volume<Vec3f>& v, const Vec3& ijk);

}  // namespace anatex
