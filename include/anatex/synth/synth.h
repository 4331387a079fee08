#pragma once
// Solid texture synthesis from 2-D exemplars by texture optimisation.
//
// The algorithm is Kopf et al. 2007, "Solid texture synthesis from 2D exemplars"
// (SIGGRAPH), section 3, with the texture optimisation of Kwatra et al. 2005
// ("Texture optimization for example-based synthesis", SIGGRAPH):
//   E(S) = sum_{v in V+} sum_{i in {x,y,z}} || s_{v,i} - e_{v,i} ||^r        (Kopf eq. 1)
// s_{v,i}: the N x N neighbourhood of voxel v in the slice orthogonal to axis i;
// e_{v,i}: its nearest exemplar neighbourhood; V+: centres whose two in-plane
// coordinates are even ("step 2"). Per level and iteration:
//  1. search: e_{v,i} for every centre, either by PCA + ANN over all exemplar anchors
//     (Kopf) or by k-coherence candidates (Tong et al. 2002; Chen & Wang 2010,
//     "High quality solid texture synthesis using position and index histogram
//     matching", Visual Computer 26(4)): the matches of the neighbouring centres,
//     shifted, plus their k most similar exemplar anchors, plus random anchors,
//     compared in PCA space;
//  2. optimisation (IRLS): every voxel becomes the weighted mean of the exemplar values
//     that the overlapping matched neighbourhoods give it, weights
//     w = ||s - e||^(r - 2) (Kopf eq. 3), re-weighted by the colour histogram and the
//     index (exemplar usage) histogram (Kopf section 4):
//       w' = w / (1 + lambda_c * sum_ch max(0, Hs(b_ch)/He(b_ch) - 1)
//                   + lambda_i * max(0, Us(p)/Ue(p) - 1))
//     (the excess of the contributed value's bin and of its exemplar pixel p, relative
//     to the exemplar's, not absolute: the absolute form of Kopf's text is tiny for
//     normalised histograms). The default Solver::Best instead copies the single
//     proposal with the largest re-weighted weight (a discrete solver in the manner of
//     Chen & Wang 2010, which does not blur); Solver::Discrete copies the proposal
//     nearest to the proposals' mean-shift mode. By default the first iterations of each
//     level weight proposals by a Gaussian falloff from their window's centre
//     (SynthOptions::startFalloff, against block seams), and each orientation's weights
//     are divided by their geometric mean (SynthOptions::balanceAxes, against streaks),
//     and the finest level's last iteration blends the orientations' best proposals at
//     voxels that would repeat their neighbour (SynthOptions::finalBlend, against streaks);
//  3. optionally a per-channel CDF histogram transfer of the solid to the exemplar's
//     (as the Prieto et al. 2012 re-implementation does after every iteration).
// Coarse to fine over `levels` pyramid levels (solid size n / 2^(levels-1-l), exemplar
// pyramid by pyramidDown()); the coarsest level starts from random exemplar pixels,
// finer ones from the coarser matches upsampled (coherent upsampling: anchor 2p + offset).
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

enum class SearchMode { KCoherence, Ann };
// Average: Kopf's IRLS weighted mean. Discrete: mean-shift mode of the proposals, then
// the proposal nearest to it. Best: the proposal with the largest re-weighted IRLS weight
// (the best-matching, least over-used neighbourhood) is copied, a discrete solver in the
// manner of Chen & Wang 2010 / Han et al. 2006 that neither blurs nor loses contrast.
// Vote: proposals of the same exemplar pixel add their weights (coherent neighbourhoods
// reinforce each other) and the pixel with the largest summed weight is copied: the index
// voting in the manner of Chen & Wang 2010 (a discrete solver: a voxel takes the exemplar
// index most supported by the overlapping neighbourhoods), with Kopf's IRLS weights.
enum class Solver { Average, Discrete, Best, Vote };
// Where SynthOptions::finalBlend applies.
enum class BlendWhere { All, Repeats };
// SynthOptions::latticeJitter.
enum class LatticeJitter { None, Iteration, Slice };

// One exemplar for one slice orientation.
struct Exemplar {
  Image2D image;                    // gray (1) or RGB (3); RGBA's alpha is dropped
  std::optional<Image2D> feature;   // binary feature mask (same size) -> signed distance channel
  std::optional<FloatImage> transition;  // per-pixel transition value e_t (guided stage), same size
};

// Per-voxel hooks for the guided stage (issue 4). Every member is optional; all volumes
// must have the solid's size (checked in validate()).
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
  //    centre (one cell per coarse voxel) instead of its voxel index.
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

struct SynthOptions {
  int size = 64;            // --size: solid edge length in voxels (cube); multiple of 2^levels
  // A box instead of the cube (x, y, z voxels, each a multiple of 2^levels); {0,0,0}:
  // size^3. The guided stage synthesises the structure's bounding box this way.
  std::array<int, 3> dims{0, 0, 0};
  Index3 solidDims() const { return (dims[0] || dims[1] || dims[2]) ? Index3(dims) : Index3{size, size, size}; }
  bool periodic = false;    // --periodic: toroidal (tileable) domain; else bounded
  std::uint64_t seed = 1;   // --seed
  int levels = 3;           // --levels: pyramid levels, coarse to fine
  // --iterations: optimisation iterations per level, coarse first. Each finer level
  // first takes its upsampling (trilinear interpolation of the coarser solid, then one
  // projection: a search on the interpolated solid and a copy of the matches, with the
  // start falloff), which is not counted here; see LevelRecord.
  std::vector<int> iterations = {6, 3, 2};
  int taps = 8;             // --taps: neighbourhood N (N x N), even
  int step = 2;             // --step: centre spacing in the slice plane (Kopf's "step 2")
  double r = 0.8;           // --r: robust exponent of the energy (IRLS)
  int exemplarSize = 128;   // --exemplar-size: exemplars are box-downsampled so that the
                            //   longer side is at most this (0: keep)
  double pcaVariance = 0.95;  // --pca-variance
  int pcaMaxDims = 32;        // --pca-max-dims
  SearchMode search = SearchMode::KCoherence;  // --search kcoherence|ann
  int annLevels = 1;        // --ann-levels: the coarsest this many levels use full ANN search
  float annEps = 1.0f;      // --ann-eps
  int coherenceK = 4;       // --coherence-k: k-coherence set size
  int randomCandidates = 2; // --random-candidates: random anchors per query (k-coherence)
  Solver solver = Solver::Best;      // --solver best|discrete|average
  int modeSteps = 3;             // --mode-steps: mean-shift steps of the discrete solver
  double modeBandwidth = 0.5;    // --mode-bandwidth: kernel sigma / spread of the proposals
  // --patch-falloff: sigma (in taps) of a Gaussian falloff of each proposal's weight with
  // its distance from its neighbourhood's centre, exp(-d^2 / 2 (sigma taps)^2); 0 = flat
  // (Kopf). Border taps count less, so a copied neighbourhood wins near its centre only and
  // the seams between copied regions follow the match quality instead of the 8 x 8 window
  // borders (a Gaussian weighting of overlapping neighbourhoods in the manner of Kwatra et
  // al. 2005, "Texture optimization for example-based synthesis").
  double patchFalloff = 0.0;
  // --start-falloff: the falloff sigma (as --patch-falloff) used, when --patch-falloff is
  // 0, in the steps that assemble a level's structure only: the first
  // startFalloffIterations[0] iterations of the coarsest level, the upsampling projection
  // of every finer level and its first startFalloffIterations[1] iterations after it
  // (--start-falloff-iterations A B). Those steps assemble a level's structure from random
  // values or from the blurred, interpolated coarser solid; with flat weights one
  // low-distance (often flat) window wins its whole footprint there, and the axis-aligned
  // blocks it leaves are kept by the later iterations and inherited by the finer levels
  // (ihc, brick). The later iterations keep
  // flat weights, which copy coherent 8 x 8 patches (a falloff in every iteration turns
  // gravel and grass into a mosaic of 2 x 2 cells). 0: off. See docs/synthesis.md, "Seams".
  double startFalloff = 0.15;
  std::array<int, 2> startFalloffIterations = {3, 0};
  // --balance-axes (default on; --no-balance-axes): each slice orientation's IRLS weights
  // are divided by their geometric mean over that orientation's centres, so that the
  // orientations win comparable shares of the voxels. Without it one orientation (z on
  // gravel and grass) wins most voxels because its windows match the slices they copied,
  // and its adjacent slices copy one match: streaks along its normal.
  bool balanceAxes = true;
  // --axis-weights WX WY WZ: factors on each slice orientation's IRLS weights (after the
  // balance), so that an orientation wins fewer (< 1) or more voxels. The guided stage
  // lowers the cross-section's (GuidedOptions::acrossWeight). Each in [0, 100].
  std::array<double, 3> axisWeights = {1.0, 1.0, 1.0};
  // --final-blend K (default 1; docs/synthesis.md, "Streaks"): in the finest level's
  // last K iterations a voxel may take the IRLS-weighted mean of each orientation's best
  // proposal (the largest re-weighted weight among that orientation's windows covering
  // it) instead of copying the overall best: one step of Kopf's average, over three
  // values (0: off, every iteration copies as Solver::Best).
  // --final-blend-where repeats (default): only at voxels whose best proposal is the same
  // exemplar pixel as the best proposal of their lower neighbour along x, y or z, i.e.
  // exactly the voxels that would repeat their neighbour (streaks: adjacent slices that
  // copy one exemplar neighbourhood); every other voxel copies its best proposal. all: at
  // every voxel (blurs: the spectrum at spacing 1 rises by 0.05-0.15). Only with
  // Solver::Best and the gather optimisation (the framed scatter path, used with guidance
  // frames, keeps copying the best).
  // --final-blend-cap c > 0 (default 4): in the blend the overall best proposal's weight
  // is at most c times the largest weight of the other orientations' best proposals (0: no
  // cap). The repeated window usually dominates its blend; with c = 4 the identical
  // neighbours on gravel and grass are 1.7-1.9 % instead of 4-5 % uncapped (9-12 % with
  // --final-blend 0), for about +0.004 more on the s1 spectrum (docs/synthesis.md,
  // "Streaks").
  int finalBlend = 1;
  BlendWhere finalBlendWhere = BlendWhere::Repeats;
  double finalBlendCap = 4.0;
  // --upsample-penalty p: in the upsampling projection of each finer level, the IRLS
  // weight of a window whose match equals that of the same centre in an adjacent slice
  // (both fine slices of a coarse one inherit it) is divided by 1 + p (0: off).
  double upsamplePenalty = 0.0;
  // --upsample-average: each finer level starts from the unit-weight mean of the values
  // that the coherently upsampled matches propose (all orientations, as Kopf's average)
  // instead of the trilinear upsampled solid.
  bool upsampleAverage = false;
  // --lattice-jitter none|iteration|slice (default none; docs/synthesis.md, "Seams",
  // round 3): in the iterations of every level after its first step (the first iteration
  // of the coarsest level, the upsampling projection of a finer one) the centres' in-plane
  // coordinates are offset + step k instead of step k, the offset in 0 .. step - 1 drawn
  // from (seed, level, iteration), so that the window borders of successive iterations do
  // not sit on one fixed lattice. iteration: one offset per solid dimension (x, y, z),
  // shared by all slices; slice: one per slice and in-plane dimension (slice k of axis a,
  // keyed on a and k as well), so that adjacent slices' window borders do not line up
  // either. The first step and each level's final search keep the unshifted lattice (the
  // upsampling of matches assumes it); each search translates the previous matches to its
  // lattice (the neighbours' anchors shifted by the offset change). Axis-aligned (gather) path only:
  // with guidance frames the lattice stays fixed. Needs --step >= 2. Note that
  // gradient.parity_ratio (metrics.h) assumes the unshifted lattice.
  LatticeJitter latticeJitter = LatticeJitter::None;
  // --symmetric-footprint (off by default; on in useAverageSchedule with several levels;
  // docs/synthesis.md, "Round 9"): in the
  // optimisation, each match of an N x N window (N is even) proposes values for N + 1 taps per
  // in-plane dimension, offsets -N/2 .. +N/2 from its centre (the exemplar pixels beyond
  // the window's last tap, where the exemplar has them), the two end taps at half weight,
  // and the falloff (--patch-falloff, --start-falloff) centred on the centre voxel. With
  // an even window on the step-2 lattice, windows start on even and end on odd voxels,
  // so all flat-weight window borders lie between voxels 2k + 1 and 2k + 2 and the voxels
  // 2k, 2k + 1 share one set of proposals: the lattice seams that gradient.parity_ratio
  // measures. The symmetric footprint gives even and odd voxels the same total weight
  // and puts borders on both sides, so flat weights no longer leave them. Axis-aligned
  // (gather) path only, as --lattice-jitter.
  bool symmetricFootprint = false;
  double colourHistogramWeight = 1.0;  // --colour-histogram: lambda_c (0: off)
  double indexHistogramWeight = 4.0;   // --index-histogram: lambda_i (0: off)
  int histogramBins = 16;              // colour histogram bins per channel
  bool histogramTransfer = true;       // --no-histogram-transfer turns off step 3
  // --band-transfer: on finer levels (level > 0), before each histogram transfer, the
  // solid's fine bands are matched, per colour channel, to the histograms of the same
  // bands of the exemplar level, and added back: a band-pass histogram match in the
  // manner of Heeger and Bergen 1995, done per slice orientation. For each constrained
  // axis a, the bands are taken in the planes normal to a, undecimated (g_0 = S,
  // g_{b+1} = B_a(g_b), band b = g_b - g_{b+1}; B_a: the binomial 1 4 6 4 1 / 16 along the
  // two in-plane axes, taps 2^b apart), exactly as the exemplar's bands are taken in its
  // plane; the solid gets the mean over the axes of the changes. The average solver
  // blurs the fine detail on which the orientations disagree; this restores its
  // contrast, so that a finer level sharpens instead of keeping the blur of its
  // interpolated start (docs/synthesis.md, "Round 4" and "Round 5"). On the coarsest
  // level, which starts from random matches (bands matched from noise sharpen the noise),
  // it runs once, in the second-to-last iteration (none with fewer than 2): the
  // structure has formed by then, and the last iteration fits the sharpened solid, so the
  // one-level average of gravel and grass loses less fine contrast ("Round 6"). Used by
  // useAverageSchedule; off by default.
  bool bandTransfer = false;
  int bands = 2;  // --bands: the band transfer's bands, 1-4 (band b: binomial taps 2^b apart)
  double featureWeight = 1.0;          // --feature-weight: weight of the signed-distance
                                       //   channel (its values are distance * 255 / taps * w)
  std::array<bool, 3> axes = {true, true, true};  // --axes: slice orientations constrained

  // Throws anatex::Error naming the CLI flag of the first invalid option.
  void validate() const;
};

// The average schedule (`anatex synth --schedule average`): Kopf 2007's IRLS weighted
// mean (eq. 3) as the solver, with a sharper robust exponent r = 0.3, k-coherence search
// from the first iteration on random matches (annLevels = 0), the start falloff (Kwatra
// 2005 Gaussian weighting, sigma startFalloff taps), and the band transfer (bandTransfer:
// every iteration of the finer levels, one of the coarsest). `levels` levels (1-3
// tested): 6 iterations at the coarsest and 4 at each finer one, all with the falloff;
// with several levels the finest has 8, the last 4 with flat weights, and the optimisation
// uses the symmetric footprint (symmetricFootprint), which keeps flat iterations free of
// lattice seams. The flat iterations take the finest level's energy below level 1's
// (ihc, 128^3: normalised 0.846-0.852 against 0.867-0.872 with 4 iterations, where it rose
// above level 1's) and raise completeness, at 2 % of sharpness and about 9 s at 128^3
// (docs/synthesis.md, "Round 9"). Sets solver, levels, iterations, r, annLevels,
// startFalloffIterations, symmetricFootprint and bandTransfer of `o` and keeps the rest.
// Every voxel averages
// the proposals of all three orientations instead of copying one of them, so the slices
// have no bars (docs/synthesis.md, "Round 4"). One level suits exemplars whose structures
// fit inside a window (gravel, grass: it beats the `best` default on the spectrum,
// oblique spectrum, axis-aligned edge and parity figures); larger structures (ihc,
// brick) need 3 levels, and come out blocky with one.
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
// below this (its structures fit well inside one window), else 3 (docs/synthesis.md,
// "Round 4").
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
// axis lies in two slice orientations (x: the columns of the y and z slices; y: the
// columns of the x slices and the rows of the z slices; z: the rows of the x and y
// slices), and a solid can show both only where their exemplars vary alike along it: no
// solid shows a brick wall on all three orientations, since along y the x slices ask for
// the bricks' short side and the z slices for their long one. Per axis seen by two
// exemplars: the ratio (>= 1) of their mean absolute luminance differences between
// neighbouring pixels along the directions that map to the axis, each plus half a grey
// level (so that flat exemplars compare finitely); 1 for an axis seen by fewer than two.
// `prepared`: preparedExemplar images of the x, y, z slice orientations, null where the
// orientation is not constrained. At 128 px with one exemplar on all three orientations:
// brick 2.3 on y, ihc 1.2, gravel and grass 1.0 ("Brick" in docs/synthesis.md).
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
  // the interpolated solid (docs/synthesis.md, "Energy report").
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

// exemplars[i]: the exemplar for slices orthogonal to axis i; all must have the same
// channel count. Axes with options.axes[i] == false are not constrained and need no
// exemplar. Throws anatex::Error for invalid input; anatex::Cancelled via progress.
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
