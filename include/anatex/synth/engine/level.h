#pragma once
// The solid at one pyramid level, and the geometry that every pass of the engine shares
// (synth/synth.h; the passes are search.h, solve.h and histogram.h).
//
// A Level holds, for pyramid level `level` (0 the coarsest) of a solid of dimensions
// SynthOptions::solidDims():
//  * d: its dimensions, solidDims() >> shift with shift = levels - 1 - level;
//  * val: C floats per voxel (8-bit units; colour channels, then the feature channel),
//    voxel (x, y, z) at lin(x, y, z) = (z d1 + y) d0 + x;
//  * active: with a guidance mask, the voxels the solver updates (the mask at this level
//    dilated by taps/2); empty: all;
//  * per slice orientation a, the match of every centre slot (an anchor id of the
//    orientation's exemplar level, -1 none) and its full squared distance.
// Centres (Kopf's "step 2"): voxel c is a centre of orientation a when its two in-plane
// coordinates (kSlicePlane[a]) are multiples of kStep and, for a bounded solid, its
// window lies inside the solid (taps/2 <= coordinate <= n - taps/2). Slot of a centre:
// (c[a] * slotsAlong(q) + c[q] / kStep) * slotsAlong(p) + c[p] / kStep.
// Guidance (synth/synth.h, Guidance) enters through the members below: the frames that
// rotate the neighbourhoods (frameFor, gather), the model map (modelPixels,
// mappedAnchor), and the candidate tests of eq. 2 (allowed, pixelAllowed). Guidance
// volumes are at the finest level and read at finestVoxel(c).
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "anatex/synth/engine/exemplar_set.h"
#include "anatex/synth/synth.h"

namespace anatex::synth::engine {

// Centre spacing in the slice plane (Kopf et al. 2007: "step 2").
inline constexpr int kStep = 2;

struct Level {
  const SynthOptions* o = nullptr;
  const Guidance* g = nullptr;
  const ExemplarSet* ex = nullptr;
  int level = 0;
  Index3 d{0, 0, 0};
  int C = 0, colourC = 0, shift = 0;
  std::vector<float> val;
  std::vector<std::uint8_t> active;
  std::array<std::vector<int>, 3> match;
  std::array<std::vector<float>, 3> dist2;

  const ExemplarLevel& exemplar(int axis) const { return ex->forAxis(axis, level); }
  int exemplarId(int axis) const { return ex->of(axis); }

  // ---- geometry
  std::size_t lin(int x, int y, int z) const { return (static_cast<std::size_t>(z) * d[1] + y) * d[0] + x; }
  std::size_t voxelCount() const { return static_cast<std::size_t>(d[0]) * d[1] * d[2]; }
  bool isActive(std::size_t v) const { return active.empty() || active[v]; }
  // Periodic wrap or bounded clamp of coordinate c along dimension dim.
  int wrapOrClamp(int c, int dim) const { return wrapOrClampIndex(c, d[dim], o->periodic); }
  int half() const { return o->taps / 2; }
  int slotsAlong(int dim) const { return (d[dim] + kStep - 1) / kStep; }
  int slotsPerAxis(int a) const { return d[a] * slotsAlong(kSlicePlane[a][0]) * slotsAlong(kSlicePlane[a][1]); }
  int slot(int a, const Index3& c) const {
    const int p = kSlicePlane[a][0], q = kSlicePlane[a][1];
    return (c[a] * slotsAlong(q) + c[q] / kStep) * slotsAlong(p) + c[p] / kStep;
  }
  Index3 unslot(int a, int s) const;
  // An in-plane coordinate v along dim may be a centre's.
  bool inPlaneRange(int v, int dim) const {
    const int n = d[dim];
    if (v < 0 || v >= n || (v % kStep)) return false;
    if (o->periodic) return true;
    return v >= half() && v <= n - o->taps + half();
  }
  bool isCentre(int a, const Index3& c) const;
  // The finest-level voxel of this level's voxel c (where guidance volumes are read).
  std::size_t finestVoxel(const Index3& c) const;

  // ---- neighbourhoods
  bool framed() const { return g->frames || g->projectedDirection; }
  // The neighbourhood frame of slice axis a at voxel c (columns kSlicePlane[a] span the
  // slice, column a is its normal), or nullptr when axis-aligned. With Guidance::frames,
  // the voxel's frame; with Guidance::projectedDirection (Chen et al. 2009's 2-D
  // rotation), the slice keeps its normal e_a and turns in its plane so that its columns
  // run along the projection of the direction (identity where the projection is below
  // 0.1); `buf` (9 floats) holds that frame.
  const float* frameFor(int a, const Index3& c, float* buf) const;
  // The slice neighbourhood of centre c on axis a (N*N*C floats, exemplar layout):
  // wrapped or clamped voxels when axis-aligned, trilinear samples along the frame else.
  void gather(int a, const Index3& c, float* out) const;

  // ---- the model map (Guidance::modelCoords)
  // The model coordinates at voxel c, in exemplar pixels of this level (plus a whole-pixel
  // offset per coordinate from the seed, the same at every level).
  std::array<double, 3> modelPixels(const Index3& c) const;
  // A key of the model-coordinate cell (one pixel of this level) of voxel c.
  std::uint64_t modelCell(const Index3& c) const;
  // The anchor nearest to the model-mapped exemplar position of centre c on axis a.
  int mappedAnchor(int a, const Index3& c) const;

  // ---- candidate restrictions (Kabul et al. 2010 eq. 2, Guidance::candidateAllowed)
  bool restricted() const { return g->transitionValue || g->candidateAllowed; }
  // Anchor `anchor` of axis a's exemplar may be the match of centre c.
  bool allowed(int a, const Index3& c, int anchor) const;
  // Eq. 2 in the optimisation (Kabul et al. 2010 apply it per voxel): an exemplar pixel
  // may give its value to a voxel with transition value st only if |st - e_t(px)| is
  // below the threshold, so region borders do not bleed by the neighbourhood's reach.
  bool pixelAllowed(const ExemplarLevel& E, float st, std::size_t px) const {
    if (!g->transitionValue || E.transition.empty()) return true;
    return std::abs(st - E.transition[px]) < g->transitionThreshold;
  }
};

// ---- level setup (level.cpp)
// A level with its dimensions and active voxels, its values random exemplar pixels
// (Kopf: the coarsest level starts from noise; with the model map, the slice-z exemplar
// mapped by the model coordinates), no matches.
Level makeLevel(const SynthOptions& o, const Guidance& g, const ExemplarSet& ex, int level);
// Random matches for every centre (with the model map: the mapped anchors).
void randomMatches(Level& L);
// Trilinear upsampling of the coarser solid (Kopf 2007: each level starts from the
// upsampled previous one); voxels outside the active region keep their random values.
void upsampleValues(Level& L, const Level& coarse);
// Coherent upsampling of the coarser level's matches (anchor 2p + 2 delta): they seed the
// k-coherence candidates of the level's first search.
void upsampleMatches(Level& L, const Level& coarse);
// Exemplar usage of the matches (SynthResult::coverage, maxUse) per orientation.
void computeCoverage(const Level& L, std::array<double, 3>& coverage, std::array<double, 3>& maxUse);

}  // namespace anatex::synth::engine
