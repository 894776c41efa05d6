// GET /experiments/{id}/events: Server-Sent Events (status, progress, generation; end
// when the experiment ends, or when the server stops, so that no client is cut off
// mid-stream).
#include <algorithm>
#include <deque>
#include <functional>
#include <map>
#include <vector>
#include <mutex>
#include <optional>

#include "api.h"
#include "herdlab/jobs/results/results.h"
#include "responses.h"

namespace herdlab::server {

using nlohmann::json;

namespace {
std::string sseEvent(const std::string& type, const json& data) { return "event: " + type + "\ndata: " + dumpJson(data) + "\n\n"; }

// A progress event: done and total, and the ETA when `row` is at hand (as the
// experiment's progress.eta_seconds has it; the list kept the first one's and then lost it)
json progressJson(long id, long done, long total, const jobs::ExperimentRow* row) {
  json j = {{"id", id}, {"done", done}, {"total", total}};
  if (row)
    if (const std::optional<double> eta = jobs::etaSeconds(*row)) j["eta_seconds"] = *eta;
  return j;
}


// The event stream of one experiment (`single`), of a set of them (GET /events?ids=...),
// or of every experiment (GET /events). Subscribed from the start, so that nothing falls
// between reading the state and the first event.
class ExperimentsFeed : public Feed {
 public:
  // `planned`: an experiment's JSON with the pool's plan (a queued one's ETA counting the
  // work ahead of it, and its `ahead`), as GET /experiments/{id} answers it
  ExperimentsFeed(jobs::Storage& storage, jobs::Pool& pool, std::vector<long> ids, bool single,
                  std::function<json(json)> planned)
      : storage_(storage), pool_(pool), planned_(std::move(planned)), single_(single), all_(ids.empty()) {
    for (long id : ids) tracked_[id];
    token_ = pool_.subscribe([this](const jobs::Event& e) {
      if (!all_ && !tracked_.count(e.experiment)) return;  // (tracked_'s keys never change)
      {
        std::lock_guard<std::mutex> lock(mutex_);
        queue_.push_back(e);
      }
      wake();
    });
  }
  ~ExperimentsFeed() override { pool_.unsubscribe(token_); }  // waits for a call in progress

  std::string next(bool stopping, bool& ended) override {
    // the first call: the state as it is (and what happened since subscribing, below)
    std::string out = started_ ? "" : start(ended);
    if (ended) return out;
    std::deque<jobs::Event> batch;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      batch.swap(queue_);
    }
    if (stopping) {
      // the server stops (the experiments resume at its next start): say so, and end
      ended = true;
      json end = {{"reason", "the server is stopping"}};
      if (single_) end["id"] = tracked_.begin()->first;
      return out + sseEvent("end", end);
    }
    if (!batch.empty()) return out + news(batch, ended);
    return out.empty() ? tick(ended) : out;
  }

 private:
  struct Tracked {
    long last_done = 0;
    bool final = false;
  };

  std::string statusEvent(const jobs::ExperimentRow& e) const {
    json j = planned_(jobs::experimentToJson(e));
    return sseEvent("status", {{"id", e.id}, {"status", j["status"]}, {"progress", j["progress"]}, {"error", j["error"]}});
  }

  // one experiment has ended: its `end`, and the stream's end once every one has
  std::string ended(long id, Tracked& t, bool& stream_ended, const json& extra = json::object()) {
    t.final = true;
    json end = {{"id", id}};
    end.update(extra);
    stream_ended = !all_ && std::all_of(tracked_.begin(), tracked_.end(), [](const auto& kv) { return kv.second.final; });
    return sseEvent("end", end);
  }

  std::string start(bool& stream_ended) {
    started_ = true;
    std::string out = "retry: 2000\n\n";
    for (auto& [id, t] : tracked_) {
      const auto row = storage_.experiment(id);
      if (!row) {  // deleted since the request was answered (or never there: GET /events?ids=)
        if (single_) {
          stream_ended = true;
          return "";
        }
        out += ended(id, t, stream_ended, {{"status", "deleted"}});
        continue;
      }
      t.last_done = row->trials_done;
      out += statusEvent(*row);
      if (jobs::isFinal(row->status)) out += ended(id, t, stream_ended, {{"status", jobs::statusName(row->status)}});
    }
    return out;
  }

  // A second without news: another process may be running them (herdlab run, MPI rank 0,
  // on this database), its commits are the events then; and a comment now and then keeps
  // proxies open.
  std::string tick(bool& stream_ended) {
    ++quiet_seconds_;
    std::string out;
    for (auto& [id, t] : tracked_) {
      if (t.final) continue;
      const auto now = storage_.experiment(id);
      if (!now || (now->trials_done == t.last_done && !jobs::isFinal(now->status))) continue;
      t.last_done = now->trials_done;
      out += sseEvent("progress", progressJson(id, now->trials_done, now->trials_total, &*now));
      if (jobs::isFinal(now->status)) out += statusEvent(*now) + ended(id, t, stream_ended);
    }
    if (!out.empty()) return out;
    return quiet_seconds_ % 15 == 0 ? ": keep-alive\n\n" : "";
  }

  std::string news(const std::deque<jobs::Event>& batch, bool& stream_ended) {
    quiet_seconds_ = 0;
    std::string out;
    // each experiment's last progress of the batch carries its ETA (one read of it per batch)
    std::map<long, const jobs::Event*> last_progress;
    for (const jobs::Event& e : batch)
      if (e.type == jobs::Event::Type::kProgress) last_progress[e.experiment] = &e;
    std::vector<long> ending;
    for (const jobs::Event& e : batch) {
      Tracked& t = tracked_[e.experiment];  // (watching every experiment: one more)
      if (e.type == jobs::Event::Type::kProgress) {
        std::optional<jobs::ExperimentRow> latest;
        if (last_progress[e.experiment] == &e) latest = storage_.experiment(e.experiment);
        out += sseEvent("progress", progressJson(e.experiment, e.done, e.total, latest ? &*latest : nullptr));
        t.last_done = e.done;
      } else if (e.type == jobs::Event::Type::kGeneration) {
        out += sseEvent("generation", e.data);
      } else if (e.type == jobs::Event::Type::kStatus) {
        if (auto now = storage_.experiment(e.experiment)) {
          out += statusEvent(*now);
          if (jobs::isFinal(now->status) && !t.final && std::find(ending.begin(), ending.end(), e.experiment) == ending.end())
            ending.push_back(e.experiment);
        }
      }
    }
    for (long id : ending) out += ended(id, tracked_[id], stream_ended);
    if (all_) tracked_.clear();  // every experiment: nothing to remember between batches
    return out;
  }

  jobs::Storage& storage_;
  jobs::Pool& pool_;
  const std::function<json(json)> planned_;
  const bool single_;  // GET /experiments/{id}/events: ends with its experiment
  const bool all_;     // GET /events without ids: every experiment's, until the server stops
  int token_ = 0;
  std::mutex mutex_;
  std::deque<jobs::Event> queue_;  // guarded by mutex_
  // next()'s own (never two calls at once); its keys are fixed unless all_
  std::map<long, Tracked> tracked_;
  bool started_ = false;
  int quiet_seconds_ = 0;
};

}  // namespace

Response Api::events(const Call& c) {
  if (!storage_.experiment(c.id)) return errorResponse(404, "no experiment " + std::to_string(c.id));
  Response r;
  r.content_type = "text/event-stream";
  r.headers.emplace_back("Cache-Control", "no-cache");
  r.feed = std::make_shared<ExperimentsFeed>(storage_, pool_, std::vector<long>{c.id}, true, plannedJson());
  return r;
}

Response Api::allEvents(const Call& c) {
  std::vector<long> ids;
  if (const auto given = c.text("ids")) {
    jobs::Problems problems;
    for (long id : experimentIds(*given, problems))
      if (std::find(ids.begin(), ids.end(), id) == ids.end()) ids.push_back(id);
    if (!problems.empty()) return errorResponse(400, "invalid query", problems);
    if (ids.empty()) return errorResponse(400, "invalid query", {{"ids", "must name at least one experiment (or leave ids out: every experiment)"}});
    if (ids.size() > kMaxEventIds)
      return errorResponse(400, "invalid query", {{"ids", "names " + std::to_string(ids.size()) + " experiments; at most " + std::to_string(kMaxEventIds)}});
  }
  Response r;
  r.content_type = "text/event-stream";
  r.headers.emplace_back("Cache-Control", "no-cache");
  r.feed = std::make_shared<ExperimentsFeed>(storage_, pool_, std::move(ids), false, plannedJson());
  return r;
}

}  // namespace herdlab::server
