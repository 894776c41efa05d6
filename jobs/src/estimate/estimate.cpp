#include "herdlab/jobs/estimate/estimate.h"

#include <algorithm>
#include <cmath>

#include "herdlab/jobs/spec/spec.h"

namespace herdlab::jobs {

TrialShape sweepTrialShape(int shepherds, int active, int passive, double duration_s, const Controller& controller,
                           const WorldConfig& world) {
  return {shepherds, active, passive, duration_s, false, costProfileOf(controller), world};
}

double herdingGenerations(int trials_per_rating, double active_share) {
  const double k = std::max(1, trials_per_rating);
  const double scenario = 1 + 2 * std::max(0.0, active_share - 0.5) + 0.8 * std::max(0.0, 0.5 - active_share);
  return 17 * std::pow(20 / k, 0.4) * scenario;
}

Estimate estimate(const ExperimentSpec& spec, int workers, const CostModel& model) {
  Estimate e;
  e.workers = std::max(1, workers);
  e.trials = spec.totalTrials();
  e.simulated_s = spec.simulatedSeconds();
  e.correction = model.correction().factor;
  e.correction_from = model.correction().experiments;
  const double speed = e.workers == 1 ? 1.0 : model.calibration().two_worker_efficiency * e.workers;
  double wall = 0;
  if (spec.evolution) {
    const EvolutionConfig& c = spec.evolution->config;
    const TrialShape candidate{c.shepherds, c.active, c.passive, c.duration_s, true, CostProfile::kAP, c.world};
    const TrialShape herding{c.shepherds, c.active, c.passive, c.duration_s, false, CostProfile::kAP, c.world};
    const double first = model.trialSeconds(candidate), herds = model.trialSeconds(herding);
    // a batch of trials ends when its last trial does: never sooner than one trial
    auto batch = [&](long trials, double trial) { return std::max(trial, static_cast<double>(trials) * trial / speed); };
    const double learnt = herdingGenerations(c.trials, static_cast<double>(c.active) / std::max(1, c.active + c.passive));
    const long per_generation = static_cast<long>(c.population) * c.trials;
    // a trial's cost after `generations` generations: a share of them herds
    auto trialAfter = [&](double generations) {
      const double h = std::min(1.0, generations / learnt);
      return h * herds + (1 - h) * first;
    };
    double run = 0;
    for (int g = 1; g <= c.generations; ++g) {
      // generation g is costed at its middle
      const double trial = trialAfter(g - 0.5);
      run += batch(per_generation, trial);
      if (c.evaluatesMeanAfter(g)) run += batch(c.evaluate_trials, trial);
    }
    // the chosen candidates herd as much as the run had learnt to by its end
    const double chosen = trialAfter(c.generations);
    if (c.reevaluationTrials() > 0) run += batch(c.reevaluationTrials(), chosen);
    if (c.post_evaluations > 0) run += batch(c.post_evaluations, chosen);
    wall = c.runs * run;
  } else {
    for (const Cell& cell : spec.cells)
      wall += spec.trials * model.trialSeconds(
                                sweepTrialShape(cell.shepherds, cell.active, cell.passive, spec.duration_s, cell.controller.values, cell.world));
    wall /= speed;
  }
  e.wall_s = wall;
  return e;
}

}  // namespace herdlab::jobs
