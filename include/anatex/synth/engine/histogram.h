#pragma once
// The histogram passes of the synthesis engine (synth/synth.h).
//
//  * histogramFactors: Kopf et al. 2007 section 4's re-weighting of the optimisation.
//    Per distinct exemplar and pixel p, the factor
//      1 / (1 + lambda_c * sum_ch max(0, Hs(b_ch)/He(b_ch) - 1)
//             + lambda_i * max(0, Us(p)/Ue(p) - 1))
//    on the IRLS weight of every proposal of p: Hs, He the solid's (active voxels) and the
//    exemplar level's colour histograms (kHistogramBins bins per channel, normalised),
//    Us, Ue the coverage of p by the matched windows of the orientations that use the
//    exemplar and by uniformly used anchors (normalised). The excess is relative to the
//    exemplar's, not absolute: the absolute form of Kopf's text is tiny for normalised
//    histograms. lambda_c = kColourHistogramWeight, lambda_i = kIndexHistogramWeight.
//  * histogramTransfer: per colour channel, the CDF transfer of the active voxels to the
//    pooled pixels of the used exemplar levels (as the Prieto et al. 2012
//    re-implementation does after every iteration); the rank within a 1/16-grey-level bin
//    is drawn at random (keyed on seed, level, channel, voxel), so a spike of equal
//    values spreads over the exemplar's quantiles.
//  * BandTransfer (SynthOptions::bandTransfer; Heeger & Bergen 1995, per slice
//    orientation): per colour channel and constrained axis a, the solid's undecimated
//    bands in the planes normal to a (g_0 = S, g_{b+1} = B_a(g_b) with taps 2^b apart,
//    band b = g_b - g_{b+1}; B_a: the binomial 1 4 6 4 1 / 16 along the two in-plane
//    axes, wrapped when periodic, clamped otherwise) are matched to the histograms of the
//    same bands of the exemplar level (pooled over the used exemplars), and S gets the
//    mean over the axes of the changes. kBands bands. The weighted mean blurs the fine
//    detail on which the orientations disagree; this restores its contrast.
// All counts are reduced in a fixed order: the results do not depend on the thread count.
#include <map>
#include <vector>

#include "anatex/synth/engine/level.h"

namespace anatex::synth::engine {

inline constexpr int kHistogramBins = 16;
inline constexpr double kColourHistogramWeight = 1.0;
inline constexpr double kIndexHistogramWeight = 4.0;
inline constexpr int kBands = 2;

// Per distinct exemplar, per pixel of its level: the weight factor above.
using HistogramFactors = std::vector<std::vector<float>>;
HistogramFactors histogramFactors(const Level& L);

void histogramTransfer(Level& L);

// The band transfer, with the exemplar bands' sorted values cached per (level, channel,
// band) across the steps of a synthesis.
class BandTransfer {
 public:
  void apply(Level& L);

 private:
  const std::vector<float>& target(const Level& L, int channel, int band);
  std::map<int, std::vector<float>> targets_;
};

}  // namespace anatex::synth::engine
