#include "anatex/coords/regions.h"

#include <algorithm>
#include <cmath>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"

namespace anatex {

void RegionOptions::validate() const {
  if (axis != "u" && axis != "v" && axis != "tau") fail("--region-axis: must be u, v or tau (got '{}')", axis);
  for (std::size_t k = 0; k < thresholds.size(); ++k) {
    if (!(thresholds[k] > 0 && thresholds[k] < 1)) fail("--thresholds: {} is not inside (0, 1)", thresholds[k]);
    if (k > 0 && !(thresholds[k] > thresholds[k - 1])) fail("--thresholds: values must increase");
  }
  if (thresholds.size() > 250) fail("--thresholds: at most 250 thresholds");
  if (!(transitionWidth > 0 && transitionWidth <= 1)) fail("--transition-width: must be in (0, 1] (got {})", transitionWidth);
}

Regions computeRegions(const CoordinateField& F, const RegionOptions& opt) {
  opt.validate();
  const int c = opt.axis == "u" ? 0 : opt.axis == "v" ? 1 : 2;
  const Grid& g = F.x2u.grid;
  Regions R;
  R.regions = MaskVolume(g, 0);
  R.transition = Volume<float>(g, 0.f);
  const std::size_t n = opt.thresholds.size();
  parallelFor(static_cast<std::int64_t>(g.voxelCount()), [&](std::int64_t q) {
    if (!F.mask[q]) return;
    double x = F.x2u[q][c];
    int r = 1;
    double st = 0;
    for (double t : opt.thresholds) {
      if (x >= t) ++r;
      double z = std::clamp((x - t) / opt.transitionWidth + 0.5, 0.0, 1.0);
      st += z * z * (3 - 2 * z);
    }
    R.regions[q] = static_cast<std::uint8_t>(r);
    R.transition[q] = n ? static_cast<float>(st / n) : 0.f;
  });
  R.voxelsPerRegion.assign(n + 1, 0);
  for (std::size_t q = 0; q < g.voxelCount(); ++q)
    if (R.regions[q]) ++R.voxelsPerRegion[R.regions[q] - 1];
  return R;
}

}  // namespace anatex
