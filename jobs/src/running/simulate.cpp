#include "herdlab/jobs/json_values.h"
#include "herdlab/jobs/running/simulate.h"

#include <cmath>

#include "herdlab/jobs/spec/json_reader.h"
#include "herdlab/jobs/running/parallel.h"
#include "herdlab/jobs/stats/stats.h"
#include "herdlab/jobs/spec/world_json.h"
#include "herdlab/simcore/rng.h"

namespace herdlab::jobs {

using nlohmann::json;
namespace {

double round2(double x) { return std::round(x * 100.0) / 100.0; }
double round4(double x) { return std::round(x * 10000.0) / 10000.0; }

}  // namespace

SimulateRequest parseSimulateRequest(const json& request, const ControllerLookup& lookup, int max_trials) {
  SimulateRequest r;
  r.controller = ControllerRef{"A+P", *findPreset("A+P")};
  Problems problems;
  {
    ObjectReader top(request, "", problems);
    if (const json* c = top.field("controller"))
      if (auto ref = resolveController(*c, "/controller", problems, lookup)) r.controller = *ref;
    top.integer("shepherds", r.shepherds, 1, 10000);
    top.integer("active", r.active, 0, 10000);
    top.integer("passive", r.passive, 0, 10000);
    top.number("duration", r.duration_s);
    top.uint64("seed", r.seed);
    top.integer("trials", r.trials, 1, max_trials);
    if (const json* w = top.field("world")) applyWorldJson(*w, r.world, "/world", problems);
    top.object("trajectory", [&](ObjectReader& t) { t.integer("every", r.trajectory_every, 1, 1000000); });
    top.finish();
  }
  validateWorld(r.world, "/world", problems);
  const TrialSetup setup{.shepherds = r.shepherds, .active = r.active, .passive = r.passive,
                         .duration_s = r.duration_s, .controller = r.controller.values};
  for (const FieldError& e : setup.validate(r.world)) problems.push_back({"/" + e.field, e.problem});
  if (!problems.empty()) throw ValidationError(std::move(problems));
  return r;
}

std::vector<TrialSetup> trialSetups(const SimulateRequest& req) {
  std::vector<TrialSetup> setups;
  for (int i = 0; i < req.trials; ++i)
    setups.push_back({.shepherds = req.shepherds, .active = req.active, .passive = req.passive,
                      .duration_s = req.duration_s, .controller = req.controller.values,
                      .seed = trialSeed(req.seed, 0, static_cast<std::uint64_t>(i)),
                      .trajectory_every = i == 0 ? req.trajectory_every : 0});
  return setups;
}

SimulateResult simulate(const SimulateRequest& req, int threads) {
  const std::vector<TrialSetup> setups = trialSetups(req);
  std::vector<TrialResult> results(setups.size());
  parallelFor(req.trials, threads, [&](int i) { results[i] = runTrial(req.world, setups[i]); });
  return summarize(req, std::move(results));
}

SimulateResult summarize(const SimulateRequest& req, std::vector<TrialResult> results) {
  SimulateResult out;
  json& s = out.summary;
  s["setup"] = {
      {"controller", controllerToJson(req.controller)},
      {"shepherds", req.shepherds},
      {"active", req.active},
      {"passive", req.passive},
      {"duration", req.duration_s},
      {"seed", req.seed},
      {"trials", req.trials},
      {"world", worldToJson(req.world)},
  };
  std::vector<double> success, fitness;
  std::vector<std::optional<double>> completion;
  json trials = json::array();
  for (int i = 0; i < req.trials; ++i) {
    const TrialResult& t = results[i];
    json row = {{"index", i}, {"seed", t.seed}, {"success", t.metrics.success}, {"fitness", t.metrics.fitness}};
    row["completion_time"] = orNull(t.metrics.completion_time);
    if (!t.warning.empty()) row["warning"] = t.warning;
    trials.push_back(std::move(row));
    success.push_back(t.metrics.success);
    fitness.push_back(t.metrics.fitness);
    completion.push_back(t.metrics.completion_time);
  }
  const CellStats st = cellStats(success, completion, fitness);
  s["trials"] = std::move(trials);
  s["mean_success"] = st.mean_success;
  s["std_success"] = st.std_success;
  s["completed"] = st.completed;
  s["median_completion_time"] = orNull(st.completion_median);
  s["mean_fitness"] = st.mean_fitness;
  if (!results.empty() && results[0].trajectory) out.trajectory = std::move(results[0].trajectory);
  return out;
}

json trajectoryToJson(const Trajectory& t, const WorldConfig& world) {
  json kinds = json::array();
  for (BodyKind k : t.kinds) kinds.push_back(bodyKindName(k));
  json frames = json::array();
  for (const Frame& f : t.frames) {
    json poses = json::array();
    for (std::size_t i = 0; i + 2 < f.poses.size(); i += 3)
      poses.push_back({round2(f.poses[i]), round2(f.poses[i + 1]), round4(f.poses[i + 2])});
    frames.push_back({{"t", round4(f.t_s)}, {"poses", std::move(poses)}, {"readings", f.readings}});
  }
  return {
      {"every", t.every},
      {"dt", world.control_dt_s * t.every},
      {"sensor_half_angle", world.sensor_half_angle_deg},
      {"radius", world.body.radius_cm},
      {"goal", {{"x", world.goal.x_cm}, {"y", world.goal.y_cm}, {"radius", world.goal.radius_cm}}},
      {"goal_region_radius", world.goal_region_radius_cm},
      {"sensor_half_angle", world.sensor_half_angle_deg},
      {"kinds", std::move(kinds)},
      {"frames", std::move(frames)},
  };
}

}  // namespace herdlab::jobs
