#include "cli_evolve.h"

#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "cli_common.h"
#include "herdlab/jobs/evolution/evolution_json.h"
#include "progress.h"

namespace herdlab::cli {
namespace {

struct EvolveFlags {
  std::optional<std::string> scenario;
  std::optional<int> active, passive;
  int shepherds = 3, generations = 500, population = 20, trials = 20, runs = 30, post_evaluations = 100;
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
    {"/params/post_evaluations", "--post-evaluations"}, {"/world/init_region", "--init-side"},
};

std::string sci(double x) {
  std::ostringstream o;
  o << std::setprecision(4) << x;
  return o.str();
}

int runEvolve(const EvolveFlags& f) {
  nlohmann::json params = {
      {"shepherds", f.shepherds}, {"generations", f.generations}, {"population", f.population},
      {"sigma0", f.sigma0},       {"trials", f.trials},           {"duration", f.duration},
      {"runs", f.runs},           {"post_evaluations", f.post_evaluations},
  };
  if (f.scenario) params["scenario"] = *f.scenario;
  if (f.active) params["active"] = *f.active;
  if (f.passive) params["passive"] = *f.passive;
  if (f.active && !f.passive) params["passive"] = 0;
  if (f.passive && !f.active) params["active"] = 0;

  jobs::Problems problems;
  if (f.threads < 1 || f.threads > 1024) problems.push_back({"--threads", "must be an integer in [1, 1024]"});
  std::optional<jobs::EvolutionSpec> spec;
  try {
    nlohmann::json world = nlohmann::json::object();
    if (f.init_side) world["init_region"]["side"] = *f.init_side;
    spec = jobs::parseEvolutionParams(params, &world, f.seed);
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
    jobs::writeGenerationCsvHeader(csv);
  }

  const jobs::EvolutionStudy study(spec->config);
  const jobs::EvolutionConfig& c = study.config();
  jobs::EvolutionResult result;
  {
    Progress progress("evolve", c.totalTrials());
    auto on_generation = [&](const jobs::GenerationReport& g) {
      if (csv.is_open()) jobs::writeGenerationCsvRow(csv, g);
      progress.note("run " + std::to_string(g.run + 1) + "/" + std::to_string(c.runs) + " gen " +
                    std::to_string(g.generation) + "/" + std::to_string(c.generations) + ": best " + sci(g.best) +
                    " mean " + sci(g.mean) + " sigma " + sci(g.sigma));
      progress.line();
    };
    auto on_run = [&](const jobs::RunOutcome& r) {
      progress.note("run " + std::to_string(r.run + 1) + " done: post-evaluated F " + sci(r.post.stats.mean_fitness) +
                    ", success " + sci(r.post.stats.mean_success));
      progress.line();
    };
    result = study.run(f.threads, on_generation, on_run, [&] { progress.tick(); });
  }
  const nlohmann::json out = jobs::evolutionResultToJson(*spec, result);
  if (!f.out.empty()) {
    std::ofstream o(f.out, std::ios::binary);
    o << out.dump(2) << "\n";
    if (!o) {
      std::cerr << "herdlab evolve: --out: cannot write " << f.out << "\n";
      return kExitFailure;
    }
  }
  if (csv.is_open() && !csv.flush()) {
    std::cerr << "herdlab evolve: --csv: write failed\n";
    return kExitFailure;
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
  cmd->add_option("--post-evaluations", f->post_evaluations, "Fresh trials for each run's best")->capture_default_str();
  cmd->add_option("--seed", f->seed, "Seed")->check(CLI::NonNegativeNumber)->capture_default_str();
  cmd->add_option("--threads", f->threads, "Worker threads (same result for any count)")->capture_default_str();
  cmd->add_option("--init-side", f->init_side, "Side of the square initialisation region in cm (default 300)");
  cmd->add_option("--csv", f->csv, "Write one row per generation to this CSV file");
  cmd->add_option("--out", f->out, "Write the JSON result to this file (it is also printed)");
  return [f] { return runEvolve(*f); };
}

}  // namespace herdlab::cli
