// MRep topology queries and validation (contract in include/anatex/medial/mrep.h).
#include "anatex/medial/mrep.h"

#include <cmath>

#include "anatex/core/error.h"

namespace anatex {

namespace {

constexpr double kUnitTolerance = 1e-3;

bool finite(const Vec3& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

void checkSpoke(const Spoke& s, const std::string& source, int row, int col, const char* which) {
  if (!finite(s.U) || !std::isfinite(s.r))
    fail("{}: atom[{}][{}]: {} spoke has a non-finite value", source, row, col, which);
  const double n = s.U.norm();
  if (std::abs(n - 1.0) > kUnitTolerance)
    fail("{}: atom[{}][{}]: {} spoke direction U is not unit (|U| = {:.6g})", source, row, col, which, n);
  if (!(s.r > 0.0)) fail("{}: atom[{}][{}]: {} spoke length r = {:.6g} must be > 0", source, row, col, which, s.r);
}

}  // namespace

bool MRep::isCrestAtom(int row, int col) const {
  if (row < 0 || row >= rows || col < 0 || col >= cols) return false;
  if (topology == GridTopology::Elliptical) return col == cols - 1;
  return row == 0 || row == rows - 1 || col == 0 || col == cols - 1;
}

std::vector<std::pair<int, int>> MRep::crestLoop() const {
  std::vector<std::pair<int, int>> loop;
  if (rows <= 0 || cols <= 0) return loop;
  if (topology == GridTopology::Elliptical) {
    // The crest is the last step of every line; lines wrap, so the loop closes by itself.
    loop.reserve(rows);
    for (int i = 0; i < rows; ++i) loop.emplace_back(i, cols - 1);
    return loop;
  }
  // Quad: walk the grid border once. Row 0 left to right, the last column downwards,
  // the last row right to left, column 0 upwards (the corner (0, 0) is not repeated).
  if (rows == 1) {
    for (int j = 0; j < cols; ++j) loop.emplace_back(0, j);
    return loop;
  }
  if (cols == 1) {
    for (int i = 0; i < rows; ++i) loop.emplace_back(i, 0);
    return loop;
  }
  loop.reserve(2 * (rows + cols) - 4);
  for (int j = 0; j < cols; ++j) loop.emplace_back(0, j);
  for (int i = 1; i < rows; ++i) loop.emplace_back(i, cols - 1);
  for (int j = cols - 2; j >= 0; --j) loop.emplace_back(rows - 1, j);
  for (int i = rows - 2; i >= 1; --i) loop.emplace_back(i, 0);
  return loop;
}

void MRep::validate(const std::string& source) const {
  if (topology == GridTopology::Elliptical) {
    if (rows < 3 || cols < 2)
      fail("{}: elliptical grid is {} lines x {} steps; need at least 3 lines and 2 steps (spine and crest)", source,
           rows, cols);
  } else if (rows < 2 || cols < 2) {
    fail("{}: grid is {} x {}; need at least 2 x 2 atoms", source, rows, cols);
  }
  const std::size_t expected = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  if (atoms.size() != expected)
    fail("{}: grid is {} x {} but holds {} atoms (expected {})", source, rows, cols, atoms.size(), expected);
  if (regions.axis != "" && regions.axis != "tau" && regions.axis != "u")
    fail("{}: regions.axis '{}' must be \"tau\" or \"u\"", source, regions.axis);
  for (std::size_t k = 0; k < regions.thresholds.size(); ++k) {
    if (!std::isfinite(regions.thresholds[k]))
      fail("{}: regions.thresholds[{}] is not finite", source, k);
    if (k > 0 && !(regions.thresholds[k] > regions.thresholds[k - 1]))
      fail("{}: regions.thresholds must be increasing (thresholds[{}] = {:.6g})", source, k, regions.thresholds[k]);
  }
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      const MedialAtom& a = atom(i, j);
      if (!finite(a.x)) fail("{}: atom[{}][{}]: position x has a non-finite value", source, i, j);
      checkSpoke(a.spokes[0], source, i, j, "side-0");
      checkSpoke(a.spokes[1], source, i, j, "side-1");
      if (a.crest) checkSpoke(*a.crest, source, i, j, "crest");
      if (a.crestBase && !finite(*a.crestBase))
        fail("{}: atom[{}][{}]: crest base has a non-finite value", source, i, j);
      if (a.crestBase && !a.crest) fail("{}: atom[{}][{}]: crest base given without a crest spoke", source, i, j);
      if (isCrestAtom(i, j) && !a.crest)
        fail("{}: atom[{}][{}]: border (crest) atom has no crest spoke", source, i, j);
    }
  }
}

}  // namespace anatex
