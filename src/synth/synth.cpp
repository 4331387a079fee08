#include "anatex/synth/synth.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <memory>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"
#include "anatex/core/random.h"
#include "anatex/core/system.h"

namespace anatex::synth {

void SynthOptions::validate() const {
  if (levels < 1 || levels > 6) fail("--levels must be in 1..6 (got {})", levels);
  if (taps < 2 || taps % 2 != 0 || taps > 32) fail("--taps must be even and in 2..32 (got {})", taps);
  const bool box = dims[0] || dims[1] || dims[2];
  if (box && (dims[0] < 1 || dims[1] < 1 || dims[2] < 1))
    fail("solid dimensions must all be positive (got {}x{}x{})", dims[0], dims[1], dims[2]);
  const Index3 d = solidDims();
  const int f = 1 << levels;
  for (int size : d) {
    if (size < 2) fail("--size must be at least 2 (got {})", size);
    if (size % f != 0) fail("--size {} must be a multiple of 2^levels = {} (see --levels)", size, f);
    const int coarsest = size >> (levels - 1);
    if (!periodic && coarsest < taps)
      fail("--size {} is too small for {} levels of a bounded solid: the coarsest level ({}) must be at least "
           "--taps ({}); use fewer --levels or --periodic",
           size, levels, coarsest, taps);
    if (periodic && coarsest < 2) fail("--size {} is too small for --levels {}", size, levels);
  }
  if (static_cast<int>(iterations.size()) != levels)
    fail("--iterations needs one count per level ({} levels, {} counts)", levels, iterations.size());
  for (int it : iterations)
    if (it < 1 || it > 100) fail("--iterations counts must be in 1..100 (got {})", it);
  for (double aw : axisWeights)
    if (!(aw >= 0 && aw <= 100)) fail("--axis-weights must be in [0, 100] (got {})", aw);
  if (!(r > 0 && r <= 2)) fail("--r must be in (0, 2] (got {})", r);
  if (exemplarSize != 0 && exemplarSize < taps) fail("--exemplar-size must be 0 or at least --taps (got {})", exemplarSize);
  if (!(pcaVariance > 0 && pcaVariance <= 1)) fail("--pca-variance must be in (0, 1] (got {})", pcaVariance);
  if (pcaMaxDims < 1) fail("--pca-max-dims must be at least 1 (got {})", pcaMaxDims);
  if (annLevels < 0) fail("--ann-levels must be >= 0 (got {})", annLevels);
  if (!(annEps >= 0)) fail("--ann-eps must be >= 0 (got {})", annEps);
  if (coherenceK < 0 || coherenceK > 32) fail("--coherence-k must be in 0..32 (got {})", coherenceK);
  if (randomCandidates < 0 || randomCandidates > 64) fail("--random-candidates must be in 0..64 (got {})", randomCandidates);
  if (!(colourHistogramWeight >= 0)) fail("--colour-histogram must be >= 0 (got {})", colourHistogramWeight);
  if (!(indexHistogramWeight >= 0)) fail("--index-histogram must be >= 0 (got {})", indexHistogramWeight);
  if (histogramBins < 2 || histogramBins > 256) fail("histogram bins must be in 2..256 (got {})", histogramBins);
  if (!(featureWeight >= 0)) fail("--feature-weight must be >= 0 (got {})", featureWeight);
  if (modeSteps < 0 || modeSteps > 20) fail("--mode-steps must be in 0..20 (got {})", modeSteps);
  if (!(patchFalloff >= 0)) fail("--patch-falloff must be >= 0 (got {})", patchFalloff);
  if (!(startFalloff >= 0)) fail("--start-falloff must be >= 0 (got {})", startFalloff);
  if (startFalloffIterations[0] < 0 || startFalloffIterations[1] < 0)
    fail("--start-falloff-iterations must be >= 0 (got {} {})", startFalloffIterations[0], startFalloffIterations[1]);
  if (finalBlend < 0 || finalBlend > 100) fail("--final-blend must be in 0..100 (got {})", finalBlend);
  if (!(finalBlendCap >= 0)) fail("--final-blend-cap must be >= 0 (got {})", finalBlendCap);
  if (!(upsamplePenalty >= 0)) fail("--upsample-penalty must be >= 0 (got {})", upsamplePenalty);
  if (latticeJitter != LatticeJitter::None && step < 2) fail("--lattice-jitter needs --step of at least 2 (got {})", step);
  if (!(modeBandwidth > 0)) fail("--mode-bandwidth must be > 0 (got {})", modeBandwidth);
  if (bands < 1 || bands > 4) fail("--bands must be 1-4 (got {})", bands);
  if (step < 1 || step > taps) fail("--step must be in 1..--taps (got {})", step);
  for (int size : d) {
    if (!periodic && ((taps / 2) % step != 0 || ((size >> (levels - 1)) - taps / 2) % step != 0))
      fail("--step {} must divide taps/2 and (coarsest size - taps/2) for a bounded solid", step);
    if (periodic && (size >> (levels - 1)) % step != 0)
      fail("--step {} must divide the coarsest size {}", step, size >> (levels - 1));
  }
  if (!axes[0] && !axes[1] && !axes[2]) fail("--axes must name at least one of x, y, z");
}

Image2D preparedExemplar(const Image2D& image, int exemplarSize) {
  FloatImage f = downsampleToMaxSide(toFloat(image), exemplarSize);
  Image2D out(f.width, f.height, f.channels);
  for (std::size_t n = 0; n < f.v.size(); ++n)
    out.pixels[n] = static_cast<std::uint8_t>(std::clamp(std::lround(f.v[n]), 0L, 255L));
  return out;
}

std::array<const Image2D*, 3> PreparedExemplars::pointers() const {
  std::array<const Image2D*, 3> p{nullptr, nullptr, nullptr};
  for (int i = 0; i < 3; ++i)
    if (index[i] >= 0) p[i] = &images[index[i]];
  return p;
}

PreparedExemplars prepareExemplars(const std::array<const Image2D*, 3>& exemplars, int exemplarSize) {
  PreparedExemplars out;
  int count = 0;
  for (int i = 0; i < 3; ++i) {
    if (!exemplars[i]) continue;
    for (int j = 0; j < i && out.index[i] < 0; ++j)
      if (exemplars[j] == exemplars[i]) out.index[i] = out.index[j];
    if (out.index[i] >= 0) continue;
    out.images[count] = preparedExemplar(*exemplars[i], exemplarSize);
    out.index[i] = count++;
  }
  return out;
}

Volume<Mat3f> framesToIndexSpace(const Volume<Vec3f>& du, const Volume<Vec3f>& dv, const Volume<Vec3f>& dtau) {
  if (!sameGrid(du.grid, dv.grid) || !sameGrid(du.grid, dtau.grid))
    fail("the frame volumes du, dv and dtau are on different grids");
  Volume<Mat3f> out(du.grid);
  const Mat3 Dt = du.grid.direction.transpose();
  const Vec3 sp = du.grid.spacing;
  parallelFor(static_cast<std::int64_t>(out.size()), [&](std::int64_t v) {
    const Vec3f* cols[3] = {&du.data[v], &dv.data[v], &dtau.data[v]};
    Mat3f m{1, 0, 0, 0, 1, 0, 0, 0, 1};
    for (int c = 0; c < 3; ++c) {
      Vec3 w = toVec3(*cols[c]);
      if (w.norm() < 1e-9) return;  // outside the mask: identity
      Vec3 idx = (Dt * w).cwiseQuotient(sp);
      idx.normalize();
      for (int d = 0; d < 3; ++d) m[c * 3 + d] = static_cast<float>(idx[d]);
    }
    out.data[v] = m;
  });
  return out;
}

nlohmann::json SynthResult::toJson() const {
  nlohmann::json j;
  j["iterations"] = nlohmann::json::array();
  for (const auto& r : iterations)
    j["iterations"].push_back({{"level", r.level}, {"iteration", r.iteration}, {"size", r.size},
                               {"energy", r.energy}, {"normalised_energy", r.normalisedEnergy},
                               {"kopf_energy", r.kopfEnergy}, {"seconds", r.seconds},
                               {"search_seconds", r.searchSeconds}, {"optimise_seconds", r.optimiseSeconds},
                               {"histogram_seconds", r.histogramSeconds}});
  j["levels"] = nlohmann::json::array();
  for (const auto& l : levels)
    j["levels"].push_back({{"level", l.level},
                           {"size", l.size},
                           {"iterations", l.iterations},
                           {"exemplar_size", l.exemplarSize},
                           {"exemplar_own", l.exemplarOwn},
                           {"entry_energy", l.entryEnergy},
                           {"entry_normalised", l.entryNormalised},
                           {"interpolated_energy", l.interpolatedEnergy},
                           {"interpolated_normalised", l.interpolatedNormalised},
                           {"upsample_seconds", l.upsampleSeconds},
                           {"final_energy", l.finalEnergy},
                           {"final_normalised", l.finalNormalised}});
  j["coverage"] = coverage;
  j["max_use_vs_uniform"] = maxUse;
  j["pca_dims"] = pcaDims;
  j["exemplar_size"] = exemplarSize;
  j["stages"] = stages;
  return j;
}

namespace {

struct Prepared {  // one distinct exemplar, all levels (index 0 = coarsest)
  std::vector<ExemplarLevel> level;
};

// Per-level working state.
struct LevelState {
  Index3 d{0, 0, 0};  // dimensions (x, y, z)
  int C = 0;        // channels (colour + feature)
  int colourC = 0;
  int shift = 0;    // finest = this level << shift
  std::vector<float> val;              // n^3 * C
  std::vector<std::uint8_t> active;    // n^3 (empty: all)
  std::array<std::vector<int>, 3> match;    // per axis, per centre slot: anchor id or -1
  std::array<std::vector<float>, 3> dist2;  // full squared distance of the match
};

class Engine {
 public:
  Engine(const std::array<const Exemplar*, 3>& ex, const SynthOptions& o, const Guidance& g, const Progress& p)
      : o_(o), g_(g), progress_(p) {
    o_.validate();
    prepareExemplars(ex);
    checkGuidance();
  }

  SynthResult run();

 private:
  SynthOptions o_;
  const Guidance& g_;
  const Progress& progress_;
  std::vector<Prepared> distinct_;
  std::vector<std::vector<double>> own_;  // distinct -> level -> own figure (LevelRecord)
  std::array<int, 3> exOf_{-1, -1, -1};  // axis -> distinct exemplar
  std::vector<std::optional<FloatImage>> transitionFinest_;
  std::vector<std::vector<FloatImage>> transitionLevels_;  // distinct -> level -> image
  int colourC_ = 0, C_ = 0;
  std::map<int, std::vector<float>> bandTargets_;  // bandTarget: level * 8 + channel
  bool feature_ = false;
  SynthResult result_;
  LevelState S_;
  int level_ = 0;
  std::array<int, 2> finestSize_{0, 0};
  // What optimise() does with the proposals of a voxel: the solver of the options, the
  // IRLS-weighted mean of each orientation's best proposal (SynthOptions::finalBlend), or
  // the plain weighted mean of all of them (SynthOptions::upsampleAverage).
  enum class Pass { Solver, AxisBlend, Average };
  Pass pass_ = Pass::Solver;
  double slicePenalty_ = 0;  // SynthOptions::upsamplePenalty while it applies, else 0
  // SynthOptions::latticeJitter: the centre lattice of the current matches (lat_) and of
  // the matches before the last search (prevLat_). off[a][k] is the offset of slice k of
  // axis a along its two in-plane dimensions (kSlicePlane[a]): centres at off + step j there.
  // Empty: no offsets (the default lattice).
  struct Lattice {
    std::array<std::vector<std::array<int, 2>>, 3> off;
  };
  Lattice lat_, prevLat_;
  static int latOff(const Lattice& L, int a, int k, int j) { return L.off[a].empty() ? 0 : L.off[a][k][j]; }

  const ExemplarLevel& ex(int axis) const { return distinct_[exOf_[axis]].level[level_]; }

  // ---------------------------------------------------------------- setup
  void prepareExemplars(const std::array<const Exemplar*, 3>& ex) {
    Stopwatch sw;
    std::map<const Exemplar*, int> ids;
    for (int a = 0; a < 3; ++a) {
      if (!o_.axes[a]) continue;
      if (!ex[a]) fail("no exemplar for the slices orthogonal to {} (--exemplar-{})", "xyz"[a], "xyz"[a]);
      auto it = ids.find(ex[a]);
      if (it == ids.end()) it = ids.emplace(ex[a], static_cast<int>(ids.size())).first;
      exOf_[a] = it->second;
    }
    std::vector<const Exemplar*> list(ids.size());
    for (auto& [p, id] : ids) list[id] = p;
    distinct_.resize(list.size());
    transitionLevels_.resize(list.size());
    for (std::size_t e = 0; e < list.size(); ++e) {
      const Exemplar& E = *list[e];
      if (E.image.width <= 0 || E.image.height <= 0) fail("exemplar {} is empty (--exemplar)", e);
      int c = E.image.channels >= 3 ? 3 : 1;
      if (colourC_ == 0) colourC_ = c;
      if (c != colourC_) fail("the exemplars mix gray and colour images (--exemplar-x/-y/-z must all be gray or all RGB)");
      bool hasF = E.feature.has_value();
      if (e == 0) feature_ = hasF && o_.featureWeight > 0;
      else if ((hasF && o_.featureWeight > 0) != feature_) fail("either every exemplar has a feature mask or none (--feature)");
    }
    C_ = colourC_ + (feature_ ? 1 : 0);
    for (std::size_t e = 0; e < list.size(); ++e) {
      const Exemplar& E = *list[e];
      FloatImage colour = downsampleToMaxSide(toFloat(E.image), o_.exemplarSize);
      FloatImage full(colour.width, colour.height, C_);
      for (int y = 0; y < colour.height; ++y)
        for (int x = 0; x < colour.width; ++x)
          for (int ch = 0; ch < colourC_; ++ch) full.at(x, y, ch) = colour.at(x, y, ch);
      if (feature_) {
        if (E.feature->width != E.image.width || E.feature->height != E.image.height)
          fail("the feature mask is {}x{} but its exemplar is {}x{} (--feature)", E.feature->width, E.feature->height,
               E.image.width, E.image.height);
        FloatImage m = downsampleToMaxSide(toFloat(*E.feature), o_.exemplarSize);
        Image2D bin(m.width, m.height, 1);
        for (int y = 0; y < m.height; ++y)
          for (int x = 0; x < m.width; ++x) bin.at(x, y, 0) = m.at(x, y, 0) > 127.5f ? 255 : 0;
        FloatImage sd = signedDistance(bin);
        for (int y = 0; y < m.height; ++y)
          for (int x = 0; x < m.width; ++x) full.at(x, y, colourC_) = sd.at(x, y, 0);
      }
      if (e == 0) finestSize_ = {full.width, full.height};
      std::vector<FloatImage> pyr(o_.levels);
      pyr[o_.levels - 1] = std::move(full);
      for (int l = o_.levels - 2; l >= 0; --l) pyr[l] = pyramidDown(pyr[l + 1]);
      std::vector<FloatImage> tr;
      if (E.transition) {
        if (E.transition->width != E.image.width || E.transition->height != E.image.height)
          fail("the transition image is {}x{} but its exemplar is {}x{}", E.transition->width, E.transition->height,
               E.image.width, E.image.height);
        tr.resize(o_.levels);
        tr[o_.levels - 1] = downsampleToMaxSide(*E.transition, o_.exemplarSize);
        for (int l = o_.levels - 2; l >= 0; --l) tr[l] = pyramidDown(tr[l + 1]);
      }
      transitionLevels_[e] = std::move(tr);
      for (int l = 0; l < o_.levels; ++l) {
        if (feature_) {  // distance in level pixels, scaled to 8-bit units per neighbourhood
          const double s = o_.featureWeight * 255.0 / (o_.taps * double(1 << (o_.levels - 1 - l)));
          const float cap = static_cast<float>(255.0 * o_.featureWeight);
          for (int y = 0; y < pyr[l].height; ++y)
            for (int x = 0; x < pyr[l].width; ++x) {
              float& f = pyr[l].at(x, y, colourC_);
              f = std::clamp(static_cast<float>(f * s), -cap, cap);
            }
        }
        ExemplarLevelOptions lo;
        lo.taps = o_.taps;
        lo.pcaVariance = o_.pcaVariance;
        lo.pcaMaxDims = o_.pcaMaxDims;
        lo.coherenceK = o_.coherenceK;
        lo.coherenceSeparation = o_.taps / 2;
        lo.annEps = o_.annEps;
        if (pyr[l].width < o_.taps || pyr[l].height < o_.taps)
          fail("exemplar {} is {}x{} at pyramid level {}, smaller than --taps {}: use fewer --levels or a larger "
               "--exemplar-size",
               e, pyr[l].width, pyr[l].height, l, o_.taps);
        distinct_[e].level.push_back(buildExemplarLevel(pyr[l], lo));
        if (!transitionLevels_[e].empty()) distinct_[e].level.back().transition = transitionLevels_[e][l].v;
      }
      own_.emplace_back();
      for (int l = 0; l < o_.levels; ++l) own_.back().push_back(ownFigure(distinct_[e].level[l]));
      progress_.update("exemplars", double(e + 1) / list.size());
    }
    for (int a = 0; a < 3; ++a)
      if (exOf_[a] >= 0) result_.pcaDims[a] = distinct_[exOf_[a]].level.back().pca.dims();
    result_.exemplarSize = finestSize_;
    result_.stages["exemplars"] = sw.seconds();
  }

  // The exemplar level's own figure: mean RMS per-tap distance of a deterministic sample
  // of up to 1024 anchors to their nearest anchor at Chebyshev offset >= taps (exact
  // nearest in PCA space; full distance of the winner). Reduced in sample order. 1024
  // anchors give the mean within 0.3 % of all anchors' on gravel and ihc (256: 0.6 %),
  // below the level-to-level differences the normalised energies are read for
  // (docs/synthesis.md, "Round 7").
  double ownFigure(const ExemplarLevel& E) const {
    const int nA = static_cast<int>(E.anchorPixel.size()), Q = std::min(nA, 1024), D = E.dimension();
    const int sep = o_.taps;
    std::vector<double> own(Q, -1.0);
    parallelForDynamic(Q, 8, [&](std::int64_t qi) {
      const int id = static_cast<int>((static_cast<std::int64_t>(qi) * nA) / Q);
      const int x = E.anchorX(id), y = E.anchorY(id);
      // The exact nearest in PCA space among the anchors that do not overlap this one.
      const int best = E.ann.nearestWhere(
          E.projected.row(id).data(),
          [&](int t) { return std::max(std::abs(E.anchorX(t) - x), std::abs(E.anchorY(t) - y)) >= sep; }, nullptr);
      if (best < 0) return;
      std::vector<float> a(D), b(D);
      E.neighbourhood(id, a.data());
      E.neighbourhood(best, b.data());
      double acc = 0;
      for (int t = 0; t < D; ++t) acc += double(a[t] - b[t]) * (a[t] - b[t]);
      own[qi] = std::sqrt(acc / D);
    });
    double sum = 0;
    int cnt = 0;
    for (double v : own)
      if (v >= 0) sum += v, ++cnt;
    return cnt ? sum / cnt : 0.0;
  }

  void checkGuidance() const {
    const Index3 want = o_.solidDims();
    auto check = [&](const Grid& g, const char* what) {
      if (g.size != want)
        fail("guidance {} is {}x{}x{} but the solid is {}x{}x{} (--size)", what, g.size[0], g.size[1], g.size[2],
             want[0], want[1], want[2]);
    };
    if (g_.frames) check(g_.frames->grid, "frames");
    if (g_.projectedDirection) check(g_.projectedDirection->grid, "projected direction");
    if (g_.frames && g_.projectedDirection) fail("guidance: give frames or a projected direction, not both");
    if (g_.modelCoords) {
      check(g_.modelCoords->grid, "model coordinates");
      for (float sc : g_.modelScale)
        if (!(sc > 0) || !std::isfinite(sc)) fail("guidance model scale must be positive (got {})", sc);
      for (const auto& ax : g_.modelAxes)
        for (int c : ax)
          if (c < 0 || c > 2) fail("guidance model axes must be 0, 1 or 2 (got {})", c);
    }
    if (g_.mask) check(g_.mask->grid, "mask");
    if (g_.transitionValue) {
      check(g_.transitionValue->grid, "transition value");
      for (int a = 0; a < 3; ++a)
        if (exOf_[a] >= 0 && transitionLevels_[exOf_[a]].empty())
          fail("a transition value volume needs a transition image on every exemplar (axis {})", "xyz"[a]);
    }
  }

  // ---------------------------------------------------------------- geometry helpers
  std::size_t lin(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * S_.d[1] + y) * S_.d[0] + x;
  }
  std::size_t voxelCount() const { return static_cast<std::size_t>(S_.d[0]) * S_.d[1] * S_.d[2]; }
  // Periodic wrap or bounded clamp of coordinate c along dimension dim.
  int wrapOrClamp(int c, int dim) const { return wrapOrClampIndex(c, S_.d[dim], o_.periodic); }
  int half() const { return o_.taps / 2; }
  int st() const { return o_.step; }
  // Centre slots per in-plane dimension (centres every step() voxels).
  int slotsAlong(int dim) const { return (S_.d[dim] + st() - 1) / st(); }
  int slotsPerAxis(int a) const { return S_.d[a] * slotsAlong(kSlicePlane[a][0]) * slotsAlong(kSlicePlane[a][1]); }
  // Centre slot of voxel c on axis a (in-plane coordinates must be the lattice offset of
  // its slice + multiples of step(); slotIn takes another lattice).
  int slotIn(int a, const Index3& c, const Lattice& L) const {
    const int p = kSlicePlane[a][0], q = kSlicePlane[a][1];
    return (c[a] * slotsAlong(q) + (c[q] - latOff(L, a, c[a], 1)) / st()) * slotsAlong(p) +
           (c[p] - latOff(L, a, c[a], 0)) / st();
  }
  int slot(int a, const Index3& c) const { return slotIn(a, c, lat_); }
  Index3 unslot(int a, int s) const {
    const int hp = slotsAlong(kSlicePlane[a][0]), hq = slotsAlong(kSlicePlane[a][1]);
    Index3 c{};
    const int ip = s % hp;
    s /= hp;
    const int iq = s % hq;
    c[a] = s / hq;
    c[kSlicePlane[a][0]] = latOff(lat_, a, c[a], 0) + st() * ip;
    c[kSlicePlane[a][1]] = latOff(lat_, a, c[a], 1) + st() * iq;
    return c;
  }
  // A centre's in-plane coordinate v along dim is allowed (off: its slice's lattice offset).
  bool inPlaneRange(int v, int dim, int off) const {
    const int n = S_.d[dim];
    if (v < off || v >= n || ((v - off) % st())) return false;
    if (o_.periodic) return true;
    return v >= half() && v <= n - o_.taps + half();
  }
  bool isCentre(int a, const Index3& c) const {
    if (!o_.axes[a]) return false;
    if (!inPlaneRange(c[kSlicePlane[a][0]], kSlicePlane[a][0], latOff(lat_, a, c[a], 0)) ||
        !inPlaneRange(c[kSlicePlane[a][1]], kSlicePlane[a][1], latOff(lat_, a, c[a], 1)))
      return false;
    if (!S_.active.empty() && !S_.active[lin(c[0], c[1], c[2])]) return false;
    return true;
  }
  std::size_t finestVoxel(const Index3& c) const {
    const int s = S_.shift;
    const Index3 n = o_.solidDims();
    return (static_cast<std::size_t>(std::min(c[2] << s, n[2] - 1)) * n[1] + std::min(c[1] << s, n[1] - 1)) * n[0] +
           std::min(c[0] << s, n[0] - 1);
  }
  bool framed() const { return g_.frames || g_.projectedDirection; }
  // The neighbourhood frame of slice axis a at voxel c (columns kSlicePlane[a] span the slice,
  // column a is its normal), or nullptr when axis-aligned. With Guidance::frames, the
  // voxel's frame; with Guidance::projectedDirection (Chen et al. 2009's 2-D rotation),
  // the slice keeps its normal e_a and turns in its plane so that its columns run along
  // the projection of the direction (identity where the projection is below 0.1).
  const float* frameFor(int a, const Index3& c, float* buf) const {
    if (g_.frames) return g_.frames->data[finestVoxel(c)].data();
    if (!g_.projectedDirection) return nullptr;
    const Vec3f& d = g_.projectedDirection->data[finestVoxel(c)];
    const int p = kSlicePlane[a][0], q = kSlicePlane[a][1];
    float cp = d[p], cq = d[q];
    const float len = std::sqrt(cp * cp + cq * cq);
    if (len < 0.1f) {
      cp = 1;
      cq = 0;
    } else {
      cp /= len;
      cq /= len;
    }
    for (int i = 0; i < 9; ++i) buf[i] = 0;
    buf[a * 3 + a] = 1;
    buf[p * 3 + p] = cp;  // column p: cos e_p + sin e_q
    buf[p * 3 + q] = cq;
    buf[q * 3 + p] = -cq;  // column q: -sin e_p + cos e_q
    buf[q * 3 + q] = cp;
    return buf;
  }

  // Trilinear sample of all channels at continuous voxel position p (neighbourhood.h).
  void sampleTrilinear(const double p[3], float* out) const {
    synth::sampleTrilinear(S_.val.data(), S_.d.data(), S_.C, o_.periodic, p, out);
  }

  // The slice neighbourhood of centre c on axis a (N*N*C floats, exemplar layout).
  void gather(int a, const Index3& c, float* out) const {
    const int N = o_.taps, h = half(), C = S_.C, p = kSlicePlane[a][0], q = kSlicePlane[a][1];
    float buf[9];
    const float* M = frameFor(a, c, buf);
    if (!M) {
      // Axis-aligned: the window's voxel offsets are (wrapped or clamped) column offsets
      // along p plus row offsets along q, computed once per window (taps <= 32, validate()).
      const std::size_t stride[3] = {1, static_cast<std::size_t>(S_.d[0]), static_cast<std::size_t>(S_.d[0]) * S_.d[1]};
      std::size_t colOff[32], rowOff[32];
      for (int t = 0; t < N; ++t) colOff[t] = static_cast<std::size_t>(wrapOrClamp(c[p] + t - h, p)) * stride[p];
      for (int b = 0; b < N; ++b) rowOff[b] = static_cast<std::size_t>(wrapOrClamp(c[q] + b - h, q)) * stride[q];
      const std::size_t base = static_cast<std::size_t>(c[a]) * stride[a];
      const float* val = S_.val.data();
      for (int b = 0; b < N; ++b)
        for (int t = 0; t < N; ++t) {
          const float* src = val + (base + rowOff[b] + colOff[t]) * C;
          for (int ch = 0; ch < C; ++ch) *out++ = src[ch];
        }
      return;
    }
    const Index3 n = S_.d;
    const std::size_t sy = static_cast<std::size_t>(n[0]), sz = static_cast<std::size_t>(n[0]) * n[1];
    const float* val = S_.val.data();
    for (int b = 0; b < N; ++b)
      for (int t = 0; t < N; ++t) {
        const float du = static_cast<float>(t - h), dv = static_cast<float>(b - h);
        const float x = c[0] + M[p * 3 + 0] * du + M[q * 3 + 0] * dv, y = c[1] + M[p * 3 + 1] * du + M[q * 3 + 1] * dv,
                    z = c[2] + M[p * 3 + 2] * du + M[q * 3 + 2] * dv;
        const float fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
        const int ix = static_cast<int>(fx), iy = static_cast<int>(fy), iz = static_cast<int>(fz);
        if (ix >= 0 && iy >= 0 && iz >= 0 && ix + 1 < n[0] && iy + 1 < n[1] && iz + 1 < n[2]) {
          // interior: the eight corners directly
          const float ax = x - fx, ay = y - fy, az = z - fz;
          const float w00 = (1 - ay) * (1 - az), w10 = ay * (1 - az), w01 = (1 - ay) * az, w11 = ay * az;
          const float* v0 = val + ((iz * sz) + iy * sy + ix) * C;
          const float* v1 = v0 + sy * C;
          const float* v2 = v0 + sz * C;
          const float* v3 = v2 + sy * C;
          for (int ch = 0; ch < C; ++ch)
            out[ch] = (1 - ax) * (w00 * v0[ch] + w10 * v1[ch] + w01 * v2[ch] + w11 * v3[ch]) +
                      ax * (w00 * v0[C + ch] + w10 * v1[C + ch] + w01 * v2[C + ch] + w11 * v3[C + ch]);
        } else {
          const double pos[3] = {x, y, z};
          sampleTrilinear(pos, out);
        }
        out += C;
      }
  }

  // The model coordinates at (this level's) voxel c, in exemplar pixels of this level.
  std::array<double, 3> modelPixels(const Index3& c) const {
    const Vec3f& m = g_.modelCoords->data[finestVoxel(c)];
    // a whole-pixel offset per coordinate from the seed (the same at every level), so
    // that different seeds give independent textures and the same seed corresponding ones
    const double f = 1 << S_.shift;
    std::array<double, 3> out;
    for (int i = 0; i < 3; ++i)
      out[i] = (m[i] * g_.modelScale[i] +
                static_cast<double>(uniformInt(1 << 12, o_.seed, 0x0ff5e7ULL, i) << (o_.levels - 1))) / f;
    return out;
  }
  // A key of the model-coordinate cell (one pixel of this level) of voxel c.
  std::uint64_t modelCell(const Index3& c) const {
    auto m = modelPixels(c);
    std::uint64_t k = 0x6d6f64656cULL;
    for (double x : m) k = hashKeys(k, static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(x))));
    return k;
  }
  // The anchor nearest to the model-mapped exemplar position of centre c on axis a.
  int mappedAnchor(int a, const Index3& c) const {
    const ExemplarLevel& E = ex(a);
    auto m = modelPixels(c);
    const int nA = static_cast<int>(E.anchorPixel.size());
    const int loX = E.anchorX(0), loY = E.anchorY(0), hiX = E.anchorX(nA - 1), hiY = E.anchorY(nA - 1);
    auto wrap = [](double x, int lo, int hi) {  // periodic over [lo, hi]
      const int w = hi - lo + 1;
      long t = std::lround(std::floor(x));
      return lo + static_cast<int>(((t % w) + w) % w);
    };
    int id = E.anchorAt(wrap(m[g_.modelAxes[a][0]], loX, hiX), wrap(m[g_.modelAxes[a][1]], loY, hiY));
    return id >= 0 ? id : 0;
  }

  bool allowed(int a, const Index3& c, int anchor) const {
    const ExemplarLevel& E = ex(a);
    if (g_.transitionValue) {
      float st = g_.transitionValue->data[finestVoxel(c)];
      float et = E.transition[E.anchorPixel[anchor]];
      if (!(std::abs(st - et) < g_.transitionThreshold)) return false;
    }
    if (g_.candidateAllowed) {
      const int s = S_.shift;
      if (!g_.candidateAllowed(finestVoxel(c), a, E.anchorX(anchor) << s, E.anchorY(anchor) << s)) return false;
    }
    return true;
  }
  bool restricted() const { return g_.transitionValue || g_.candidateAllowed; }
  // Eq. 2 in the optimisation (Kabul et al. 2010 apply it per voxel): an exemplar pixel
  // may give its value to a voxel with transition value st only if |st - e_t(px)| is
  // below the threshold, so region borders do not bleed by the neighbourhood's reach.
  bool pixelAllowed(const ExemplarLevel& E, float st, std::size_t px) const {
    if (!g_.transitionValue || E.transition.empty()) return true;
    return std::abs(st - E.transition[px]) < g_.transitionThreshold;
  }

  // ---------------------------------------------------------------- search
  // --lattice-jitter: the lattice of the search keyed `iteration` (run()'s search keys: 0
  // is the level's first search, on the random matches of level 0 or the upsampling
  // projection of a finer level, whose upsampled matches sit on the unshifted lattice;
  // iterations + (level > 0) is the level's final search, whose matches are upsampled:
  // both keep the unshifted lattice, every search between them is shifted).
  Lattice latticeFor(int iteration) const {
    Lattice L;
    const int finalKey = o_.iterations[level_] + (level_ > 0 ? 1 : 0);
    if (o_.latticeJitter == LatticeJitter::None || framed() || iteration <= 0 || iteration >= finalKey) return L;
    Index3 dimOff{0, 0, 0};
    for (int d = 0; d < 3; ++d)
      dimOff[d] = static_cast<int>(uniformInt(st(), o_.seed, 0x1a771ceULL, level_, iteration, d));
    for (int a = 0; a < 3; ++a) {
      L.off[a].resize(S_.d[a]);
      for (int k = 0; k < S_.d[a]; ++k)
        for (int j = 0; j < 2; ++j)
          L.off[a][k][j] = o_.latticeJitter == LatticeJitter::Iteration
                               ? dimOff[kSlicePlane[a][j]]
                               : static_cast<int>(uniformInt(st(), o_.seed, 0x1a771cfULL, level_, iteration, a, k, j));
    }
    return L;
  }

  void search(int iteration, bool useAnn) {
    const int N = o_.taps, C = S_.C, D = N * N * C;
    prevLat_ = std::move(lat_);
    lat_ = latticeFor(iteration);
    for (int a = 0; a < 3; ++a) {
      if (!o_.axes[a]) continue;
      const int slots = slotsPerAxis(a);
      const ExemplarLevel& E = ex(a);
      const int d = E.pca.dims(), K = E.coherenceK;
      const std::vector<int>& prev = S_.match[a];
      std::vector<int> next(slots, -1);
      std::vector<float> nd2(slots, 0.f);
      parallelForDynamic(slots, 256, [&](std::int64_t s) {
        Index3 c = unslot(a, static_cast<int>(s));
        if (!isCentre(a, c)) return;
        thread_local std::vector<float> q, y, full;
        thread_local std::vector<int> cand, idx;
        thread_local std::vector<float> dd;
        q.resize(D);
        y.resize(d);
        full.resize(D);
        gather(a, c, q.data());
        E.pca.project(q.data(), y.data());
        auto pcaDist = [&](int id) {
          const float* e = E.projected.row(id).data();
          float acc = 0;
          for (int t = 0; t < d; ++t) {
            float diff = y[t] - e[t];
            acc += diff * diff;
          }
          return acc;
        };
        int best = -1;
        float bestD = std::numeric_limits<float>::infinity();
        auto usable = [&](int id) { return id >= 0 && !(restricted() && !allowed(a, c, id)); };
        auto consider = [&](int id, float bias = 1.f) {
          if (!usable(id)) return;
          float dist = pcaDist(id) * bias;
          if (dist < bestD) {
            bestD = dist;
            best = id;
          }
        };
        // consider() over a list: four candidates' distances at a time, as four
        // independent sums each in component order (the same floats as pcaDist, but the
        // sums no longer wait on each other), then compared in list order.
        auto considerAll = [&](const std::vector<int>& ids) {
          const std::size_t n = ids.size();
          std::size_t i = 0;
          for (; i + 4 <= n; i += 4) {
            const float* e[4];
            bool ok[4];
            for (int k = 0; k < 4; ++k) {
              const int id = ids[i + k];
              ok[k] = usable(id);
              e[k] = E.projected.row(ok[k] ? id : 0).data();
            }
            float acc0 = 0, acc1 = 0, acc2 = 0, acc3 = 0;
            for (int t = 0; t < d; ++t) {
              const float d0 = y[t] - e[0][t], d1 = y[t] - e[1][t], d2 = y[t] - e[2][t], d3 = y[t] - e[3][t];
              acc0 += d0 * d0;
              acc1 += d1 * d1;
              acc2 += d2 * d2;
              acc3 += d3 * d3;
            }
            const float acc[4] = {acc0, acc1, acc2, acc3};
            for (int k = 0; k < 4; ++k)
              if (ok[k] && acc[k] < bestD) {
                bestD = acc[k];
                best = ids[i + k];
              }
          }
          for (; i < n; ++i) consider(ids[i]);
        };
        const std::uint64_t key = g_.modelCoords ? hashKeys(o_.seed, 0x5ea2c5ULL, level_, iteration, a, modelCell(c))
                                                 : hashKeys(o_.seed, 0x5ea2c4ULL, level_, iteration, a, s);
        if (useAnn) {
          int k = restricted() ? 16 : 1;
          idx.resize(k);
          dd.resize(k);
          int found = E.ann.knn(y.data(), k, o_.annEps, idx.data(), dd.data());
          for (int t = 0; t < found; ++t) consider(idx[t]);
        } else {
          cand.clear();
          const int p = kSlicePlane[a][0], qa = kSlicePlane[a][1];
          // (With --lattice-jitter the previous matches of this slice sit on its previous
          // lattice, shifted by -(dlP, dlQ): the neighbours are taken there and their
          // anchors shifted by the offset.)
          const int dlP = latOff(lat_, a, c[a], 0) - latOff(prevLat_, a, c[a], 0);
          const int dlQ = latOff(lat_, a, c[a], 1) - latOff(prevLat_, a, c[a], 1);
          for (int dq = -1; dq <= 1; ++dq)
            for (int dp = -1; dp <= 1; ++dp) {
              Index3 cn = c;
              const int op = st() * dp - dlP, oq = st() * dq - dlQ;
              if (o_.periodic) {
                cn[p] = wrapOrClamp(c[p] + op, p);
                cn[qa] = wrapOrClamp(c[qa] + oq, qa);
              } else {
                cn[p] = c[p] + op;
                cn[qa] = c[qa] + oq;
                if (cn[p] < 0 || cn[p] >= S_.d[p] || cn[qa] < 0 || cn[qa] >= S_.d[qa]) continue;
              }
              int m = prev[slotIn(a, cn, prevLat_)];
              if (m < 0) continue;
              int id = E.anchorAt(E.anchorX(m) - op, E.anchorY(m) - oq);
              if (id < 0 || std::find(cand.begin(), cand.end(), id) != cand.end()) continue;
              cand.push_back(id);
            }
          // The matches of the same centre in the two adjacent slices (along the normal):
          // after upsampling, slices 2k and 2k+1 start from the same coarse match, and
          // these candidates let them diverge.
          for (int dn = -1; dn <= 1; dn += 2) {
            Index3 cn = c;
            cn[a] = c[a] + dn;
            if (o_.periodic) cn[a] = wrapOrClamp(cn[a], a);
            else if (cn[a] < 0 || cn[a] >= S_.d[a]) continue;
            // (the adjacent slice's previous lattice: its centre nearest c, anchor shifted)
            const int sP = latOff(lat_, a, c[a], 0) - latOff(prevLat_, a, cn[a], 0);
            const int sQ = latOff(lat_, a, c[a], 1) - latOff(prevLat_, a, cn[a], 1);
            const bool shifted = sP || sQ;
            if (shifted) {
              cn[p] = c[p] - sP;
              cn[qa] = c[qa] - sQ;
              if (o_.periodic) cn[p] = wrapOrClamp(cn[p], p), cn[qa] = wrapOrClamp(cn[qa], qa);
              else if (cn[p] < 0 || cn[qa] < 0 || cn[p] >= S_.d[p] || cn[qa] >= S_.d[qa]) continue;
            }
            int m = prev[slotIn(a, cn, prevLat_)];
            if (m >= 0 && shifted) m = E.anchorAt(E.anchorX(m) + sP, E.anchorY(m) + sQ);
            if (m >= 0 && std::find(cand.begin(), cand.end(), m) == cand.end()) cand.push_back(m);
          }
          const std::size_t base = cand.size();
          for (std::size_t t = 0; t < base; ++t)
            for (int k = 0; k < K; ++k) cand.push_back(E.coherence[static_cast<std::size_t>(cand[t]) * K + k]);
          const int nAnchors = static_cast<int>(E.anchorPixel.size());
          for (int r = 0; r < o_.randomCandidates; ++r) cand.push_back(static_cast<int>(uniformInt(nAnchors, key, r)));
          considerAll(cand);
          if (best < 0)  // every candidate was forbidden: a wider random search
            for (int r = 0; r < 64 && best < 0; ++r) consider(static_cast<int>(uniformInt(nAnchors, key, 1000 + r)));
        }
        // the model map stays a candidate, preferred where it is nearly as good
        if (g_.modelCoords) consider(mappedAnchor(a, c), g_.modelPreference);
        if (best < 0) best = prev[s] >= 0 ? prev[s] : 0;
        E.neighbourhood(best, full.data());
        float acc = 0;
        for (int t = 0; t < D; ++t) {
          float diff = q[t] - full[t];
          acc += diff * diff;
        }
        next[s] = best;
        nd2[s] = acc;
      });
      S_.match[a] = std::move(next);
      S_.dist2[a] = std::move(nd2);
    }
  }

  // Energy of the current matches, reduced in slot order.
  void recordEnergy(int iteration, double seconds) { result_.iterations.push_back(energyOfMatches(iteration, seconds)); }

  IterationRecord energyOfMatches(int iteration, double seconds) const {
    double sumRms = 0, sumKopf = 0, sumNorm = 0;
    std::size_t count = 0;
    const double taps = double(o_.taps) * o_.taps * S_.C;
    for (int a = 0; a < 3; ++a) {
      double sumA = 0;
      for (std::size_t s = 0; s < S_.match[a].size(); ++s)
        if (S_.match[a][s] >= 0) {
          double d2 = S_.dist2[a][s];
          sumA += std::sqrt(d2 / taps);
          sumKopf += std::pow(d2, o_.r / 2);
          ++count;
        }
      sumRms += sumA;
      if (exOf_[a] >= 0) {
        const double own = own_[exOf_[a]][level_];
        sumNorm += own > 0 ? sumA / own : 0.0;
      }
    }
    IterationRecord r;
    r.level = level_;
    r.iteration = iteration;
    r.size = S_.d[0];
    r.dims = S_.d;
    r.energy = count ? sumRms / count : 0;
    r.normalisedEnergy = count ? sumNorm / count : 0;
    r.kopfEnergy = count ? sumKopf / count : 0;
    r.seconds = seconds;
    return r;
  }

  // ---------------------------------------------------------------- histograms
  int bin(float v) const {
    return std::clamp(static_cast<int>(v * o_.histogramBins / 256.0f), 0, o_.histogramBins - 1);
  }

  // Per-distinct-exemplar, per-pixel weight factor 1 / (1 + colour excess + index excess).
  std::vector<std::vector<float>> histogramFactors() const {
    const int B = o_.histogramBins, cc = colourC_;
    std::vector<std::vector<float>> factors(distinct_.size());
    // Solid colour histogram over active voxels (counts are order independent).
    std::vector<double> hs(static_cast<std::size_t>(B) * cc, 0.0);
    std::size_t nvox = 0;
    if (o_.colourHistogramWeight > 0) {
      const std::size_t V = S_.val.size() / S_.C;
      for (std::size_t v = 0; v < V; ++v) {
        if (!S_.active.empty() && !S_.active[v]) continue;
        for (int ch = 0; ch < cc; ++ch) hs[ch * B + bin(S_.val[v * S_.C + ch])] += 1;
        ++nvox;
      }
      for (double& h : hs) h /= std::max<std::size_t>(1, nvox);
    }
    for (std::size_t e = 0; e < distinct_.size(); ++e) {
      const ExemplarLevel& E = distinct_[e].level[level_];
      const int W = E.image.width, H = E.image.height, N = o_.taps, h = half();
      const std::size_t P = static_cast<std::size_t>(W) * H;
      std::vector<double> he(static_cast<std::size_t>(B) * cc, 0.0);
      for (std::size_t px = 0; px < P; ++px)
        for (int ch = 0; ch < cc; ++ch) he[ch * B + bin(E.image.v[px * E.image.channels + ch])] += 1.0 / P;
      // Index histogram: coverage of each exemplar pixel by the matched windows (all axes
      // that use this exemplar) against the coverage by uniformly used anchors.
      std::vector<double> us(P, 0.0), ue(P, 0.0);
      double totalS = 0, totalE = 0;
      if (o_.indexHistogramWeight > 0) {
        for (int id = 0; id < static_cast<int>(E.anchorPixel.size()); ++id) {
          int x0 = E.anchorX(id) - h, y0 = E.anchorY(id) - h;
          for (int b = 0; b < N; ++b)
            for (int t = 0; t < N; ++t) ue[static_cast<std::size_t>(y0 + b) * W + x0 + t] += 1;
        }
        totalE = double(E.anchorPixel.size()) * N * N;
        for (int a = 0; a < 3; ++a) {
          if (exOf_[a] != static_cast<int>(e)) continue;
          for (int m : S_.match[a]) {
            if (m < 0) continue;
            int x0 = E.anchorX(m) - h, y0 = E.anchorY(m) - h;
            for (int b = 0; b < N; ++b)
              for (int t = 0; t < N; ++t) us[static_cast<std::size_t>(y0 + b) * W + x0 + t] += 1;
            totalS += N * N;
          }
        }
      }
      std::vector<float>& f = factors[e];
      f.assign(P, 1.f);
      for (std::size_t px = 0; px < P; ++px) {
        double excess = 0;
        if (o_.colourHistogramWeight > 0 && nvox > 0) {
          double ex = 0;
          for (int ch = 0; ch < cc; ++ch) {
            int bb = bin(E.image.v[px * E.image.channels + ch]);
            double hev = he[ch * B + bb];
            if (hev > 0) ex += std::max(0.0, hs[ch * B + bb] / hev - 1.0);
          }
          excess += o_.colourHistogramWeight * ex;
        }
        if (o_.indexHistogramWeight > 0 && totalS > 0 && ue[px] > 0)
          excess += o_.indexHistogramWeight * std::max(0.0, (us[px] / totalS) / (ue[px] / totalE) - 1.0);
        f[px] = static_cast<float>(1.0 / (1.0 + excess));
      }
    }
    return factors;
  }

  // Per-channel CDF transfer of the active voxels to the exemplar's distribution.
  // The sorted fine band E - B(E) of channel ch of the used exemplars at this level
  // (pooled), for bandTransfer; computed once per (level, channel).
  const std::vector<float>& bandTarget(int ch, int band) {
    const int key = (level_ * 8 + ch) * 8 + band;
    if (auto it = bandTargets_.find(key); it != bandTargets_.end()) return it->second;
    std::vector<float>& target = bandTargets_[key];
    for (int e = 0; e < static_cast<int>(distinct_.size()); ++e) {
      bool used = false;
      for (int a = 0; a < 3; ++a) used = used || exOf_[a] == e;
      if (!used) continue;
      FloatImage I = distinct_[e].level[level_].image;
      for (int b = 0; b < band; ++b) I = binomialBlur(I, 1 << b);
      const FloatImage B = binomialBlur(I, 1 << band);
      for (int y = 0; y < I.height; ++y)
        for (int x = 0; x < I.width; ++x) target.push_back(I.at(x, y, ch) - B.at(x, y, ch));
    }
    std::sort(target.begin(), target.end());
    return target;
  }

  // The active voxels of `band` given the histogram of the sorted `target`; the change
  // (matched - band) is added to `delta`. Each value's rank is read from a histogram of
  // kBins bins over [-256, 256] (a band of 8-bit values lies inside it), interpolated
  // linearly within its bin (monotone), and mapped to the target's quantile at that rank.
  // The counts are integers summed over fixed chunks, so the result does not depend on
  // the thread count.
  void matchBand(const std::vector<float>& band, const std::vector<float>& target, std::vector<float>& delta) {
    constexpr int kBins = 16384;
    constexpr double kLo = -256.0, kScale = kBins / 512.0;
    const std::size_t V = band.size();
    if (target.empty() || V == 0) return;
    auto pos = [&](float x) { return std::clamp((x - kLo) * kScale, 0.0, kBins - 1e-9); };
    const std::size_t chunks = std::min<std::size_t>(16, (V + 65535) / 65536);
    std::vector<std::vector<std::uint32_t>> partial(chunks, std::vector<std::uint32_t>(kBins, 0));
    parallelForDynamic(static_cast<std::int64_t>(chunks), 1, [&](std::int64_t c) {
      std::vector<std::uint32_t>& h = partial[c];
      for (std::size_t v = V * c / chunks, end = V * (c + 1) / chunks; v < end; ++v)
        if (S_.active.empty() || S_.active[v]) ++h[static_cast<int>(pos(band[v]))];
    });
    std::vector<double> hist(kBins, 0.0), cum(kBins + 1, 0.0);
    for (const auto& h : partial)
      for (int b = 0; b < kBins; ++b) hist[b] += h[b];
    for (int b = 0; b < kBins; ++b) cum[b + 1] = cum[b] + hist[b];
    const double total = cum[kBins];
    if (total <= 0) return;
    const double T = static_cast<double>(target.size());
    parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t v) {
      if (!S_.active.empty() && !S_.active[v]) return;
      const double p = pos(band[v]);
      const int b = static_cast<int>(p);
      const double rank = (cum[b] + (p - b) * hist[b]) / total;
      const double t = std::clamp(rank * T - 0.5, 0.0, T - 1);
      const std::size_t i0 = static_cast<std::size_t>(t), i1 = std::min<std::size_t>(i0 + 1, target.size() - 1);
      const double fr = t - i0;
      delta[v] += static_cast<float>(target[i0] * (1 - fr) + target[i1] * fr) - band[v];
    });
  }

  // SynthOptions::bandTransfer (Heeger & Bergen 1995, per slice orientation): per colour
  // channel and constrained axis a, the solid's undecimated bands in the planes normal to
  // a (g_0 = S, g_{b+1} = B_a(g_b) with taps 2^b apart, band b = g_b - g_{b+1}; B_a: the
  // binomial 1 4 6 4 1 / 16 along the two in-plane axes, wrapped when periodic, clamped
  // otherwise) are matched to the histograms of the same bands of the exemplar level
  // (pooled over the used exemplars), and S gets the mean over the axes of the changes.
  void bandTransfer() {
    const int cc = colourC_, C = S_.C;
    const Index3 n = S_.d;
    const std::size_t V = voxelCount();
    const float* k = kBinomial5;
    const int NB = std::max(1, o_.bands);
    // One pass of the binomial along axis d, taps dl apart (rows of x are contiguous).
    auto pass = [&](const std::vector<float>& src, std::vector<float>& dst, int d, int dl) {
      parallelFor(static_cast<std::int64_t>(n[1]) * n[2], [&](std::int64_t row) {
        const int y = static_cast<int>(row % n[1]), z = static_cast<int>(row / n[1]);
        float* o = dst.data() + lin(0, y, z);
        if (d == 0) {
          const float* r = src.data() + lin(0, y, z);
          for (int x = 0; x < n[0]; ++x) {
            float acc = 0;
            if (x >= 2 * dl && x + 2 * dl < n[0]) {
              for (int t = -2; t <= 2; ++t) acc += k[t + 2] * r[x + t * dl];
            } else {
              for (int t = -2; t <= 2; ++t) acc += k[t + 2] * r[wrapOrClamp(x + t * dl, 0)];
            }
            o[x] = acc;
          }
        } else {
          const float* r[5];
          for (int t = -2; t <= 2; ++t)
            r[t + 2] = src.data() + (d == 1 ? lin(0, wrapOrClamp(y + t * dl, 1), z) : lin(0, y, wrapOrClamp(z + t * dl, 2)));
          for (int x = 0; x < n[0]; ++x)
            o[x] = k[0] * r[0][x] + k[1] * r[1][x] + k[2] * r[2][x] + k[3] * r[3][x] + k[4] * r[4][x];
        }
      });
    };
    // Four solid-sized buffers (the channel's values stay in S_.val until the end).
    std::vector<float> cur(V), next(V), tmp(V), delta(V);
    for (int ch = 0; ch < cc; ++ch) {
      parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t v) { delta[v] = 0; });
      int axes = 0;
      for (int ax = 0; ax < 3; ++ax) {
        if (exOf_[ax] < 0) continue;
        ++axes;
        // The two in-plane axes of the slices normal to ax.
        const int d0 = ax == 0 ? 1 : 0, d1 = ax == 2 ? 1 : 2;
        parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t v) { cur[v] = S_.val[v * C + ch]; });
        for (int bnd = 0; bnd < NB; ++bnd) {
          pass(cur, tmp, d0, 1 << bnd);
          pass(tmp, next, d1, 1 << bnd);
          parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t v) { cur[v] -= next[v]; });  // band bnd
          matchBand(cur, bandTarget(ch, bnd), delta);
          std::swap(cur, next);
        }
      }
      if (axes == 0) continue;
      const float inv = 1.0f / static_cast<float>(axes);
      parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t v) {
        if (S_.active.empty() || S_.active[v]) S_.val[v * C + ch] += delta[v] * inv;
      });
    }
  }

  void histogramTransfer() {
    // Target: all pixels of the used exemplars at this level (pooled).
    const int cc = colourC_;
    const std::size_t V = S_.val.size() / S_.C;
    constexpr int kBins = 4096;
    for (int ch = 0; ch < cc; ++ch) {
      std::vector<float> target;
      for (int a = 0; a < 3; ++a) {
        if (exOf_[a] < 0) continue;
        const ExemplarLevel& E = ex(a);
        for (std::size_t px = 0; px < E.image.v.size() / E.image.channels; ++px)
          target.push_back(E.image.v[px * E.image.channels + ch]);
      }
      std::sort(target.begin(), target.end());
      std::vector<double> hist(kBins, 0.0);
      auto fb = [&](float v) {
        double x = std::clamp(v / 256.0 * kBins, 0.0, kBins - 1e-6);
        return x;
      };
      std::size_t total = 0;
      for (std::size_t v = 0; v < V; ++v) {
        if (!S_.active.empty() && !S_.active[v]) continue;
        hist[static_cast<int>(fb(S_.val[v * S_.C + ch]))] += 1;
        ++total;
      }
      if (total == 0) continue;
      std::vector<double> cum(kBins + 1, 0.0);
      for (int b = 0; b < kBins; ++b) cum[b + 1] = cum[b] + hist[b];
      const double T = static_cast<double>(target.size());
      parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t v) {
        if (!S_.active.empty() && !S_.active[v]) return;
        float& x = S_.val[v * S_.C + ch];
        // Voxels within one (1/16 grey level) bin are ordered at random (keyed on the
        // voxel), so that a spike of equal values is spread over the exemplar's quantiles.
        int b = static_cast<int>(fb(x));
        double rank = (cum[b] + uniform01(o_.seed, 0x7a11ULL, level_, ch, v) * hist[b]) / total;  // in [0, 1]
        double t = std::clamp(rank * T - 0.5, 0.0, T - 1);
        std::size_t i0 = static_cast<std::size_t>(t);
        std::size_t i1 = std::min<std::size_t>(i0 + 1, target.size() - 1);
        double fr = t - i0;
        x = static_cast<float>(target[i0] * (1 - fr) + target[i1] * fr);
      });
    }
  }

  // ---------------------------------------------------------------- optimisation
  // Each voxel gathers the exemplar values that the matched neighbourhoods covering it
  // propose (Kwatra 2005 / Kopf 2007 IRLS) and becomes their weighted mean, or with the
  // discrete solver the proposal nearest to that mean.
  void optimise(const std::vector<std::vector<float>>* factors, bool unitWeights) {
    const int C = S_.C, N = o_.taps, h = half();
    const Index3 n = S_.d;
    std::vector<float> out(S_.val.size());
    // --final-blend-where repeats: per voxel, the (exemplar, pixel) id that Solver::Best
    // would copy and the blended value; a second pass blends the voxels whose id repeats
    // their lower neighbour's along some axis.
    const bool repeats = pass_ == Pass::AxisBlend && o_.finalBlendWhere == BlendWhere::Repeats;
    std::vector<std::int64_t> winId;
    std::vector<float> blendVal;
    if (repeats) {
      winId.assign(voxelCount(), -1);
      blendVal.assign(S_.val.size(), 0.f);
    }
    const double wexp = (o_.r - 2.0) / 2.0;
    const double floorD2 = 1e-2 * N * N * C;
    // Per-centre IRLS weights.
    std::array<std::vector<float>, 3> w;
    for (int a = 0; a < 3; ++a) {
      if (!o_.axes[a]) continue;
      w[a].assign(S_.match[a].size(), 0.f);
      parallelFor(static_cast<std::int64_t>(w[a].size()), [&](std::int64_t s) {
        if (S_.match[a][s] < 0) return;
        w[a][s] = unitWeights ? 1.f : static_cast<float>(std::pow(std::max<double>(S_.dist2[a][s], floorD2), wexp));
        // --upsample-penalty: a window whose match is also the match of the same centre in
        // an adjacent slice (both fine slices of a coarse one inherit it) counts less.
        if (slicePenalty_ > 0) {
          const Index3 c = unslot(a, static_cast<int>(s));
          int same = 0;
          for (int dn = -1; dn <= 1; dn += 2) {
            Index3 cn = c;
            cn[a] = c[a] + dn;
            if (o_.periodic) cn[a] = wrapOrClamp(cn[a], a);
            else if (cn[a] < 0 || cn[a] >= S_.d[a]) continue;
            same += S_.match[a][slot(a, cn)] == S_.match[a][s];
          }
          if (same) w[a][s] /= static_cast<float>(1.0 + slicePenalty_);
        }
      });
      // --balance-axes: divide by the axis' geometric mean weight (reduced in slot order),
      // so that no slice orientation wins most voxels merely because its windows copy
      // their own slices (which then stack along its normal: streaks).
      if (o_.balanceAxes && !unitWeights) {
        double sumLog = 0;
        std::size_t cnt = 0;
        for (std::size_t s = 0; s < w[a].size(); ++s)
          if (S_.match[a][s] >= 0) sumLog += std::log(double(w[a][s])), ++cnt;
        if (cnt) {
          const float g = static_cast<float>(std::exp(sumLog / cnt));
          for (float& x : w[a]) x /= g;
        }
      }
      if (o_.axisWeights[a] != 1.0 && !unitWeights)
        for (float& x : w[a]) x *= static_cast<float>(o_.axisWeights[a]);
    }
    const bool framed = this->framed();
    // Per-tap falloff factor (--patch-falloff), separable: fall[t] * fall[b], for the
    // footprint's taps t = 0 .. NF - 1 at offsets t - h from the centre: the window's N
    // taps, or with --symmetric-footprint N + 1, the end taps at half weight and the
    // falloff centred on the centre voxel instead of the window's middle (N is even).
    const bool symmetric = o_.symmetricFootprint;
    const int NF = symmetric ? N + 1 : N;
    float fall[33];
    for (int t = 0; t < NF; ++t) {
      const double d = symmetric ? t - h : t - h + 0.5, sg = o_.patchFalloff * N;
      fall[t] = o_.patchFalloff > 0 ? static_cast<float>(std::exp(-d * d / (2 * sg * sg))) : 1.f;
      if (symmetric && (t == 0 || t == N)) fall[t] *= 0.5f;
    }
    if (framed && o_.solver == Solver::Best && pass_ == Pass::Solver && scatterFits()) {
      optimiseFramedBest(factors, w);
      return;
    }
    parallelForDynamic(static_cast<std::int64_t>(n[1]) * n[2], 16, [&](std::int64_t row) {
      const int y = static_cast<int>(row % n[1]), z = static_cast<int>(row / n[1]);
      constexpr int kMax = 4096;
      thread_local std::vector<float> vals, wts;
      thread_local std::vector<std::int64_t> ids;
      thread_local std::vector<std::uint8_t> axs;
      vals.resize(static_cast<std::size_t>(kMax) * C);
      wts.resize(kMax);
      ids.resize(kMax);
      axs.resize(kMax);
      std::vector<double> mean(C);
      // The weighted mean alone (Solver::Average, Pass::Average) sums the proposals as they
      // come, in the order the other solvers store them: the same sums, no stores.
      const bool meanOnly = (o_.solver == Solver::Average && pass_ == Pass::Solver) || pass_ == Pass::Average;
      double wsum = 0;
      for (int x = 0; x < n[0]; ++x) {
        const Index3 v{x, y, z};
        const std::size_t lv = lin(x, y, z);
        float* dst = &out[lv * C];
        const float* old = &S_.val[lv * C];
        if (!S_.active.empty() && !S_.active[lv]) {
          for (int ch = 0; ch < C; ++ch) dst[ch] = old[ch];
          continue;
        }
        int m = 0;
        wsum = 0;
        std::fill(mean.begin(), mean.end(), 0.0);
        const float stV = g_.transitionValue ? g_.transitionValue->data[finestVoxel(v)] : 0.f;
        // id: (distinct exemplar, pixel) of the proposal, for Solver::Vote.
        int curAxis = 0;
        auto push = [&](const float* px, float wt, std::int64_t id) {
          if (m >= kMax) return;
          if (meanOnly) {
            wsum += wt;
            for (int ch = 0; ch < C; ++ch) mean[ch] += double(wt) * px[ch];
            ++m;
            return;
          }
          for (int ch = 0; ch < C; ++ch) vals[static_cast<std::size_t>(m) * C + ch] = px[ch];
          ids[m] = id;
          axs[m] = static_cast<std::uint8_t>(curAxis);
          wts[m++] = wt;
        };
        for (int a = 0; a < 3; ++a) {
          if (!o_.axes[a]) continue;
          curAxis = a;
          const ExemplarLevel& E = ex(a);
          const std::vector<float>* fac = factors ? &(*factors)[exOf_[a]] : nullptr;
          const int p = kSlicePlane[a][0], q = kSlicePlane[a][1];
          if (!framed) {
            // The centres covering v in this slice: offsets t (columns) and b (rows) whose
            // centre coordinate is a valid centre, with that coordinate / step.
            int nP = 0, nQ = 0, tP[33], iP[33], bQ[33], iQ[33];
            const int offP = latOff(lat_, a, v[a], 0), offQ = latOff(lat_, a, v[a], 1);
            for (int t = 0; t < NF; ++t) {
              int cp = v[p] - (t - h);
              if (o_.periodic) cp = ((cp % n[p]) + n[p]) % n[p];
              if (inPlaneRange(cp, p, offP)) tP[nP] = t, iP[nP++] = (cp - offP) / st();
              int cq = v[q] - (t - h);
              if (o_.periodic) cq = ((cq % n[q]) + n[q]) % n[q];
              if (inPlaneRange(cq, q, offQ)) bQ[nQ] = t, iQ[nQ++] = (cq - offQ) / st();
            }
            const int hp = slotsAlong(p), hq = slotsAlong(q);
            const int* matchA = S_.match[a].data();
            const float* wA = w[a].data();
            // The proposal of the match of anchor pixel ap at tap (t, b): exemplar pixel
            // ap + (b - h) W + (t - h). Only the symmetric footprint's end taps (t or b = N)
            // can fall past the exemplar's last column or row.
            const int W = E.image.width, H = E.image.height;
            for (int jq = 0; jq < nQ; ++jq) {
              const int b = bQ[jq];
              const int rowSlot = (v[a] * hq + iQ[jq]) * hp;
              const std::ptrdiff_t rowOff = static_cast<std::ptrdiff_t>(b - h) * W;
              for (int jp = 0; jp < nP; ++jp) {
                const int t = tP[jp];
                const int s = rowSlot + iP[jp];
                int id = matchA[s];
                if (id < 0) continue;
                const int ap = E.anchorPixel[id];
                if ((t == N && ap % W + h >= W) || (b == N && ap / W + h >= H)) continue;
                const std::size_t px = static_cast<std::size_t>(ap + rowOff + (t - h));
                if (!pixelAllowed(E, stV, px)) continue;
                float wt = wA[s] * (fac ? (*fac)[px] : 1.f) * fall[t] * fall[b];
                push(&E.image.v[px * C], wt, (static_cast<std::int64_t>(exOf_[a]) << 40) | static_cast<std::int64_t>(px));
              }
            }
          } else {
            optimiseFramed(a, v, E, fac, w[a], push, exOf_[a]);
          }
        }
        if (m == 0) {
          for (int ch = 0; ch < C; ++ch) dst[ch] = old[ch];
          continue;
        }
        if (meanOnly) {
          for (int ch = 0; ch < C; ++ch) dst[ch] = static_cast<float>(mean[ch] / wsum);
          continue;
        }
        if (pass_ == Pass::AxisBlend) {
          // Each orientation's largest-weight proposal (first on ties), then their
          // weighted mean: one step of Kopf's IRLS average, over the three orientations'
          // winners only. With --final-blend-where repeats the overall winner (what
          // Solver::Best copies) is kept unless the second pass below finds a repeat.
          int bi[3], nb = 0;
          {
            int ba[3] = {-1, -1, -1};
            for (int i = 0; i < m; ++i)
              if (ba[axs[i]] < 0 || wts[i] > wts[ba[axs[i]]]) ba[axs[i]] = i;
            for (int a = 0; a < 3; ++a)
              if (ba[a] >= 0) bi[nb++] = ba[a];
          }
          int top = bi[0];  // the overall best (first on ties: lowest axis)
          for (int j = 1; j < nb; ++j)
            if (wts[bi[j]] > wts[top]) top = bi[j];
          double ws = 0, acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
          // --final-blend-cap c > 0: the winner counts at most c x the largest weight of
          // the other orientations' best proposals (a repeated window usually dominates).
          double capW = 0;
          for (int j = 0; j < nb; ++j)
            if (bi[j] != top) capW = std::max(capW, double(wts[bi[j]]));
          for (int j = 0; j < nb; ++j) {
            double wj = wts[bi[j]];
            if (o_.finalBlendCap > 0 && bi[j] == top && nb > 1) wj = std::min(wj, o_.finalBlendCap * capW);
            ws += wj;
            for (int ch = 0; ch < C; ++ch) acc[ch] += wj * vals[static_cast<std::size_t>(bi[j]) * C + ch];
          }
          if (repeats) {  // best now, the blend kept for the second pass
            winId[lv] = ids[top];
            for (int ch = 0; ch < C; ++ch) {
              dst[ch] = vals[static_cast<std::size_t>(top) * C + ch];
              blendVal[lv * C + ch] = static_cast<float>(acc[ch] / ws);
            }
            continue;
          }
          for (int ch = 0; ch < C; ++ch) dst[ch] = static_cast<float>(acc[ch] / ws);
          continue;
        }
        if (o_.solver == Solver::Vote && pass_ == Pass::Solver) {  // largest summed weight per exemplar pixel (first on ties)
          // Open-addressing table (linear probing), O(m) per voxel; slot order does not
          // affect the result: the winner is compared by (summed weight, first index).
          constexpr int kH = 128;
          std::int64_t hk[kH];
          float hw[kH];
          int hf[kH], used[kH], nUsed = 0;
          int bestI = 0;
          if (m <= kH / 2) {
            std::fill(hk, hk + kH, std::int64_t{-1});  // ids are >= 0
            for (int i = 0; i < m; ++i) {
              int hsl = static_cast<int>((static_cast<std::uint64_t>(ids[i]) * 0x9E3779B97F4A7C15ULL) >> 57);
              while (true) {
                if (hk[hsl] < 0) {
                  used[nUsed++] = hsl;
                  hk[hsl] = ids[i];
                  hw[hsl] = 0;
                  hf[hsl] = i;
                  break;
                }
                if (hk[hsl] == ids[i]) break;
                hsl = (hsl + 1) & (kH - 1);
              }
              hw[hsl] += wts[i];
            }
            float bestW = -1;
            for (int u = 0; u < nUsed; ++u) {
              const int hsl = used[u];
              if (hw[hsl] > bestW || (hw[hsl] == bestW && hf[hsl] < bestI)) {
                bestW = hw[hsl];
                bestI = hf[hsl];
              }
            }
          } else {  // many proposals (framed path): quadratic
            double bestW = -1;
            for (int i = 0; i < m; ++i) {
              bool seen = false;
              for (int j = 0; j < i && !seen; ++j) seen = ids[j] == ids[i];
              if (seen) continue;
              double sw = wts[i];
              for (int j = i + 1; j < m; ++j)
                if (ids[j] == ids[i]) sw += wts[j];
              if (sw > bestW) {
                bestW = sw;
                bestI = i;
              }
            }
          }
          for (int ch = 0; ch < C; ++ch) dst[ch] = vals[static_cast<std::size_t>(bestI) * C + ch];
          continue;
        }
        if (o_.solver == Solver::Best && pass_ == Pass::Solver) {  // copy the best re-weighted proposal (first on ties)
          int bestI = 0;
          for (int i = 1; i < m; ++i)
            if (wts[i] > wts[bestI]) bestI = i;
          for (int ch = 0; ch < C; ++ch) dst[ch] = vals[static_cast<std::size_t>(bestI) * C + ch];
          continue;
        }
        for (int i = 0; i < m; ++i) {
          wsum += wts[i];
          for (int ch = 0; ch < C; ++ch) mean[ch] += double(wts[i]) * vals[static_cast<std::size_t>(i) * C + ch];
        }
        for (int ch = 0; ch < C; ++ch) mean[ch] /= wsum;
        if (o_.solver == Solver::Average || pass_ == Pass::Average) {
          for (int ch = 0; ch < C; ++ch) dst[ch] = static_cast<float>(mean[ch]);
        } else {
          // Mode seeking: a few mean-shift steps from the weighted mean with a Cauchy
          // kernel 1 / (1 + d^2 / 2 sigma^2), sigma = modeBandwidth x the proposals'
          // weighted spread, then the proposal nearest to the mode is copied.
          double var = 0;
          for (int i = 0; i < m; ++i)
            for (int ch = 0; ch < C; ++ch) {
              double diff = vals[static_cast<std::size_t>(i) * C + ch] - mean[ch];
              var += wts[i] * diff * diff;
            }
          var /= wsum;
          const double inv2s2 = 1.0 / (2.0 * std::max(1.0, o_.modeBandwidth * o_.modeBandwidth * var));
          double acc[8];
          for (int step = 0; step < o_.modeSteps; ++step) {
            double ws = 0;
            std::fill(acc, acc + C, 0.0);
            for (int i = 0; i < m; ++i) {
              double d = 0;
              for (int ch = 0; ch < C; ++ch) {
                double diff = vals[static_cast<std::size_t>(i) * C + ch] - mean[ch];
                d += diff * diff;
              }
              double k = wts[i] / (1.0 + d * inv2s2);  // Cauchy kernel: cheap, heavy-tailed
              ws += k;
              for (int ch = 0; ch < C; ++ch) acc[ch] += k * vals[static_cast<std::size_t>(i) * C + ch];
            }
            if (ws <= 0) break;
            for (int ch = 0; ch < C; ++ch) mean[ch] = acc[ch] / ws;
          }
          int bestI = 0;
          double bestD = std::numeric_limits<double>::infinity();
          for (int i = 0; i < m; ++i) {
            double d = 0;
            for (int ch = 0; ch < C; ++ch) {
              double diff = vals[static_cast<std::size_t>(i) * C + ch] - mean[ch];
              d += diff * diff;
            }
            if (d < bestD) {
              bestD = d;
              bestI = i;
            }
          }
          for (int ch = 0; ch < C; ++ch) dst[ch] = vals[static_cast<std::size_t>(bestI) * C + ch];
        }
      }
    });
    if (repeats) {
      // A voxel that copies the same exemplar pixel as its lower neighbour along x, y or
      // z (a repeat: two slices copy one neighbourhood) takes the blend (reads only the
      // first pass' arrays: deterministic).
      parallelFor(static_cast<std::int64_t>(voxelCount()), [&](std::int64_t v) {
        if (winId[v] < 0) return;
        const int x = static_cast<int>(v % n[0]), y = static_cast<int>((v / n[0]) % n[1]),
                  z = static_cast<int>(v / (static_cast<std::int64_t>(n[0]) * n[1]));
        const int c[3] = {x, y, z};
        bool rep = false;
        for (int d = 0; d < 3 && !rep; ++d) {
          if (c[d] == 0 && !o_.periodic) continue;
          int q[3] = {x, y, z};
          q[d] = (c[d] + n[d] - 1) % n[d];
          rep = winId[lin(q[0], q[1], q[2])] == winId[v];
        }
        if (rep)
          for (int ch = 0; ch < C; ++ch) out[v * C + ch] = blendVal[v * C + ch];
      });
    }
    S_.val = std::move(out);
  }

  // Proposal ids of the scatter path: (axis 2 bits, slot 28 bits).
  bool scatterFits() const {
    for (int a = 0; a < 3; ++a)
      if (o_.axes[a] && slotsPerAxis(a) >= (1 << 28)) return false;
    return true;
  }

  // The framed optimisation for Solver::Best, in scatter form; the same proposals as the
  // gather of optimiseFramed, found from the centres' side. A centre c's rotated slice
  // neighbourhood covers the voxels v with |n . (v - c)| < 1/2 and in-plane offset
  // (lp, lq) = (M_p . (v - c), M_q . (v - c)) in [-h, h - 1]^2; each such voxel lies in the
  // unit cell of exactly one tap (t, b) (|lp - (t - h)| <= 1/2, |lq - (b - h)| <= 1/2), and
  // the integer points of a tap's unit cell are among the 8 corners of floor(tap
  // position), because a unit cube extends less than one voxel along every grid axis. So
  // every centre visits 8 corners per tap. A voxel copies the proposal with the largest
  // weight w_c (1 - |n . (v - c)|) * histogram factor * falloff, the exemplar sampled
  // bilinearly at anchor + (lp, lq), like the gather. The maximum is taken with a 64-bit
  // atomic on (the weight's top 24 bits, axis, slot), a total order, so the result does
  // not depend on the threads' order. Cost: 8 N^2 cheap tests per centre instead of a
  // search of the centres around every voxel.
  void optimiseFramedBest(const std::vector<std::vector<float>>* factors, const std::array<std::vector<float>, 3>& w) {
    const int C = S_.C, N = o_.taps, h = half();
    const Index3 n = S_.d;
    const std::size_t V = voxelCount();
    std::vector<std::atomic<std::uint64_t>> best(V);
    parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t v) { best[v].store(0, std::memory_order_relaxed); });
    // the exemplar position (continuous) of voxel v in centre c's neighbourhood
    auto local = [&](int a, const Index3& c, const float* M, const int* v, double& lp, double& lq, double& ln) {
      const int p = kSlicePlane[a][0], q = kSlicePlane[a][1];
      lp = lq = ln = 0;
      for (int d = 0; d < 3; ++d) {
        int off = v[d] - c[d];
        if (o_.periodic) {  // the nearest periodic image
          if (off > n[d] / 2) off -= n[d];
          if (off < -n[d] / 2) off += n[d];
        }
        lp += M[p * 3 + d] * off;
        lq += M[q * 3 + d] * off;
        ln += M[a * 3 + d] * off;
      }
    };
    for (int a = 0; a < 3; ++a) {
      if (!o_.axes[a]) continue;
      const ExemplarLevel& E = ex(a);
      const std::vector<float>* fac = factors ? &(*factors)[exOf_[a]] : nullptr;
      const int p = kSlicePlane[a][0], q = kSlicePlane[a][1];
      parallelForDynamic(static_cast<std::int64_t>(S_.match[a].size()), 256, [&](std::int64_t s) {
        const int id = S_.match[a][s];
        if (id < 0) return;
        const Index3 c = unslot(a, static_cast<int>(s));
        float buf[9];
        const float* M = frameFor(a, c, buf);
        for (int b = 0; b < N; ++b)
          for (int t = 0; t < N; ++t) {
            const double tp = t - h, tq = b - h;
            int base[3];
            for (int d = 0; d < 3; ++d)
              base[d] = static_cast<int>(std::floor(c[d] + M[p * 3 + d] * tp + M[q * 3 + d] * tq));
            for (int corner = 0; corner < 8; ++corner) {
              int v[3] = {base[0] + (corner & 1), base[1] + ((corner >> 1) & 1), base[2] + ((corner >> 2) & 1)};
              double lp, lq, ln;
              local(a, c, M, v, lp, lq, ln);
              if (!(std::abs(ln) < 0.5) || !(std::abs(lp - tp) <= 0.5) || !(std::abs(lq - tq) <= 0.5)) continue;
              const double fx = lp + h, fy = lq + h;
              if (fx < 0 || fy < 0 || fx > N - 1 || fy > N - 1) continue;
              bool inside = true;
              for (int d = 0; d < 3; ++d) {
                if (o_.periodic) v[d] = ((v[d] % n[d]) + n[d]) % n[d];
                else if (v[d] < 0 || v[d] >= n[d]) inside = false;
              }
              if (!inside) continue;
              const std::size_t lv = lin(v[0], v[1], v[2]);
              if (!S_.active.empty() && !S_.active[lv]) continue;
              const double ex = E.anchorX(id) - h + fx, ey = E.anchorY(id) - h + fy;
              const std::size_t pix = static_cast<std::size_t>(std::lround(ey)) * E.image.width + std::lround(ex);
              if (g_.transitionValue && !pixelAllowed(E, g_.transitionValue->data[finestVoxel(Index3{v[0], v[1], v[2]})], pix))
                continue;
              float wt = w[a][s] * static_cast<float>(1.0 - std::abs(ln)) * (fac ? (*fac)[pix] : 1.f);
              if (o_.patchFalloff > 0) {
                const double sg = o_.patchFalloff * N, dp = fx - h + 0.5, dq = fy - h + 0.5;
                wt *= static_cast<float>(std::exp(-(dp * dp + dq * dq) / (2 * sg * sg)));
              }
              if (!(wt > 0)) continue;
              const std::uint64_t key = (static_cast<std::uint64_t>(std::bit_cast<std::uint32_t>(wt) >> 8) << 30) |
                                        (static_cast<std::uint64_t>(a) << 28) | static_cast<std::uint64_t>(s);
              std::uint64_t cur = best[lv].load(std::memory_order_relaxed);
              while (key > cur && !best[lv].compare_exchange_weak(cur, key, std::memory_order_relaxed)) {
              }
            }
          }
      });
    }
    parallelFor(static_cast<std::int64_t>(V), [&](std::int64_t lvi) {
      const std::uint64_t key = best[lvi].load(std::memory_order_relaxed);
      if (!key) return;  // no proposal: keep the value
      const int a = static_cast<int>((key >> 28) & 3), s = static_cast<int>(key & ((1u << 28) - 1));
      const ExemplarLevel& E = ex(a);
      const int id = S_.match[a][s];
      const Index3 c = unslot(a, s);
      float buf[9];
      const float* M = frameFor(a, c, buf);
      const std::size_t lv = static_cast<std::size_t>(lvi);
      const int v[3] = {static_cast<int>(lv % n[0]), static_cast<int>((lv / n[0]) % n[1]),
                        static_cast<int>(lv / (static_cast<std::size_t>(n[0]) * n[1]))};
      double lp, lq, ln;
      local(a, c, M, v, lp, lq, ln);
      const double ex = E.anchorX(id) + lp, ey = E.anchorY(id) + lq;
      const int x0 = static_cast<int>(std::floor(ex)), y0 = static_cast<int>(std::floor(ey));
      const double ax = ex - x0, ay = ey - y0;
      const int x1 = std::min(x0 + 1, E.image.width - 1), y1 = std::min(y0 + 1, E.image.height - 1);
      for (int ch = 0; ch < C; ++ch)
        S_.val[lv * C + ch] =
            static_cast<float>((1 - ay) * ((1 - ax) * E.image.at(x0, y0, ch) + ax * E.image.at(x1, y0, ch)) +
                               ay * ((1 - ax) * E.image.at(x0, y1, ch) + ax * E.image.at(x1, y1, ch)));
    });
  }

  // The framed (rotated-neighbourhood) gather: every centre c whose rotated slice
  // neighbourhood passes within half a voxel of v contributes the exemplar value at v's
  // in-plane position (bilinear), weighted by (1 - distance to the slice plane).
  // The candidate centres are enumerated in the slab |n_v . (c - v)| < 1 around v's own
  // slice plane (n_v: v's frame normal of this axis), solved for the coordinate along
  // which n_v is largest (about 3 per column instead of a whole cube); each is then tested
  // exactly in its own frame. Frames that turn by more than ~30 degrees between
  // neighbouring voxels can lose a few contributions; the guided stage smooths them.
  template <class Push>
  void optimiseFramed(int a, const Index3& v, const ExemplarLevel& E, const std::vector<float>* fac,
                      const std::vector<float>& w, Push& push, int exId) const {
    const int C = S_.C, N = o_.taps, h = half(), p = kSlicePlane[a][0], q = kSlicePlane[a][1];
    const Index3 n = S_.d;
    const int rad = static_cast<int>(std::ceil(h * 1.4143)) + 1;
    float px[8];
    float bufV[9], buf[9];
    const float* Mv = frameFor(a, v, bufV);
    const double nv[3] = {Mv[a * 3 + 0], Mv[a * 3 + 1], Mv[a * 3 + 2]};
    int k = 0;
    for (int d = 1; d < 3; ++d)
      if (std::abs(nv[d]) > std::abs(nv[k])) k = d;
    const int d1 = (k + 1) % 3, d2 = (k + 2) % 3;
    // unit steps along d1, d2, k (no dynamically indexed stores in the loop: they stall
    // the store-to-load forwarding)
    const int e1x = d1 == 0, e1y = d1 == 1, e1z = d1 == 2, e2x = d2 == 0, e2y = d2 == 1, e2z = d2 == 2;
    const int ekx = k == 0, eky = k == 1, ekz = k == 2;
    constexpr double kSlab = 1.0;  // half-thickness searched: 0.5 + slack for the frame's turn
    // Centres have in-plane coordinates (p, q) that are multiples of step(): along those
    // of d1, d2 only every step()-th offset is visited.
    auto first = [&](int d) {
      if (d == a) return -rad;
      int o = -rad;
      while (((v[d] + o) % st() + st()) % st()) ++o;
      return o;
    };
    const int s1 = d1 == a ? 1 : st(), s2 = d2 == a ? 1 : st();
    const int r2 = rad * rad;
    for (int o1 = first(d1); o1 <= rad; o1 += s1)
      for (int o2 = first(d2); o2 <= rad; o2 += s2) {
        if (o1 * o1 + o2 * o2 > r2) continue;
        const double r0 = nv[d1] * o1 + nv[d2] * o2;
        double lo = (-kSlab - r0) / nv[k], hi = (kSlab - r0) / nv[k];
        if (lo > hi) std::swap(lo, hi);
        const int kLo = std::max(-rad, static_cast<int>(std::ceil(lo))), kHi = std::min(rad, static_cast<int>(std::floor(hi)));
        for (int ok = kLo; ok <= kHi; ++ok) {
          const int ox = o1 * e1x + o2 * e2x + ok * ekx, oy = o1 * e1y + o2 * e2y + ok * eky,
                    oz = o1 * e1z + o2 * e2z + ok * ekz;
          Index3 c{v[0] + ox, v[1] + oy, v[2] + oz};
          bool inside = true;
          for (int d = 0; d < 3; ++d) {
            if (o_.periodic) c[d] = ((c[d] % n[d]) + n[d]) % n[d];
            else if (c[d] < 0 || c[d] >= n[d]) inside = false;
          }
          if (!inside || (c[p] % st()) || (c[q] % st()) || !isCentre(a, c)) continue;
          int s = slot(a, c);
          int id = S_.match[a][s];
          if (id < 0) continue;
          const float* M = frameFor(a, c, buf);
          const double off[3] = {-double(ox), -double(oy), -double(oz)};  // v - c
          double lp = 0, lq = 0, ln = 0;
          for (int d = 0; d < 3; ++d) {
            lp += M[p * 3 + d] * off[d];
            lq += M[q * 3 + d] * off[d];
            ln += M[a * 3 + d] * off[d];
          }
          if (std::abs(ln) >= 0.5) continue;
          double fx = lp + h, fy = lq + h;
          if (fx < 0 || fy < 0 || fx > N - 1 || fy > N - 1) continue;
          double ex = E.anchorX(id) - h + fx, ey = E.anchorY(id) - h + fy;
          int x0 = static_cast<int>(std::floor(ex)), y0 = static_cast<int>(std::floor(ey));
          double ax = ex - x0, ay = ey - y0;
          int x1 = std::min(x0 + 1, E.image.width - 1), y1 = std::min(y0 + 1, E.image.height - 1);
          for (int ch = 0; ch < C; ++ch)
            px[ch] = static_cast<float>((1 - ay) * ((1 - ax) * E.image.at(x0, y0, ch) + ax * E.image.at(x1, y0, ch)) +
                                        ay * ((1 - ax) * E.image.at(x0, y1, ch) + ax * E.image.at(x1, y1, ch)));
          std::size_t pix = static_cast<std::size_t>(std::lround(ey)) * E.image.width + std::lround(ex);
          if (g_.transitionValue && !pixelAllowed(E, g_.transitionValue->data[finestVoxel(v)], pix)) continue;
          float wt = w[s] * static_cast<float>(1.0 - std::abs(ln)) * (fac ? (*fac)[pix] : 1.f);
          if (o_.patchFalloff > 0) {
            const double sg = o_.patchFalloff * N, dp = fx - h + 0.5, dq = fy - h + 0.5;
            wt *= static_cast<float>(std::exp(-(dp * dp + dq * dq) / (2 * sg * sg)));
          }
          push(px, wt, (static_cast<std::int64_t>(exId) << 40) | static_cast<std::int64_t>(pix));
        }
      }
  }

  // ---------------------------------------------------------------- level setup
  void buildActive() {
    S_.active.clear();
    if (!g_.mask) return;
    const Index3 n = S_.d;
    const int s = S_.shift, f = 1 << s;
    const Index3 N = o_.solidDims();
    std::vector<std::uint8_t> act(voxelCount(), 0);
    parallelFor(n[2], [&](std::int64_t z) {
      for (int y = 0; y < n[1]; ++y)
        for (int x = 0; x < n[0]; ++x) {
          bool any = false;
          for (int zz = int(z) * f; zz < std::min(N[2], int(z + 1) * f) && !any; ++zz)
            for (int yy = y * f; yy < std::min(N[1], (y + 1) * f) && !any; ++yy)
              for (int xx = x * f; xx < std::min(N[0], (x + 1) * f) && !any; ++xx)
                any = g_.mask->data[(static_cast<std::size_t>(zz) * N[1] + yy) * N[0] + xx] != 0;
          act[lin(x, y, int(z))] = any;
        }
    });
    // Dilate by taps/2 (separable box max), so the mask's neighbourhoods are synthesised too.
    const int r = half();
    for (int d = 0; d < 3; ++d) {
      std::vector<std::uint8_t> tmp(act.size(), 0);
      const int d1 = (d + 1) % 3, d2 = (d + 2) % 3, nd = n[d];
      parallelFor(static_cast<std::int64_t>(n[d1]) * n[d2], [&](std::int64_t line) {
        int u = static_cast<int>(line % n[d1]), w2 = static_cast<int>(line / n[d1]);
        for (int t = 0; t < nd; ++t) {
          std::uint8_t any = 0;
          for (int k = -r; k <= r && !any; ++k) {
            int tt = t + k;
            if (o_.periodic) tt = ((tt % nd) + nd) % nd;
            else if (tt < 0 || tt >= nd) continue;
            Index3 c{};
            c[d] = tt;
            c[(d + 1) % 3] = u;
            c[(d + 2) % 3] = w2;
            any = act[lin(c[0], c[1], c[2])];
          }
          Index3 c{};
          c[d] = t;
          c[(d + 1) % 3] = u;
          c[(d + 2) % 3] = w2;
          tmp[lin(c[0], c[1], c[2])] = any;
        }
      });
      act = std::move(tmp);
    }
    S_.active = std::move(act);
  }

  void randomInit() {
    const int C = S_.C;
    S_.val.assign(voxelCount() * C, 0.f);
    int a0 = o_.axes[2] ? 2 : (o_.axes[1] ? 1 : 0);
    const ExemplarLevel& E = ex(a0);
    const std::uint64_t P = static_cast<std::uint64_t>(E.image.width) * E.image.height;
    const int W = E.image.width, H = E.image.height;
    parallelFor(static_cast<std::int64_t>(voxelCount()), [&](std::int64_t v) {
      std::uint64_t px;
      if (g_.modelCoords) {  // the exemplar mapped through the model coordinates
        const Index3 c{static_cast<int>(v % S_.d[0]), static_cast<int>((v / S_.d[0]) % S_.d[1]),
                       static_cast<int>(v / (static_cast<std::int64_t>(S_.d[0]) * S_.d[1]))};
        auto m = modelPixels(c);
        long x = std::lround(std::floor(m[g_.modelAxes[a0][0]])), y = std::lround(std::floor(m[g_.modelAxes[a0][1]]));
        px = static_cast<std::uint64_t>(((y % H) + H) % H) * W + static_cast<std::uint64_t>(((x % W) + W) % W);
      } else {
        px = uniformInt(P, o_.seed, 0x1417ULL, level_, v);
      }
      for (int ch = 0; ch < C; ++ch) S_.val[v * C + ch] = E.image.v[px * C + ch];
    });
  }

  void randomMatches() {
    for (int a = 0; a < 3; ++a) {
      S_.match[a].assign(o_.axes[a] ? slotsPerAxis(a) : 0, -1);
      S_.dist2[a].assign(S_.match[a].size(), 0.f);
      if (!o_.axes[a]) continue;
      const int nA = static_cast<int>(ex(a).anchorPixel.size());
      parallelFor(static_cast<std::int64_t>(S_.match[a].size()), [&](std::int64_t s) {
        const Index3 c = unslot(a, static_cast<int>(s));
        if (!isCentre(a, c)) return;
        S_.match[a][s] = g_.modelCoords ? mappedAnchor(a, c) : static_cast<int>(uniformInt(nA, o_.seed, 0xa11ULL, level_, a, s));
      });
    }
  }

  // Trilinear upsampling of the coarser solid (Kopf 2007: each level starts from the
  // upsampled previous one); voxels outside the active region keep their random values.
  void upsampleValues(const LevelState& coarse) {
    const int C = S_.C;
    const Index3 n = S_.d, nc = coarse.d;
    auto cw = [&](int c, int d) { return o_.periodic ? ((c % nc[d]) + nc[d]) % nc[d] : std::clamp(c, 0, nc[d] - 1); };
    parallelFor(static_cast<std::int64_t>(n[1]) * n[2], [&](std::int64_t row) {
      const int y = static_cast<int>(row % n[1]), z = static_cast<int>(row / n[1]);
      for (int x = 0; x < n[0]; ++x) {
        const std::size_t lv = lin(x, y, z);
        if (!S_.active.empty() && !S_.active[lv]) continue;
        const double p[3] = {(x + 0.5) / 2 - 0.5, (y + 0.5) / 2 - 0.5, (z + 0.5) / 2 - 0.5};
        int i0[3];
        double f[3];
        for (int d = 0; d < 3; ++d) {
          i0[d] = static_cast<int>(std::floor(p[d]));
          f[d] = p[d] - i0[d];
        }
        float* dst = &S_.val[lv * C];
        for (int ch = 0; ch < C; ++ch) dst[ch] = 0;
        for (int k = 0; k < 8; ++k) {
          double w = ((k & 1) ? f[0] : 1 - f[0]) * ((k & 2) ? f[1] : 1 - f[1]) * ((k & 4) ? f[2] : 1 - f[2]);
          const int cx = cw(i0[0] + (k & 1), 0), cy = cw(i0[1] + ((k >> 1) & 1), 1), cz = cw(i0[2] + ((k >> 2) & 1), 2);
          const float* src = &coarse.val[((static_cast<std::size_t>(cz) * nc[1] + cy) * nc[0] + cx) * C];
          for (int ch = 0; ch < C; ++ch) dst[ch] += static_cast<float>(w * src[ch]);
        }
      }
    });
  }

  // Coherent upsampling of the coarser level's matches (anchor 2p + 2 delta): they seed
  // the k-coherence candidates of the first search.
  void upsampleMatches(const LevelState& coarse, const std::array<const ExemplarLevel*, 3>& coarseEx) {
    const Index3 nc = coarse.d;
    for (int a = 0; a < 3; ++a) {
      S_.match[a].assign(o_.axes[a] ? slotsPerAxis(a) : 0, -1);
      S_.dist2[a].assign(S_.match[a].size(), 0.f);
      if (!o_.axes[a]) continue;
      const ExemplarLevel& E = ex(a);
      const ExemplarLevel& Ec = *coarseEx[a];
      const int p = kSlicePlane[a][0], q = kSlicePlane[a][1], hpc = (nc[p] + st() - 1) / st(), hqc = (nc[q] + st() - 1) / st();
      const int nA = static_cast<int>(E.anchorPixel.size());
      const int loX = E.anchorX(0), loY = E.anchorY(0), hiX = E.anchorX(nA - 1), hiY = E.anchorY(nA - 1);
      parallelFor(static_cast<std::int64_t>(S_.match[a].size()), [&](std::int64_t s) {
        Index3 c = unslot(a, static_cast<int>(s));
        if (!isCentre(a, c)) return;
        Index3 cc{c[0] / 2, c[1] / 2, c[2] / 2};
        int dp = 0, dq = 0;
        Index3 pc = cc;
        pc[p] = cc[p] / st() * st();
        pc[q] = cc[q] / st() * st();
        if (!o_.periodic) {  // bounded coarse centres live in [h, nc - taps + h]
          const int lo = (half() + st() - 1) / st() * st();
          pc[p] = std::clamp(pc[p], lo, (nc[p] - o_.taps + half()) / st() * st());
          pc[q] = std::clamp(pc[q], lo, (nc[q] - o_.taps + half()) / st() * st());
        }
        dp = cc[p] - pc[p];
        dq = cc[q] - pc[q];
        int cs = (pc[a] * hqc + pc[q] / st()) * hpc + pc[p] / st();
        int m = coarse.match[a][cs];
        int id;
        if (m >= 0) {
          int X = 2 * (Ec.anchorX(m) + dp), Y = 2 * (Ec.anchorY(m) + dq);
          X = std::clamp(X, loX, hiX);
          Y = std::clamp(Y, loY, hiY);
          id = E.anchorAt(X, Y);
        } else {
          id = static_cast<int>(uniformInt(nA, o_.seed, 0xa12ULL, level_, a, s));
        }
        S_.match[a][s] = id;
      });
    }
  }

  void computeCoverage() {
    const int N = o_.taps, h = half();
    for (int a = 0; a < 3; ++a) {
      if (!o_.axes[a]) continue;
      const ExemplarLevel& E = ex(a);
      std::vector<double> use(static_cast<std::size_t>(E.image.width) * E.image.height, 0.0);
      double total = 0;
      for (int m : S_.match[a]) {
        if (m < 0) continue;
        for (int b = 0; b < N; ++b)
          for (int t = 0; t < N; ++t)
            use[static_cast<std::size_t>(E.anchorY(m) - h + b) * E.image.width + E.anchorX(m) - h + t] += 1;
        total += N * N;
      }
      std::size_t used = 0;
      double mx = 0;
      for (double u : use) {
        used += u > 0;
        mx = std::max(mx, u);
      }
      result_.coverage[a] = double(used) / use.size();
      result_.maxUse[a] = total > 0 ? mx / (total / use.size()) : 0;
    }
  }
};

SynthResult Engine::run() {
  const int L = o_.levels;
  int totalIt = 0, doneIt = 0;
  for (int l = 0; l < L; ++l) totalIt += o_.iterations[l] + (l > 0);
  LevelState coarse;
  std::array<const ExemplarLevel*, 3> coarseEx{nullptr, nullptr, nullptr};
  const double userFalloff = o_.patchFalloff;
  for (level_ = 0; level_ < L; ++level_) {
    Stopwatch lsw;
    LevelState st;
    st.shift = L - 1 - level_;
    for (int d = 0; d < 3; ++d) st.d[d] = o_.solidDims()[d] >> st.shift;
    st.C = C_;
    st.colourC = colourC_;
    S_ = std::move(st);
    buildActive();
    randomInit();
    const bool ann = o_.search == SearchMode::Ann || level_ < o_.annLevels;
    const bool finest = level_ == L - 1;
    // One step of the optimisation (Kopf 2007 section 3.2): a search (`key` keys its
    // random candidates), the histogram factors, the optimisation (falloff sigma
    // `falloff`) and the histogram transfer. Returns the energy record of the search, i.e.
    // of the solid entering the step.
    auto step = [&](int key, int iteration, double falloff, double penalty, Pass pass) {
      Stopwatch isw;
      search(key, ann);
      const double tSearch = isw.seconds();
      IterationRecord rec = energyOfMatches(iteration, 0);
      auto factors = histogramFactors();
      const double tHist = isw.seconds();
      o_.patchFalloff = falloff;  // o_ is the engine's own copy; both optimisation paths read it
      slicePenalty_ = penalty;
      pass_ = pass;
      optimise(&factors, false);
      pass_ = Pass::Solver;
      slicePenalty_ = 0;
      const double tOpt = isw.seconds();
      // The band transfer: every step of a finer level; on the coarsest level (which starts
      // from noise) once, in its second-to-last iteration, which the last one then fits.
      if (o_.bandTransfer && (level_ > 0 || iteration + 2 == o_.iterations[level_])) bandTransfer();
      if (o_.histogramTransfer) histogramTransfer();
      rec.seconds = isw.seconds();
      rec.searchSeconds = tSearch;
      rec.optimiseSeconds = tOpt - tHist;
      rec.histogramSeconds = (tHist - tSearch) + (rec.seconds - tOpt);
      ++doneIt;
      progress_.update("synthesis", double(doneIt) / totalIt);
      return rec;
    };
    LevelRecord lr;
    if (level_ == 0) {
      randomMatches();
    } else {
      // Upsampling: the coarser solid interpolated trilinearly (Kopf 2007: each level
      // starts from the upsampled previous one), its matches upsampled coherently (the
      // first search's k-coherence seeds), then one projection: a search on the
      // interpolated solid and a copy of its matches with the start falloff, which puts
      // exemplar detail into the blurred solid. The level's records start after it.
      Stopwatch usw;
      upsampleValues(coarse);
      upsampleMatches(coarse, coarseEx);
      if (o_.upsampleAverage) {
        // --upsample-average: the first fine solid is the unit-weight mean of the values
        // that the upsampled matches propose (all three orientations), not the trilinear one.
        pass_ = Pass::Average;
        o_.patchFalloff = 0;
        optimise(nullptr, true);
        pass_ = Pass::Solver;
      }
      if (o_.bandTransfer && level_ > 0) bandTransfer();
      if (o_.histogramTransfer) histogramTransfer();
      const IterationRecord interpolated =
          step(0, -1, userFalloff > 0 ? userFalloff : o_.startFalloff, o_.upsamplePenalty, Pass::Solver);
      lr.interpolatedEnergy = interpolated.energy;
      lr.interpolatedNormalised = interpolated.normalisedEnergy;
      lr.upsampleSeconds = usw.seconds();
    }
    const int keyOffset = level_ > 0 ? 1 : 0;  // the projection took search key 0
    for (int it = 0; it < o_.iterations[level_]; ++it) {
      // The falloff of this iteration: --patch-falloff where set, else --start-falloff in
      // the first --start-falloff-iterations of the level (after the projection).
      const int startIts = o_.startFalloffIterations[level_ == 0 ? 0 : 1];
      const double falloff = userFalloff > 0 ? userFalloff : it < startIts ? o_.startFalloff : 0.0;
      // --final-blend: the last iterations of the finest level (Solver::Best, gather path)
      const Pass pass = (finest && it + o_.finalBlend >= o_.iterations[level_] && o_.solver == Solver::Best && !framed())
                            ? Pass::AxisBlend
                            : Pass::Solver;
      result_.iterations.push_back(step(it + keyOffset, it, falloff, 0.0, pass));
    }
    // A search on the level's output: its energy (record K), the matches that seed the
    // next level's k-coherence search, and for the last level the final figures.
    {
      Stopwatch isw;
      search(o_.iterations[level_] + keyOffset, ann);
      recordEnergy(o_.iterations[level_], isw.seconds());
      result_.iterations.back().searchSeconds = isw.seconds();
    }
    {
      lr.level = level_;
      lr.size = S_.d[0];
      lr.iterations = o_.iterations[level_];
      const int a0 = o_.axes[2] ? 2 : (o_.axes[1] ? 1 : 0);
      lr.exemplarSize = {ex(a0).image.width, ex(a0).image.height};
      double own = 0;
      int na = 0;
      for (int a = 0; a < 3; ++a)
        if (exOf_[a] >= 0) own += own_[exOf_[a]][level_], ++na;
      lr.exemplarOwn = na ? own / na : 0;
      const IterationRecord& first = result_.iterations[result_.iterations.size() - 1 - o_.iterations[level_]];
      const IterationRecord& last = result_.iterations.back();
      lr.entryEnergy = first.energy;
      lr.entryNormalised = first.normalisedEnergy;
      lr.finalEnergy = last.energy;
      lr.finalNormalised = last.normalisedEnergy;
      result_.levels.push_back(lr);
    }
    result_.stages[fmt::format("level{}", level_)] = lsw.seconds();
    if (level_ + 1 < L) {
      coarse = std::move(S_);
      for (int a = 0; a < 3; ++a) coarseEx[a] = o_.axes[a] ? &ex(a) : nullptr;
    }
  }
  level_ = L - 1;
  o_.patchFalloff = userFalloff;
  computeCoverage();  // on the last level's final search, which describes the output
  // Output.
  Grid grid;
  grid.size = S_.d;
  result_.channels = colourC_;
  const std::size_t V = voxelCount();
  auto outside = [&](std::size_t v) { return g_.mask && !g_.mask->data[v]; };
  auto q8 = [](float x) { return static_cast<std::uint8_t>(std::clamp(std::lround(x), 0L, 255L)); };
  if (colourC_ == 1) {
    result_.gray = Volume<std::uint8_t>(grid);
    for (std::size_t v = 0; v < V; ++v) result_.gray.data[v] = outside(v) ? 0 : q8(S_.val[v * C_]);
  } else {
    result_.rgb = Volume<RGB8>(grid);
    for (std::size_t v = 0; v < V; ++v)
      for (int ch = 0; ch < 3; ++ch) result_.rgb.data[v][ch] = outside(v) ? 0 : q8(S_.val[v * C_ + ch]);
  }
  return std::move(result_);
}

}  // namespace

void useAverageSchedule(SynthOptions& o, int levels) {
  if (levels < 1) fail("--levels must be >= 1 (got {})", levels);
  o.solver = Solver::Average;
  o.levels = levels;
  o.iterations.assign(static_cast<std::size_t>(levels), 4);
  o.iterations[0] = 6;
  // Several levels: the finest ends with 4 flat-weight iterations after its 4 with the
  // falloff, seamless with the symmetric footprint (docs/synthesis.md, "Round 9").
  if (levels > 1) o.iterations.back() = 8;
  o.symmetricFootprint = levels > 1;
  o.r = 0.3;
  o.annLevels = 0;
  o.startFalloffIterations = {6, 4};
  o.bandTransfer = true;
}

double exemplarCorrelation(const Image2D& img, int lag) {
  if (lag < 1) fail("exemplarCorrelation: lag must be >= 1 (got {})", lag);
  const int W = img.width, H = img.height, cc = img.channels >= 3 ? 3 : 1;
  if (W <= lag && H <= lag) fail("the exemplar ({}x{}) is not larger than the lag {}", W, H, lag);
  std::vector<double> l(static_cast<std::size_t>(W) * H);
  double mean = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      double s = 0;
      for (int c = 0; c < cc; ++c) s += img.at(x, y, c);
      l[static_cast<std::size_t>(y) * W + x] = s / cc;
      mean += s / cc;
    }
  mean /= double(W) * H;
  double var = 0;
  for (double& v : l) v -= mean, var += v * v;
  var /= double(W) * H;
  if (var <= 1e-12) return 1.0;
  double best = -1;
  for (int dir = 0; dir < 2; ++dir) {
    const int dx = dir == 0 ? lag : 0, dy = dir == 1 ? lag : 0;
    if (W <= dx || H <= dy) continue;
    double sum = 0;
    for (int y = 0; y + dy < H; ++y)
      for (int x = 0; x + dx < W; ++x)
        sum += l[static_cast<std::size_t>(y) * W + x] * l[static_cast<std::size_t>(y + dy) * W + x + dx];
    best = std::max(best, sum / (double(W - dx) * (H - dy) * var));
  }
  return best;
}

int averageScheduleLevels(const std::array<const Image2D*, 3>& prepared, int taps, double* correlation) {
  double worst = -1;
  for (const Image2D* e : prepared)
    if (e) worst = std::max(worst, exemplarCorrelation(*e, std::max(1, taps / 2)));
  if (correlation) *correlation = worst;
  return worst < kOneLevelCorrelation ? 1 : 3;
}

std::array<double, 3> axisConsistency(const std::array<const Image2D*, 3>& prepared) {
  // mean |l(p + 1) - l(p)| of the luminance along columns (dir 0: x) or rows (dir 1: y)
  auto meanDiff = [](const Image2D& img, int dir) {
    const int W = img.width, H = img.height, cc = img.channels >= 3 ? 3 : 1;
    auto lum = [&](int x, int y) {
      double s = 0;
      for (int c = 0; c < cc; ++c) s += img.at(x, y, c);
      return s / cc;
    };
    double sum = 0;
    std::size_t n = 0;
    for (int y = 0; y + (dir == 1) < H; ++y)
      for (int x = 0; x + (dir == 0) < W; ++x, ++n) sum += std::abs(lum(x + (dir == 0), y + (dir == 1)) - lum(x, y));
    return n ? sum / n : 0.0;
  };
  constexpr double kFlat = 0.5;  // half a grey level: flat exemplars compare finitely
  const auto& seen = kAxisSeenBy;  // the two (orientation, image direction) pairs per axis
  std::array<double, 3> ratio{1, 1, 1};
  for (int d = 0; d < 3; ++d) {
    const Image2D* A = prepared[seen[d][0][0]];
    const Image2D* B = prepared[seen[d][1][0]];
    if (!A || !B) continue;
    const double a = meanDiff(*A, seen[d][0][1]), b = meanDiff(*B, seen[d][1][1]);
    ratio[d] = (std::max(a, b) + kFlat) / (std::min(a, b) + kFlat);
  }
  return ratio;
}

SynthResult synthesize(const std::array<const Exemplar*, 3>& exemplars, const SynthOptions& options,
                       const Guidance& guidance, const Progress& progress) {
  Engine e(exemplars, options, guidance, progress);
  return e.run();
}

SynthResult synthesize(const Exemplar& exemplar, const SynthOptions& options, const Guidance& guidance,
                       const Progress& progress) {
  return synthesize({&exemplar, &exemplar, &exemplar}, options, guidance, progress);
}

}  // namespace anatex::synth
