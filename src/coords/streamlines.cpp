#include "anatex/coords/streamlines.h"

#include <algorithm>
#include <cmath>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"

namespace anatex {

void StreamlineOptions::validate() const {
  if (!(seedSpacing > 0)) fail("--seed-spacing: must be > 0 mm (got {})", seedSpacing);
  if (!(step > 0)) fail("--step: must be > 0 mm (got {})", step);
  if (maxSteps < 1) fail("streamlines: maxSteps must be >= 1");
}

Vec3 sampleTrilinear(const Volume<Vec3f>& v, const Vec3& p) {
  const Grid& g = v.grid;
  double x = std::clamp(p[0], 0.0, g.size[0] - 1.0), y = std::clamp(p[1], 0.0, g.size[1] - 1.0),
         z = std::clamp(p[2], 0.0, g.size[2] - 1.0);
  int i = std::min(static_cast<int>(x), std::max(0, g.size[0] - 2));
  int j = std::min(static_cast<int>(y), std::max(0, g.size[1] - 2));
  int k = std::min(static_cast<int>(z), std::max(0, g.size[2] - 2));
  double fx = x - i, fy = y - j, fz = z - k;
  Vec3 out = Vec3::Zero();
  for (int c = 0; c < 8; ++c) {
    int a = i + (c & 1), b = j + ((c >> 1) & 1), d = k + ((c >> 2) & 1);
    if (!g.contains(a, b, d)) continue;
    double w = ((c & 1) ? fx : 1 - fx) * (((c >> 1) & 1) ? fy : 1 - fy) * (((c >> 2) & 1) ? fz : 1 - fz);
    out += w * toVec3(v.at(a, b, d));
  }
  return out;
}

Polylines traceStreamlines(const Volume<Vec3f>& du, const MaskVolume& mask, const StreamlineOptions& opt) {
  opt.validate();
  const Grid& g = du.grid;
  if (!sameGrid(g, mask.grid)) fail("streamlines: du and mask are on different grids");
  std::vector<Vec3> seeds;
  int stride[3];
  for (int a = 0; a < 3; ++a) stride[a] = std::max(1, static_cast<int>(std::lround(opt.seedSpacing / g.spacing[a])));
  for (int k = stride[2] / 2; k < g.size[2]; k += stride[2])
    for (int j = stride[1] / 2; j < g.size[1]; j += stride[1])
      for (int i = stride[0] / 2; i < g.size[0]; i += stride[0])
        if (mask.at(i, j, k)) seeds.emplace_back(i, j, k);
  const Mat3 toIndex = g.indexToWorldMatrix().inverse();
  const Mat3 toWorld = g.indexToWorldMatrix();
  auto inside = [&](const Vec3& p) {
    int i = static_cast<int>(std::lround(p[0])), j = static_cast<int>(std::lround(p[1])),
        k = static_cast<int>(std::lround(p[2]));
    return g.contains(i, j, k) && mask.at(i, j, k);
  };
  Polylines out;
  out.lines.resize(seeds.size());
  parallelForDynamic(static_cast<std::int64_t>(seeds.size()), 16, [&](std::int64_t s) {
    auto trace = [&](double sign) {
      std::vector<Vec3> pts;
      Vec3 p = seeds[s];
      Vec3 prev = sign * sampleTrilinear(du, p);
      if (prev.norm() < 0.1) return pts;
      prev.normalize();
      for (int it = 0; it < opt.maxSteps; ++it) {
        auto dir = [&](const Vec3& q) {
          Vec3 d = sampleTrilinear(du, q);
          if (d.dot(prev) < 0) d = -d;
          return d;
        };
        Vec3 d1 = dir(p);
        if (d1.norm() < 0.1) break;
        Vec3 mid = p + toIndex * (0.5 * opt.step * d1.normalized());
        Vec3 d2 = dir(mid);
        if (d2.norm() < 0.1) break;
        Vec3 next = p + toIndex * (opt.step * d2.normalized());
        if (!inside(next)) break;
        prev = d2.normalized();
        p = next;
        pts.push_back(p);
      }
      return pts;
    };
    std::vector<Vec3> back = trace(-1.0), fwd = trace(1.0);
    std::vector<Vec3>& line = out.lines[s];
    line.reserve(back.size() + fwd.size() + 1);
    for (auto it = back.rbegin(); it != back.rend(); ++it) line.push_back(g.origin + toWorld * *it);
    line.push_back(g.origin + toWorld * seeds[s]);
    for (const auto& q : fwd) line.push_back(g.origin + toWorld * q);
    double len = 0;
    for (std::size_t q = 1; q < line.size(); ++q) len += (line[q] - line[q - 1]).norm();
    if (len < opt.minLength) line.clear();
  });
  out.lines.erase(std::remove_if(out.lines.begin(), out.lines.end(), [](const auto& l) { return l.empty(); }),
                  out.lines.end());
  return out;
}

}  // namespace anatex
