#pragma once
// Volume<T>: a dense voxel array with its world Grid (see grid.h for the frame).
// Memory order is i fastest, then j, then k. Instantiated (and readable/writable by
// io/image_io.h) for uint8_t, int16_t, int32_t, float, Vec3f, RGB8 and RGBA8.
#include <cassert>
#include <vector>

#include "anatex/core/grid.h"

namespace anatex {

template <class T>
struct Volume {
  Grid grid;
  std::vector<T> data;

  Volume() = default;
  explicit Volume(const Grid& g, const T& fill = T{}) : grid(g), data(g.voxelCount(), fill) {}

  std::size_t size() const { return data.size(); }
  T& operator[](std::size_t n) { return data[n]; }
  const T& operator[](std::size_t n) const { return data[n]; }
  T& at(int i, int j, int k) {
    assert(grid.contains(i, j, k));
    return data[grid.linear(i, j, k)];
  }
  const T& at(int i, int j, int k) const {
    assert(grid.contains(i, j, k));
    return data[grid.linear(i, j, k)];
  }
};

using MaskVolume = Volume<std::uint8_t>;

}  // namespace anatex
