#include "anatex/render/slices.h"

#include <algorithm>
#include <cmath>

#include "anatex/core/error.h"

namespace anatex {

RGB8 viridis(double t) {
  t = std::clamp(t, 0.0, 1.0);
  // piecewise-linear through a few points of a blue-teal-green-yellow ramp
  static const double P[5][3] = {{68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
  double x = t * 4.0;
  int i = std::min(3, static_cast<int>(x));
  double f = x - i;
  RGB8 c;
  for (int k = 0; k < 3; ++k) c[k] = static_cast<std::uint8_t>(std::lround(P[i][k] + f * (P[i + 1][k] - P[i][k])));
  return c;
}

RGB8 grayMap(double t) {
  auto g = static_cast<std::uint8_t>(std::lround(255.0 * std::clamp(t, 0.0, 1.0)));
  return {g, g, g};
}

RGB8 labelColor(int label) {
  if (label <= 0) return {0, 0, 0};
  static const RGB8 P[8] = {{230, 159, 0},  {86, 180, 233}, {0, 158, 115}, {240, 228, 66},
                            {0, 114, 178},  {213, 94, 0},   {204, 121, 167}, {200, 200, 200}};
  return P[(label - 1) % 8];
}

namespace {
struct SliceGeom {
  int w, h;
  // voxel of pixel (x, y)
  Index3 voxel(int axis, int index, int x, int y, const Grid& g) const {
    if (axis == 2) return {x, y, index};
    if (axis == 1) return {x, index, g.size[2] - 1 - y};
    return {index, x, g.size[2] - 1 - y};
  }
};
SliceGeom geomOf(const Grid& g, int axis, int index) {
  if (axis < 0 || axis > 2) fail("slice: axis must be 0, 1 or 2 (got {})", axis);
  if (index < 0 || index >= g.size[axis]) fail("slice: index {} outside 0..{}", index, g.size[axis] - 1);
  if (axis == 2) return {g.size[0], g.size[1]};
  if (axis == 1) return {g.size[0], g.size[2]};
  return {g.size[1], g.size[2]};
}
}  // namespace

Image2D sliceImage(const Volume<float>& v, int axis, int index, double lo, double hi, const ColorMap& cmap,
                   const MaskVolume* mask, RGB8 background) {
  SliceGeom s = geomOf(v.grid, axis, index);
  Image2D img(s.w, s.h, 3);
  double span = hi > lo ? hi - lo : 1.0;
  for (int y = 0; y < s.h; ++y)
    for (int x = 0; x < s.w; ++x) {
      auto [i, j, k] = s.voxel(axis, index, x, y, v.grid);
      RGB8 c = (mask && !mask->at(i, j, k)) ? background : cmap((v.at(i, j, k) - lo) / span);
      for (int ch = 0; ch < 3; ++ch) img.at(x, y, ch) = c[ch];
    }
  return img;
}

Image2D sliceImage(const Volume<RGB8>& v, int axis, int index) {
  SliceGeom s = geomOf(v.grid, axis, index);
  Image2D img(s.w, s.h, 3);
  for (int y = 0; y < s.h; ++y)
    for (int x = 0; x < s.w; ++x) {
      auto [i, j, k] = s.voxel(axis, index, x, y, v.grid);
      for (int ch = 0; ch < 3; ++ch) img.at(x, y, ch) = v.at(i, j, k)[ch];
    }
  return img;
}

Image2D labelSliceImage(const MaskVolume& labels, int axis, int index) {
  SliceGeom s = geomOf(labels.grid, axis, index);
  Image2D img(s.w, s.h, 3);
  for (int y = 0; y < s.h; ++y)
    for (int x = 0; x < s.w; ++x) {
      auto [i, j, k] = s.voxel(axis, index, x, y, labels.grid);
      RGB8 c = labelColor(labels.at(i, j, k));
      for (int ch = 0; ch < 3; ++ch) img.at(x, y, ch) = c[ch];
    }
  return img;
}

Image2D montage(const std::vector<Image2D>& images, int columns, int pad) {
  if (images.empty()) fail("montage: no images");
  columns = std::max(1, std::min<int>(columns, static_cast<int>(images.size())));
  int cw = 0, ch = 0;
  for (const auto& im : images) {
    cw = std::max(cw, im.width);
    ch = std::max(ch, im.height);
  }
  int rows = (static_cast<int>(images.size()) + columns - 1) / columns;
  Image2D out(columns * cw + (columns + 1) * pad, rows * ch + (rows + 1) * pad, 3, 24);
  for (std::size_t n = 0; n < images.size(); ++n) {
    const Image2D& im = images[n];
    int ox = pad + static_cast<int>(n % columns) * (cw + pad), oy = pad + static_cast<int>(n / columns) * (ch + pad);
    ox += (cw - im.width) / 2;
    oy += (ch - im.height) / 2;
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x)
        for (int c = 0; c < 3; ++c) {
          int src = im.channels >= 3 ? c : 0;
          out.at(ox + x, oy + y, c) = im.at(x, y, src);
        }
  }
  return out;
}

Volume<float> channel(const Volume<Vec3f>& v, int c) {
  Volume<float> out(v.grid);
  for (std::size_t n = 0; n < v.size(); ++n) out[n] = v[n][c];
  return out;
}

}  // namespace anatex

#include "anatex/coords/coordinate_field.h"

namespace anatex {

Image2D coordinatePreview(const CoordinateField& F, const MaskVolume& regions) {
  const Grid& g = F.mask.grid;
  Vec3 c = Vec3::Zero();
  std::size_t n = 0;
  for (std::size_t q = 0; q < g.voxelCount(); ++q)
    if (F.mask[q]) {
      auto [i, j, k] = g.unlinear(q);
      c += Vec3(i, j, k);
      ++n;
    }
  if (n) c /= static_cast<double>(n);
  Volume<float> ch[3] = {channel(F.x2u, 0), channel(F.x2u, 1), channel(F.x2u, 2)};
  std::vector<Image2D> cells;
  for (int axis : {2, 1, 0}) {
    int index = std::clamp(static_cast<int>(std::lround(c[axis])), 0, g.size[axis] - 1);
    for (int q = 0; q < 3; ++q) cells.push_back(sliceImage(ch[q], axis, index, 0.0, 1.0, viridis, &F.mask));
    cells.push_back(labelSliceImage(regions, axis, index));
  }
  return montage(cells, 4);
}

}  // namespace anatex
