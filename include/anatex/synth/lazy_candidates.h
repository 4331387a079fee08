#pragma once
// 3-D candidates for the lazy engine (synth/lazy.h, LazyOptions::candidates3d): Dong,
// Lefebvre, Tong and Drettakis 2008 ("Lazy solid texture synthesis", EGSR), section 4.2,
// "3D candidates": triples of exemplar pixels, one per slice plane of a texel, whose 2-D
// neighbourhoods agree where the planes cross, so that a texel can take all three at once
// and the mean of their colours keeps the exemplar's contrast.
//
// The planes of a texel with frame columns (e0, e1, e2) (synth/lazy.h): plane 0 has image
// x along e1 and y along e2, plane 1 x along e0 and y along e2, plane 2 x along e0 and y
// along e1. They cross on three lines through the texel, of N = taps pixels each:
//   along e2: plane 0's column and plane 1's column;
//   along e1: plane 0's row and plane 2's column;
//   along e0: plane 1's row and plane 2's row.
// A triple (p0, p1, p2) scores the squared colour differences along the three lines
// (centre pixels included: the lines all hold it), lower is more consistent.
//
// Tables. For each plane a ("role") and each anchor of plane a's exemplar, the K most
// consistent triples that hold it, as the anchor ids of the two other planes (in plane
// order: role 0 holds (p1, p2), role 1 (p0, p2), role 2 (p0, p1)). Built exactly up to
// kExactAnchors anchors per exemplar level: each line's searchK nearest lines in the other
// plane's exemplar (AnnIndex over the N-pixel lines), the searchK^2 pairs scored; above,
// inherited from the coarser level as the k-coherence sets are: the triple of a child
// pixel is twice its parent's triple plus the child's offset, the offset along the axis
// the anchor's plane does not span taken as 0 or 1, whichever scores better.
#include <array>
#include <vector>

#include "anatex/synth/neighbourhood.h"

namespace anatex::synth::detail {

struct Candidates3D {
  int K = 0;
  // role a -> anchors of plane a's exemplar x K x 2 anchor ids (the other planes, in order)
  std::array<std::vector<int>, 3> other;
  const int* triple(int role, int anchor, int k) const { return &other[role][(std::size_t(anchor) * K + k) * 2]; }
  std::size_t bytes() const { return (other[0].size() + other[1].size() + other[2].size()) * sizeof(int); }
};

inline constexpr int kExactCandidateAnchors = 128 * 128;

// E[a]: plane a's exemplar level (the same object for planes sharing an exemplar); K >= 1.
// coarser: the same planes' tables one level coarser (null: search exactly); used when an
// exemplar level has more than kExactCandidateAnchors anchors.
Candidates3D buildCandidates3D(const std::array<const ExemplarLevel*, 3>& E, int K, int searchK,
                               const Candidates3D* coarser, const std::array<const ExemplarLevel*, 3>* coarserE);

// The anisotropy of an exemplar: the coherence (lambda1 - lambda2) / (lambda1 + lambda2) of
// its mean structure tensor (the outer products of its luminance gradients, central
// differences): about 0 for round cells or marble, near 1 for stripes.
double exemplarAnisotropy(const FloatImage& image);

// The consistency score of a triple of anchor ids (plane order), as above.
float tripleScore(const std::array<const ExemplarLevel*, 3>& E, int p0, int p1, int p2);

}  // namespace anatex::synth::detail
