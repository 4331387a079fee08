#pragma once
// Quality figures of a solid texture against its 2-D exemplar(s), the ones the
// literature compares solids by (docs/synthesis.md, "Metrics"). Every figure is given
// for neighbourhoods of taps x taps samples at tap spacings 1, 2 and 4 pixels/voxels.
//
//  * energy (Kopf et al. 2007, eq. 1): for sampled slice neighbourhoods s, the distance
//    to the nearest exemplar neighbourhood e (PCA + ANN, eps = annEps), reported as the
//    mean RMS per-tap distance sqrt(||s - e||^2 / (taps^2 C)) in 8-bit units, for the three
//    axis slices and three 45-degree oblique slices (normals (1,1,0), (1,0,1), (0,1,1)).
//    With frames, "axis" and "oblique" directions are taken in each voxel's local frame.
//  * histogram: per-channel mean and standard deviation of the solid (inside the mask)
//    and of the exemplar, their relative deviations in percent, and the L1 distance
//    between their 32-bin normalised histograms (0 = equal, 2 = disjoint).
//  * completeness (Simakov et al. 2008, "Summarizing visual data using bidirectional
//    similarity", CVPR): the mean distance (same units) from sampled exemplar
//    neighbourhoods to their nearest sampled slice neighbourhood; and the exemplar's own
//    figure, each exemplar neighbourhood against its nearest non-overlapping one
//    (Chebyshev offset >= taps * spacing); ratio = solid / own (about 1 is good).
//  * spectrum: ||Cov_s - Cov_e||_F / ||Cov_e||_F of the neighbourhood vectors (the patch
//    covariance, equivalently the local power spectrum), for axis and oblique slices.
//  * gradient: the mean absolute difference of neighbouring voxels along each axis, split
//    by the parity of the lower voxel (synthesis centres sit on even coordinates, so
//    window borders fall on one parity); parity_ratio = odd / even edges per axis,
//    parity_worst = the largest max(r, 1/r) over the axes (1 = no lattice-aligned seams).
//    equal_fraction: the share of neighbouring voxel pairs with identical values (slices
//    that copy each other along an axis show as streaks, and raise it above the
//    exemplars' own exemplar_equal_fraction). Also the exemplars' own mean difference
//    along columns and rows, and sharpness: per axis, the mean difference over the
//    exemplar figure that the two slice orientations containing the axis imply (1 = the
//    exemplar's fine contrast; below 1 blur, above 1 noise or seams), and their mean.
//  * axis_aligned_edges: among the strong edges (Sobel magnitude of the channel mean at
//    least the exemplars' 80th percentile) of every axis slice, the fraction whose
//    direction lies within 11.25 degrees of a slice axis (per slice axis and pooled), the
//    exemplars' own fraction (0.25 for isotropic edges) and solid / exemplar: blocky,
//    axis-aligned seams raise it above 1. Per tap spacing (Sobel taps s apart).
//  * lines: oriented structure (blades, fibres, the layers of a bone). Per tap spacing s
//    and judged slice orientation, the structure-tensor line strength of all its axis
//    slices (inside the mask, gradients across its border left out; not in local frames)
//    (central differences of the channel mean, the tensor summed over a (4s + 1)^2 box,
//    so that lines must be longer to count at larger s;
//    sum(lambda1 - lambda2) / sum(lambda1 + lambda2) over the slice pixels: 1 for parallel
//    lines, near 0 for isotropic blobs or noise; Bigun & Granlund 1987), the exemplar's,
//    and solid / exemplar (below 1: shorter or broken lines; above 1: streaks); and for
//    both the share of the line strength within 11.25 degrees of a slice axis
//    (*_axis_aligned: 0.25 for lines of any direction; bars along the axes raise it).
//  * coverage: the fraction of exemplar pixels covered by the matched exemplar
//    neighbourhoods of the axis-slice samples, and the most-covered pixel's count over
//    the mean count (1 = perfectly uniform).
//
// Slices are oriented as in synth.h: the slice orthogonal to x maps exemplar columns to
// y and rows to z, orthogonal to y columns to x and rows to z, orthogonal to z columns to
// x and rows to y. Obliques use the exemplars of x, z and z. Sampling is trilinear at
// continuous positions, clamped at the volume border (wrapped when periodic).
// Randomness (the sample positions) is keyed on the seed: results are deterministic.
#include <array>
#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/core/image2d.h"
#include "anatex/core/progress.h"
#include "anatex/core/volume.h"
#include "anatex/synth/synth.h"

namespace anatex::synth {

// A solid as float channels (8-bit units), voxel-major: values[(linear) * channels + c].
struct SolidSamples {
  Index3 size{0, 0, 0};
  int channels = 0;
  std::vector<float> values;
};
SolidSamples toSamples(const Volume<std::uint8_t>& v);
SolidSamples toSamples(const Volume<RGB8>& v);

struct MetricsOptions {
  std::vector<int> spacings = {1, 2, 4};
  int taps = 8;
  int samplesPerOrientation = 3000;  // slice neighbourhoods sampled per orientation
  int exemplarSamples = 1500;        // exemplar neighbourhoods for completeness
  double r = 0.8;
  int exemplarSize = 128;            // --exemplar-size: as synthesis (0: keep)
  bool periodic = false;             // sample the solid with wrap-around
  float annEps = 0.5f;
  double pcaVariance = 0.95;
  int pcaMaxDims = 32;
  std::uint64_t seed = 1;
  void validate() const;  // throws anatex::Error naming the flag
};

// exemplars[i]: the exemplar for slices orthogonal to axis i (may all be the same), or
// null for a free orientation (one that synthesis left unconstrained, `anatex synth
// --axes`): its slices are not judged. Every figure then uses the judged orientations
// only: energy and spectrum skip the axis and oblique slices whose exemplar is free
// (oblique_mean and spectrum "oblique" are null when none is left), completeness pools
// the judged slices against the first judged exemplar, sharpness averages the judged
// orientations that contain each axis (no figure for an axis that lies only in free
// ones), and axis_aligned_edges skips the free slices. At least one must be given.
// mask: optional, solid-sized; samples only centres inside it. frames: optional,
// solid-sized index-space frames (framesToIndexSpace).
nlohmann::json computeMetrics(const SolidSamples& solid, const std::array<const Image2D*, 3>& exemplars,
                              const MetricsOptions& options, const Volume<std::uint8_t>* mask = nullptr,
                              const Volume<Mat3f>* frames = nullptr, const Progress& progress = {});

}  // namespace anatex::synth
