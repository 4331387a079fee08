#pragma once
// Pass 0 of the synthesis engine (synth/synth.h): the exemplars as the engine searches
// them.
//
// Per distinct exemplar (the same Exemplar pointer on several slice orientations is
// prepared once): the colour channels box-downsampled to SynthOptions::exemplarSize
// (longer side), plus, when the exemplars have a feature mask (Kopf et al. 2007 section
// 3.3), a signed-distance channel in level pixels scaled to 8-bit units per neighbourhood
// (distance * 255 / (taps * 2^(levels-1-l)), clamped to +-255); the Gaussian pyramid of
// that image (pyramidDown, level 0 the coarsest) and at every level an ExemplarLevel
// (synth/neighbourhood.h: valid anchors, PCA to 95 % of the variance and at most 32
// dimensions, the k-d tree and k-coherence sets of 4 partners at least taps/2 apart).
// The optional transition image e_t is box-downsampled and pyramid-reduced alike.
// Gray exemplars saved as RGB (every pixel of every exemplar with R = G = B, as most
// photographs of gray textures are) are synthesised as one channel: a third of the
// neighbourhood dimension and of the work; outputChannels() stays 3, so the solid is
// written as the user gave the exemplars (SynthResult::rgb with R = G = B).
//
// The own figure of every exemplar level (LevelRecord::exemplarOwn): the mean RMS per-tap
// distance of a deterministic sample of up to 1024 anchors to their nearest anchor at
// Chebyshev offset >= taps (exact nearest in PCA space; the full distance of the winner),
// reduced in sample order. 1024 anchors give the mean within 0.3 % of all anchors' on
// gravel and ihc, below the level-to-level differences the normalised energies are read
// for.
//
// Errors (anatex::Error, naming the flag): a constrained orientation without exemplar,
// an empty exemplar, gray and colour exemplars mixed, a feature mask on some exemplars
// only or of another size, a transition image of another size, an exemplar level smaller
// than the neighbourhood.
#include <array>
#include <vector>

#include "anatex/core/progress.h"
#include "anatex/synth/synth.h"

namespace anatex::synth::engine {

class ExemplarSet {
 public:
  // Reports "exemplars" progress per distinct exemplar.
  ExemplarSet(const std::array<const Exemplar*, 3>& exemplars, const SynthOptions& options, const Progress& progress);

  int distinctCount() const { return static_cast<int>(levels_.size()); }
  // The distinct exemplar of slice orientation `axis`, -1 when it is not constrained.
  int of(int axis) const { return of_[axis]; }
  const ExemplarLevel& level(int distinct, int level) const { return levels_[distinct][level]; }
  // The exemplar level of orientation `axis` (which must be constrained).
  const ExemplarLevel& forAxis(int axis, int level) const { return levels_[of_[axis]][level]; }
  double own(int distinct, int level) const { return own_[distinct][level]; }
  bool hasTransition(int distinct) const { return hasTransition_[distinct]; }
  int colourChannels() const { return colourC_; }
  int channels() const { return C_; }  // colour + feature
  // The colour channels of the output: colourChannels(), or 3 for gray exemplars saved as RGB.
  int outputChannels() const { return outputC_; }
  std::array<int, 2> finestSize() const { return finestSize_; }

 private:
  std::vector<std::vector<ExemplarLevel>> levels_;  // distinct -> level
  std::vector<std::vector<double>> own_;            // distinct -> level
  std::vector<bool> hasTransition_;
  std::array<int, 3> of_{-1, -1, -1};
  int colourC_ = 0, C_ = 0, outputC_ = 0;
  std::array<int, 2> finestSize_{0, 0};
};

}  // namespace anatex::synth::engine
