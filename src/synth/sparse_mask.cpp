#include "anatex/synth/sparse_mask.h"

#include "anatex/core/error.h"

namespace anatex::synth {

SparseMask::SparseMask(int brick) : B_(brick) {
  if (brick < 2 || brick > 32) fail("lazy synthesis: brick size must be in [2, 32] (got {})", brick);
  full_ = brick == 32 ? 0xffffffffu : ((1u << brick) - 1u);
}

std::vector<std::uint32_t>& SparseMask::rowsOf(const BrickKey& k) {
  auto it = bricks_.find(k);
  if (it == bricks_.end()) it = bricks_.emplace(k, std::vector<std::uint32_t>(std::size_t(B_) * B_, 0u)).first;
  return it->second;
}

void SparseMask::insert(const Index3& t) {
  const BrickKey k{floorDiv(t[0], B_), floorDiv(t[1], B_), floorDiv(t[2], B_)};
  const int x = t[0] - k.x * B_, y = t[1] - k.y * B_, z = t[2] - k.z * B_;
  rowsOf(k)[std::size_t(z) * B_ + y] |= 1u << x;
}

bool SparseMask::contains(const Index3& t) const {
  const BrickKey k{floorDiv(t[0], B_), floorDiv(t[1], B_), floorDiv(t[2], B_)};
  auto it = bricks_.find(k);
  if (it == bricks_.end()) return false;
  const int x = t[0] - k.x * B_, y = t[1] - k.y * B_, z = t[2] - k.z * B_;
  return (it->second[std::size_t(z) * B_ + y] >> x) & 1u;
}

std::int64_t SparseMask::count() const {
  std::int64_t n = 0;
  for (const auto& [k, rows] : bricks_)
    for (std::uint32_t r : rows) n += __builtin_popcount(r);
  return n;
}

SparseMask SparseMask::dilated(int r) const {
  if (r < 0 || r >= B_) fail("lazy synthesis: dilation radius {} must be in [0, {})", r, B_);
  if (r == 0) return *this;
  const int B = B_;
  // along x: shifts within the row word, spilling into the x neighbours
  SparseMask sx(B);
  for (const auto& [k, rows] : bricks_) {
    // std::map's nodes are stable: the pointers stay valid while bricks are added
    std::vector<std::uint32_t>* own = &sx.rowsOf(k);
    std::vector<std::uint32_t>* plus = nullptr;
    std::vector<std::uint32_t>* minus = nullptr;
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const std::uint64_t v = rows[i];
      if (!v) continue;
      std::uint64_t o = v, hi = 0, lo = 0;
      for (int s = 1; s <= r; ++s) {
        const std::uint64_t up = v << s, down = (v << B) >> s;  // down: v >> s, with the spill kept below bit B
        o |= (up & full_) | (down >> B);
        hi |= up >> B;      // past x = B - 1: the +x brick's low bits
        lo |= down & full_;  // below x = 0: the -x brick's high bits
      }
      (*own)[i] |= static_cast<std::uint32_t>(o & full_);
      if (hi) {
        if (!plus) plus = &sx.rowsOf({k.x + 1, k.y, k.z});
        (*plus)[i] |= static_cast<std::uint32_t>(hi & full_);
      }
      if (lo) {
        if (!minus) minus = &sx.rowsOf({k.x - 1, k.y, k.z});
        (*minus)[i] |= static_cast<std::uint32_t>(lo & full_);
      }
    }
  }
  // along y and z: rows OR-ed into the rows d away (std::map's references stay valid on insert)
  auto alongRows = [&](const SparseMask& in, int axis) {
    SparseMask out(B);
    for (const auto& [k, rows] : in.bricks_) {
      // a brick's rows go to itself and its two neighbours along the axis: look each up once
      std::vector<std::uint32_t>* dst[3] = {nullptr, nullptr, nullptr};
      for (int z = 0; z < B; ++z)
        for (int y = 0; y < B; ++y) {
          const std::uint32_t v = rows[std::size_t(z) * B + y];
          if (!v) continue;
          for (int d = -r; d <= r; ++d) {
            const int c = (axis == 1 ? y : z) + d;
            const int bo = floorDiv(c, B), cl = c - bo * B;
            std::vector<std::uint32_t>*& to = dst[bo + 1];  // bo in -1..1 (r < B)
            if (!to) {
              BrickKey t = k;
              if (axis == 1) t.y += bo;
              else t.z += bo;
              to = &out.rowsOf(t);
            }
            const int yy = axis == 1 ? cl : y, zz = axis == 1 ? z : cl;
            (*to)[std::size_t(zz) * B + yy] |= v;
          }
        }
    }
    return out;
  };
  return alongRows(alongRows(sx, 1), 2);
}

SparseMask SparseMask::halved() const {
  SparseMask out(B_);
  if (B_ % 2) {
    forEach([&](const Index3& t) { out.insert({floorDiv(t[0], 2), floorDiv(t[1], 2), floorDiv(t[2], 2)}); });
    return out;
  }
  // An even brick's texels halve into one half of its parent brick, floor(k / 2): x into
  // bits (k.x mod 2) B/2 .. + B/2 (bit pairs OR-ed), rows y and z likewise.
  const int H = B_ / 2;
  for (const auto& kv : bricks_) {
    const BrickKey& k = kv.first;
    const BrickKey p{floorDiv(k.x, 2), floorDiv(k.y, 2), floorDiv(k.z, 2)};
    const int sx = (k.x - 2 * p.x) * H, sy = (k.y - 2 * p.y) * H, sz = (k.z - 2 * p.z) * H;
    std::vector<std::uint32_t>* dst = nullptr;
    for (int z = 0; z < B_; ++z)
      for (int y = 0; y < B_; ++y) {
        const std::uint32_t v = kv.second[std::size_t(z) * B_ + y];
        if (!v) continue;
        const std::uint32_t pairs = v | (v >> 1);
        std::uint32_t c = 0;
        for (int b = 0; b < H; ++b) c |= ((pairs >> (2 * b)) & 1u) << b;
        if (!dst) dst = &out.rowsOf(p);
        (*dst)[std::size_t(sz + z / 2) * B_ + (sy + y / 2)] |= c << sx;
      }
  }
  return out;
}

void SparseMask::unite(const SparseMask& other) {
  if (other.B_ != B_) fail("lazy synthesis: masks of different brick sizes");
  for (const auto& kv : other.bricks_) insertRows(kv.first, kv.second);
}

void SparseMask::insertRows(const BrickKey& key, const std::vector<std::uint32_t>& rows) {
  if (rows.size() != std::size_t(B_) * B_) fail("lazy synthesis: a brick of {} rows (brick size {})", rows.size(), B_);
  std::vector<std::uint32_t>& own = rowsOf(key);
  for (std::size_t i = 0; i < rows.size(); ++i) own[i] |= rows[i];
}

SparseMask SparseMask::minus(const SparseMask& other) const {
  if (other.B_ != B_) fail("lazy synthesis: masks of different brick sizes");
  SparseMask out(B_);
  for (const auto& [k, rows] : bricks_) {
    auto it = other.bricks_.find(k);
    std::vector<std::uint32_t> r = rows;
    bool any = false;
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (it != other.bricks_.end()) r[i] &= ~it->second[i];
      any |= r[i] != 0;
    }
    if (any) out.bricks_.emplace(k, std::move(r));
  }
  return out;
}

void SparseMask::forEach(const std::function<void(const Index3&)>& f) const {
  for (const auto& kv : bricks_) {  // (no structured binding: the lambda captures the key)
    const BrickKey& k = kv.first;
    forEachBit(kv.second, B_, [&](int x, int y, int z) { f({k.x * B_ + x, k.y * B_ + y, k.z * B_ + z}); });
  }
}

}  // namespace anatex::synth
