#include "anatex/synth/synth.h"

#include <algorithm>
#include <cmath>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"
#include "anatex/synth/engine/level.h"
#include "anatex/synth/engine/schedule.h"

namespace anatex::synth {

void SynthOptions::validate() const {
  if (levels < 1 || levels > 6) fail("--levels must be in 1..6 (got {})", levels);
  if (taps < 2 || taps % 2 != 0 || taps > 32) fail("--taps must be even and in 2..32 (got {})", taps);
  const bool box = dims[0] || dims[1] || dims[2];
  if (box && (dims[0] < 1 || dims[1] < 1 || dims[2] < 1))
    fail("solid dimensions must all be positive (got {}x{}x{})", dims[0], dims[1], dims[2]);
  const Index3 d = solidDims();
  const int f = 1 << levels;
  constexpr int step = engine::kStep;
  for (int size : d) {
    if (size < 2) fail("--size must be at least 2 (got {})", size);
    if (size % f != 0) fail("--size {} must be a multiple of 2^levels = {} (see --levels)", size, f);
    const int coarsest = size >> (levels - 1);
    if (!periodic && coarsest < taps)
      fail("--size {} is too small for {} levels of a bounded solid: the coarsest level ({}) must be at least "
           "--taps ({}); use fewer --levels or --periodic",
           size, levels, coarsest, taps);
    if (periodic && coarsest < 2) fail("--size {} is too small for --levels {}", size, levels);
    if (!periodic && ((taps / 2) % step != 0 || (coarsest - taps / 2) % step != 0))
      fail("--taps {}: a bounded solid needs taps/2 and (coarsest size {} - taps/2) even (the centres' step 2)", taps,
           coarsest);
    if (periodic && coarsest % step != 0) fail("--size {}: the coarsest level ({}) must be even", size, coarsest);
  }
  if (static_cast<int>(iterations.size()) != levels)
    fail("--iterations needs one count per level ({} levels, {} counts)", levels, iterations.size());
  for (int it : iterations)
    if (it < 1 || it > 100) fail("--iterations counts must be in 1..100 (got {})", it);
  for (double aw : axisWeights)
    if (!(aw >= 0 && aw <= 100)) fail("--axis-weights must be in [0, 100] (got {})", aw);
  if (!(r > 0 && r <= 2)) fail("--r must be in (0, 2] (got {})", r);
  if (exemplarSize != 0 && exemplarSize < taps) fail("--exemplar-size must be 0 or at least --taps (got {})", exemplarSize);
  if (annLevels < 0) fail("--ann-levels must be >= 0 (got {})", annLevels);
  if (!(falloff >= 0 && falloff <= 10)) fail("--falloff must be in [0, 10] (got {})", falloff);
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

nlohmann::json histogramDeviation(const SynthResult& r, const Image2D& prep) {
  const int C = r.channels;
  nlohmann::json h;
  for (int c = 0; c < C; ++c) {
    double s = 0, s2 = 0, es = 0, es2 = 0;
    const std::size_t V = C == 1 ? r.gray.size() : r.rgb.size();
    for (std::size_t v = 0; v < V; ++v) {
      double x = C == 1 ? r.gray.data[v] : r.rgb.data[v][c];
      s += x;
      s2 += x * x;
    }
    const std::size_t P2 = static_cast<std::size_t>(prep.width) * prep.height;
    for (std::size_t p = 0; p < P2; ++p) {
      double x = prep.pixels[p * prep.channels + (prep.channels == 1 ? 0 : c)];
      es += x;
      es2 += x * x;
    }
    double m = s / V, sd = std::sqrt(std::max(0.0, s2 / V - m * m));
    double em = es / P2, esd = std::sqrt(std::max(0.0, es2 / P2 - em * em));
    h["solid_mean"].push_back(m);
    h["solid_std"].push_back(sd);
    h["exemplar_mean"].push_back(em);
    h["exemplar_std"].push_back(esd);
    h["mean_deviation_pct"].push_back(100.0 * (m - em) / std::max(1e-9, em));
    h["std_deviation_pct"].push_back(100.0 * (sd - esd) / std::max(1e-9, esd));
  }
  return h;
}

Solver parseSolver(const std::string& s) {
  if (s == "best") return Solver::Best;
  if (s == "average") return Solver::Average;
  fail("--solver must be best or average (got '{}')", s);
}

std::string toString(Solver s) { return s == Solver::Average ? "average" : "best"; }

std::vector<int> defaultIterations(int levels) {
  if (levels < 1) fail("--levels must be >= 1 (got {})", levels);
  const int finest[3] = {6, 4, 3};  // of the finest three levels, coarse first
  std::vector<int> it(static_cast<std::size_t>(levels), 3);
  for (int l = 0; l < levels && l < 3; ++l) it[levels - 1 - l] = finest[2 - l];
  for (int l = 1; l < levels; ++l) it[l] -= 1;  // a finer level's first step is its projection
  return it;
}

nlohmann::json toJson(const SynthOptions& o) {
  std::string axes;
  for (int a = 0; a < 3; ++a)
    if (o.axes[a]) axes += "xyz"[a];
  return {{"size", o.size},
          {"dims", o.dims},
          {"periodic", o.periodic},
          {"seed", o.seed},
          {"solver", toString(o.solver)},
          {"levels", o.levels},
          {"iterations", o.iterations},
          {"taps", o.taps},
          {"r", o.r},
          {"exemplar_size", o.exemplarSize},
          {"ann_levels", o.annLevels},
          {"axes", axes},
          {"axis_weights", o.axisWeights},
          {"histograms", o.histograms},
          {"band_transfer", o.bandTransfer},
          {"symmetric_footprint", o.symmetricFootprint},
          {"falloff", o.falloff},
          {"falloff_every_iteration", o.falloffEveryIteration}};
}

void useAverageSchedule(SynthOptions& o, int levels) {
  if (levels < 1) fail("--levels must be >= 1 (got {})", levels);
  o.solver = Solver::Average;
  o.levels = levels;
  o.iterations.assign(static_cast<std::size_t>(levels), 4);
  o.iterations[0] = 6;
  // Several levels: the finest ends with 4 flat-weight iterations after its 4 with the
  // falloff (engine/schedule.h), seamless with the symmetric footprint.
  if (levels > 1) o.iterations.back() = 8;
  o.symmetricFootprint = levels > 1;
  o.r = 0.3;
  o.annLevels = 0;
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
  return engine::Session(exemplars, options, guidance).run(progress);
}

SynthResult synthesize(const Exemplar& exemplar, const SynthOptions& options, const Guidance& guidance,
                       const Progress& progress) {
  return synthesize({&exemplar, &exemplar, &exemplar}, options, guidance, progress);
}

}  // namespace anatex::synth
