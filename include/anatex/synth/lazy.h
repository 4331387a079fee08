#pragma once
// Lazy guided solid synthesis: the texture at its own scale (LazyOptions::pixelMm, the
// physical size of one exemplar pixel), computed only where it is asked for.
//
// References: Lefebvre and Hoppe 2005 ("Parallel controllable texture synthesis",
// SIGGRAPH): a pyramid of exemplar coordinates, upsampled coherently and corrected by
// passes whose texels each depend only on a fixed neighbourhood of the previous pass;
// Dong, Lefebvre, Tong and Drettakis 2008 ("Lazy solid texture synthesis", EGSR): the same
// in 3-D, evaluated only in the dependency cone of the requested texels and cached;
// Wei and Levoy 2002 (order-independent synthesis); Tong et al. 2002 (k-coherence);
// Kabul et al. 2010 sections 5.2-5.4 (the guidance: neighbourhoods rotated by the model
// frame, per-direction exemplars with colour transfer, eq. 2's material constraint).
//
// Texture space. Level l (0 the coarsest of L) is the lattice Z^3 of world LPS points
// t * h_l, h_l = pixelMm * 2^(L-1-l) mm, whatever the voxel size of the coordinates' grid;
// its exemplars are the user's images reduced l - (L-1) times by the binomial pyramid
// (synth/neighbourhood.h), full size at the finest level (`maxExemplarSize` 0 keeps them).
//
// State. Each texel holds, per slice plane a of its frame, an exemplar pixel c_a (an
// anchor whose N x N window, N = `taps`, lies inside the exemplar) and the plane whose
// match was closest; its colour is the mean of the planes' exemplar colours at their
// pixels, plane 0 weighted by acrossWeight (averagePlanes, the default), or the closest
// plane's.
//   * The planes at a texel (guidance sampled at its world point, LazyGuidance): plane 0
//     spanned by the frame's columns (1, 2) with `across`, plane 1 by (0, 2) with
//     `along`, plane 2 by (0, 1) with `sheet` (default `along`); exemplar x along the
//     first, y along the second. Orient::Full: [du, e_v, du x e_v] (synth/guided.h);
//     Du: the rotation taking world x to du; None: the world axes; Project2d: the world
//     planes, each turned in itself to du's projection (Chen et al. 2009).
//   * Level 0, pass 0: every c_a a random anchor keyed on (seed, plane, texel); with 3-D
//     candidates (candidates3d), coherent patches: in blocks of 16^3 texels each plane
//     shows its exemplar at a random offset per block plus the texel's position projected
//     on the plane's axes (Lefebvre and Hoppe 2005's tiled start).
//   * Level l > 0, pass 0 (upsampling): c_a = 2 c_a(parent) + the child's offset from
//     its parent (t - 2 floor(t / 2)) projected on plane a's axes and rounded; the parent's
//     closest plane.
//   * Pass k > 0 (correction): per plane, the N x N neighbourhood of pass k-1's colours
//     at the lattice points round(t + i e1 + j e2) (i, j in [-N/2, N/2]) is compared,
//     in the level's PCA space (synth/neighbourhood.h), with the candidates: for each of
//     the 3 x 3 nearest taps q, c_a(q) - (i, j) and its k-coherence partners, the taps
//     two steps along image x each way (coherence along du's streamlines in the planes
//     that hold du), plus one random anchor; eq. 2 drops an exemplar pixel p when |s_t(t) - e_t(p)| >= threshold
//     (the transition field sampled trilinearly). The nearest wins; on ties, the first.
//     With 3-D candidates the planes are chosen together: each plane's 2 nearest
//     candidates expand to their K triples (synth/lazy_candidates.h), with the texel's own
//     triple; the triple whose three distances sum least wins.
//   Passes: `coarsePasses` on level 0, `finestPasses` on the finest, `passes` between.
// Dependency cone. A texel of pass k reads pass k-1 within Chebyshev radius
// r = round(N/2 sqrt 2) (the rotated taps; N/2 with Orient::None, whose taps stay on the
// world axes), pass 0 reads its parent; so a request computes,
// level by level, the requested texels dilated by r per pass, halved per level.
// Consistency: a texel's value is a pure function of its position, the guidance and the
// options: it does not depend on which request computed it, on their order, on the
// brick size or on the thread count (LazySynthesis.SameTexelsWhateverTheRequests).
// Cache: computed texels stay, per (level, pass), in bricks of `brick`^3 texels, within
// `cacheMb` (the intermediate passes are dropped beyond it).
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "anatex/coords/coordinate_field.h"
#include "anatex/coords/frames.h"
#include "anatex/core/progress.h"
#include "anatex/synth/guided.h"

namespace anatex::synth {

inline constexpr int kLazyMaxExemplarSide = 1024;  // texels hold 10-bit exemplar pixels

struct LazyOptions {
  double pixelMm = 0.2;   // --pixel-mm: mm per exemplar pixel at the finest level, > 0
  int levels = 4;         // pyramid levels (1..8); fewer when the exemplar's coarsest level would be under 4 N px
  int coarsePasses = 4;   // correction passes on level 0
  int passes = 2;         // correction passes on each level between the coarsest and the finest
  // Correction passes on the finest level (1 level: coarsePasses); -1: 1 when the pyramid
  // has 3 or more levels (the coarser levels carry the structure: a 512 px exemplar's
  // cuts look the same with 1 and 2, at half the texels), else 2 (a 64 px exemplar's
  // 2 levels: blobs wash out with 1).
  int finestPasses = -1;
  int taps = 5;           // N, odd, 3..9
  int coherence = 2;      // k-coherence partners per candidate (0..4)
  int pcaDims = 12;       // PCA components of the neighbourhoods compared
  int brick = 8;          // cache brick edge (texels), 4..32
  // Cache budget, MB: a request is computed in tiles of 16^3 finest bricks, and whenever
  // the cache exceeds this after a tile, the intermediate passes of the levels above the
  // coarsest are dropped (recomputed, to the same bytes, where a later tile or request
  // needs them); the final passes stay. 0: after every tile.
  double cacheMb = 256;
  int maxExemplarSize = 0;  // 0: exemplars as given; else box-downsampled to this longer side
  std::uint64_t seed = 1;
  Orient orient = Orient::Full;
  bool colourTransfer = true;
  // A texel's colour: the mean of its three planes' exemplar pixels (Kopf et al. 2007's
  // average of the slices' proposals, at the centre only), or (false) the pixel of the
  // plane whose match was closest (sharper, but neighbouring texels that pick different
  // planes show different patches: noise; measured in docs/synthesis.md).
  bool averagePlanes = true;
  // --across-weight: the weight of plane 0 (the cross-section, spanned by e_v and e_tau)
  // in a texel's mean, in [0, 1]; planes 1 and 2 weigh 1. As the dense engine's
  // GuidedOptions::acrossWeight: lower values make fibres continuous along du (wood2
  // along the autochthon at 0.5: continuity 0.63 -> 0.48, fibre error 7.0 -> 3.9 degrees),
  // at the cost of the cross-section's own pattern in cuts through.
  double acrossWeight = 1.0;
  // 3-D candidates (Dong et al. 2008 section 4.2; src/synth/lazy_candidates.h): the K most
  // consistent triples of pixels per exemplar pixel, so that a correction chooses a
  // texel's three planes together (their mean keeps the exemplar's contrast); 0: each plane
  // alone. -1 (auto): 2 when no exemplar of the material has a dominant direction
  // (anisotropy under 0.25, LazyStats::anisotropy: leopard, pink_marble, walnut, ihc,
  // gravel, generated blobs), else 0: stripes on all three planes have no consistent
  // solid, and triples turned wood2's fibres along the autochthon from 8 to 31 degrees
  // off du (bench_lazy_fibres; docs/synthesis.md).
  int candidates3d = -1;
  void validate() const;  // throws anatex::Error naming the flag
};

// The guidance at any world point: the frame (extended by nearest-voxel layers beyond
// the mask), the three slice planes' axes and the transition value.
class LazyGuidance {
 public:
  LazyGuidance(const CoordinateField& field, const Frames& frames, const Volume<float>* transition, Orient orient);
  struct Sample {
    Vec3 axis[3][2];  // per plane a: image x and image y, world unit vectors
    float transition = 0;
  };
  Sample at(const Vec3& world) const;
  const Grid& grid() const { return du_.grid; }

 private:
  Orient orient_;
  Volume<Vec3f> du_, ev_;  // unit vectors; (0, 0, 0) where undefined
  Volume<float> transition_;  // a copy (empty: none)
};

struct LazyStats {
  std::vector<std::int64_t> texels;  // computed texels per level (all passes)
  std::int64_t corrections = 0;      // texel corrections (all levels and passes)
  std::int64_t requested = 0;        // points asked for (all calls)
  std::size_t bricks = 0;
  std::size_t cacheBytes = 0;        // the bricks' state
  std::size_t peakCacheBytes = 0;    // the most it held (measured after each tile)
  int releases = 0;                  // times the intermediate passes were dropped
  std::size_t exemplarBytes = 0;     // the prepared exemplar levels
  int levels = 0;
  std::array<int, 2> exemplarSize{0, 0};  // finest, of `along`
  double anisotropy = 0;                  // the largest exemplarAnisotropy of the material's exemplars
  int candidates3d = 0;                   // the 3-D candidates used (LazyOptions::candidates3d resolved)
};

// Memory (the guard of pipeline/memory.h): what a LazySynthesizer keeps between images,
// its exemplar levels (about 160 B per finest exemplar pixel, the pyramid, PCA rows,
// k-coherence sets and 3-D candidates: 26 MB for a 512 x 512 colour exemplar without the
// candidates, 42 MB with them) and the final passes that stay
// after trim() (up to 95 MB measured on the TotalSegmentator scene at 0.2 mm: 100 MB);
// and the peak of one image's request above that: the cache budget and one tile's
// overshoot (260 MB measured at the 256 MB default: 1.25 x cacheMb).
double lazyHeldBytes(double exemplarPixels);
double lazyRequestPeakBytes(const LazyOptions& options);

class LazySynthesizer {
 public:
  // The guidance and exemplars are prepared here (the exemplar levels, their PCA and
  // k-coherence sets: the fixed cost of a structure). The coordinates need not outlive
  // the call. Throws anatex::Error for bad options or material.
  LazySynthesizer(const CoordinateField& field, const Frames& frames, const Volume<float>* transition,
                  const GuidedMaterial& material, const LazyOptions& options, const Progress& progress = {});
  ~LazySynthesizer();
  LazySynthesizer(const LazySynthesizer&) = delete;
  LazySynthesizer& operator=(const LazySynthesizer&) = delete;

  // The colours (0..255) at world LPS points: trilinear over the finest level's texels,
  // each computed (with its dependency cone) if it is not cached yet. Reports "lazy"
  // progress per level and pass.
  std::vector<RGB8> colours(const std::vector<Vec3>& points, const Progress& progress = {});
  // The same, for points that each stand for footprintMm of the picture (a pixel's side,
  // mm): trilinear over the final texels of level levelFor(footprintMm), the texture
  // minified as a mip-map is (level l's exemplars are the binomial pyramid's reduction of
  // the user's images, its texels h_l = pixelMm 2^(L-1-l) apart). Only that level and the
  // coarser ones are computed: a 256 px picture of a structure drawn at 0.1 mm skips the
  // finest levels, and shows their mean colours instead of aliasing them. A footprint
  // under 2 pixelMm gives the finest level, the bytes of colours(points). Level l's
  // texels are the ones the finer levels are made from: consistency holds across
  // footprints. Throws anatex::Error for a negative or NaN footprint.
  std::vector<RGB8> colours(const std::vector<Vec3>& points, double footprintMm, const Progress& progress = {});
  // The level a footprint samples: the coarsest l with h_l <= max(footprintMm, pixelMm),
  // i.e. L-1 - floor(log2(footprintMm / pixelMm)), clamped to [0, L-1].
  int levelFor(double footprintMm) const;
  // What a caller that draws image after image calls between them: drops every cached
  // intermediate pass; the final passes of the levels stay (the coarsest level's cones are
  // the widest, shared by the images; the finest's are what forEachTexel reads), or,
  // keepTexels false, only the coarsest level's. What goes is recomputed, to the same
  // bytes, where a later request needs it; without keepTexels, forEachTexel sees only what
  // later requests compute.
  void trim(bool keepTexels = true);
  // The finest level's final texels computed so far (the requested points' trilinear
  // corners; trim() keeps them), in the sparse set's order (brick, then z, y, x), with
  // their colours (0..255); texel t lies at world LPS t * options().pixelMm.
  void forEachTexel(const std::function<void(const Index3&, const RGB8&)>& f) const;
  LazyStats stats() const;
  const LazyOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// An unguided cube from the lazy engine, to compare with the dense engine's cubes
// (`anatex synth --lazy --size N` without --coords; `anatex metrics` judges it, and
// bench_lazy_cubes): size^3 texels of the finest level with the world axes as frame
// (Orient::None whatever options.orient says), texel (i, j, k) at world (i, j, k) *
// pixelMm, the grid's origin 0. The slices orthogonal to x take `material.across`, to y
// `along`, to z `sheet` (each `along` where not given), oriented as in synth.h. size in
// 8..512; material regions (a transition image) are refused: a cube has no field.
Volume<RGB8> lazyCube(const GuidedMaterial& material, int size, const LazyOptions& options,
                      const Progress& progress = {});

}  // namespace anatex::synth
