#include "herdlab/jobs/evolution/evolution_json.h"

#include "herdlab/jobs/json_values.h"

#include <cmath>

#include "herdlab/jobs/spec/controllers.h"
#include "herdlab/jobs/spec/json_reader.h"
#include "herdlab/jobs/spec/scenario.h"
#include "herdlab/jobs/spec/world_json.h"

namespace herdlab::jobs {

using nlohmann::json;

json postEvaluationToJson(const PostEvaluation& p) {
  const CellStats& s = p.stats;
  return {
      {"trials", p.trials},
      {"mean_fitness", s.mean_fitness},
      {"fitness_ci95", {p.fitness_low, p.fitness_high}},
      {"mean_success", s.mean_success},
      {"success_ci95", {p.success_low, p.success_high}},
      {"std_success", s.std_success},
      {"completed", s.completed},
      {"median_completion_time", orNull(s.completion_median)},
  };
}

namespace {

json ratedToJson(const RatedCandidate& c) {
  return {{"generation", c.generation}, {"candidate", c.candidate}, {"rating", c.fitness}};
}

json choiceToJson(const RunChoice& c) {
  json j = {{"method", selectionName(c.method)},
            {"values", controllerFromGenotype(c.genotype)},
            {"genotype", c.genotype}};
  j["candidate"] = c.candidate ? ratedToJson(*c.candidate) : json(nullptr);
  if (c.method == Selection::kReevaluate) {
    json re = json::array();
    for (const Reevaluated& r : c.reevaluated) {
      json e = ratedToJson(r.candidate);
      e["mean_fitness"] = r.mean_fitness;
      e["mean_success"] = r.mean_success;
      re.push_back(std::move(e));
    }
    j["reevaluated"] = std::move(re);
  }
  return j;
}

}  // namespace

json runOutcomeToJson(const RunOutcome& r) {
  return {
      {"run", r.run},
      {"generations", r.generations},
      {"stop_reason", stopReasonName(r.stop)},
      {"best", {{"values", r.best}, {"genotype", r.best_genotype}, {"fitness", r.best_fitness}}},
      {"chosen", choiceToJson(r.choice)},
      {"post_evaluation", postEvaluationToJson(r.post)},
  };
}

Controller chosenController(const json& run) {
  // runs stored before selection existed chose their best
  const auto it = run.find("chosen");
  return (it != run.end() ? it->at("values") : run.at("best").at("values")).get<Controller>();
}

std::vector<RunOutcome> storedOutcomes(const std::vector<json>& runs) {
  std::vector<RunOutcome> outcomes;
  for (const json& r : runs) {
    RunOutcome o;
    o.run = r.at("run").get<int>();
    o.best_fitness = r.at("best").at("fitness").get<double>();
    o.post.trials = r.at("post_evaluation").at("trials").get<int>();
    o.post.stats.mean_fitness = r.at("post_evaluation").at("mean_fitness").get<double>();
    o.best = chosenController(r);
    outcomes.push_back(o);
  }
  return outcomes;
}

json ratedCandidatesToJson(const std::vector<RatedCandidate>& top) {
  json out = json::array();
  for (const RatedCandidate& c : top) {
    json e = ratedToJson(c);
    e["genotype"] = c.genotype;
    out.push_back(std::move(e));
  }
  return out;
}

std::vector<RatedCandidate> ratedCandidatesFromJson(const json& j) {
  std::vector<RatedCandidate> out;
  if (!j.is_array()) return out;
  for (const json& e : j)
    out.push_back({e.at("generation").get<int>(), e.at("candidate").get<int>(), e.at("rating").get<double>(),
                   e.at("genotype").get<Genotype>()});
  return out;
}

}  // namespace herdlab::jobs
