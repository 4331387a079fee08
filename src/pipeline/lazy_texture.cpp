#include "anatex/pipeline/lazy_texture.h"

#include <cmath>

#include "anatex/core/error.h"
#include "anatex/synth/guided_metrics.h"

namespace anatex::pipeline {

std::vector<RGB8> LazyTextureSource::colours(const std::vector<Vec3>& points, double footprintMm,
                                             const Progress& progress) {
  std::vector<RGB8> c = lazy_.colours(points, footprintMm, progress);
  lazy_.trim(keepTexels_);
  return c;
}

nlohmann::json lazyFigures(const synth::LazySynthesizer& lazy) {
  const synth::LazyStats st = lazy.stats();
  return {{"pixel_mm", lazy.options().pixelMm},
          {"levels", st.levels},
          {"requested_points", st.requested},
          {"texels", st.texels},
          {"corrections", st.corrections},
          {"cache_mb", st.cacheBytes / 1048576.0},
          {"peak_cache_mb", st.peakCacheBytes / 1048576.0},
          {"cache_releases", st.releases},
          {"exemplar_mb", st.exemplarBytes / 1048576.0},
          {"exemplar_size", st.exemplarSize},
          {"exemplar_anisotropy", st.anisotropy},
          {"candidates_3d", st.candidates3d}};
}

nlohmann::json lazyRegionFigures(synth::LazySynthesizer& lazy, const synth::RegionAtlas& atlas,
                                 const MaskVolume& regions, const Volume<float>& st, int stride,
                                 const Progress& progress) {
  if (stride < 1) fail("lazy region figures: stride {} must be at least 1", stride);
  const Grid& g = regions.grid;
  MaskVolume sampled(g, 0);
  std::vector<Vec3> points;
  std::vector<std::size_t> at;
  // every stride^3-th voxel of each region in scan order: thin regions (a cortical
  // layer a voxel or two thick) keep their share of the samples
  const std::size_t every = std::size_t(stride) * stride * stride;
  std::vector<std::size_t> seen(atlas.regions, 0);
  for (std::size_t n = 0; n < regions.size(); ++n) {
    const int r = regions[n];
    if (r < 1 || r > atlas.regions || seen[r - 1]++ % every) continue;
    sampled[n] = static_cast<std::uint8_t>(r);
    auto [i, j, k] = g.unlinear(n);
    points.push_back(g.indexToWorld(i, j, k));
    at.push_back(n);
  }
  const std::vector<RGB8> c = lazy.colours(points, progress);
  lazy.trim();
  Volume<RGB8> texture(g, RGB8{0, 0, 0});
  for (std::size_t p = 0; p < at.size(); ++p) texture[at[p]] = c[p];
  const auto expected = atlas.expectedColours();
  const auto fidelity = synth::regionFidelity(texture, sampled, expected);
  const auto deep = synth::regionFidelity(texture, synth::regionsOutsideBands(sampled, st, atlas.regions), expected);
  std::vector<std::size_t> voxels(atlas.regions, 0);
  for (std::size_t n = 0; n < sampled.size(); ++n)
    if (sampled[n]) ++voxels[sampled[n] - 1];
  nlohmann::json list = nlohmann::json::array();
  for (int q = 0; q < atlas.regions; ++q)
    list.push_back({{"region", q + 1}, {"voxels", voxels[q]}, {"fidelity", fidelity[q]},
                    {"fidelity_outside_bands", deep[q]}});
  return list;
}

SparseColours lazyTexels(const synth::LazySynthesizer& lazy, const MaskVolume& mask) {
  SparseColours out;
  out.spacing = lazy.options().pixelMm;
  const Grid& g = mask.grid;
  lazy.forEachTexel([&](const Index3& t, const RGB8& c) {
    const Vec3 ijk = g.worldToIndex(Vec3(t[0], t[1], t[2]) * out.spacing);
    const int i = static_cast<int>(std::lround(ijk[0])), j = static_cast<int>(std::lround(ijk[1])),
              k = static_cast<int>(std::lround(ijk[2]));
    if (!g.contains(i, j, k) || !mask.at(i, j, k)) return;
    out.texels.push_back(t);
    out.colours.push_back(c);
  });
  return out;
}

}  // namespace anatex::pipeline
