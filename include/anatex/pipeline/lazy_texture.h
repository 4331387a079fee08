#pragma once
// The lazy engine (synth/lazy.h) as the renderers see it (render/scene.h TextureSource),
// and its figures for report.json; `anatex run` (material.pixel_mm) and `anatex synth
// --lazy` use both.
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/io/vdb_io.h"
#include "anatex/render/scene.h"
#include "anatex/synth/lazy.h"
#include "anatex/synth/material.h"

namespace anatex::pipeline {

// The side (px) at which `anatex run` draws a lazy structure's generated exemplars (at
// least the scene's exemplar_size; image files stay as they are). The dense engine's
// exemplar_size (64 by default) bounds its cost; the lazy engine's cost barely grows with
// the exemplar, and a larger one has more variety and a deeper pyramid, whose coarse
// levels carry the dependency cones with fewer texels (the demo's cuts and cutaway at
// 256 px: 32 s with 64 px exemplars, see docs/synthesis.md).
inline constexpr int kLazyGeneratedExemplarSize = 256;
// The lazy engine's cache budget in `anatex run` (synth::LazyOptions::cacheMb): 64 MB, not
// the engine's 256. Measured (session 16, 2 cores): the demo's peak 663 -> 549 MB max RSS
// in 69.6 -> 71.2 s; the TotalSegmentator scene at 0.2 mm with a 1024^2 cutaway 682 ->
// 563 MB, cutaway 16.6 s either way (the intermediate passes a tile drops are recomputed
// only where a later tile's cone reaches them).
inline constexpr double kLazyCacheMb = 64;

// Each image asks once for all its points; the intermediate passes of one image are of
// little use to the next (a cut along and one through share a line), so after every
// call they go (LazySynthesizer::trim); the final passes of the levels above the
// coarsest stay only with keepTexels (what the VDB export of lazyTexels reads; they also
// spare a later image the cones it shares: the demo's cutaway 26.0 s without them, 23.3 s
// with). The engine must outlive it.
class LazyTextureSource : public TextureSource {
 public:
  explicit LazyTextureSource(synth::LazySynthesizer& lazy, bool keepTexels = true)
      : lazy_(lazy), keepTexels_(keepTexels) {}
  // The engine's colours at the mip level of the footprint (LazySynthesizer::levelFor).
  std::vector<RGB8> colours(const std::vector<Vec3>& points, double footprintMm, const Progress& progress) override;

 private:
  synth::LazySynthesizer& lazy_;
  bool keepTexels_;
};

// {"pixel_mm", "levels", "requested_points", "texels" (per level, all passes, recomputed
// ones too), "corrections", "cache_mb", "peak_cache_mb", "cache_releases", "exemplar_mb",
// "exemplar_size"}: report.json's figures.NAME.lazy.
nlohmann::json lazyFigures(const synth::LazySynthesizer& lazy);

// The lazy engine's computed finest texels (LazySynthesizer::forEachTexel: what the
// pictures asked for, with their trilinear corners) whose nearest voxel of `mask` is
// inside the structure: the sparse volume of an OpenVDB export (io/vdb_io.h), spacing
// pixel_mm, texel t at world LPS t * pixel_mm.
SparseColours lazyTexels(const synth::LazySynthesizer& lazy, const MaskVolume& mask);

// The lazy texture's region fidelity, judged as addRegionFigures (pipeline/figures.h)
// judges a voxel texture: the engine's colours at the centres of every stride^3-th voxel
// of each region of `regions` in scan order (labels 1..R, 0 outside), then per region r
// {region, voxels (those sampled), fidelity, fidelity_outside_bands} against the atlas
// tiles' colours (synth::regionFidelity; the bands of the transition field `st`,
// synth::regionsOutsideBands). The samples' texels are computed (their cones), then the
// engine is trimmed. stride >= 1.
nlohmann::json lazyRegionFigures(synth::LazySynthesizer& lazy, const synth::RegionAtlas& atlas,
                                 const MaskVolume& regions, const Volume<float>& st, int stride = 2,
                                 const Progress& progress = {});

}  // namespace anatex::pipeline
