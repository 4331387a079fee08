#pragma once
// The search pass of the synthesis engine (synth/synth.h; Kopf et al. 2007 section 3.1).
//
// For every centre c of every constrained slice orientation a of a Level (engine/level.h),
// the match e_{c,a}: the exemplar anchor whose N x N neighbourhood is nearest to the
// solid's slice neighbourhood s_{c,a} (Level::gather), compared in the exemplar level's
// PCA space, among
//  * ann: all anchors, by the k-d tree (approximate, eps 1; with candidate restrictions
//    the 16 nearest, the first allowed one wins);
//  * else k-coherence candidates (Tong et al. 2002; Chen & Wang 2010): the matches of the
//    8 neighbouring centres in the slice and of the same centre in the two adjacent
//    slices, shifted to c, their k-coherence partners, and kRandomCandidates random
//    anchors keyed on (seed, level, key, axis, slot), or on the model-coordinate cell
//    with Guidance::modelCoords. When every candidate is forbidden (eq. 2), up to 64
//    more random anchors are tried.
// With Guidance::modelCoords the model-mapped anchor is always a candidate, its distance
// times Guidance::modelPreference. Candidates are compared in list order (the first of
// equal distances wins); four PCA distances at a time, each summed in component order,
// so the result does not depend on the grouping.
// The previous matches (Level::match) seed the k-coherence candidates and are replaced;
// Level::dist2 receives each new match's full squared distance (all channels).
// `key` keys the random candidates: run()'s searches of one level are keyed 0, 1, ...
#include "anatex/synth/engine/level.h"

namespace anatex::synth::engine {

// Random anchors per k-coherence query.
inline constexpr int kRandomCandidates = 2;

void search(Level& L, int key, bool ann);

// The energy record (synth.h IterationRecord) of the current matches: mean RMS per-tap
// distance, the same normalised by the exemplar levels' own figures, and Kopf's mean
// ||s - e||^r; reduced in slot order. `seconds` is left 0.
IterationRecord energyOfMatches(const Level& L, int iteration);

}  // namespace anatex::synth::engine
