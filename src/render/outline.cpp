#include "anatex/render/outline.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace anatex {

std::vector<std::vector<Vec2>> isoContours(const std::vector<double>& f, int w, int h, double level) {
  // The padded field: one sample below the level around the image, so contours close.
  const int W = w + 2, H = h + 2;
  const double below = level - 1;
  auto value = [&](int x, int y) {  // padded coordinates
    if (x <= 0 || y <= 0 || x > w || y > h) return below;
    return f[static_cast<std::size_t>(y - 1) * w + (x - 1)];
  };
  // Edge ids: horizontal edge from (x, y) to (x+1, y): 2 * (y * W + x); vertical from
  // (x, y) to (x, y+1): 2 * (y * W + x) + 1. Each crossing edge gets one point.
  const std::size_t nEdges = 2 * static_cast<std::size_t>(W) * H;
  std::vector<std::array<int, 2>> edgeSegs(nEdges, {-1, -1});
  std::vector<std::array<std::size_t, 2>> segs;
  auto point = [&](std::size_t e) {
    int x = static_cast<int>((e / 2) % W), y = static_cast<int>((e / 2) / W);
    int x1 = (e & 1) ? x : x + 1, y1 = (e & 1) ? y + 1 : y;
    double a = value(x, y), b = value(x1, y1);
    double t = (level - a) / (b - a);
    // back to image pixel coordinates (the padding shifts by one)
    return Vec2(x - 1 + t * (x1 - x), y - 1 + t * (y1 - y));
  };
  auto addSeg = [&](std::size_t a, std::size_t b) {
    int id = static_cast<int>(segs.size());
    segs.push_back({a, b});
    for (std::size_t e : {a, b}) {
      auto& s = edgeSegs[e];
      (s[0] < 0 ? s[0] : s[1]) = id;
    }
  };
  for (int y = 0; y + 1 < H; ++y)
    for (int x = 0; x + 1 < W; ++x) {
      const double v00 = value(x, y), v10 = value(x + 1, y), v01 = value(x, y + 1), v11 = value(x + 1, y + 1);
      const int code = (v00 >= level) | (v10 >= level) << 1 | (v11 >= level) << 2 | (v01 >= level) << 3;
      if (code == 0 || code == 15) continue;
      const std::size_t top = 2 * (static_cast<std::size_t>(y) * W + x), left = top + 1,
                        bottom = 2 * (static_cast<std::size_t>(y + 1) * W + x), right = 2 * (static_cast<std::size_t>(y) * W + x + 1) + 1;
      switch (code) {
        case 1: case 14: addSeg(left, top); break;
        case 2: case 13: addSeg(top, right); break;
        case 3: case 12: addSeg(left, right); break;
        case 4: case 11: addSeg(right, bottom); break;
        case 6: case 9: addSeg(top, bottom); break;
        case 7: case 8: addSeg(left, bottom); break;
        case 5: case 10: {
          const bool centreIn = 0.25 * (v00 + v10 + v01 + v11) >= level;
          // code 5: corners 00 and 11 inside
          if ((code == 5) == centreIn) {
            addSeg(left, bottom);
            addSeg(top, right);
          } else {
            addSeg(left, top);
            addSeg(right, bottom);
          }
          break;
        }
        default: break;
      }
    }
  std::vector<std::vector<Vec2>> out;
  std::vector<char> used(segs.size(), 0);
  for (std::size_t s0 = 0; s0 < segs.size(); ++s0) {
    if (used[s0]) continue;
    std::vector<Vec2> poly;
    std::size_t s = s0, from = segs[s0][0];
    while (!used[s]) {
      used[s] = 1;
      poly.push_back(point(from));
      const std::size_t to = segs[s][0] == from ? segs[s][1] : segs[s][0];
      const auto& es = edgeSegs[to];
      const int next = es[0] == static_cast<int>(s) ? es[1] : es[0];
      if (next < 0) break;
      s = static_cast<std::size_t>(next);
      from = to;
    }
    out.push_back(std::move(poly));
  }
  return out;
}

double totalTurning(const std::vector<Vec2>& poly) {
  std::vector<Vec2> p;
  for (const Vec2& q : poly)
    if (p.empty() || (q - p.back()).norm() > 1e-12) p.push_back(q);
  while (p.size() > 1 && (p.front() - p.back()).norm() <= 1e-12) p.pop_back();
  const std::size_t n = p.size();
  if (n < 3) return 0;
  double sum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2 a = p[i] - p[(i + n - 1) % n], b = p[(i + 1) % n] - p[i];
    sum += std::abs(std::atan2(a[0] * b[1] - a[1] * b[0], a.dot(b)));
  }
  return sum;
}

double ellipseDistance(double a, double b, const Vec2& p) {
  // Squared distance to (a cos t, b sin t): coarse scan, then golden-section search.
  auto d2 = [&](double t) {
    const double dx = a * std::cos(t) - p[0], dy = b * std::sin(t) - p[1];
    return dx * dx + dy * dy;
  };
  const int n = 128;
  int best = 0;
  double bestD = d2(0);
  for (int i = 1; i < n; ++i) {
    double d = d2(2 * M_PI * i / n);
    if (d < bestD) {
      bestD = d;
      best = i;
    }
  }
  double lo = 2 * M_PI * (best - 1) / n, hi = 2 * M_PI * (best + 1) / n;
  const double g = 0.5 * (std::sqrt(5.0) - 1);
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo), f1 = d2(x1), f2 = d2(x2);
  for (int it = 0; it < 80; ++it) {
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - g * (hi - lo);
      f1 = d2(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + g * (hi - lo);
      f2 = d2(x2);
    }
  }
  return std::sqrt(std::min({bestD, f1, f2}));
}

std::vector<Vec2> resampleClosed(const std::vector<Vec2>& poly, double step) {
  const std::size_t n = poly.size();
  if (n < 2 || !(step > 0)) return poly;
  std::vector<double> cum(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) cum[i + 1] = cum[i] + (poly[(i + 1) % n] - poly[i]).norm();
  const double L = cum[n];
  const int m = std::max(3, static_cast<int>(std::lround(L / step)));
  std::vector<Vec2> out;
  std::size_t e = 0;
  for (int k = 0; k < m; ++k) {
    const double s = L * k / m;
    while (e + 1 < n && cum[e + 1] <= s) ++e;
    const double len = cum[e + 1] - cum[e];
    const double t = len > 0 ? (s - cum[e]) / len : 0;
    out.push_back(poly[e] + t * (poly[(e + 1) % n] - poly[e]));
  }
  return out;
}

OutlineFigures ellipseOutlineFigures(const std::vector<Vec2>& poly, double a, double b, double turningStep) {
  OutlineFigures F;
  F.vertices = static_cast<int>(poly.size());
  if (poly.empty()) return F;
  double sum = 0, len = 0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Vec2& p = poly[i];
    const Vec2& q = poly[(i + 1) % poly.size()];
    const double l = (q - p).norm();
    sum += l * ellipseDistance(a, b, 0.5 * (p + q));
    len += l;
    F.maxDistance = std::max(F.maxDistance, ellipseDistance(a, b, p));
  }
  F.meanDistance = len > 0 ? sum / len : ellipseDistance(a, b, poly[0]);
  F.totalTurning = totalTurning(turningStep > 0 ? resampleClosed(poly, turningStep) : poly);
  return F;
}

}  // namespace anatex
