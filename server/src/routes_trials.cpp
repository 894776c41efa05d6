// POST /trials: a few trials someone waits for (the dashboard's replay and compare).
// They run on the simulation workers, ahead of the experiments' trials, never on the
// connection's thread; a request is bounded in compute (kMaxTrialBodySeconds), at most
// max_trial_requests run at once (503 beyond), and its trials stop as soon as its client
// goes away or the server stops.
#include "api.h"

#include <algorithm>
#include <cmath>

#include "herdlab/jobs/running/simulate.h"
#include "herdlab/jobs/spec/json_reader.h"
#include "responses.h"

namespace herdlab::server {

using nlohmann::json;

namespace {
constexpr std::size_t kMaxTrialBodies = 250;
constexpr double kMaxTrialDuration = 1500;

}  // namespace

Response Api::runTrials(const Call& c) {
  const json body = jobs::parseJsonDocument(c.request.body);
  if (body.is_discarded()) return errorResponse(400, "the body is not valid JSON");
  const jobs::SimulateRequest sim = jobs::parseSimulateRequest(body, pool_.controllerLookup(), 10);
  jobs::Problems problems;
  const double bodies = sim.shepherds + sim.active + sim.passive;
  if (sim.duration_s > kMaxTrialDuration)
    problems.push_back({"/duration", "must be at most 1500 s for a synchronous trial (use POST /experiments)"});
  if (bodies > kMaxTrialBodies) problems.push_back({"/shepherds", "at most 250 bodies in a synchronous trial"});
  const double cost = sim.trials * sim.duration_s * bodies;
  if (problems.empty() && cost > kMaxTrialBodySeconds)
    problems.push_back({"/trials", "trials x duration x bodies is " + jobs::thousands(cost) + " body-seconds; a synchronous request may have " +
                                       jobs::thousands(kMaxTrialBodySeconds) + " (fewer trials, a shorter duration or fewer bodies; or POST /experiments)"});
  if (problems.empty() && sim.trajectory_every > 0) {
    const int least = smallestEvery(sim.duration_s, sim.world.control_dt_s, static_cast<int>(bodies));
    if (sim.trajectory_every < least)
      problems.push_back({"/trajectory/every", "must be at least " + std::to_string(least) + " for " + std::to_string(static_cast<int>(bodies)) +
                                                   " bodies over " + std::to_string(static_cast<long>(sim.duration_s)) + " s: a trajectory has at most " +
                                                   jobs::thousands(kMaxTrajectoryPoints) + " body-frames"});
  }
  if (!problems.empty()) return errorResponse(400, "invalid trial", problems);

  std::vector<TrialResult> results;
  std::shared_ptr<void> slot;
  if (auto refused = runOnWorkers(c, sim.world, jobs::trialSetups(sim), results, slot)) return *refused;
  const jobs::SimulateResult out = jobs::summarize(sim, std::move(results));
  json j = out.summary;
  if (out.trajectory) j["trajectory"] = jobs::trajectoryToJson(*out.trajectory, sim.world);
  Response r = jsonResponse(200, j);
  r.hold = std::move(slot);
  return r;
}

std::shared_ptr<void> Api::heavySlot() {
  // at most max_trial_requests at once: the rest are told to come back
  struct Slot {
    std::atomic<int>& running;
    ~Slot() { --running; }
  };
  std::shared_ptr<Slot> slot(new Slot{trial_requests_running_});  // (one Slot: a copy would count down twice)
  if (++trial_requests_running_ > options_.max_trial_requests) {
    ++trial_requests_refused_;
    return nullptr;
  }
  return slot;
}

Response Api::heavyRefused() const {
  return unavailable(std::to_string(options_.max_trial_requests) +
                         " trial requests and comparisons are running, as many as this server runs at once; try again shortly",
                     1);
}

int smallestEvery(double duration_s, double control_dt_s, int bodies) {
  // a trial of `ticks` control steps records ceil(ticks / every) + 1 frames (simcore's runTrial)
  const long ticks = std::lround(duration_s / control_dt_s);
  const long frames = kMaxTrajectoryPoints / std::max(1, bodies);  // at most
  if (frames < 2) return 1000000;
  return static_cast<int>(std::clamp<long>((ticks + frames - 2) / (frames - 1), 1, 1000000));
}

std::optional<Response> Api::runOnWorkers(const Call& c, const WorldConfig& world, const std::vector<TrialSetup>& setups,
                                          std::vector<TrialResult>& out, std::shared_ptr<void>& held) {
  std::shared_ptr<void> slot = heavySlot();
  if (!slot) return heavyRefused();
  std::optional<std::vector<TrialResult>> results =
      pool_.runTrials(world, setups, [&] { return c.request.abandoned && c.request.abandoned(); });
  if (!results) {
    slot.reset();  // no longer running before it is counted as abandoned (a reader sees one, then the other)
    ++trial_requests_abandoned_;  // the trials have stopped; a client that left reads nothing
    return unavailable("the trials were stopped: the server is stopping", 1);
  }
  ++trial_requests_done_;
  out = std::move(*results);
  held = std::move(slot);
  return std::nullopt;
}

}  // namespace herdlab::server
