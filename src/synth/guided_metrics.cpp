#include "anatex/synth/guided_metrics.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>
#include <nanoflann.hpp>

#include "anatex/core/error.h"
#include "anatex/core/image2d.h"
#include "anatex/core/parallel.h"

namespace anatex::synth {

Volume<float> luminance(const Volume<RGB8>& v) {
  Volume<float> L(v.grid);
  for (std::size_t n = 0; n < v.size(); ++n) L[n] = 0.299f * v[n][0] + 0.587f * v[n][1] + 0.114f * v[n][2];
  return L;
}

namespace {

// Mask-normalised separable Gaussian blur of `f` (several channels) along the 3 axes.
void maskedBlur(std::vector<std::array<float, 6>>& f, const MaskVolume& mask, double sigma) {
  const Grid& g = mask.grid;
  int rad = std::max(1, static_cast<int>(std::ceil(2.5 * sigma)));
  std::vector<float> w(2 * rad + 1);
  for (int d = -rad; d <= rad; ++d) w[d + rad] = static_cast<float>(std::exp(-0.5 * d * d / (sigma * sigma)));
  std::vector<float> weight(g.voxelCount());
  for (std::size_t n = 0; n < weight.size(); ++n) weight[n] = mask[n] ? 1.f : 0.f;
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<std::array<float, 6>> out(f.size());
    std::vector<float> wout(weight.size());
    const std::int64_t stride = axis == 0 ? 1 : axis == 1 ? g.size[0] : static_cast<std::int64_t>(g.size[0]) * g.size[1];
    parallelFor(static_cast<std::int64_t>(g.voxelCount()), [&](std::int64_t n) {
      auto ijk = g.unlinear(static_cast<std::size_t>(n));
      std::array<float, 6> acc{};
      float wa = 0;
      for (int d = -rad; d <= rad; ++d) {
        int q = ijk[axis] + d;
        if (q < 0 || q >= g.size[axis]) continue;
        std::int64_t m = n + d * stride;
        float ww = w[d + rad] * weight[m];
        if (ww == 0) continue;
        for (int c = 0; c < 6; ++c) acc[c] += w[d + rad] * f[m][c];
        wa += ww;
      }
      out[n] = acc;
      wout[n] = wa;
    });
    f.swap(out);
    weight.swap(wout);
  }
  for (std::size_t n = 0; n < f.size(); ++n)
    if (weight[n] > 0)
      for (auto& x : f[n]) x /= weight[n];
}

MaskVolume erode(const MaskVolume& m, int steps) {
  MaskVolume cur = m;
  const Grid& g = m.grid;
  for (int s = 0; s < steps; ++s) {
    MaskVolume next = cur;
    parallelFor(static_cast<std::int64_t>(g.voxelCount()), [&](std::int64_t n) {
      if (!cur[n]) return;
      auto [i, j, k] = g.unlinear(static_cast<std::size_t>(n));
      const int d[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
      for (const auto& o : d) {
        int a = i + o[0], b = j + o[1], c = k + o[2];
        if (!g.contains(a, b, c) || !cur.at(a, b, c)) {
          next[n] = 0;
          return;
        }
      }
    });
    cur.data.swap(next.data);
  }
  return cur;
}

}  // namespace

namespace {
OrientationFigures quartiles(std::vector<double> angles) {
  OrientationFigures out;
  out.voxels = angles.size();
  if (angles.empty()) return out;
  auto q = [&](double p) {
    std::vector<double> v = angles;
    std::size_t k = static_cast<std::size_t>(p * (v.size() - 1));
    std::nth_element(v.begin(), v.begin() + k, v.end());
    return v[k];
  };
  out.medianDegrees = q(0.5);
  out.p25Degrees = q(0.25);
  out.p75Degrees = q(0.75);
  return out;
}

// The angle in [0, 90] degrees between the least-variation eigenvector of J restricted to
// the plane [a b] (orthonormal) and a; < 0 where J has no structure in that plane.
double planeAngle(const Mat3& T, const Vec3& a, const Vec3& b) {
  Eigen::Matrix<double, 3, 2> P;
  P.col(0) = a;
  P.col(1) = b;
  Eigen::Matrix2d J2 = P.transpose() * T * P;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(J2);
  if (es.eigenvalues()[1] <= 1e-9) return -1;
  Eigen::Vector2d dir = es.eigenvectors().col(0);  // smallest eigenvalue: along the structure
  return std::acos(std::min(1.0, std::abs(dir[0]))) * 180.0 / M_PI;
}
}  // namespace

FrameOrientation frameOrientation(const Volume<RGB8>& tex, const MaskVolume& mask, const Volume<Vec3f>& du,
                                  const Volume<Vec3f>& dv, double sigma, int erosion) {
  const Grid& g = tex.grid;
  if (!sameGrid(g, mask.grid) || !sameGrid(g, du.grid) || !sameGrid(g, dv.grid))
    fail("orientation: texture, mask and frame volumes must share one grid");
  Volume<float> L = luminance(tex);
  const Mat3 Minvt = g.indexToWorldMatrix().inverse().transpose();
  std::vector<std::array<float, 6>> J(g.voxelCount(), std::array<float, 6>{});
  parallelFor(static_cast<std::int64_t>(g.voxelCount()), [&](std::int64_t n) {
    if (!mask[n]) return;
    auto [i, j, k] = g.unlinear(static_cast<std::size_t>(n));
    Vec3 gi;
    const int d[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int a = 0; a < 3; ++a) {
      int ip = i + d[a][0], jp = j + d[a][1], kp = k + d[a][2], im = i - d[a][0], jm = j - d[a][1], km = k - d[a][2];
      bool hp = g.contains(ip, jp, kp) && mask.at(ip, jp, kp), hm = g.contains(im, jm, km) && mask.at(im, jm, km);
      gi[a] = hp && hm ? 0.5 * (L.at(ip, jp, kp) - L.at(im, jm, km)) : 0.0;
    }
    Vec3 gw = Minvt * gi;
    J[n] = {float(gw[0] * gw[0]), float(gw[0] * gw[1]), float(gw[0] * gw[2]),
            float(gw[1] * gw[1]), float(gw[1] * gw[2]), float(gw[2] * gw[2])};
  });
  maskedBlur(J, mask, sigma);
  MaskVolume inner = erode(mask, erosion);
  std::vector<double> fibre, cross;
  // continuity: |L(x + h du) - L(x)| and |L(x + h e_v) - L(x)|, h = the smallest spacing,
  // L trilinear from in-mask voxels only (a step that reaches outside is skipped)
  const Mat3 worldToIndex = g.indexToWorldMatrix().inverse();
  const double h = g.spacing.minCoeff();
  auto lumAt = [&](const Vec3& p, double& out) {
    const int i0 = static_cast<int>(std::floor(p[0])), j0 = static_cast<int>(std::floor(p[1])),
              k0 = static_cast<int>(std::floor(p[2]));
    const double fx = p[0] - i0, fy = p[1] - j0, fz = p[2] - k0;
    double acc = 0;
    for (int c = 0; c < 8; ++c) {
      const int a = i0 + (c & 1), b = j0 + ((c >> 1) & 1), d = k0 + ((c >> 2) & 1);
      if (!g.contains(a, b, d) || !mask.at(a, b, d)) return false;
      acc += (c & 1 ? fx : 1 - fx) * ((c >> 1) & 1 ? fy : 1 - fy) * ((c >> 2) & 1 ? fz : 1 - fz) * L.at(a, b, d);
    }
    out = acc;
    return true;
  };
  double alongSum = 0, acrossSum = 0;
  std::size_t alongN = 0, acrossN = 0;
  for (std::size_t n = 0; n < g.voxelCount(); ++n) {
    if (!inner[n]) continue;
    Vec3 a = toVec3(du[n]), b = toVec3(dv[n]);
    if (a.norm() < 0.5 || b.norm() < 0.5) continue;
    Mat3 T;
    const auto& q = J[n];
    T << q[0], q[1], q[2], q[1], q[3], q[4], q[2], q[4], q[5];
    const double f = planeAngle(T, a, b);
    if (f >= 0) fibre.push_back(f);
    // the cross-section plane: e_v = dv made orthogonal to du, and du x e_v
    const Vec3 au = a.normalized();
    Vec3 ev = b - b.dot(au) * au;
    if (ev.norm() < 1e-6) continue;
    ev.normalize();
    const double c = planeAngle(T, ev, au.cross(ev));
    if (c >= 0) cross.push_back(c);
    {
      auto [i, j, k] = g.unlinear(n);
      const Vec3 p(i, j, k);
      double l1 = 0;
      if (lumAt(p + worldToIndex * (h * au), l1)) alongSum += std::abs(l1 - L[n]), ++alongN;
      if (lumAt(p + worldToIndex * (h * ev), l1)) acrossSum += std::abs(l1 - L[n]), ++acrossN;
    }
  }
  FrameOrientation out{quartiles(std::move(fibre)), quartiles(std::move(cross))};
  out.alongDifference = alongN ? alongSum / alongN : 0.0;
  out.acrossDifference = acrossN ? acrossSum / acrossN : 0.0;
  return out;
}

OrientationFigures orientationError(const Volume<RGB8>& tex, const MaskVolume& mask, const Volume<Vec3f>& du,
                                    const Volume<Vec3f>& dv, double sigma, int erosion) {
  return frameOrientation(tex, mask, du, dv, sigma, erosion).fibre;
}

namespace {
struct CoordCloud {
  std::vector<std::array<float, 3>> pts;
  std::size_t kdtree_get_point_count() const { return pts.size(); }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return pts[i][d]; }
  template <class B>
  bool kdtree_get_bbox(B&) const {
    return false;
  }
};
}  // namespace

double textureCorrespondence(const Volume<RGB8>& a, const CoordinateField& fa, const Volume<RGB8>& b,
                             const CoordinateField& fb, int stride) {
  if (!sameGrid(a.grid, fa.mask.grid) || !sameGrid(b.grid, fb.mask.grid))
    fail("correspondence: each texture must be on its coordinates' grid");
  CoordCloud cloud;
  std::vector<float> lumB;
  for (std::size_t n = 0; n < b.size(); ++n)
    if (fb.mask[n]) {
      cloud.pts.push_back(fb.x2u[n]);
      lumB.push_back(0.299f * b[n][0] + 0.587f * b[n][1] + 0.114f * b[n][2]);
    }
  if (cloud.pts.empty()) fail("correspondence: the second instance has no voxels with coordinates");
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CoordCloud>, CoordCloud, 3>;
  Tree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  std::vector<double> x, y;
  for (std::size_t n = 0; n < a.size(); n += std::max(1, stride)) {
    if (!fa.mask[n]) continue;
    std::size_t idx = 0;
    float d2 = 0;
    nanoflann::KNNResultSet<float, std::size_t> rs(1);
    rs.init(&idx, &d2);
    tree.findNeighbors(rs, fa.x2u[n].data(), nanoflann::SearchParams(10));
    x.push_back(0.299 * a[n][0] + 0.587 * a[n][1] + 0.114 * a[n][2]);
    y.push_back(lumB[idx]);
  }
  if (x.size() < 3) return 0.0;
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    mx += x[i];
    my += y[i];
  }
  mx /= x.size();
  my /= y.size();
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
  }
  return sxx > 0 && syy > 0 ? sxy / std::sqrt(sxx * syy) : 0.0;
}

ColourStats exemplarRegionStats(const Image2D& ex, const std::vector<int>& labels, int label) {
  if (labels.size() != static_cast<std::size_t>(ex.width) * ex.height)
    fail("region statistics: {} labels for a {}x{} exemplar", labels.size(), ex.width, ex.height);
  ColourStats s;
  Vec3 sum = Vec3::Zero(), sq = Vec3::Zero();
  std::size_t n = 0;
  for (std::size_t p = 0; p < labels.size(); ++p) {
    if (labels[p] != label) continue;
    Vec3 c;
    for (int k = 0; k < 3; ++k) c[k] = ex.pixels[p * ex.channels + (ex.channels >= 3 ? k : 0)];
    sum += c;
    sq += c.cwiseAbs2();
    ++n;
  }
  if (!n) fail("region statistics: no exemplar pixel has region {}", label);
  s.mean = sum / n;
  s.sd = (sq / n - s.mean.cwiseAbs2()).cwiseMax(1.0).cwiseSqrt();
  return s;
}

std::vector<double> regionFidelity(const Volume<RGB8>& tex, const MaskVolume& regions,
                                   const std::vector<ColourStats>& expected) {
  const Grid& g = tex.grid;
  if (!sameGrid(g, regions.grid)) fail("regions: texture and regions must share one grid");
  const int R = static_cast<int>(expected.size());
  Vec3 pooled = Vec3::Zero();
  for (const auto& e : expected) pooled += e.sd.cwiseAbs2();
  pooled = (pooled / std::max(1, R)).cwiseSqrt().cwiseMax(1.0);
  std::vector<std::size_t> total(R, 0), good(R, 0);
  for (std::size_t n = 0; n < g.voxelCount(); ++n) {
    int r = regions[n];
    if (r < 1 || r > R) continue;
    auto [i, j, k] = g.unlinear(n);
    Vec3 m = Vec3::Zero();
    int cnt = 0;
    for (int dk = -1; dk <= 1; ++dk)
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          int a = i + di, b = j + dj, c = k + dk;
          if (!g.contains(a, b, c) || regions.at(a, b, c) != r) continue;
          const RGB8& p = tex.at(a, b, c);
          m += Vec3(p[0], p[1], p[2]);
          ++cnt;
        }
    m /= cnt;
    int best = 0;
    double bestD = 1e300;
    for (int q = 0; q < R; ++q) {
      double d = (m - expected[q].mean).cwiseQuotient(pooled).squaredNorm();
      if (d < bestD) {
        bestD = d;
        best = q;
      }
    }
    ++total[r - 1];
    good[r - 1] += best == r - 1;
  }
  std::vector<double> out(R, 0.0);
  for (int q = 0; q < R; ++q) out[q] = total[q] ? static_cast<double>(good[q]) / total[q] : 0.0;
  return out;
}

}  // namespace anatex::synth
