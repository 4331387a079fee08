#pragma once
// Solid texture synthesis from 2-D exemplars by texture optimisation: the public call.
//
// The algorithm is Kopf et al. 2007, "Solid texture synthesis from 2D exemplars"
// (SIGGRAPH), section 3, with the texture optimisation of Kwatra et al. 2005
// ("Texture optimization for example-based synthesis", SIGGRAPH):
//   E(S) = sum_{v in V+} sum_{i in {x,y,z}} || s_{v,i} - e_{v,i} ||^r        (Kopf eq. 1)
// s_{v,i}: the N x N neighbourhood of voxel v in the slice orthogonal to axis i;
// e_{v,i}: its nearest exemplar neighbourhood; V+: centres whose two in-plane
// coordinates are even ("step 2"). Coarse to fine over `levels` pyramid levels, each
// level a few iterations of search and optimisation.
//
// The engine is a chain of passes, one header each under synth/engine/ (docs/synthesis.md
// describes them with their figures):
//   exemplar_set.h  the exemplar pyramid per distinct exemplar, its PCA and index;
//   level.h         one pyramid level of the solid and the geometry the passes share;
//   search.h        the search: PCA + ANN, or k-coherence candidates;
//   solve.h         the optimisation: Kopf's weighted mean (eq. 3) or the best copy;
//   histogram.h     re-weighting, CDF transfer and band transfer;
//   schedule.h      what each step of each level does, and the Session that runs them.
// Guided synthesis (synth/guided.h) uses the same passes with per-voxel frames, a mask
// and candidate restrictions (Guidance below).
//
// Axes and slices: the solid has voxel index (i, j, k) = (x, y, z), i fastest. The slice
// orthogonal to axis x spans (y, z) and maps exemplar columns to y and rows to z; the
// slice orthogonal to y maps columns to x and rows to z; orthogonal to z, columns to x
// and rows to y. So exemplar rows run along z in the two vertical slices.
//
// Determinism: all randomness comes from core/random.h keyed on (seed, level, iteration,
// axis, centre, draw); every parallel loop writes only its own voxels/centres; sums are
// reduced in index order. The same options give the same bytes at any thread count.
//
// Values are 8-bit units (0..255), in float while synthesising; output RGB8 or gray.
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatex/core/image2d.h"
#include "anatex/core/progress.h"
#include "anatex/core/volume.h"
#include "anatex/synth/neighbourhood.h"

namespace anatex::synth {

// A 3x3 rotation, column-major: columns 0, 1, 2 are the unit directions (in voxel index
// space, not world) that replace the index axes x, y, z when the slice neighbourhoods of
// a voxel are sampled. Identity = axis-aligned Kopf.
using Mat3f = std::array<float, 9>;

// Best: every voxel copies the proposal with the largest re-weighted IRLS weight (the
// best-matching, least over-used neighbourhood; a discrete solver in the manner of Chen &
// Wang 2010 and Han et al. 2006 that neither blurs nor loses contrast). The guided
// stage's solver. Average: Kopf's IRLS weighted mean of all proposals (eq. 3), the
// cubes' solver (useAverageSchedule).
enum class Solver { Best, Average };

// One exemplar for one slice orientation.
struct Exemplar {
  Image2D image;                    // gray (1) or RGB (3); RGBA's alpha is dropped
  std::optional<Image2D> feature;   // binary feature mask (same size) -> signed distance channel
  std::optional<FloatImage> transition;  // per-pixel transition value e_t (guided stage), same size
};

// Per-voxel hooks for the guided stage. Every member is optional; all volumes must have
// the solid's size (checked when the synthesis starts).
struct Guidance {
  // Per-voxel neighbourhood frame (see Mat3f): slice neighbourhoods are sampled along the
  // frame's columns with trilinear interpolation, in the search and in the optimisation.
  const Volume<Mat3f>* frames = nullptr;
  // Instead of frames: a per-voxel direction (voxel index space; e.g. du) for Chen et al.
  // 2009's per-slice 2-D rotation ("project2d"): each slice keeps its axis-aligned normal
  // and turns in its own plane so that its neighbourhood's columns (exemplar x) run along
  // the direction's projection onto the slice.
  const Volume<Vec3f>* projectedDirection = nullptr;
  // Synthesise only these voxels (non-zero); the solver also updates a margin of
  // taps/2 voxels around them so that their neighbourhoods are synthesised too. Voxels
  // outside mask + margin keep the initial random values; the output is 0 there.
  const Volume<std::uint8_t>* mask = nullptr;
  // Candidate restriction (Kabul et al. 2010, eq. 2): an exemplar anchor p is a candidate
  // at voxel w only when |transitionValue(w) - e_t(p)| < transitionThreshold, with e_t the
  // exemplar's `transition` image. Needs Exemplar::transition on every used exemplar.
  const Volume<float>* transitionValue = nullptr;
  float transitionThreshold = 0.1f;
  // Initialisation in model coordinates (Kabul et al. 2010 section 5.2, consistency across
  // instances): per voxel of the solid, model coordinates (for the guided stage u, v, tau)
  // and `modelScale`, exemplar pixels (finest level) per unit of each coordinate. Then
  //  - the coarsest level's starting matches put the exemplar on the structure like a
  //    texture map: the centre of a slice orthogonal to axis a starts at exemplar pixel
  //    (coord[modelAxes[a][0]] * scale, coord[modelAxes[a][1]] * scale) (wrapped), and the
  //    starting values are the slice-z exemplar mapped the same way;
  //  - the random candidates of the search are keyed on the model-coordinate cell of the
  //    centre (one cell per coarse voxel) instead of its voxel index;
  //  - the orientations' weights are not balanced (all three start coherent from the map;
  //    see engine/solve.h).
  // So two structures of one model (the same parameterisation) start from the same texture
  // at the same (u, v, tau) and keep it where their shapes agree.
  const Volume<Vec3f>* modelCoords = nullptr;
  std::array<float, 3> modelScale{32.f, 32.f, 32.f};
  std::array<std::array<int, 2>, 3> modelAxes{{{1, 2}, {0, 2}, {0, 1}}};
  // Every search also considers the model-mapped anchor, its squared distance multiplied
  // by this (< 1: the map wins where it is nearly as good as the best candidate).
  float modelPreference = 0.8f;
  // A general predicate, applied after the transition test: (voxel linear index, axis,
  // exemplar pixel x, y at the finest level, scaled for coarser levels) -> allowed.
  std::function<bool(std::size_t voxel, int axis, int x, int y)> candidateAllowed;
};

// The options a user sets (18). Everything else the engine does is fixed by the solver
// and documented in engine/schedule.h. The defaults are the guided stage's (solver Best,
// 3 levels); useAverageSchedule() sets the cubes' schedule.
struct SynthOptions {
  int size = 64;            // --size: solid edge length in voxels (cube); multiple of 2^levels
  // A box instead of the cube (x, y, z voxels, each a multiple of 2^levels); {0,0,0}:
  // size^3. The guided stage synthesises the structure's bounding box this way.
  std::array<int, 3> dims{0, 0, 0};
  Index3 solidDims() const { return (dims[0] || dims[1] || dims[2]) ? Index3(dims) : Index3{size, size, size}; }
  bool periodic = false;    // --periodic: toroidal (tileable) domain; else bounded
  std::uint64_t seed = 1;   // --seed
  Solver solver = Solver::Best;  // --solver best|average (see Solver)
  int levels = 3;           // --levels: pyramid levels, coarse to fine (1..6)
  // --iterations: optimisation iterations per level, coarse first. Each finer level
  // first takes its upsampling (trilinear interpolation of the coarser solid, then one
  // projection: a search on the interpolated solid and a copy of the matches, with the
  // falloff), which is not counted here; see LevelRecord.
  std::vector<int> iterations = {6, 3, 2};
  int taps = 8;             // --taps: neighbourhood N (N x N), even, 2..32 (Kopf: 8)
  double r = 0.8;           // --r: robust exponent of the energy (IRLS weights ||s-e||^(r-2))
  int exemplarSize = 128;   // --exemplar-size: exemplars are box-downsampled so that the
                            //   longer side is at most this (0: keep)
  // --ann-levels: the coarsest this many levels search all exemplar anchors by PCA + ANN
  // (Kopf); finer ones use k-coherence candidates (Tong et al. 2002). >= levels: ANN on
  // every level (Kopf's original), 0: k-coherence everywhere (the average schedule).
  int annLevels = 1;
  std::array<bool, 3> axes = {true, true, true};  // --axes: slice orientations constrained
  // Factors on each slice orientation's IRLS weights, so that an
  // orientation wins fewer (< 1) or more voxels. The guided stage lowers the
  // cross-section's (GuidedOptions::acrossWeight). Each in [0, 100].
  std::array<double, 3> axisWeights = {1.0, 1.0, 1.0};
  // --no-histograms turns off Kopf's histogram matching (section 4): the re-weighting of
  // proposals by the colour and index (exemplar usage) histograms, and the per-channel CDF
  // transfer of the solid to the exemplar after every step. The region atlas turns it off
  // (synth/material.h: it would compare every region with the whole atlas).
  bool histograms = true;
  // --band-transfer: before each CDF transfer of the finer levels (and once on the
  // coarsest, in its second-to-last iteration), the solid's two finest bands per slice
  // orientation are matched to the exemplar's (Heeger & Bergen 1995): restores the
  // contrast the weighted mean blurs. Part of the average schedule.
  bool bandTransfer = false;
  // --symmetric-footprint: in the optimisation each match of an N x N window proposes the
  // N + 1 taps -N/2 .. +N/2 per in-plane dimension, the end taps at half weight, so that
  // even and odd voxels of the step-2 lattice get the same total weight and flat-weight
  // iterations leave no lattice seams. Axis-aligned path only. Part of the average
  // schedule with several levels.
  bool symmetricFootprint = false;
  // --falloff: sigma (in taps) of a Gaussian falloff exp(-d^2 / 2 (sigma N)^2) of each
  // proposal's weight with its distance d from its window's centre (Kwatra et al. 2005's
  // weighting of overlapping neighbourhoods), used in the steps that assemble a level's
  // structure (engine/schedule.h: the first iterations of each level and the upsampling
  // projection; flat weights with one window winning its whole footprint there leave
  // axis-aligned blocks). 0: flat weights everywhere.
  double falloff = 0.15;
  // With the falloff in every step, not only the assembling ones (the region atlas: a
  // matched window then wins near its centre only, so regions do not bleed by its reach).
  bool falloffEveryIteration = false;

  // Throws anatex::Error naming the CLI flag of the first invalid option.
  void validate() const;
};

// "best" or "average" (--solver); throws anatex::Error naming --solver.
Solver parseSolver(const std::string& s);
std::string toString(Solver s);

// The iterations of `levels` levels when none are given (the levels schedule): the finest
// three levels, coarse first, 6, 4 and 3 steps and the others 3, each finer level's count
// less its upsampling projection: {6, 3, 2} for 3 levels (the default), {4, 2} for 2, {3}
// for 1, {3, 5, 3, 2} for 4.
std::vector<int> defaultIterations(int levels);

// Every option of `o` as JSON, keys in snake_case (the reports' parameters): size, dims,
// periodic, seed, solver, levels, iterations, taps, r, exemplar_size, ann_levels, axes
// (letters of xyz), axis_weights, histograms, band_transfer, symmetric_footprint, falloff,
// falloff_every_iteration.
nlohmann::json toJson(const SynthOptions& o);

// The average schedule (`anatex synth --schedule average`): Kopf 2007's IRLS weighted
// mean (eq. 3) as the solver, with a sharper robust exponent r = 0.3, k-coherence search
// from the first iteration (annLevels = 0) and the band transfer. `levels` levels (1-3
// tested): 6 iterations at the coarsest and 4 at each finer one; with several levels the
// finest has 8 and the optimisation uses the symmetric footprint. Sets solver, levels,
// iterations, r, annLevels, symmetricFootprint and bandTransfer of `o` and keeps the
// rest. One level suits exemplars whose structures fit inside a window (gravel, grass);
// larger structures (ihc, brick) need 3 levels (averageScheduleLevels).
void useAverageSchedule(SynthOptions& o, int levels);

// The normalised autocorrelation of an exemplar's luminance (the mean of its colour
// channels) at a shift of `lag` pixels, the larger of the shifts along columns (x) and
// rows (y): sum (l(p) - m)(l(p + lag) - m) / (count * variance) over the pixel pairs
// inside the image. 1 for a constant image (no variance), near 0 when the texture's
// structures are smaller than lag. `prepared`: the exemplar as synthesis uses it
// (preparedExemplar). Measured at 128 px and lag 4 (taps / 2): gravel 0.00, grass 0.03,
// brick 0.56, ihc 0.80.
double exemplarCorrelation(const Image2D& prepared, int lag);

// The average schedule runs one level when every exemplar's correlation at taps / 2 is
// below this (its structures fit well inside one window), else 3.
constexpr double kOneLevelCorrelation = 0.2;

// The number of levels of the average schedule for these exemplars (preparedExemplar
// images; null entries are skipped): 1 when exemplarCorrelation(e, max(1, taps / 2)) <
// kOneLevelCorrelation for every exemplar, else 3. `correlation`, when given, receives the
// largest of their correlations.
int averageScheduleLevels(const std::array<const Image2D*, 3>& prepared, int taps, double* correlation = nullptr);

// The in-plane axes of each slice orientation, by the slice convention above:
// kSlicePlane[orientation] = {the axis of exemplar columns, the axis of exemplar rows}.
inline constexpr int kSlicePlane[3][2] = {{1, 2}, {0, 2}, {0, 1}};

// The two (slice orientation, exemplar direction) pairs that see each solid axis, by the
// slice convention above: kAxisSeenBy[axis][k] = {orientation 0-2, 0 columns / 1 rows}
// (x: columns of the y and z slices; y: columns of the x slices, rows of the z slices;
// z: rows of the x and y slices). Used by axisConsistency and the metrics' sharpness.
inline constexpr int kAxisSeenBy[3][2][2] = {{{1, 0}, {2, 0}}, {{0, 0}, {2, 1}}, {{0, 1}, {1, 1}}};

// Whether the slice orientations' exemplars agree along each solid axis. Every solid
// axis lies in two slice orientations, and a solid can show both only where their
// exemplars vary alike along it: no solid shows a brick wall on all three orientations,
// since along y the x slices ask for the bricks' short side and the z slices for their
// long one. Per axis seen by two exemplars: the ratio (>= 1) of their mean absolute
// luminance differences between neighbouring pixels along the directions that map to the
// axis, each plus half a grey level (so that flat exemplars compare finitely); 1 for an
// axis seen by fewer than two. `prepared`: preparedExemplar images of the x, y, z slice
// orientations, null where the orientation is not constrained. At 128 px with one
// exemplar on all three orientations: brick 2.3 on y, ihc 1.2, gravel and grass 1.0.
std::array<double, 3> axisConsistency(const std::array<const Image2D*, 3>& prepared);

// axisConsistency above this: the exemplars contradict each other along that axis
// (`anatex synth` warns and suggests per-direction exemplars or fewer --axes).
constexpr double kInconsistentAxis = 1.5;

// Energy record of one search: mean over centres and axes of the RMS per-tap distance
// sqrt(||s - e||^2 / (N^2 C)) (8-bit units, all channels incl. the feature) between each
// slice neighbourhood of the current solid and its match. Each level of K iterations has
// K + 1 records: iteration i < K measures the solid entering iteration i (record 0: the
// random solid of the coarsest level, the upsampled solid of a finer one, i.e. after its
// projection), iteration K the level's output (a search after its last iteration; the
// last level's is the final measurement of the output solid).
struct IterationRecord {
  int level = 0, iteration = 0, size = 0;  // size: the level's x dimension
  Index3 dims{0, 0, 0};                    // the level's dimensions
  double energy = 0;          // as above
  // energy / the exemplar level's own figure (LevelRecord::exemplarOwn, per axis): raw
  // energies of different levels are not comparable (finer exemplar levels have more
  // detail), normalised ones are; 1 = as close as the exemplar is to itself.
  double normalisedEnergy = 0;
  double kopfEnergy = 0;      // mean ||s - e||^r per centre (Kopf eq. 1 / #terms)
  double seconds = 0;          // the whole iteration (the search alone for record K)
  double searchSeconds = 0, optimiseSeconds = 0, histogramSeconds = 0;  // its phases
};

// Per-level summary.
struct LevelRecord {
  int level = 0, size = 0, iterations = 0;
  std::array<int, 2> exemplarSize{0, 0};  // of the first constrained axis' exemplar
  // The exemplar level's own figure (mean over the constrained axes): the mean RMS per-tap
  // distance of its neighbourhoods to their nearest non-overlapping neighbourhood
  // (Chebyshev offset >= taps; as metrics.h's completeness "exemplar_own", on a
  // deterministic sample of up to 1024 anchors, exact nearest in PCA space).
  double exemplarOwn = 0;
  double entryEnergy = 0, entryNormalised = 0;  // record 0: the solid the level starts from
  // Finer levels: the energy of the interpolated coarser solid, measured by the search of
  // the upsampling projection (0 on the coarsest level). Kopf's energy rates blurred
  // solids low, so it is below entryEnergy: the projection copies exemplar detail into
  // the interpolated solid.
  double interpolatedEnergy = 0, interpolatedNormalised = 0;
  double upsampleSeconds = 0;  // interpolation, projection and histogram transfer
  double finalEnergy = 0, finalNormalised = 0;  // record K: the level's output
};

struct SynthResult {
  Volume<std::uint8_t> gray;  // when the exemplars are gray (channels == 1)
  Volume<RGB8> rgb;           // when they are RGB
  int channels = 0;           // 1 or 3
  std::vector<IterationRecord> iterations;
  std::vector<LevelRecord> levels;
  // Exemplar usage at the finest level (per exemplar axis): fraction of exemplar pixels
  // covered by a matched neighbourhood, and max coverage / mean coverage.
  std::array<double, 3> coverage{0, 0, 0}, maxUse{0, 0, 0};
  nlohmann::json stages;      // seconds per stage: "exemplars", "level0", ...
  std::array<int, 3> pcaDims{0, 0, 0};  // finest level, per axis
  std::array<int, 2> exemplarSize{0, 0};  // width, height used (finest)
  nlohmann::json toJson() const;   // iterations, levels, coverage, stages
};

// `anatex synth`'s histogram figures: per colour channel the mean and standard deviation
// of the solid (all voxels) and of `prepared` (the exemplar as synthesis used it), and
// their deviations in percent (solid_mean, solid_std, exemplar_mean, exemplar_std,
// mean_deviation_pct, std_deviation_pct, each an array over the channels).
nlohmann::json histogramDeviation(const SynthResult& solid, const Image2D& prepared);

// exemplars[i]: the exemplar for slices orthogonal to axis i; all must have the same
// channel count. Axes with options.axes[i] == false are not constrained and need no
// exemplar. Throws anatex::Error for invalid input; anatex::Cancelled via progress.
// The same as engine::Session(exemplars, options, guidance).run(progress).
SynthResult synthesize(const std::array<const Exemplar*, 3>& exemplars, const SynthOptions& options,
                       const Guidance& guidance = {}, const Progress& progress = {});

// Convenience: one exemplar for all three orientations.
SynthResult synthesize(const Exemplar& exemplar, const SynthOptions& options,
                       const Guidance& guidance = {}, const Progress& progress = {});

// Converts world LPS frame vectors (du, dv, dtau per voxel, e.g. coords/frames.h) to the
// index-space Mat3f that Guidance::frames and the metrics take: each column is
// grid.direction^T * w / spacing, normalised (a unit step in voxel index space). Zero
// vectors (outside a mask) give the identity.
Volume<Mat3f> framesToIndexSpace(const Volume<Vec3f>& du, const Volume<Vec3f>& dv, const Volume<Vec3f>& dtau);

// The exemplar as synthesis uses it (downsampled to options.exemplarSize), 8-bit.
Image2D preparedExemplar(const Image2D& image, int exemplarSize);

// preparedExemplar of the x, y, z orientations' exemplars, once per distinct exemplar
// (the same pointer on several orientations is prepared once); null entries stay null.
struct PreparedExemplars {
  std::array<Image2D, 3> images;
  std::array<int, 3> index{-1, -1, -1};  // orientation -> images[] entry, -1: none
  std::array<const Image2D*, 3> pointers() const;
};
PreparedExemplars prepareExemplars(const std::array<const Image2D*, 3>& exemplars, int exemplarSize);

}  // namespace anatex::synth
