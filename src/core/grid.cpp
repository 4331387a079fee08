#include "anatex/core/grid.h"

#include <cmath>

#include <fmt/format.h>

namespace anatex {

Grid Grid::covering(const Vec3& lo, const Vec3& hi, double spacing) {
  Grid g;
  g.spacing = Vec3::Constant(spacing);
  for (int a = 0; a < 3; ++a) {
    double extent = std::max(0.0, hi[a] - lo[a]);
    g.size[a] = static_cast<int>(std::ceil(extent / spacing)) + 1;
    // centre the grid on the box
    double span = (g.size[a] - 1) * spacing;
    g.origin[a] = 0.5 * (lo[a] + hi[a]) - 0.5 * span;
  }
  return g;
}

std::string Grid::toString() const {
  return fmt::format("{}x{}x{} voxels, spacing ({:.4g}, {:.4g}, {:.4g}) mm, origin ({:.4g}, {:.4g}, {:.4g}) mm LPS",
                     size[0], size[1], size[2], spacing[0], spacing[1], spacing[2], origin[0], origin[1],
                     origin[2]);
}

bool sameGrid(const Grid& a, const Grid& b, double tol) {
  if (a.size != b.size) return false;
  if ((a.origin - b.origin).cwiseAbs().maxCoeff() > tol * std::max(1.0, a.spacing.maxCoeff())) return false;
  if ((a.spacing - b.spacing).cwiseAbs().maxCoeff() > tol * a.spacing.maxCoeff()) return false;
  if ((a.direction - b.direction).cwiseAbs().maxCoeff() > tol) return false;
  return true;
}

}  // namespace anatex
