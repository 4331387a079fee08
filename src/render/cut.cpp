#include "anatex/render/cut.h"

#include <algorithm>
#include <cmath>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"
#include "anatex/render/boundary.h"
#include "anatex/render/sampling.h"

namespace anatex {

double cutPeakBytes(double pixels) { return 16.0 * pixels; }
double cutawayPeakBytes(double pixels) { return 96.0 * pixels; }

void CutOptions::validate() const {
  plane.validate("cut.plane");
  if (!std::isfinite(up[0]) || !std::isfinite(up[1]) || !std::isfinite(up[2]) || up.norm() < 1e-9)
    fail("cut.up: must be a finite non-zero vector");
  if (!std::isfinite(pixelSize) || pixelSize <= 0) fail("cut.pixelSize: must be > 0 mm (got {})", pixelSize);
  if (width < 1 || width > 16384) fail("cut.width: must be in 1..16384 (got {})", width);
  if (height < 1 || height > 16384) fail("cut.height: must be in 1..16384 (got {})", height);
  window.validate("cut.window");
  if (!(textureOpacity >= 0 && textureOpacity <= 1))
    fail("cut.textureOpacity: must be in [0, 1] (got {})", textureOpacity);
}

CutFrame cutFrame(const Plane& plane, const Vec3& preferredUp) {
  CutFrame f;
  f.normal = plane.unitNormal();
  const double minSin = std::sin(M_PI / 180.0);  // 1 degree
  Vec3 candidates[3] = {preferredUp.normalized(), Vec3(0, -1, 0), Vec3(1, 0, 0)};
  for (const Vec3& c : candidates) {
    Vec3 u = c - c.dot(f.normal) * f.normal;
    if (u.norm() > minSin) {
      f.up = u.normalized();
      break;
    }
  }
  f.right = f.up.cross(f.normal).normalized();
  return f;
}

Vec3 cutPixelToWorld(const CutOptions& o, double x, double y) {
  CutFrame f = cutFrame(o.plane, o.up);
  return o.plane.point + (x - 0.5 * (o.width - 1)) * o.pixelSize * f.right -
         (y - 0.5 * (o.height - 1)) * o.pixelSize * f.up;
}

void fitCutToMask(CutOptions& o, const MaskVolume& mask, double marginMM, int longSide) {
  CutFrame f = cutFrame(o.plane, o.up);
  const Grid& g = mask.grid;
  double ex = 0, ey = 0;
  bool any = false;
  const double near = 0.87 * g.spacing.maxCoeff();
  for (std::size_t q = 0; q < mask.size(); ++q)
    if (mask[q]) {
      auto [i, j, k] = g.unlinear(q);
      Vec3 d = g.indexToWorld(i, j, k) - o.plane.point;
      if (std::abs(d.dot(f.normal)) > near) continue;
      ex = std::max(ex, std::abs(d.dot(f.right)));
      ey = std::max(ey, std::abs(d.dot(f.up)));
      any = true;
    }
  if (!any) fail("cut.plane: does not meet the structure to fit");
  // the long side spans longSide pixels: 2 (e + margin) = (longSide - 1) ps, exactly
  if (longSide > 1) o.pixelSize = 2 * (std::max(ex, ey) + marginMM) / (longSide - 1);
  double ps = o.pixelSize > 0 ? o.pixelSize : 0.5;
  o.width = std::clamp(static_cast<int>(std::ceil(2 * (ex + marginMM) / ps - 1e-9)) + 1, 1, 4096);
  o.height = std::clamp(static_cast<int>(std::ceil(2 * (ey + marginMM) / ps - 1e-9)) + 1, 1, 4096);
}

Image2D renderCut(const RenderScene& scene, const CutOptions& o, const Progress& progress) {
  std::vector<int> ignored;
  return renderCut(scene, o, ignored, progress);
}

Image2D renderCut(const RenderScene& scene, const CutOptions& o, std::vector<int>& structureAtPixel,
                  const Progress& progress) {
  o.validate();
  scene.validate();
  CutFrame f = cutFrame(o.plane, o.up);
  Image2D img(o.width, o.height, 3);
  structureAtPixel.assign(static_cast<std::size_t>(o.width) * o.height, 0);
  std::vector<render::GridMap> maps;
  for (const auto& s : scene.structures) maps.emplace_back(s.mask->grid);
  const std::vector<std::size_t> order = drawingOrder(scene);  // the smallest structure on top
  // The boundary fields: the scene's, or built here (render/boundary.h).
  std::vector<Volume<float>> built;
  std::vector<const Volume<float>*> fields(scene.structures.size(), nullptr);
  std::vector<double> outsideValue(scene.structures.size(), 1.0), exactWithin(fields.size(), 1.0);
  if (o.smooth) {
    built.reserve(scene.structures.size());
    for (std::size_t s = 0; s < scene.structures.size(); ++s) {
      const TexturedStructure& st = scene.structures[s];
      if (st.boundary) {
        fields[s] = st.boundary;
      } else {
        built.push_back(smoothBoundary(*st.mask));
        fields[s] = &built.back();
      }
      outsideValue[s] = st.mask->grid.spacing.maxCoeff();
      exactWithin[s] = 0.5 * st.mask->grid.spacing.maxCoeff() + 2 * o.pixelSize;
    }
  }
  render::GridMap ctMap = scene.ct ? render::GridMap(scene.ct->grid) : render::GridMap();
  auto pixelWorld = [&](int x, int y) {
    return Vec3(o.plane.point + (x - 0.5 * (o.width - 1)) * o.pixelSize * f.right -
                (y - 0.5 * (o.height - 1)) * o.pixelSize * f.up);
  };
  // Structures with a TextureSource: the colours of every pixel they cover, asked for in
  // one call (first the pixels, in row order, then the source).
  std::vector<std::vector<std::int32_t>> sourceIndex(scene.structures.size());
  std::vector<std::vector<RGB8>> sourceColour(scene.structures.size());
  for (std::size_t s = 0; s < scene.structures.size() && o.smooth; ++s) {
    const TexturedStructure& st = scene.structures[s];
    if (!st.source) continue;
    std::vector<std::int32_t>& index = sourceIndex[s];
    index.assign(static_cast<std::size_t>(o.width) * o.height, -1);
    parallelFor(o.height, [&](std::int64_t y) {
      for (int x = 0; x < o.width; ++x) {
        const Vec3 p = maps[s].point(pixelWorld(x, static_cast<int>(y)));
        if (!render::inDomain(st.mask->grid, p)) continue;
        const double phi = render::boundaryValue(*fields[s], p, outsideValue[s], exactWithin[s]);
        if (0.5 - 0.5 * phi / o.pixelSize > 0) index[static_cast<std::size_t>(y) * o.width + x] = 0;
      }
    });
    std::vector<Vec3> points;
    for (std::size_t n = 0; n < index.size(); ++n)
      if (index[n] == 0) {
        index[n] = static_cast<std::int32_t>(points.size());
        points.push_back(pixelWorld(static_cast<int>(n % o.width), static_cast<int>(n / o.width)));
      }
    sourceColour[s] = st.source->colours(points, o.pixelSize, progress);
    if (sourceColour[s].size() != points.size())
      fail("scene.structures[{}].source: gave {} colours for {} points", s, sourceColour[s].size(), points.size());
  }
  // Rows in blocks so that progress is reported (and may cancel) from this thread.
  const int block = 64;
  for (int y0 = 0; y0 < o.height; y0 += block) {
    int y1 = std::min(o.height, y0 + block);
    parallelFor(y1 - y0, [&](std::int64_t r) {
      int y = y0 + static_cast<int>(r);
      for (int x = 0; x < o.width; ++x) {
        const Vec3 w = pixelWorld(x, y);
        double rgb[3] = {o.background[0] * 1.0, o.background[1] * 1.0, o.background[2] * 1.0};
        if (scene.ct) {
          Vec3 p = ctMap.point(w);
          if (render::inDomain(scene.ct->grid, p)) {
            double gray = 255.0 * o.window.gray(render::trilinear(*scene.ct, p));
            rgb[0] = rgb[1] = rgb[2] = gray;
          }
        }
        if (o.smooth) {
          // front to back in coverage: T is the part of the pixel no structure covers yet,
          // base the weight of what lies below (the uncovered part and, with
          // textureOpacity < 1, what shows through the first structure that covers)
          double acc[3] = {0, 0, 0}, T = 1, base = 0;
          for (std::size_t s : order) {
            if (T <= 1e-6) break;
            const TexturedStructure& st = scene.structures[s];
            Vec3 p = maps[s].point(w);
            if (!render::inDomain(st.mask->grid, p)) continue;  // beyond the grid: outside
            double phi = render::boundaryValue(*fields[s], p, outsideValue[s], exactWithin[s]);
            double cov = std::clamp(0.5 - 0.5 * phi / o.pixelSize, 0.0, 1.0);
            if (cov <= 0) continue;
            double t[3];
            const std::int32_t si = st.source ? sourceIndex[s][static_cast<std::size_t>(y) * o.width + x] : -1;
            if (si >= 0) {
              for (int c = 0; c < 3; ++c) t[c] = sourceColour[s][static_cast<std::size_t>(si)][c];
            } else {
              render::maskedTextureNear(*st.texture, *st.mask, p, t);
            }
            for (int c = 0; c < 3; ++c) acc[c] += T * cov * o.textureOpacity * t[c];
            base += T * cov * (1 - o.textureOpacity);
            T *= 1 - cov;
            int& at = structureAtPixel[static_cast<std::size_t>(y) * o.width + x];
            if (at == 0 && cov >= 0.5) at = static_cast<int>(s) + 1;
          }
          for (int c = 0; c < 3; ++c) rgb[c] = acc[c] + (T + base) * rgb[c];
        }
        for (std::size_t s : order) {
          if (o.smooth) break;
          const TexturedStructure& st = scene.structures[s];
          Vec3 p = maps[s].point(w);
          if (!render::nearestMask(*st.mask, p)) continue;
          double t[3];
          render::maskedTexture(*st.texture, *st.mask, p, t);
          for (int c = 0; c < 3; ++c) rgb[c] = o.textureOpacity * t[c] + (1 - o.textureOpacity) * rgb[c];
          structureAtPixel[static_cast<std::size_t>(y) * o.width + x] = static_cast<int>(s) + 1;
          break;
        }
        for (int c = 0; c < 3; ++c)
          img.at(x, y, c) = static_cast<std::uint8_t>(std::lround(std::clamp(rgb[c], 0.0, 255.0)));
      }
    });
    progress.update("cut", static_cast<double>(y1) / o.height);
  }
  return img;
}

}  // namespace anatex
