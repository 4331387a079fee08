#pragma once
// Helpers of the smooth-outline tests (tests/render/test_smooth.cpp): issue 19's
// ellipsoid measurement on a rendered cut. bench/bench_smooth.cpp does the same.
#include <cmath>
#include <vector>

#include "anatex/render/cut.h"
#include "anatex/render/outline.h"

namespace anatex::testutil {

inline Mat3 rotation(double axDeg, double ayDeg) {
  return (Eigen::AngleAxisd(axDeg * M_PI / 180, Vec3::UnitX()) * Eigen::AngleAxisd(ayDeg * M_PI / 180, Vec3::UnitY()))
      .toRotationMatrix();
}

inline std::vector<Vec2> shifted(const std::vector<Vec2>& p, double dx, double dy) {
  std::vector<Vec2> o;
  for (const Vec2& q : p) o.emplace_back(q[0] + dx, q[1] + dy);
  return o;
}

// The ellipsoid (y/a)^2 + ... <= 1, y = R^T x (its axes R e_x, R e_y, R e_z), labelled at
// the voxel centres of an axis-aligned grid of `spacing` mm centred on the origin.
inline MaskVolume rotatedEllipsoidLabel(double a, double b, double c, const Mat3& R, double spacing, double margin) {
  Grid g;
  const int n = static_cast<int>(std::ceil((a + margin) / spacing));
  g.size = {2 * n + 1, 2 * n + 1, 2 * n + 1};
  g.spacing = Vec3::Constant(spacing);
  g.origin = Vec3::Constant(-n * spacing);
  MaskVolume m(g, 0);
  for (std::size_t q = 0; q < m.size(); ++q) {
    auto [i, j, k] = g.unlinear(q);
    const Vec3 y = R.transpose() * g.indexToWorld(i, j, k);
    m[q] = (y[0] / a) * (y[0] / a) + (y[1] / b) * (y[1] / b) + (y[2] / c) * (y[2] / c) <= 1 ? 1 : 0;
  }
  return m;
}

// Issue 19's figures of a cut through the centre of an ellipsoid label whose axes are
// the columns of R: the plane spanned by R's columns `ra` (image right, semi-axis a) and
// `ua` (image up, semi-axis b), drawn at 0.1 mm per pixel in white on black (no CT);
// the outline is the 50 % contour of the drawn image (marching squares on the red
// channel at 127.5), in mm, against the analytic ellipse; turning at 0.5 mm steps.
inline OutlineFigures ellipsoidCutFigures(const MaskVolume& label, const Mat3& R, int ra, int ua, double a, double b,
                                          bool smooth, Image2D* image = nullptr) {
  Volume<RGB8> tex(label.grid, RGB8{255, 255, 255});
  RenderScene scene;
  scene.structures.push_back({"ellipsoid", &tex, &label});
  CutOptions co;
  const Vec3 right = R.col(ra), up = R.col(ua);
  co.plane = Plane{Vec3::Zero(), up.cross(right)};  // right = up x n
  co.up = up;
  co.pixelSize = 0.1;
  co.width = static_cast<int>(std::lround(2 * (a + 3) / co.pixelSize)) + 1;
  co.height = static_cast<int>(std::lround(2 * (b + 3) / co.pixelSize)) + 1;
  co.smooth = smooth;
  const Image2D im = renderCut(scene, co);
  std::vector<double> f(static_cast<std::size_t>(im.width) * im.height);
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) f[static_cast<std::size_t>(y) * im.width + x] = im.at(x, y, 0);
  auto cs = isoContours(f, im.width, im.height, 127.5);
  std::size_t best = 0;
  for (std::size_t i = 0; i < cs.size(); ++i)
    if (cs[i].size() > cs[best].size()) best = i;
  std::vector<Vec2> mm;
  if (!cs.empty())
    for (const Vec2& p : cs[best])
      mm.emplace_back((p[0] - 0.5 * (im.width - 1)) * co.pixelSize, -(p[1] - 0.5 * (im.height - 1)) * co.pixelSize);
  if (image) *image = im;
  return ellipseOutlineFigures(mm, a, b, 0.5);
}

}  // namespace anatex::testutil
