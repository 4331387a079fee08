#pragma once
// A sparse set of integer lattice points (texels), stored as bricks of B^3 bits: the
// dependency sets of the lazy synthesizer (synth/lazy.h).
//
// Brick (bx, by, bz) holds the texels t with floor(t / B) = (bx, by, bz) (floor division,
// so negative indices work); inside a brick, row (z * B + y) is a B-bit word, bit x.
// B is in [2, 32]. Iteration order (forEach) is by brick key, then z, y, x: deterministic,
// whatever the insertion order.
#include <cstdint>
#include <functional>
#include <map>
#include <vector>

#include "anatex/core/grid.h"

namespace anatex::synth {

struct BrickKey {
  int x = 0, y = 0, z = 0;
  bool operator<(const BrickKey& o) const { return z != o.z ? z < o.z : (y != o.y ? y < o.y : x < o.x); }
  bool operator==(const BrickKey& o) const { return x == o.x && y == o.y && z == o.z; }
};

inline int floorDiv(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// Calls f(x, y, z) for every set bit of one brick's rows (rows[z * B + y], bit x), in z,
// y, x order; x, y, z are in the brick (0..B-1).
template <class F>
void forEachBit(const std::vector<std::uint32_t>& rows, int B, F&& f) {
  for (int z = 0; z < B; ++z)
    for (int y = 0; y < B; ++y) {
      std::uint32_t v = rows[std::size_t(z) * B + y];
      while (v) {
        const int x = __builtin_ctz(v);
        v &= v - 1;
        f(x, y, z);
      }
    }
}

class SparseMask {
 public:
  explicit SparseMask(int brick = 8);
  int brick() const { return B_; }
  void insert(const Index3& t);
  bool contains(const Index3& t) const;
  bool empty() const { return bricks_.empty(); }
  std::int64_t count() const;
  std::size_t brickCount() const { return bricks_.size(); }
  // Every texel within Chebyshev distance r of a texel of the set (a box dilation, done
  // per axis on the bit rows); r in [0, B).
  SparseMask dilated(int r) const;
  // The texels floor(t / 2) (the parents one pyramid level coarser), same brick size
  // (row-wise for an even brick size).
  SparseMask halved() const;
  // This set minus `other` (same brick size).
  SparseMask minus(const SparseMask& other) const;
  // Adds every texel of `other` (same brick size), brick by brick.
  void unite(const SparseMask& other);
  // Adds the set bits of one brick's rows (rows[z * B + y], bit x).
  void insertRows(const BrickKey& key, const std::vector<std::uint32_t>& rows);
  void forEach(const std::function<void(const Index3&)>& f) const;
  // The bricks and their rows, for callers that work brick by brick.
  const std::map<BrickKey, std::vector<std::uint32_t>>& bricks() const { return bricks_; }

 private:
  int B_;
  std::uint32_t full_;
  std::map<BrickKey, std::vector<std::uint32_t>> bricks_;  // rows[z * B + y], bit x
  std::vector<std::uint32_t>& rowsOf(const BrickKey& k);
};

}  // namespace anatex::synth
