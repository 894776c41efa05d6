// /experiments: submit (or estimate), list, read, cancel, resume, delete, results.
#include <algorithm>
#include <cctype>
#include <optional>
#include <set>
#include <sstream>

#include "api.h"
#include "herdlab/jobs/estimate/estimate.h"
#include "herdlab/jobs/json_values.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/spec/json_reader.h"
#include "herdlab/jobs/spec/spec.h"
#include "responses.h"

namespace herdlab::server {

using nlohmann::json;

namespace {
// cancel, resume and delete take no body; an empty one, or any JSON (such as {}), is fine
std::optional<Response> refuseBody(const Call& c) {
  if (!c.request.body.empty() && jobs::parseJsonDocument(c.request.body).is_discarded())  // or a key twice: 400 too
    return errorResponse(400, "the body is not valid JSON");
  return std::nullopt;
}

std::string name(long id) { return "experiment " + std::to_string(id); }

json linksOf(long id, const std::string& kind) {
  const std::string self = "/experiments/" + std::to_string(id);
  json links = {{"self", self}, {"results", self + "/results"}, {"events", self + "/events"}, {"cancel", self + "/cancel"},
                {"resume", self + "/resume"}, {"trials_csv", self + "/trials.csv"}};
  if (kind == "evolution") links["generations_csv"] = self + "/generations.csv";
  else links["cells_csv"] = self + "/cells.csv";
  return links;
}
}  // namespace

void Api::listFilter(const Call& c, jobs::ExperimentFilter& f) {
  // (each value checked by dispatch against the route's QueryParam)
  f.kind = c.text("kind");
  f.status = c.text("status");
  f.name_contains = c.text("name");
  if (auto v = c.integer("limit")) f.limit = static_cast<int>(*v);
  if (auto v = c.integer("offset")) f.offset = static_cast<int>(*v);
  if (auto v = c.text("sort")) {
    f.sort = *v;
    // names read A to Z, the best F lowest (best) first, other numbers and times largest
    // (newest) first, unless `order` says
    f.ascending = f.sort == "name" || f.sort == "kind" || f.sort == "status" || f.sort == "best_fitness";
  }
  if (auto v = c.text("order")) f.ascending = *v == "asc";
  f.tag = c.text("tag");
  f.controller = c.text("controller");
  f.min_success = c.number("min_success");
  f.created_after = c.text("created_after");
  if (auto v = c.text("param"))
    for (const auto& [path, value] : paramConditions(*v, nullptr)) {
      // a number as a number (shepherds:3 matches 3 and 3.0), true/false as such, else text
      const json parsed = json::parse(value, nullptr, false);
      f.params.emplace_back(path, parsed.is_number() || parsed.is_boolean() ? parsed : json(value));
    }
}

std::shared_ptr<const Api::Plan> Api::plan() {
  std::lock_guard<std::mutex> lock(plan_mutex_);
  const auto now = std::chrono::steady_clock::now();
  if (plan_ && now - planned_at_ < std::chrono::seconds(1)) return plan_;
  auto next = std::make_shared<Plan>();
  // this pool's experiments, read by id: what it runs, and its queue in the order it
  // starts it (the first kPlannedQueueMax of it played out)
  jobs::Pool::Order order = pool_.order();
  std::vector<jobs::ExperimentRow> run, waiting;
  for (const long id : order.running)
    if (auto row = storage_.experiment(id); row && !jobs::isFinal(row->status)) run.push_back(std::move(*row));
  const std::size_t planned = std::min<std::size_t>(order.queued.size(), kPlannedQueueMax);
  for (std::size_t i = 0; i < planned; ++i)
    if (auto row = storage_.experiment(order.queued[i]); row && !jobs::isFinal(row->status)) waiting.push_back(std::move(*row));
  const double epoch = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  next->pace = jobs::poolPace(run, epoch, options_.workers);
  next->work = jobs::poolWork(run, waiting, next->pace.factor.value_or(1.0));
  next->queued_etas = jobs::playOut(next->work, pool_.maxRunning());
  const long running = static_cast<long>(order.running.size());
  next->live = running + static_cast<long>(order.queued.size());
  next->whole_queue = planned == order.queued.size();
  next->ahead.reserve(order.queued.size());
  for (std::size_t i = 0; i < order.queued.size(); ++i) next->ahead.emplace(order.queued[i], running + static_cast<long>(i));
  plan_ = std::move(next);
  planned_at_ = now;
  return plan_;
}

std::shared_ptr<const Api::Plan> Api::planFor(const std::vector<jobs::ExperimentRow>& rows) {
  const bool live = std::any_of(rows.begin(), rows.end(), [](const jobs::ExperimentRow& e) { return !jobs::isFinal(e.status); });
  return live ? plan() : std::make_shared<const Plan>();
}

void Api::replan() {
  std::lock_guard<std::mutex> lock(plan_mutex_);
  plan_.reset();
}

json Api::paceJson(const jobs::PoolPace& pace) {
  return {{"pace", jobs::orNull(pace.factor)},
          {"pace_from", pace.experiments},
          {"slower_than_calibrated", pace.factor.value_or(1.0) > kSlowerThanCalibrated}};
}

json Api::withPlan(json experiment, const Plan& plan) const {
  if (experiment["status"] != "queued") return experiment;
  const auto it = plan.queued_etas.find(experiment["id"].get<long>());
  // counted with what runs and waits ahead of it on the pool, at its pace
  experiment["progress"]["eta_seconds"] = it == plan.queued_etas.end() ? json(nullptr) : json(it->second);
  experiment["progress"]["eta_counts_work_ahead"] = true;
  const auto ahead = plan.ahead.find(experiment["id"].get<long>());
  experiment["progress"]["ahead"] = ahead == plan.ahead.end() ? json(nullptr) : json(ahead->second);
  return experiment;
}

std::function<json(json)> Api::plannedJson() {
  return [this](json experiment) { return experiment["status"] == "queued" ? withPlan(std::move(experiment), *plan()) : experiment; };
}

Response Api::listExperiments(const Call& c) {
  jobs::ExperimentFilter f;
  listFilter(c, f);
  json items = json::array();
  const std::vector<jobs::ExperimentRow> rows = storage_.experiments(f);
  const auto p = planFor(rows);
  for (const jobs::ExperimentRow& e : rows) items.push_back(withPlan(jobs::experimentToJson(e), *p));
  return jsonResponse(200, {{"experiments", items}, {"total", storage_.countExperiments(f)}, {"limit", f.limit}, {"offset", f.offset},
                            {"pool", paceJson(p->pace)}});
}

Response Api::listExperimentsCsv(const Call& c) {
  jobs::ExperimentFilter f;
  f.limit = static_cast<int>(kListCsvMax);  // the whole list unless `limit` says
  listFilter(c, f);
  std::ostringstream out;
  const std::vector<jobs::ExperimentRow> rows = storage_.experiments(f);
  const auto p = planFor(rows);
  jobs::writeExperimentsCsv(rows, out, &p->queued_etas);
  Response r;
  r.content_type = "text/csv; charset=utf-8";
  r.headers.emplace_back("Content-Disposition", "attachment; filename=\"experiments.csv\"");
  r.body = out.str();
  return r;
}

Response Api::createExperiment(const Call& c) {
  const json spec = jobs::parseJsonDocument(c.request.body);
  if (spec.is_discarded()) return errorResponse(400, "the body is not valid JSON");
  const bool dry = c.flag("dry_run").value_or(false);
  // its size is checked before anything is stored or queued
  const jobs::ExperimentSpec parsed = jobs::parseSpec(spec, pool_.controllerLookup());
  if (jobs::Problems too_big = jobs::sizeProblems(parsed, options_.spec_limits); !too_big.empty())
    return errorResponse(400, "the experiment is too large for this server", too_big);
  if (dry) {
    const jobs::Estimate est = jobs::estimate(parsed, options_.workers, pool_.costModel());
    // if it were submitted now: behind what runs and waits, at the pool's pace (none when
    // the queue is longer than what is played out)
    const auto p = plan();
    std::vector<jobs::PoolWork> work = p->work;
    work.push_back({-1, est.wall_s * p->pace.factor.value_or(1.0), true});
    const json eta = p->whole_queue ? json(jobs::playOut(work, pool_.maxRunning())[-1]) : json(nullptr);
    return jsonResponse(200, {{"valid", true}, {"estimate", jobs::estimateToJson(est)},
                              {"if_submitted_now", {{"eta_seconds", eta}, {"ahead", p->live}}},
                              {"pool", paceJson(p->pace)}, {"resolved", parsed.resolved}});
  }
  const long id = pool_.submit(spec);
  replan();  // its ETA counts the work ahead of it from its first answer on
  const jobs::ExperimentRow row = *storage_.experiment(id);
  Response r = jsonResponse(201, {{"id", id}, {"status", jobs::statusName(row.status)}, {"estimate", row.estimate},
                                  {"links", linksOf(id, row.kind)}});
  r.headers.emplace_back("Location", "/experiments/" + std::to_string(id));
  return r;
}

Response Api::getExperiment(const Call& c) {
  const auto row = storage_.experiment(c.id);
  if (!row) return errorResponse(404, "no " + name(c.id));
  const auto p = jobs::isFinal(row->status) ? std::make_shared<const Plan>() : plan();
  json j = withPlan(jobs::experimentToJson(*row), *p);
  j["pool"] = paceJson(p->pace);
  j["spec"] = row->resolved;
  j["submitted"] = row->spec;
  return jsonResponse(200, j);
}

Response Api::deleteExperiment(const Call& c) {
  if (auto bad = refuseBody(c)) return *bad;
  if (const auto removed = experiments_.remove(c.id); !removed) return refusalResponse(removed.refusal());
  replan();
  Response r;
  r.status = 204;
  r.content_type.clear();
  return r;
}

Response Api::cancelExperiment(const Call& c) {
  if (auto bad = refuseBody(c)) return *bad;
  const auto cancelled = experiments_.cancel(c.id);
  replan();
  if (!cancelled) return refusalResponse(cancelled.refusal());
  if (cancelled->stopping) return jsonResponse(202, {{"id", c.id}, {"status", "cancelling"}});
  return jsonResponse(200, {{"id", c.id}, {"status", "cancelled"}});
}

Response Api::resumeExperiment(const Call& c) {
  if (auto bad = refuseBody(c)) return *bad;
  const auto resumed = experiments_.resume(c.id);
  replan();
  if (!resumed) return refusalResponse(resumed.refusal());
  const jobs::ExperimentRow& row = resumed->before;
  return jsonResponse(202, {{"id", c.id}, {"status", jobs::statusName(resumed->status)},
                            {"progress", {{"done", row.trials_done}, {"total", row.trials_total}}},
                            {"links", linksOf(c.id, row.kind)}});
}

Response Api::labelExperiment(const Call& c) {
  const json body = jobs::parseJsonDocument(c.request.body);
  if (body.is_discarded()) return errorResponse(400, "the body is not valid JSON");
  if (!storage_.experiment(c.id)) return errorResponse(404, "no " + name(c.id));
  jobs::Problems problems;
  jobs::Storage::Labels labels;
  jobs::ObjectReader r(body, "", problems);
  std::string text;
  if (r.string("name", text)) {
    if (std::string p = jobs::textProblem(text, jobs::kMaxTitleChars); !p.empty()) problems.push_back({"/name", p});
    labels.name = text;
  }
  if (const json* tags = r.field("tags")) {
    // at most kMaxTags once repeats are dropped (21 copies of one tag are one tag); an array
    // far longer than that is refused before it is read (and its problems, one per entry,
    // stay few)
    if (!tags->is_array() || tags->size() > 5 * kMaxTags) {
      problems.push_back({"/tags", "must be an array of at most " + std::to_string(kMaxTags) + " tags (and of " +
                                       std::to_string(5 * kMaxTags) + " entries with repeats)"});
    } else {
      std::vector<std::string> list;
      std::set<std::string> seen;
      for (std::size_t i = 0; i < tags->size(); ++i) {
        const json& t = (*tags)[i];
        const std::string at = "/tags/" + std::to_string(i);
        if (!t.is_string()) {
          problems.push_back({at, "must be a string, got " + jobs::jsonTypeName(t)});
          continue;
        }
        std::string p = jobs::textProblem(t.get<std::string>(), kMaxTagChars);
        if (p.empty() && t.get<std::string>().find_first_of(",;") != std::string::npos)
          p = "must not hold a comma or a semicolon (a list of tags is separated by commas, and experiments.csv separates them by semicolons)";
        if (!p.empty()) problems.push_back({at, p});
        else if (seen.insert(t.get<std::string>()).second) list.push_back(t.get<std::string>());
      }
      if (list.size() > kMaxTags)
        problems.push_back({"/tags", "must be an array of at most " + std::to_string(kMaxTags) + " tags, got " + std::to_string(list.size()) + " different ones"});
      labels.tags = std::move(list);
    }
  }
  if (r.string("notes", text)) {
    // empty notes clear them
    if (std::string p = text.empty() ? "" : jobs::textProblem(text, kMaxNotesChars, /*multiline=*/true); !p.empty())
      problems.push_back({"/notes", p});
    labels.notes = text;
  }
  r.finish();
  if (!labels.name && !labels.tags && !labels.notes && problems.empty())
    problems.push_back({"", "must give at least one of name, tags, notes"});
  if (!problems.empty()) return errorResponse(400, "invalid labels", problems);
  if (!storage_.setLabels(c.id, labels)) return errorResponse(404, "no " + name(c.id));
  return jsonResponse(200, jobs::experimentToJson(*storage_.experiment(c.id)));
}

Response Api::results(const Call& c) {
  const auto row = storage_.experiment(c.id);
  if (!row) return errorResponse(404, "no " + name(c.id));
  if (auto bad = c.badQuery()) return *bad;
  const int since = static_cast<int>(c.integer("since").value_or(-1));
  json j = jobs::resultsToJson(storage_, *row, since);
  j["experiment"] = jobs::experimentToJson(*row);
  // cells with trials but no aggregate yet (running, cancelled or failed), marked partial
  if (row->kind != "evolution") j["partial_cells"] = partialCells(*row);
  return jsonResponse(200, j);
}

}  // namespace herdlab::server
