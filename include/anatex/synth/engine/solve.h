#pragma once
// The optimisation pass of the synthesis engine (synth/synth.h; Kwatra et al. 2005,
// Kopf et al. 2007 section 3.2): every active voxel of a Level gathers the exemplar
// values that the matched neighbourhoods covering it propose, and
//  * Solver::Average: becomes their weighted mean (Kopf's IRLS step, eq. 3);
//  * Solver::Best: copies the proposal with the largest weight (first on ties);
//  * Solver::Best with step.axisBlend (the finest level's last iteration, axis-aligned):
//    as Best, except at voxels whose best proposal is the same exemplar pixel as the best
//    proposal of their lower neighbour along x, y or z (a repeat: adjacent slices copying
//    one neighbourhood, i.e. streaks), which take the weighted mean of each orientation's
//    best proposal, the overall best's weight capped at kBlendCap times the others' largest.
// The weight of a proposal of centre c's match (orientation a, exemplar pixel px):
//   w = max(||s - e||^2, 1e-2 N^2 C)^((r - 2)/2)         IRLS (Kopf eq. 3)
//       / geometric mean of w over a's centres           (orientation balance; off with
//                                                         Guidance::modelCoords)
//       * SynthOptions::axisWeights[a]
//       * histogram factor of px (histogram.h; none: 1)
//       * falloff(t) falloff(b)                          (step.falloff > 0: Gaussian of
//                                                         the tap's offset from the centre)
// With guidance frames (rotated neighbourhoods) a centre proposes, to every voxel within
// half a voxel of its rotated slice, the exemplar value at the voxel's in-plane position
// (bilinear), weighted by (1 - distance to the slice plane) as well. Solver::Best then
// runs in scatter form (solve_framed.cpp): each centre visits the 8 corners of every
// tap's cell, and the maximum is taken with a 64-bit atomic on (weight, axis, slot), a
// total order, so the result does not depend on the threads' order.
// Eq. 2 (Guidance::transitionValue) applies per voxel: a pixel whose e_t is too far from
// the voxel's s_t proposes nothing. A voxel without proposals keeps its value.
#include "anatex/synth/engine/histogram.h"
#include "anatex/synth/engine/level.h"

namespace anatex::synth::engine {

// The cap of the repeats' blend (above).
inline constexpr double kBlendCap = 4.0;

struct SolveStep {
  double falloff = 0;      // sigma in taps; 0: flat weights
  bool axisBlend = false;  // the repeats' blend (Solver::Best, axis-aligned only)
};

// factors: histogramFactors(L), or null for none.
void solve(Level& L, const HistogramFactors* factors, const SolveStep& step);

// The framed Solver::Best in scatter form (solve_framed.cpp); `w` the per-centre weights.
// False when the proposal ids do not fit its key (2^28 slots per orientation): then the
// caller gathers instead.
bool solveFramedBest(Level& L, const HistogramFactors* factors, const std::array<std::vector<float>, 3>& w,
                     double falloff);

}  // namespace anatex::synth::engine
