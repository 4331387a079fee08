#pragma once
// The schedule of the synthesis engine (synth/synth.h): what each step of each pyramid
// level does, and the Session that runs the passes in that order.
//
// Per level l (0 the coarsest), Kopf et al. 2007 section 3.2:
//  * start: level 0 from random exemplar pixels and random matches; a finer level from the
//    coarser solid interpolated trilinearly and its matches upsampled coherently
//    (engine/level.h), then the band transfer (when on) and the CDF transfer, then the
//    projection: one step (below) keyed 0 on the interpolated solid;
//  * SynthOptions::iterations[l] steps, each a search (search.h), the histogram factors
//    (histogram.h, when SynthOptions::histograms), the optimisation (solve.h), the band
//    transfer (when on: every step of a finer level, the second-to-last iteration of
//    level 0, whose structure has formed by then and which the last one fits) and the
//    CDF transfer (when SynthOptions::histograms);
//  * a final search on the level's output: its energy record, and the matches the next
//    level upsamples.
// The search is ANN on levels l < SynthOptions::annLevels, k-coherence above.
// Falloff (SynthOptions::falloff): the projection, and the first
// kStartFalloffIterations(solver, l) iterations (3 of level 0 and none of the finer ones
// for Solver::Best; 6 of level 0 and 4 of the finer ones for Solver::Average, which with
// the average schedule's 8 iterations leaves the finest level 4 flat ones), or every step
// with SynthOptions::falloffEveryIteration. Those steps assemble a level's structure from
// noise or blur; with flat weights one low-distance window wins its whole footprint and
// leaves axis-aligned blocks, while flat weights later copy coherent patches.
// The repeats' blend (solve.h): the finest level's last iteration, Solver::Best,
// axis-aligned neighbourhoods only.
#include <vector>

#include "anatex/synth/engine/exemplar_set.h"
#include "anatex/synth/engine/solve.h"
#include "anatex/synth/synth.h"

namespace anatex::synth::engine {

// The iterations of level `level` (after the projection) that use the falloff.
int kStartFalloffIterations(Solver solver, int level);

struct StepPlan {
  int key = 0;         // keys the search's random candidates
  int iteration = 0;   // -1: the projection
  SolveStep solve;
  bool bandTransfer = false;
};

struct LevelPlan {
  bool ann = false;              // the level's searches are ANN
  std::vector<StepPlan> steps;   // a finer level's projection first, then its iterations
  int finalKey = 0;              // the final search's key
};

// The plan of every level; throws as options.validate().
std::vector<LevelPlan> schedule(const SynthOptions& options, const Guidance& guidance);

// One synthesis: the options and guidance checked, then run() builds the exemplar set and
// runs the schedule (progress "exemplars", then "synthesis" per step; returning false from
// the progress callback throws anatex::Cancelled).
class Session {
 public:
  Session(const std::array<const Exemplar*, 3>& exemplars, const SynthOptions& options, const Guidance& guidance);
  // With a plan of its own (schedule() with steps changed, for an ablation): one
  // LevelPlan per level, each with the steps schedule() gives it (checked).
  Session(const std::array<const Exemplar*, 3>& exemplars, const SynthOptions& options, const Guidance& guidance,
          std::vector<LevelPlan> plan);
  SynthResult run(const Progress& progress = {});

 private:
  void checkGuidance(const ExemplarSet& ex) const;
  std::array<const Exemplar*, 3> exemplars_;
  SynthOptions o_;
  const Guidance& g_;
  std::vector<LevelPlan> plan_;
};

}  // namespace anatex::synth::engine
