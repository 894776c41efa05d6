// The REST API as a pure handler: a parsed request in, a response out (Beast's
// http_server_async handle_request). The route table (Api::routes) is the only dispatch:
// a request matches one of its {method, pattern, handler, query} rows or gets 404/405
// (GET of anything else: the dashboard's static files); the OpenAPI test checks the
// table against schema/openapi.json. Nothing here knows sockets; streamed responses (CSV,
// Server-Sent Events) write through a Sink. The handlers live in routes_*.cpp, events.cpp
// and downloads.cpp, one subject each.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "herdlab/jobs/results/eta.h"
#include "herdlab/jobs/running/pool.h"
#include "herdlab/jobs/service/experiments.h"
#include "herdlab/jobs/storage/storage.h"
#include "message.h"
#include "metrics.h"
#include "security.h"
#include "static_files.h"

namespace herdlab::server {

struct ApiOptions {
  AccessPolicy access;        // token, and the names Host may carry
  std::string web_dir;        // the dashboard's files; empty: none
  int workers = 2;
  int max_trial_requests = 8;  // POST /trials running at once; more get 503
  jobs::SpecLimits spec_limits;  // what one POST /experiments may ask for
};

// What a handler gets: the request, its path parameters and its query (each name once,
// only names the route takes).
// A query parameter a route takes, and what its value must be; dispatch checks each one
// given (a 400 naming it and what it must be) before the handler runs.
struct QueryParam {
  enum class Type { kText, kInteger, kFlag, kChoice, kNumber };
  std::string name;
  Type type = Type::kText;
  long min = 0, max = 0;             // kInteger: [min, max]
  std::vector<std::string> choices;  // kChoice
  std::string what;                  // what it stands for, in its 400 ("a cell index")
  double low = 0, high = 0;          // kNumber: [low, high]
  // kText: what is wrong with a value (empty: nothing), if the route cares
  std::function<std::string(const std::string&)> check;
};
QueryParam textParam(std::string name, std::function<std::string(const std::string&)> check = {});
QueryParam numberParam(std::string name, double low, double high, std::string what = "");
QueryParam integerParam(std::string name, long min, long max, std::string what = "");
QueryParam flagParam(std::string name);
QueryParam choiceParam(std::string name, std::vector<std::string> choices);

struct Call {
  const Request& request;
  std::map<std::string, std::string> params;  // {id}, {name}
  std::map<std::string, std::string> query;   // as given, each checked by its QueryParam; a bare "?name" has the value ""
  long id = 0;                                // {id}, checked to be a positive integer
  // what is wrong with the values given (dispatch has answered 400 for them, except on the
  // routes of one experiment: their handlers answer badQuery() once it is found)
  jobs::Problems query_problems;
  std::optional<Response> badQuery() const;
  // a query parameter's value, if given (dispatch has checked it is one)
  std::optional<std::string> text(const std::string& name) const;
  std::optional<long> integer(const std::string& name) const;
  std::optional<bool> flag(const std::string& name) const;
  std::optional<double> number(const std::string& name) const;
};

class Api;

struct Route {
  std::string method;
  std::string pattern;  // OpenAPI style: /experiments/{id}
  Response (Api::*handler)(const Call&);
  std::vector<QueryParam> query;  // the query parameters it takes; any other is a 400
};

// A synchronous trial request's bound: trials x simulated seconds x bodies.
inline constexpr double kMaxTrialBodySeconds = 300000;
// GET /experiments/{id}/trials: trials per page by default and at most.
inline constexpr long kTrialsPageDefault = 1000;
// GET /experiments: experiments per page at most; GET /experiments.csv: rows at most.
inline constexpr long kListPageMax = 1000;
inline constexpr long kListCsvMax = 100000;
// A queued experiment's ETA counts at most this many queued ahead of it (beyond: none).
inline constexpr int kPlannedQueueMax = 2000;
// The pool's pace above this is "slower than calibrated" (estimates are within about 15 %).
inline constexpr double kSlowerThanCalibrated = 1.25;
// GET /events?ids=: experiments one stream follows at most.
inline constexpr std::size_t kMaxEventIds = 200;
// PATCH /experiments/{id}: tags, a tag's characters, a note's characters (a name's:
// jobs::kMaxTitleChars)
inline constexpr std::size_t kMaxTags = 20, kMaxTagChars = 50, kMaxNotesChars = 10000;
inline constexpr long kTrialsPageMax = 10000;
// An API answer of at least this many bytes is gzipped for a client that takes it.
inline constexpr std::size_t kGzipAtLeast = 1024;
// A trajectory in an answer: bodies x frames at most (about 30 bytes of JSON each).
inline constexpr long kMaxTrajectoryPoints = 1000000;
// The smallest `every` (control steps between frames) that keeps a trajectory of `bodies`
// over `duration_s` within kMaxTrajectoryPoints.
int smallestEvery(double duration_s, double control_dt_s, int bodies);

class Api {
 public:
  Api(jobs::Storage& storage, jobs::Pool& pool, ApiOptions options);
  // Never throws: every failure is an error response.
  Response handle(const Request& request);
  static const std::vector<Route>& routes();
  HttpMetrics& metrics() { return metrics_; }

 private:
  Response dispatch(const Request& request, std::string& route);

  // routes_service.cpp
  Response health(const Call& c);
  Response metricsText(const Call& c);
  Response openapi(const Call& c);
  Response presets(const Call& c);
  Response kinds(const Call& c);
  // routes_experiments.cpp
  Response listExperiments(const Call& c);
  // GET /experiments.csv: the list (same filters and sort) as CSV, every row by default
  Response listExperimentsCsv(const Call& c);
  // the filters, sort and page of a listing (their values checked by dispatch)
  static void listFilter(const Call& c, jobs::ExperimentFilter& f);
  Response createExperiment(const Call& c);
  Response getExperiment(const Call& c);
  Response deleteExperiment(const Call& c);
  Response cancelExperiment(const Call& c);
  Response resumeExperiment(const Call& c);
  // PATCH /experiments/{id}: its name, tags and notes
  Response labelExperiment(const Call& c);
  Response results(const Call& c);
  // downloads.cpp
  Response trialsCsv(const Call& c);
  Response cellsCsv(const Call& c);
  Response generationsCsv(const Call& c);
  Response csv(const Call& c, const std::string& which);
  // events.cpp
  Response events(const Call& c);
  Response allEvents(const Call& c);
  // routes_controllers.cpp
  Response listControllers(const Call& c);
  Response getController(const Call& c);
  Response createController(const Call& c);
  // routes_trials.cpp
  Response runTrials(const Call& c);
  // `setups` on the simulation workers for a request that waits (at most
  // max_trial_requests at once); an answer if they did not run (503), else their results.
  // `slot`: the request's place among those max_trial_requests, which the answer holds
  // (Response::hold) until it is sent.
  std::optional<Response> runOnWorkers(const Call& c, const WorldConfig& world, const std::vector<TrialSetup>& setups,
                                       std::vector<TrialResult>& out, std::shared_ptr<void>& slot);
  // A place among the max_trial_requests heavy requests (trials, replays, comparisons)
  // that run at once, held until the answer is sent (Response::hold); null when all are
  // taken (then heavyRefused(), a 503).
  std::shared_ptr<void> heavySlot();
  Response heavyRefused() const;
  // routes_workbench.cpp: what the dashboard's run, replay and compare pages read
  Response experimentTrials(const Call& c);
  Response replayTrial(const Call& c);
  Response compare(const Call& c);
  nlohmann::json partialCells(const jobs::ExperimentRow& row);
  // The pool's pace and the ETAs of queued experiments counting the work ahead of each
  // (jobs/results/eta.h), made at most once a second (and anew after a change of the
  // queue here); and an experiment's JSON with them. Only this pool's experiments count:
  // what another process runs on the same database is not ahead of anything here.
  struct Plan {
    jobs::PoolPace pace;
    std::map<long, double> queued_etas;         // the first kPlannedQueueMax queued
    std::unordered_map<long, long> ahead;       // every queued one: how many run or wait before it
    std::vector<jobs::PoolWork> work;           // what runs and waits, in order (for a dry run's ETA)
    long live = 0;                              // how many run or wait
    bool whole_queue = true;                    // false when the queue is longer than kPlannedQueueMax
  };
  std::shared_ptr<const Plan> plan();
  // the plan when any of `rows` is live (queued or running), else an empty one
  std::shared_ptr<const Plan> planFor(const std::vector<jobs::ExperimentRow>& rows);
  void replan();  // the queue changed here: the next answer plans anew
  nlohmann::json withPlan(nlohmann::json experiment, const Plan& plan) const;
  // withPlan with the plan as it is when called (for the event streams' status events)
  std::function<nlohmann::json(nlohmann::json)> plannedJson();
  static nlohmann::json paceJson(const jobs::PoolPace& pace);

  jobs::Storage& storage_;
  jobs::Pool& pool_;
  const ApiOptions options_;
  const Guard guard_;
  const StaticFiles static_files_;
  HttpMetrics metrics_;
  const std::chrono::steady_clock::time_point started_;
  // POST /trials: how many run now, and how each ended (for /metrics)
  std::atomic<int> trial_requests_running_{0};
  // cancel, resume and delete of experiments (shared rules with herdlab run)
  jobs::Experiments experiments_;
  std::mutex plan_mutex_;
  std::chrono::steady_clock::time_point planned_at_{};
  std::shared_ptr<const Plan> plan_;
  std::atomic<long> trial_requests_done_{0}, trial_requests_refused_{0}, trial_requests_abandoned_{0};
};

// A query flag: "", 1/0, true/false, yes/no, on/off in any case; nullopt for anything else.
std::optional<bool> parseFlag(const std::string& value);
// A comma-separated list, each item without its surrounding spaces.
std::vector<std::string> splitList(const std::string& s);
// `ids=1,2,...`: the experiment ids of a comma-separated list, in order (the first item that
// is not one is a problem of `ids`, and the list ends there).
std::vector<long> experimentIds(const std::string& list, jobs::Problems& problems);
// GET /experiments?param=: the FIELD:VALUE items of a comma-separated list, at most
// kMaxParamConditions; `problem` (if given) says what is wrong, else stays empty.
inline constexpr std::size_t kMaxParamConditions = 10;
std::vector<std::pair<std::string, std::string>> paramConditions(const std::string& list, std::string* problem);
// A query number: a decimal (no exponent, inf or nan) in [lo, hi]; nullopt for anything else.
std::optional<double> parseQueryNumber(const std::string& s, double lo, double hi);
// A query integer of at most 9 digits in [lo, hi]; nullopt for anything else.
std::optional<long> parseQueryInt(const std::string& s, long lo, long hi);

}  // namespace herdlab::server
