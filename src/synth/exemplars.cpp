#include "anatex/synth/exemplars.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "anatex/core/error.h"
#include "anatex/core/random.h"

namespace anatex::synth {

namespace {
void checkArgs(int size, double period) {
  if (size < 8 || size > 4096) fail("exemplar: size must be in [8, 4096] (got {})", size);
  if (!(period >= 2 && period <= size)) fail("exemplar: period must be in [2, size] (got {})", period);
}
std::uint8_t shade(double lum, std::uint8_t tint) {
  return static_cast<std::uint8_t>(std::clamp(std::lround(lum * tint), 0L, 255L));
}
// The toroidal distance from pixel (x, y) to the nearest centre, with x distances divided
// by sx and y distances by sy (cells sx x sy px are unit circles), on a size x size tile.
double nearestCell(int x, int y, const std::vector<Vec2>& centres, int size, double sx, double sy) {
  double best = 1e30;  // squared (std::hypot per centre was 6 % of the demo)
  for (const auto& c : centres) {
    double dx = std::abs(x - c[0]), dy = std::abs(y - c[1]);
    dx = std::min(dx, size - dx) / sx;
    dy = std::min(dy, size - dy) / sy;
    best = std::min(best, dx * dx + dy * dy);
  }
  return std::sqrt(best);
}
}  // namespace

Image2D stripeExemplar(int size, double period, RGB8 tint, std::uint64_t seed) {
  checkArgs(size, period);
  Image2D img(size, size, 3);
  const int fibres = static_cast<int>(std::ceil(size / period)) + 2;
  std::vector<double> bright(fibres), phase(fibres);
  for (int f = 0; f < fibres; ++f) {
    bright[f] = 0.75 + 0.25 * uniform01(seed, 1, f);
    phase[f] = 6.283185307 * uniform01(seed, 2, f);
  }
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      double wave = 0.6 * std::sin(6.283185307 * x / size * 2 + phase[static_cast<int>(y / period) % fibres]);
      double yy = y + wave;
      int f = static_cast<int>(std::floor(yy / period));
      double t = yy / period - f;  // 0..1 across the fibre
      double profile = 0.55 + 0.45 * std::sin(3.14159265 * t);
      double noise = 0.06 * (uniform01(seed, 3, x, y) - 0.5);
      double lum = profile * bright[((f % fibres) + fibres) % fibres] + noise;
      for (int c = 0; c < 3; ++c) img.at(x, y, c) = shade(lum, tint[c]);
    }
  return img;
}

Image2D blobExemplar(int size, double period, RGB8 tint, std::uint64_t seed) {
  checkArgs(size, period);
  Image2D img(size, size, 3);
  // jittered grid of cell centres, toroidal distance so the exemplar tiles
  const int n = std::max(1, static_cast<int>(std::round(size / period)));
  const double cell = static_cast<double>(size) / n;
  std::vector<Vec2> centres;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      centres.emplace_back((i + 0.5 + 0.5 * (uniform01(seed, 4, i, j) - 0.5)) * cell,
                           (j + 0.5 + 0.5 * (uniform01(seed, 5, i, j) - 0.5)) * cell);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      double r = nearestCell(x, y, centres, size, 1.0, 1.0) / (0.42 * cell);
      double lum = r < 1 ? 0.95 - 0.25 * r * r : 0.45;
      lum += 0.06 * (uniform01(seed, 6, x, y) - 0.5);
      for (int c = 0; c < 3; ++c) img.at(x, y, c) = shade(lum, tint[c]);
    }
  return img;
}

Image2D ribbonExemplar(int size, double period, double aspect, RGB8 tint, std::uint64_t seed) {
  checkArgs(size, period);
  if (!(aspect >= 1 && aspect * period <= size)) fail("exemplar: aspect must be in [1, size / period] (got {})", aspect);
  Image2D img(size, size, 3);
  // rows of cells `period` apart (image y), each cell aspect x period long (image x);
  // alternate rows shifted by half a cell, centres jittered; toroidal, so it tiles
  const int ny = std::max(1, static_cast<int>(std::round(size / period)));
  const int nx = std::max(1, static_cast<int>(std::round(size / (period * aspect))));
  const double cy = static_cast<double>(size) / ny, cx = static_cast<double>(size) / nx;
  std::vector<Vec2> centres;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      centres.emplace_back((i + 0.5 * (j % 2) + 0.5 + 0.4 * (uniform01(seed, 7, i, j) - 0.5)) * cx,
                           (j + 0.5 + 0.3 * (uniform01(seed, 8, i, j) - 0.5)) * cy);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      double r = nearestCell(x, y, centres, size, cx, cy) / 0.45;
      double lum = r < 1 ? 0.95 - 0.25 * r * r : 0.45;
      lum += 0.06 * (uniform01(seed, 9, x, y) - 0.5);
      for (int c = 0; c < 3; ++c) img.at(x, y, c) = shade(lum, tint[c]);
    }
  return img;
}

}  // namespace anatex::synth
