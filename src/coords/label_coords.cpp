// Model coordinates straight from a label map (see include/anatex/coords/label_coords.h).
#include "anatex/coords/label_coords.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <type_traits>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/Sparse>
#include <fmt/format.h>

#include "anatex/coords/distance_map.h"
#include "anatex/core/error.h"
#include "anatex/core/parallel.h"

namespace anatex {

MaskVolume selectLabel(const Volume<std::int32_t>& labels, int value, const std::string& source) {
  MaskVolume mask(labels.grid, 0);
  std::size_t hits = 0;
  for (std::size_t n = 0; n < labels.size(); ++n) {
    if (labels[n] == value) {
      mask[n] = 1;
      ++hits;
    }
  }
  if (hits == 0) {
    std::set<std::int32_t> present(labels.data.begin(), labels.data.end());
    std::string list;
    int shown = 0;
    for (std::int32_t p : present) {
      if (shown == 40) {
        list += fmt::format(", ... ({} values)", present.size());
        break;
      }
      list += (shown ? ", " : "") + std::to_string(p);
      ++shown;
    }
    if (present.empty()) list = "none: the image is empty";
    fail("{}: label value {} is not in the image (values present: {})", source, value, list);
  }
  return mask;
}

Grid resampledLabelGrid(const Grid& G, double spacingMm) {
  Grid g = G;
  Vec3 x0;
  for (int a = 0; a < 3; ++a) {
    const double extent = G.size[a] * G.spacing[a];
    const double n = std::max(1.0, std::round(extent / spacingMm));
    g.size[a] = static_cast<int>(std::min(n, 2147483647.0));
    g.spacing[a] = spacingMm;
    const double step = spacingMm / G.spacing[a];
    x0[a] = -0.5 + 0.5 * step + 0.5 * (G.size[a] - n * step);
  }
  g.origin = G.indexToWorld(x0);
  return g;
}

MaskVolume resampleLabel(const MaskVolume& mask, double spacingMm) {
  if (!(spacingMm > 0)) fail("resample label: spacing must be > 0 mm (got {})", spacingMm);
  const Grid& G = mask.grid;
  Grid g = G;
  Vec3 x0;  // the first new voxel centre in old continuous index
  Vec3 step;  // new voxel step in old index units
  double count = 1;
  for (int a = 0; a < 3; ++a) {
    const double extent = G.size[a] * G.spacing[a];
    g.size[a] = std::max(1, static_cast<int>(std::lround(extent / spacingMm)));
    g.spacing[a] = spacingMm;
    step[a] = spacingMm / G.spacing[a];
    // centre the new cells on the old extent [-0.5, size - 0.5] (old index)
    x0[a] = -0.5 + 0.5 * step[a] + 0.5 * (G.size[a] - g.size[a] * step[a]);
    count *= g.size[a];
  }
  if (count > 2147483647.0)
    fail("resample label: {} mm voxels would give {:.0f} voxels (at most 2^31)", spacingMm, count);
  g.origin = G.indexToWorld(x0);
  MaskVolume out(g, 0);
  auto at = [&](int i, int j, int k) -> double {
    i = std::clamp(i, 0, G.size[0] - 1);
    j = std::clamp(j, 0, G.size[1] - 1);
    k = std::clamp(k, 0, G.size[2] - 1);
    return mask.at(i, j, k) ? 1.0 : 0.0;
  };
  parallelFor(g.size[2], [&](std::int64_t k) {
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i) {
        const double x[3] = {x0[0] + i * step[0], x0[1] + j * step[1], x0[2] + static_cast<double>(k) * step[2]};
        int b[3];
        double t[3];
        for (int a = 0; a < 3; ++a) {
          const double c = std::clamp(x[a], 0.0, static_cast<double>(G.size[a] - 1));
          b[a] = std::min(static_cast<int>(std::floor(c)), std::max(0, G.size[a] - 2));
          t[a] = c - b[a];
        }
        double v = 0;
        for (int corner = 0; corner < 8; ++corner) {
          double w = 1;
          for (int a = 0; a < 3; ++a) w *= ((corner >> a) & 1) ? t[a] : 1 - t[a];
          if (w > 0) v += w * at(b[0] + (corner & 1), b[1] + ((corner >> 1) & 1), b[2] + ((corner >> 2) & 1));
        }
        out.at(i, j, static_cast<int>(k)) = v >= 0.5 ? 1 : 0;
      }
  });
  return out;
}

void LabelCoordsOptions::validate() const {
  if (!(capFraction > 0.0 && capFraction < 0.5))
    fail("label coords option capFraction = {} must lie in (0, 0.5)", capFraction);
  if (!(rimFraction > 0.0 && rimFraction < 0.5))
    fail("label coords option rimFraction = {} must lie in (0, 0.5)", rimFraction);
  if (slabs < 0 || slabs == 1 || slabs > 100000)
    fail("label coords option slabs = {} must be 0 (automatic) or in [2, 100000]", slabs);
  if (!(ridgeSharpness > 0.0 && ridgeSharpness <= 1.0))
    fail("label coords option ridgeSharpness = {} must lie in (0, 1]", ridgeSharpness);
  if (minComponentVoxels < 1)
    fail("label coords option minComponentVoxels = {} must be at least 1", minComponentVoxels);
  if (!(solverTolerance > 0.0 && solverTolerance < 1.0))
    fail("label coords option solverTolerance = {} must lie in (0, 1)", solverTolerance);
  if (maxSolverIterations < 1)
    fail("label coords option maxSolverIterations = {} must be at least 1", maxSolverIterations);
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The mask cropped to its bounding box, with its voxel list and world positions.
struct Domain {
  Grid grid;                       // cropped grid (same spacing and direction)
  Index3 lo{0, 0, 0};              // offset of the crop in the input grid
  MaskVolume in;                   // 1 inside
  std::vector<std::size_t> voxels; // linear indices (cropped grid) of the mask voxels
  std::vector<int> slot;           // cropped linear index -> position in voxels, or -1
  std::vector<Vec3> pos;           // world position of voxels[s]
  std::vector<int> comp;           // component of voxels[s] (0 = largest)
  std::vector<std::vector<int>> components;  // slots per component, largest first
};

const int kFace[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};

Domain makeDomain(const MaskVolume& mask) {
  const Grid& G = mask.grid;
  Index3 lo{G.size[0], G.size[1], G.size[2]}, hi{-1, -1, -1};
  for (int k = 0; k < G.size[2]; ++k)
    for (int j = 0; j < G.size[1]; ++j)
      for (int i = 0; i < G.size[0]; ++i)
        if (mask.at(i, j, k)) {
          lo = {std::min(lo[0], i), std::min(lo[1], j), std::min(lo[2], k)};
          hi = {std::max(hi[0], i), std::max(hi[1], j), std::max(hi[2], k)};
        }
  if (hi[0] < 0) fail("label map coordinates: the mask is empty (no voxel is inside)");
  // One voxel of (background) margin where the grid allows: beyond the crop is then
  // either real background or the outside of the grid.
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max(lo[a] - 1, 0);
    hi[a] = std::min(hi[a] + 1, G.size[a] - 1);
  }
  Domain d;
  d.lo = lo;
  d.grid = G;
  d.grid.size = {hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, hi[2] - lo[2] + 1};
  d.grid.origin = G.indexToWorld(lo[0], lo[1], lo[2]);
  d.in = MaskVolume(d.grid, 0);
  d.slot.assign(d.grid.voxelCount(), -1);
  for (int k = 0; k < d.grid.size[2]; ++k)
    for (int j = 0; j < d.grid.size[1]; ++j)
      for (int i = 0; i < d.grid.size[0]; ++i)
        if (mask.at(i + lo[0], j + lo[1], k + lo[2])) {
          std::size_t n = d.grid.linear(i, j, k);
          d.in[n] = 1;
          d.slot[n] = static_cast<int>(d.voxels.size());
          d.voxels.push_back(n);
          d.pos.push_back(d.grid.indexToWorld(i, j, k));
        }

  // 6-connected components (the Laplace stencil's connectivity), largest first.
  d.comp.assign(d.voxels.size(), -1);
  std::vector<std::vector<int>> comps;
  std::vector<int> stack;
  for (std::size_t s0 = 0; s0 < d.voxels.size(); ++s0) {
    if (d.comp[s0] >= 0) continue;
    const int id = static_cast<int>(comps.size());
    comps.emplace_back();
    d.comp[s0] = id;
    stack.assign(1, static_cast<int>(s0));
    while (!stack.empty()) {
      int s = stack.back();
      stack.pop_back();
      comps[id].push_back(s);
      Index3 ijk = d.grid.unlinear(d.voxels[s]);
      for (const auto& f : kFace) {
        int i = ijk[0] + f[0], j = ijk[1] + f[1], k = ijk[2] + f[2];
        if (!d.grid.contains(i, j, k)) continue;
        int t = d.slot[d.grid.linear(i, j, k)];
        if (t >= 0 && d.comp[t] < 0) {
          d.comp[t] = id;
          stack.push_back(t);
        }
      }
    }
  }
  std::vector<int> order(comps.size());
  for (std::size_t c = 0; c < order.size(); ++c) order[c] = static_cast<int>(c);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return comps[a].size() > comps[b].size(); });
  std::vector<int> rank(comps.size());
  for (std::size_t r = 0; r < order.size(); ++r) rank[order[r]] = static_cast<int>(r);
  for (int& c : d.comp) c = rank[c];
  d.components.resize(comps.size());
  for (std::size_t r = 0; r < order.size(); ++r) {
    d.components[r] = std::move(comps[order[r]]);
    std::sort(d.components[r].begin(), d.components[r].end());
  }
  return d;
}

// Unit eigenvectors of the covariance of pts (decreasing eigenvalue).
void principalAxes(const std::vector<Vec3>& pts, Vec3& centroid, Vec3 axes[3]) {
  centroid.setZero();
  for (const Vec3& p : pts) centroid += p;
  centroid /= static_cast<double>(pts.size());
  Mat3 cov = Mat3::Zero();
  for (const Vec3& p : pts) cov += (p - centroid) * (p - centroid).transpose();
  Eigen::SelfAdjointEigenSolver<Mat3> es(cov);
  for (int a = 0; a < 3; ++a) axes[a] = es.eigenvectors().col(2 - a);  // ascending -> descending
}

// Sign convention: the coordinate of largest magnitude is positive.
Vec3 canonicalSign(const Vec3& a) {
  int m = 0;
  for (int c = 1; c < 3; ++c)
    if (std::abs(a[c]) > std::abs(a[m]) + 1e-12) m = c;
  return a[m] < 0 ? Vec3(-a) : a;
}

struct SolveStats {
  int iterations = 0;
  double residual = 0.0;
};

// Solves the zero-flux Laplace equation on the voxels `slots` (one 6-connected
// component) with Dirichlet values fixed[s] (NaN = free); writes out[s] for every slot.
// guess[s] is the initial value of free voxels.
SolveStats solveLaplace(const Domain& d, const std::vector<int>& slots, const std::vector<double>& fixed,
                        const std::vector<double>& guess, std::vector<double>& out,
                        const LabelCoordsOptions& opt) {
  const Vec3 w(1.0 / (d.grid.spacing[0] * d.grid.spacing[0]), 1.0 / (d.grid.spacing[1] * d.grid.spacing[1]),
               1.0 / (d.grid.spacing[2] * d.grid.spacing[2]));
  std::vector<int> local(slots.size(), -1);
  // Map slot -> unknown index via a sorted slot list (slots is sorted).
  auto unknownOf = [&](int s) -> int {
    auto it = std::lower_bound(slots.begin(), slots.end(), s);
    return local[it - slots.begin()];
  };
  int n = 0;
  for (std::size_t q = 0; q < slots.size(); ++q)
    if (std::isnan(fixed[slots[q]])) local[q] = n++;
  for (int s : slots)
    if (!std::isnan(fixed[s])) out[s] = fixed[s];
  SolveStats st;
  if (n == 0) return st;

  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<std::size_t>(n) * 7);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n), x0(n);
  for (std::size_t q = 0; q < slots.size(); ++q) {
    const int r = local[q];
    if (r < 0) continue;
    const int s = slots[q];
    x0[r] = guess[s];
    Index3 ijk = d.grid.unlinear(d.voxels[s]);
    double diag = 0.0;
    for (int f = 0; f < 6; ++f) {
      int i = ijk[0] + kFace[f][0], j = ijk[1] + kFace[f][1], k = ijk[2] + kFace[f][2];
      if (!d.grid.contains(i, j, k)) continue;
      int t = d.slot[d.grid.linear(i, j, k)];
      if (t < 0) continue;  // zero flux through the boundary
      const double wf = w[f / 2];
      diag += wf;
      if (std::isnan(fixed[t]))
        trip.emplace_back(r, unknownOf(t), -wf);
      else
        rhs[r] += wf * fixed[t];
    }
    trip.emplace_back(r, r, diag);
  }
  // With Lower|Upper, Eigen runs CG's sparse product on OpenMP threads; below a few
  // hundred thousand unknowns the per-iteration thread barrier costs more than it saves
  // (20x more on a loaded 2-core machine, measured), so small systems use the serial
  // self-adjoint (Lower) product instead.
  auto run = [&](auto A, auto uplo) {
    using SpMat = decltype(A);
    A.setFromTriplets(trip.begin(), trip.end());
    Eigen::ConjugateGradient<SpMat, decltype(uplo)::value> cg;
    cg.setTolerance(opt.solverTolerance);
    cg.setMaxIterations(opt.maxSolverIterations);
    cg.compute(A);
    Eigen::VectorXd x = cg.solveWithGuess(rhs, x0);
    st.iterations = static_cast<int>(cg.iterations());
    st.residual = cg.error();
    return x;
  };
  constexpr int kParallelUnknowns = 200000;
  Eigen::VectorXd x =
      n >= kParallelUnknowns
          ? run(Eigen::SparseMatrix<double, Eigen::RowMajor>(n, n), std::integral_constant<int, Eigen::Lower | Eigen::Upper>{})
          : run(Eigen::SparseMatrix<double, Eigen::ColMajor>(n, n), std::integral_constant<int, Eigen::Lower>{});
  for (std::size_t q = 0; q < slots.size(); ++q)
    if (local[q] >= 0) out[slots[q]] = x[local[q]];
  return st;
}

// Piecewise-linear interpolation through (xs, ys), xs increasing.
double interp(const std::vector<double>& xs, const std::vector<double>& ys, double x) {
  if (x <= xs.front()) return ys.front();
  if (x >= xs.back()) return ys.back();
  auto it = std::upper_bound(xs.begin(), xs.end(), x);
  std::size_t b = static_cast<std::size_t>(it - xs.begin()), a = b - 1;
  double t = (xs[b] - xs[a]) > 0 ? (x - xs[a]) / (xs[b] - xs[a]) : 0.0;
  return ys[a] + t * (ys[b] - ys[a]);
}

void normalise01(std::vector<double>& u) {
  auto [mn, mx] = std::minmax_element(u.begin(), u.end());
  double lo = *mn, hi = *mx;
  for (double& x : u) x = hi > lo ? (x - lo) / (hi - lo) : 0.5;
}

}  // namespace

LabelCoordsResult labelMapCoordinates(const MaskVolume& mask, const LabelCoordsOptions& opt,
                                      const Progress& progress) {
  opt.validate();
  progress.update("label coords: setup", 0.0);
  LabelCoordsResult res;
  Domain d = makeDomain(mask);
  const std::size_t N = d.voxels.size();
  res.maskVoxels = N;
  res.components = static_cast<int>(d.components.size());
  const Vec3& h = d.grid.spacing;
  const double hMax = h.maxCoeff(), hMin = h.minCoeff();

  // ---- principal axes of the whole mask
  principalAxes(d.pos, res.centroid, res.axis);
  for (int a = 0; a < 2; ++a) res.axis[a] = canonicalSign(res.axis[a]);
  res.axis[2] = res.axis[0].cross(res.axis[1]).normalized();
  std::vector<double> t1(N), t2(N);
  double lo1 = 1e300, hi1 = -1e300;
  for (std::size_t s = 0; s < N; ++s) {
    Vec3 q = d.pos[s] - res.centroid;
    t1[s] = q.dot(res.axis[0]);
    t2[s] = q.dot(res.axis[1]);
    lo1 = std::min(lo1, t1[s]);
    hi1 = std::max(hi1, t1[s]);
  }
  for (int a = 0; a < 3; ++a) {
    double mn = 1e300, mx = -1e300;
    for (std::size_t s = 0; s < N; ++s) {
      double e = (d.pos[s] - res.centroid).dot(res.axis[a]);
      mn = std::min(mn, e);
      mx = std::max(mx, e);
    }
    res.extentMm[a] = mx - mn;
  }
  const double extent1 = hi1 - lo1;
  res.slabs = opt.slabs > 0 ? opt.slabs
                            : std::clamp(static_cast<int>(std::lround(extent1 / (2.0 * hMax))), 4, 128);
  const int K = res.slabs;

  // ---- tau: distances to the background, the boundary voxels and the medial ridge
  progress.update("label coords: distances", 0.05);
  MaskVolume background(d.grid, 0), boundary(d.grid, 0);
  for (std::size_t n = 0; n < d.grid.voxelCount(); ++n) background[n] = d.in[n] ? 0 : 1;
  std::vector<char> isBoundary(N, 0);
  for (std::size_t s = 0; s < N; ++s) {
    Index3 ijk = d.grid.unlinear(d.voxels[s]);
    for (const auto& f : kFace) {
      int i = ijk[0] + f[0], j = ijk[1] + f[1], k = ijk[2] + f[2];
      const bool inCrop = d.grid.contains(i, j, k);
      if ((inCrop && !d.in.at(i, j, k)) || (!inCrop && opt.gridEdgeIsBoundary)) {
        isBoundary[s] = 1;
        break;
      }
    }
    boundary[d.voxels[s]] = isBoundary[s];
  }
  // Off the crop is the outside of the grid (the crop has a background margin elsewhere).
  bool edgeIsBoundary = opt.gridEdgeIsBoundary;
  if (std::none_of(isBoundary.begin(), isBoundary.end(), [](char b) { return b != 0; })) {
    edgeIsBoundary = true;  // the mask fills the grid: its edge is the only boundary there is
    res.gridEdgeUsedAsBoundary = true;
    for (std::size_t s = 0; s < N; ++s) {
      Index3 ijk = d.grid.unlinear(d.voxels[s]);
      for (const auto& f : kFace)
        if (!d.grid.contains(ijk[0] + f[0], ijk[1] + f[1], ijk[2] + f[2])) isBoundary[s] = 1;
      boundary[d.voxels[s]] = isBoundary[s];
    }
  }
  res.gridEdgeUsedAsBoundary = edgeIsBoundary;
  const Volume<float> dB = distanceToSeeds(background, /*outsideIsSeed=*/edgeIsBoundary);
  const Volume<float> db = distanceToSeeds(boundary, false);

  progress.update("label coords: medial ridge", 0.15);
  // d_B along a line; off the crop (= off the grid): 0 when the grid edge is a boundary,
  // unknown (NaN: no peak can be decided there) when it is open.
  const double offGrid = edgeIsBoundary ? 0.0 : kNaN;
  auto dAt = [&](int i, int j, int k) -> double {
    return d.grid.contains(i, j, k) ? static_cast<double>(dB.at(i, j, k)) : offGrid;
  };
  std::vector<std::array<int, 3>> dirs;
  for (int dk = -1; dk <= 1; ++dk)
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        // one of each +/- pair: the first nonzero coordinate is positive
        int first = di != 0 ? di : (dj != 0 ? dj : dk);
        if (first > 0) dirs.push_back({di, dj, dk});
      }
  const Mat3 M = d.grid.indexToWorldMatrix();
  std::vector<double> dirLen(dirs.size());
  for (std::size_t e = 0; e < dirs.size(); ++e)
    dirLen[e] = (M * Vec3(dirs[e][0], dirs[e][1], dirs[e][2])).norm();
  const double kap = opt.ridgeSharpness;
  std::vector<char> ridge(N, 0);
  parallelFor(static_cast<std::int64_t>(N), [&](std::int64_t s) {
    Index3 x = d.grid.unlinear(d.voxels[s]);
    const double d0 = dB[d.voxels[s]];
    const double eqTol = 1e-3 * hMin;
    for (std::size_t e = 0; e < dirs.size(); ++e) {
      const double need = kap * dirLen[e];
      for (int sg = -1; sg <= 1; sg += 2) {  // +e and -e play both roles
        const int ex = sg * dirs[e][0], ey = sg * dirs[e][1], ez = sg * dirs[e][2];
        const double dm = dAt(x[0] - ex, x[1] - ey, x[2] - ez);
        if (!(d0 - dm >= need)) continue;  // also when dm is unknown
        const double dp = dAt(x[0] + ex, x[1] + ey, x[2] + ez);
        if (d0 - dp >= need ||
            (std::abs(dp - d0) <= eqTol && dp - dAt(x[0] + 2 * ex, x[1] + 2 * ey, x[2] + 2 * ez) >= need)) {
          ridge[s] = 1;
          return;
        }
      }
    }
  });
  // Boundary voxels are left out of S: they pass the criterion only where the object is
  // one or two voxels thick along a line (thin parts, convex edges and corners), and as
  // ridge seeds they would pull tau towards 0 right next to the boundary.
  for (std::size_t s = 0; s < N; ++s)
    if (ridge[s] && isBoundary[s]) {
      ridge[s] = 0;
      ++res.thinVoxels;
    }
  for (const auto& cs : d.components) {  // every component with an interior needs a ridge
    bool any = false;
    double mx = -1.0;
    for (int s : cs) {
      any = any || ridge[s];
      if (!isBoundary[s]) mx = std::max(mx, static_cast<double>(dB[d.voxels[s]]));
    }
    if (!any && mx >= 0.0)
      for (int s : cs)
        if (!isBoundary[s] && dB[d.voxels[s]] >= mx - 1e-4 * hMin) ridge[s] = 1;
  }
  MaskVolume ridgeMask(d.grid, 0);
  for (std::size_t s = 0; s < N; ++s) {
    ridgeMask[d.voxels[s]] = ridge[s];
    res.ridgeVoxels += ridge[s] ? 1 : 0;
  }
  const Volume<float> dS = distanceToSeeds(ridgeMask, false);
  std::vector<double> tau(N);
  for (std::size_t s = 0; s < N; ++s) {
    const double a = dS[d.voxels[s]], b = db[d.voxels[s]];
    if (b <= 0.0) {
      tau[s] = 1.0;  // a boundary voxel
    } else {
      tau[s] = a / (a + b);
    }
  }

  // ---- u: Laplace between the two end caps of the principal axis, per component
  progress.update("label coords: u solve", 0.25);
  std::vector<double> u(N, kNaN), v(N, kNaN), fixed(N, kNaN), guess(N, 0.5);
  std::vector<char> fellBack(N, 0);
  const double span1 = extent1 > 0 ? extent1 : 1.0;
  const double capDepth = std::max(opt.capFraction * extent1, hMax);
  for (std::size_t c = 0; c < d.components.size(); ++c) {
    const auto& cs = d.components[c];
    double lo = 1e300, hi = -1e300;
    for (int s : cs) {
      lo = std::min(lo, t1[s]);
      hi = std::max(hi, t1[s]);
    }
    const double range = hi - lo;
    const double depth = std::min(capDepth, range / 3.0);
    const bool solvable = static_cast<int>(cs.size()) >= opt.minComponentVoxels && range >= hMin;
    if (!solvable) {
      for (int s : cs) {
        u[s] = extent1 > 0 ? (t1[s] - lo1) / span1 : 0.5;
        fellBack[s] = 1;
      }
      continue;
    }
    const double a = (lo - lo1) / span1, b = (hi - lo1) / span1;
    for (int s : cs) {
      if (t1[s] <= lo + depth) {
        fixed[s] = a;
        ++res.capU0Voxels;
      } else if (t1[s] >= hi - depth) {
        fixed[s] = b;
        ++res.capU1Voxels;
      }
      guess[s] = (t1[s] - lo1) / span1;
    }
    SolveStats st = solveLaplace(d, cs, fixed, guess, u, opt);
    res.uIterations = std::max(res.uIterations, st.iterations);
    res.uResidual = std::max(res.uResidual, st.residual);
    ++res.solvedComponents;
    progress.update("label coords: u solve", 0.25 + 0.3 * (c + 1.0) / d.components.size());
  }
  for (std::size_t s = 0; s < N; ++s)
    if (!std::isfinite(u[s])) {  // a solve that did not converge to finite values
      u[s] = extent1 > 0 ? (t1[s] - lo1) / span1 : 0.5;
      fellBack[s] = 1;
    }
  normalise01(u);

  // ---- arc-length re-parameterisation of u along the slab-centroid centreline
  auto slabOf = [&](double x) { return std::clamp(static_cast<int>(x * K), 0, K - 1); };
  auto slabCentroids = [&](std::vector<Vec3>& cen, std::vector<double>& ubar, std::vector<int>& count) {
    cen.assign(K, Vec3::Zero());
    ubar.assign(K, 0.0);
    count.assign(K, 0);
    for (std::size_t s = 0; s < N; ++s) {
      int k = slabOf(u[s]);
      cen[k] += d.pos[s];
      ubar[k] += u[s];
      ++count[k];
    }
    for (int k = 0; k < K; ++k)
      if (count[k]) {
        cen[k] /= count[k];
        ubar[k] /= count[k];
      }
  };
  std::vector<Vec3> cen;
  std::vector<double> ubar;
  std::vector<int> count;
  if (opt.arcLengthU && N > 1) {
    slabCentroids(cen, ubar, count);
    std::vector<double> xs, ys;
    Vec3 prev = Vec3::Zero();
    double sAcc = 0.0;
    for (int k = 0; k < K; ++k) {
      if (!count[k]) continue;
      if (!xs.empty()) sAcc += std::max((cen[k] - prev).norm(), 1e-6 * hMin);
      xs.push_back(ubar[k]);
      ys.push_back(sAcc);
      prev = cen[k];
    }
    if (xs.size() >= 2) {
      const std::size_t L = xs.size() - 1;
      const double s0 = xs[1] > xs[0] ? (ys[1] - ys[0]) / (xs[1] - xs[0]) : 0.0;
      const double s1 = xs[L] > xs[L - 1] ? (ys[L] - ys[L - 1]) / (xs[L] - xs[L - 1]) : 0.0;
      xs.insert(xs.begin(), 0.0);
      ys.insert(ys.begin(), ys.front() - s0 * xs[1]);
      xs.push_back(1.0);
      ys.push_back(ys.back() + s1 * (1.0 - xs[xs.size() - 2]));
      const double y0 = ys.front(), y1 = ys.back();
      if (y1 > y0)
        for (double& x : u) x = (interp(xs, ys, x) - y0) / (y1 - y0);
    }
  }

  // ---- v: Laplace between the two rims of equal-u slabs, per component
  progress.update("label coords: v solve", 0.6);
  slabCentroids(cen, ubar, count);
  std::vector<Vec3> tangent(K, res.axis[0]), across(K, res.axis[1]);
  {
    std::vector<int> ne;
    for (int k = 0; k < K; ++k)
      if (count[k]) ne.push_back(k);
    for (std::size_t p = 0; p < ne.size(); ++p) {
      Vec3 t = cen[ne[std::min(p + 1, ne.size() - 1)]] - cen[ne[p > 0 ? p - 1 : 0]];
      if (t.norm() > 1e-9) tangent[ne[p]] = t.dot(res.axis[0]) < 0 ? Vec3(-t.normalized()) : t.normalized();
    }
    std::vector<Mat3> cov(K, Mat3::Zero());
    for (std::size_t s = 0; s < N; ++s) {
      int k = slabOf(u[s]);
      Vec3 q = d.pos[s] - cen[k];
      q -= q.dot(tangent[k]) * tangent[k];
      cov[k] += q * q.transpose();
    }
    Vec3 prevAxis = res.axis[1];
    for (int k : ne) {
      Vec3 a = prevAxis - prevAxis.dot(tangent[k]) * tangent[k];
      if (count[k] >= 3) {
        Eigen::SelfAdjointEigenSolver<Mat3> es(cov[k]);
        if (es.eigenvalues()[2] > 1e-12) a = es.eigenvectors().col(2);
      }
      if (a.norm() < 1e-9) a = res.axis[1];
      a.normalize();
      if (a.dot(prevAxis) < 0) a = -a;
      across[k] = a;
      prevAxis = a;
    }
  }
  std::fill(fixed.begin(), fixed.end(), kNaN);
  std::vector<double> p2(N);
  for (std::size_t s = 0; s < N; ++s) p2[s] = (d.pos[s] - cen[slabOf(u[s])]).dot(across[slabOf(u[s])]);
  for (std::size_t c = 0; c < d.components.size(); ++c) {
    const auto& cs = d.components[c];
    std::vector<double> lo(K, 1e300), hi(K, -1e300);
    for (int s : cs) {
      int k = slabOf(u[s]);
      lo[k] = std::min(lo[k], p2[s]);
      hi[k] = std::max(hi[k], p2[s]);
    }
    std::size_t n0 = 0, n1 = 0;
    if (static_cast<int>(cs.size()) >= opt.minComponentVoxels) {
      for (int s : cs) {
        int k = slabOf(u[s]);
        const double w = hi[k] - lo[k];
        if (w < 2.0 * hMin) continue;  // fewer than three voxels across
        if (p2[s] <= lo[k] + opt.rimFraction * w) {
          fixed[s] = 0.0;
          ++n0;
        } else if (p2[s] >= hi[k] - opt.rimFraction * w) {
          fixed[s] = 1.0;
          ++n1;
        }
      }
    }
    if (n0 == 0 || n1 == 0) {  // no usable rims: projection fallback
      double mn = 1e300, mx = -1e300;
      for (int s : cs) {
        mn = std::min(mn, t2[s]);
        mx = std::max(mx, t2[s]);
      }
      for (int s : cs) {
        fixed[s] = kNaN;
        v[s] = mx > mn ? (t2[s] - mn) / (mx - mn) : 0.5;
        fellBack[s] = 1;
      }
      continue;
    }
    res.capV0Voxels += n0;
    res.capV1Voxels += n1;
    for (int s : cs) {
      int k = slabOf(u[s]);
      guess[s] = hi[k] > lo[k] ? (p2[s] - lo[k]) / (hi[k] - lo[k]) : 0.5;
    }
    SolveStats st = solveLaplace(d, cs, fixed, guess, v, opt);
    res.vIterations = std::max(res.vIterations, st.iterations);
    res.vResidual = std::max(res.vResidual, st.residual);
    progress.update("label coords: v solve", 0.6 + 0.35 * (c + 1.0) / d.components.size());
  }

  // ---- assemble the field on the input grid
  progress.update("label coords: output", 0.97);
  CoordinateField& F = res.field;
  F.x2u = Volume<Vec3f>(mask.grid, kUndefinedCoords);
  F.mask = MaskVolume(mask.grid, 0);
  F.part = MaskVolume(mask.grid, PartOutside);
  res.tauMin = 1e300;
  res.tauMax = -1e300;
  for (std::size_t s = 0; s < N; ++s) {
    res.fallbackVoxels += fellBack[s] ? 1 : 0;
    const double uu = std::clamp(u[s], 0.0, 1.0), vv = std::clamp(v[s], 0.0, 1.0),
                 tt = std::clamp(tau[s], 0.0, 1.0);
    if (!std::isfinite(u[s]) || !std::isfinite(v[s]) || !std::isfinite(tau[s])) continue;
    Index3 ijk = d.grid.unlinear(d.voxels[s]);
    std::size_t n = mask.grid.linear(ijk[0] + d.lo[0], ijk[1] + d.lo[1], ijk[2] + d.lo[2]);
    F.x2u[n] = {static_cast<float>(uu), static_cast<float>(vv), static_cast<float>(tt)};
    F.mask[n] = 1;
    F.part[n] = PartLabelMap;
    ++res.definedVoxels;
    res.tauMin = std::min(res.tauMin, tt);
    res.tauMax = std::max(res.tauMax, tt);
  }
  if (res.definedVoxels == 0) res.tauMin = res.tauMax = 0.0;
  res.coverage = static_cast<double>(res.definedVoxels) / static_cast<double>(N);
  progress.update("label coords: done", 1.0);
  return res;
}

}  // namespace anatex
