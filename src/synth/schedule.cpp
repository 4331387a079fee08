#include "anatex/synth/engine/schedule.h"

#include <cmath>

#include "anatex/core/error.h"
#include "anatex/core/system.h"
#include "anatex/synth/engine/histogram.h"
#include "anatex/synth/engine/level.h"
#include "anatex/synth/engine/search.h"

namespace anatex::synth::engine {

int kStartFalloffIterations(Solver solver, int level) {
  if (solver == Solver::Average) return level == 0 ? 6 : 4;
  return level == 0 ? 3 : 0;
}

std::vector<LevelPlan> schedule(const SynthOptions& o, const Guidance& g) {
  o.validate();
  const bool framed = g.frames || g.projectedDirection;
  std::vector<LevelPlan> plan(o.levels);
  for (int l = 0; l < o.levels; ++l) {
    LevelPlan& P = plan[l];
    P.ann = l < o.annLevels;
    const int K = o.iterations[l], keyOffset = l > 0 ? 1 : 0;
    auto band = [&](int iteration) { return o.bandTransfer && (l > 0 || iteration + 2 == K); };
    if (l > 0) {
      StepPlan proj;
      proj.key = 0;
      proj.iteration = -1;
      proj.solve.falloff = o.falloff;
      proj.bandTransfer = band(-1);
      P.steps.push_back(proj);
    }
    const int startIts = kStartFalloffIterations(o.solver, l);
    for (int it = 0; it < K; ++it) {
      StepPlan s;
      s.key = it + keyOffset;
      s.iteration = it;
      s.solve.falloff = (o.falloffEveryIteration || it < startIts) ? o.falloff : 0.0;
      s.solve.axisBlend = l == o.levels - 1 && it + 1 >= K && o.solver == Solver::Best && !framed;
      s.bandTransfer = band(it);
      P.steps.push_back(s);
    }
    P.finalKey = K + keyOffset;
  }
  return plan;
}

Session::Session(const std::array<const Exemplar*, 3>& exemplars, const SynthOptions& options,
                 const Guidance& guidance)
    : exemplars_(exemplars), o_(options), g_(guidance), plan_(schedule(o_, g_)) {}

Session::Session(const std::array<const Exemplar*, 3>& exemplars, const SynthOptions& options,
                 const Guidance& guidance, std::vector<LevelPlan> plan)
    : Session(exemplars, options, guidance) {
  if (plan.size() != plan_.size()) fail("synthesis plan: {} levels, the options have {}", plan.size(), plan_.size());
  for (std::size_t l = 0; l < plan.size(); ++l)
    if (plan[l].steps.size() != plan_[l].steps.size())
      fail("synthesis plan: level {} has {} steps, the options give it {}", l, plan[l].steps.size(),
           plan_[l].steps.size());
  plan_ = std::move(plan);
}

void Session::checkGuidance(const ExemplarSet& ex) const {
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
      if (ex.of(a) >= 0 && !ex.hasTransition(ex.of(a)))
        fail("a transition value volume needs a transition image on every exemplar (axis {})", "xyz"[a]);
  }
}

SynthResult Session::run(const Progress& progress) {
  SynthResult result;
  Stopwatch esw;
  const ExemplarSet ex(exemplars_, o_, progress);
  for (int a = 0; a < 3; ++a)
    if (ex.of(a) >= 0) result.pcaDims[a] = ex.forAxis(a, o_.levels - 1).pca.dims();
  result.exemplarSize = ex.finestSize();
  result.stages["exemplars"] = esw.seconds();
  checkGuidance(ex);
  const std::vector<LevelPlan>& plan = plan_;
  const int L = o_.levels;
  int totalIt = 0, doneIt = 0;
  for (const LevelPlan& P : plan) totalIt += static_cast<int>(P.steps.size());
  BandTransfer bands;
  Level coarse;
  Level S;
  // One step: a search, the histogram factors, the optimisation and the histogram
  // passes. Returns the energy record of the search, i.e. of the solid entering the step.
  auto step = [&](const StepPlan& sp, bool ann) {
    Stopwatch isw;
    search(S, sp.key, ann);
    const double tSearch = isw.seconds();
    IterationRecord rec = energyOfMatches(S, sp.iteration);
    HistogramFactors factors;
    if (o_.histograms) factors = histogramFactors(S);
    const double tHist = isw.seconds();
    solve(S, o_.histograms ? &factors : nullptr, sp.solve);
    const double tOpt = isw.seconds();
    if (sp.bandTransfer) bands.apply(S);
    if (o_.histograms) histogramTransfer(S);
    rec.seconds = isw.seconds();
    rec.searchSeconds = tSearch;
    rec.optimiseSeconds = tOpt - tHist;
    rec.histogramSeconds = (tHist - tSearch) + (rec.seconds - tOpt);
    ++doneIt;
    progress.update("synthesis", double(doneIt) / totalIt);
    return rec;
  };
  for (int level = 0; level < L; ++level) {
    Stopwatch lsw;
    const LevelPlan& P = plan[level];
    S = makeLevel(o_, g_, ex, level);
    LevelRecord lr;
    std::size_t first = 0;  // P.steps' first iteration (after the projection)
    if (level == 0) {
      randomMatches(S);
    } else {
      Stopwatch usw;
      upsampleValues(S, coarse);
      upsampleMatches(S, coarse);
      if (o_.bandTransfer) bands.apply(S);
      if (o_.histograms) histogramTransfer(S);
      const IterationRecord interpolated = step(P.steps[0], P.ann);
      lr.interpolatedEnergy = interpolated.energy;
      lr.interpolatedNormalised = interpolated.normalisedEnergy;
      lr.upsampleSeconds = usw.seconds();
      first = 1;
    }
    for (std::size_t i = first; i < P.steps.size(); ++i) result.iterations.push_back(step(P.steps[i], P.ann));
    // A search on the level's output: its energy (record K), the matches that seed the
    // next level's k-coherence search, and for the last level the final figures.
    {
      Stopwatch isw;
      search(S, P.finalKey, P.ann);
      IterationRecord rec = energyOfMatches(S, o_.iterations[level]);
      rec.seconds = isw.seconds();
      rec.searchSeconds = isw.seconds();
      result.iterations.push_back(rec);
    }
    lr.level = level;
    lr.size = S.d[0];
    lr.iterations = o_.iterations[level];
    const int a0 = o_.axes[2] ? 2 : (o_.axes[1] ? 1 : 0);
    lr.exemplarSize = {S.exemplar(a0).image.width, S.exemplar(a0).image.height};
    double own = 0;
    int na = 0;
    for (int a = 0; a < 3; ++a)
      if (ex.of(a) >= 0) own += ex.own(ex.of(a), level), ++na;
    lr.exemplarOwn = na ? own / na : 0;
    const IterationRecord& firstRec = result.iterations[result.iterations.size() - 1 - o_.iterations[level]];
    const IterationRecord& last = result.iterations.back();
    lr.entryEnergy = firstRec.energy;
    lr.entryNormalised = firstRec.normalisedEnergy;
    lr.finalEnergy = last.energy;
    lr.finalNormalised = last.normalisedEnergy;
    result.levels.push_back(lr);
    result.stages[fmt::format("level{}", level)] = lsw.seconds();
    if (level + 1 < L) coarse = std::move(S);
  }
  computeCoverage(S, result.coverage, result.maxUse);  // on the last level's final search
  // Output.
  Grid grid;
  grid.size = S.d;
  result.channels = ex.outputChannels();
  const int C = S.C, cc = ex.colourChannels();  // cc 1 with channels 3: gray exemplars saved as RGB
  const std::size_t V = S.voxelCount();
  auto outside = [&](std::size_t v) { return g_.mask && !g_.mask->data[v]; };
  auto q8 = [](float x) { return static_cast<std::uint8_t>(std::clamp(std::lround(x), 0L, 255L)); };
  if (result.channels == 1) {
    result.gray = Volume<std::uint8_t>(grid);
    for (std::size_t v = 0; v < V; ++v) result.gray.data[v] = outside(v) ? 0 : q8(S.val[v * C]);
  } else {
    result.rgb = Volume<RGB8>(grid);
    for (std::size_t v = 0; v < V; ++v)
      for (int ch = 0; ch < 3; ++ch) result.rgb.data[v][ch] = outside(v) ? 0 : q8(S.val[v * C + (cc == 3 ? ch : 0)]);
  }
  return result;
}

}  // namespace anatex::synth::engine
