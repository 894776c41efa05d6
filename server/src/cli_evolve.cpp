#include "cli_evolve.h"

#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "cli_common.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/running/pool.h"
#include "herdlab/jobs/spec/spec.h"
#include "herdlab/jobs/storage/storage.h"
#include "herdlab/simcore/trial.h"
#include "progress.h"

namespace herdlab::cli {
namespace {

struct EvolveFlags {
  std::optional<std::string> scenario;
  std::optional<int> active, passive;
  int shepherds = 3, generations = 500, population = 20, trials = 20, runs = 30, post_evaluations = 100;
  std::string selection = "best-ever";
  int reevaluate_top = 10, reevaluate_trials = 20, evaluate_every = 0, evaluate_trials = 20;
  int threads = 2;
  double sigma0 = 0.72, duration = 600;
  std::uint64_t seed = 1;
  std::optional<double> init_side;
  std::string csv, out;
};

const FlagMap kEvolveFlags = {
    {"/params/scenario", "--scenario"},     {"/params/active", "--active"},
    {"/params/passive", "--passive"},       {"/params/shepherds", "--shepherds"},
    {"/params/generations", "--generations"}, {"/params/population", "--population"},
    {"/params/sigma0", "--sigma0"},         {"/params/trials", "--trials"},
    {"/params/duration", "--duration"},     {"/params/runs", "--runs"},
    {"/params/post_evaluations", "--post-evaluations"}, {"/params/selection", "--selection"},
    {"/params/reevaluate_top", "--reevaluate-top"}, {"/params/reevaluate_trials", "--reevaluate-trials"},
    {"/params/evaluate_every", "--evaluate-every"}, {"/params/evaluate_trials", "--evaluate-trials"},
    {"/world/init_region", "--init-side"},
};

std::string sci(double x) {
  std::ostringstream o;
  o << std::setprecision(4) << x;
  return o.str();
}

nlohmann::json specOf(const EvolveFlags& f) {
  nlohmann::json params = {
      {"shepherds", f.shepherds}, {"generations", f.generations}, {"population", f.population},
      {"sigma0", f.sigma0},       {"trials", f.trials},           {"duration", f.duration},
      {"runs", f.runs},           {"post_evaluations", f.post_evaluations},
      {"selection", f.selection}, {"reevaluate_top", f.reevaluate_top},
      {"reevaluate_trials", f.reevaluate_trials}, {"evaluate_every", f.evaluate_every},
      {"evaluate_trials", f.evaluate_trials},
  };
  if (f.scenario) params["scenario"] = *f.scenario;
  if (f.active) params["active"] = *f.active;
  if (f.passive) params["passive"] = *f.passive;
  if (f.active && !f.passive) params["passive"] = 0;
  if (f.passive && !f.active) params["active"] = 0;
  nlohmann::json spec = {{"kind", "evolution"}, {"name", "herdlab evolve"}, {"seed", f.seed}, {"params", params}};
  if (f.init_side) spec["world"]["init_region"]["side"] = *f.init_side;
  return spec;
}

// One line per generation (and the rating of the mean, when there is one).
std::string generationNote(const nlohmann::json& g, int runs, int generations) {
  std::string s = "run " + std::to_string(g["run"].get<int>() + 1) + "/" + std::to_string(runs) + " gen " +
                  std::to_string(g["generation"].get<int>()) + "/" + std::to_string(generations) + ": best " +
                  sci(g["best"].get<double>()) + " mean " + sci(g["mean"].get<double>()) + " sigma " +
                  sci(g["sigma"].get<double>());
  if (const nlohmann::json& m = g["mean_evaluation"]; m.is_object())
    s += "; the mean on " + std::to_string(m["trials"].get<int>()) + " fresh trials: F " +
         sci(m["mean_fitness"].get<double>()) + ", success " + sci(m["mean_success"].get<double>());
  return s;
}

// herdlab evolve is herdlab run of an evolution spec on a database in memory: the same
// engine (the pool's), the same results JSON and generations.csv.
int runEvolve(const EvolveFlags& f) {
  const nlohmann::json spec_json = specOf(f);
  jobs::Problems problems;
  if (f.threads < 1 || f.threads > 1024) problems.push_back({"--threads", "must be an integer in [1, 1024]"});
  std::optional<jobs::ExperimentSpec> spec;
  try {
    spec = jobs::parseSpec(spec_json, {});
  } catch (const jobs::ValidationError& e) {
    problems.insert(problems.end(), e.problems().begin(), e.problems().end());
  }
  if (!problems.empty()) {
    printProblems("evolve", problems, kEvolveFlags);
    return kExitUsage;
  }
  std::ofstream csv;
  if (!f.csv.empty()) {
    csv.open(f.csv, std::ios::binary);
    if (!csv) {
      std::cerr << "herdlab evolve: --csv: cannot write " << f.csv << "\n";
      return kExitFailure;
    }
  }

  const jobs::EvolutionConfig& c = spec->evolution->config;
  jobs::Storage storage(":memory:");
  long id = 0;
  {
    Progress progress("evolve", c.totalTrials());
    jobs::PoolOptions options;
    options.workers = f.threads;
    options.run_trial = [&](int, const WorldConfig& world, const TrialSetup& setup, const StopPredicate& stop) {
      TrialResult r = runTrial(world, setup, stop);
      progress.tick();
      return r;
    };
    jobs::Pool pool(storage, options);
    const int token = pool.subscribe([&](const jobs::Event& e) {
      if (e.type == jobs::Event::Type::kProgress) progress.committed(e.done);
      if (e.type != jobs::Event::Type::kGeneration) return;
      progress.note(generationNote(e.data, c.runs, c.generations));
      progress.line();
    });
    id = pool.submit(spec_json);
    const jobs::Status status = pool.wait(id);
    pool.unsubscribe(token);
    progress.line();
    if (status != jobs::Status::kDone) {
      std::cerr << "herdlab evolve: " << storage.experiment(id)->error << "\n";
      return kExitFailure;
    }
  }
  const jobs::ExperimentRow row = *storage.experiment(id);
  nlohmann::json out = jobs::resultsToJson(storage, row);
  for (const nlohmann::json& r : out["runs"])
    std::cerr << "herdlab evolve: run " << r["run"].get<int>() + 1 << ": chose " << r["chosen"]["method"].get<std::string>()
              << ", post-evaluated F " << sci(r["post_evaluation"]["mean_fitness"].get<double>()) << ", success "
              << sci(r["post_evaluation"]["mean_success"].get<double>()) << "\n";
  if (csv.is_open()) {
    jobs::writeGenerationsCsv(storage, row, csv);
    if (!csv.flush()) {
      std::cerr << "herdlab evolve: --csv: write failed\n";
      return kExitFailure;
    }
  }
  if (!f.out.empty()) {
    std::ofstream o(f.out, std::ios::binary);
    o << out.dump(2) << "\n";
    if (!o) {
      std::cerr << "herdlab evolve: --out: cannot write " << f.out << "\n";
      return kExitFailure;
    }
  }
  std::cout << out.dump(2) << "\n";
  return kExitOk;
}

}  // namespace

std::function<int()> addEvolveCommand(CLI::App& app) {
  auto f = std::make_shared<EvolveFlags>();
  CLI::App* cmd = app.add_subcommand("evolve", "Evolve controllers with CMA-ES (docs/model.md §6) and print the study as JSON");
  cmd->add_option("--scenario", f->scenario, "active | passive | combined (10 elements; default combined)");
  cmd->add_option("--active", f->active, "Active elements (instead of --scenario)");
  cmd->add_option("--passive", f->passive, "Passive elements (instead of --scenario)");
  cmd->add_option("--shepherds", f->shepherds, "Shepherds m")->capture_default_str();
  cmd->add_option("--generations", f->generations, "Generations per run")->capture_default_str();
  cmd->add_option("--population", f->population, "CMA-ES lambda")->capture_default_str();
  cmd->add_option("--sigma0", f->sigma0, "Initial step size (genotype space, mean 0)")->capture_default_str();
  cmd->add_option("--trials", f->trials, "Trials per candidate evaluation")->capture_default_str();
  cmd->add_option("--duration", f->duration, "Simulated seconds per trial")->capture_default_str();
  cmd->add_option("--runs", f->runs, "Independent runs")->capture_default_str();
  cmd->add_option("--post-evaluations", f->post_evaluations, "Fresh trials for each run's choice")->capture_default_str();
  cmd->add_option("--selection", f->selection,
                  "Each run's choice: best-ever (its best-rated candidate), mean (the final distribution mean), "
                  "reevaluate (its --reevaluate-top best re-rated on --reevaluate-trials fresh trials)")
      ->capture_default_str();
  cmd->add_option("--reevaluate-top", f->reevaluate_top, "selection reevaluate: how many candidates")->capture_default_str();
  cmd->add_option("--reevaluate-trials", f->reevaluate_trials, "selection reevaluate: fresh trials each")->capture_default_str();
  cmd->add_option("--evaluate-every", f->evaluate_every,
                  "Rate the distribution mean every K generations on --evaluate-trials fresh trials (0: never)")
      ->capture_default_str();
  cmd->add_option("--evaluate-trials", f->evaluate_trials, "Fresh trials per rating of the mean")->capture_default_str();
  cmd->add_option("--seed", f->seed, "Seed")->check(wholeNumber(0))->capture_default_str();
  cmd->add_option("--threads", f->threads, "Worker threads (same result for any count)")->capture_default_str();
  cmd->add_option("--init-side", f->init_side, "Side of the square initialisation region in cm (default 300)");
  cmd->add_option("--csv", f->csv, "Write generations.csv (one row per generation) to this file");
  cmd->add_option("--out", f->out, "Write the JSON results (as herdlab run's) to this file (they are also printed)");
  return [f] { return runEvolve(*f); };
}

}  // namespace herdlab::cli
