// GET /experiments/{id}/events: Server-Sent Events (status, progress, generation; end
// when the experiment ends, or when the server stops, so that no client is cut off
// mid-stream).
#include <algorithm>
#include <deque>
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


// One experiment's event stream. Subscribed from the start, so that nothing falls between
// reading the state and the first event.
class ExperimentFeed : public Feed {
 public:
  ExperimentFeed(jobs::Storage& storage, jobs::Pool& pool, long id) : storage_(storage), pool_(pool), id_(id) {
    token_ = pool_.subscribe([this](const jobs::Event& e) {
      if (e.experiment != id_) return;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        queue_.push_back(e);
      }
      wake();
    });
  }
  ~ExperimentFeed() override { pool_.unsubscribe(token_); }  // waits for a call in progress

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
      // the server stops (the experiment resumes at its next start): say so, and end
      ended = true;
      return out + sseEvent("end", {{"id", id_}, {"reason", "the server is stopping"}});
    }
    if (!batch.empty()) return out + news(batch, ended);
    return out.empty() ? tick(ended) : out;
  }

 private:
  std::string statusEvent(const jobs::ExperimentRow& e) const {
    json j = jobs::experimentToJson(e);
    return sseEvent("status", {{"id", id_}, {"status", j["status"]}, {"progress", j["progress"]}, {"error", j["error"]}});
  }

  std::string start(bool& ended) {
    started_ = true;
    const auto row = storage_.experiment(id_);
    if (!row) {  // deleted since the request was answered
      ended = true;
      return "";
    }
    last_done_ = row->trials_done;
    std::string out = "retry: 2000\n\n" + statusEvent(*row);
    if (jobs::isFinal(row->status)) {
      out += sseEvent("end", {{"id", id_}, {"status", jobs::statusName(row->status)}});
      ended = true;
    }
    return out;
  }

  // A second without news: another process may be running it (herdlab run, MPI rank 0,
  // on this database), its commits are the events then; and a comment now and then keeps
  // proxies open.
  std::string tick(bool& ended) {
    ++quiet_seconds_;
    if (auto now = storage_.experiment(id_); now && (now->trials_done != last_done_ || jobs::isFinal(now->status))) {
      last_done_ = now->trials_done;
      std::string out = sseEvent("progress", progressJson(id_, now->trials_done, now->trials_total, &*now));
      if (jobs::isFinal(now->status)) {
        out += statusEvent(*now) + sseEvent("end", {{"id", id_}});
        ended = true;
      }
      return out;
    }
    return quiet_seconds_ % 15 == 0 ? ": keep-alive\n\n" : "";
  }

  std::string news(const std::deque<jobs::Event>& batch, bool& ended) {
    quiet_seconds_ = 0;
    std::string out;
    // the batch's last progress carries the ETA (one read of the experiment per batch)
    const auto last_progress = std::find_if(batch.rbegin(), batch.rend(), [](const jobs::Event& e) { return e.type == jobs::Event::Type::kProgress; });
    for (const jobs::Event& e : batch) {
      if (e.type == jobs::Event::Type::kProgress) {
        std::optional<jobs::ExperimentRow> latest;
        if (&e == &*last_progress) latest = storage_.experiment(id_);
        out += sseEvent("progress", progressJson(id_, e.done, e.total, latest ? &*latest : nullptr));
        last_done_ = e.done;
      } else if (e.type == jobs::Event::Type::kGeneration) {
        out += sseEvent("generation", e.data);
      } else if (e.type == jobs::Event::Type::kStatus) {
        if (auto now = storage_.experiment(id_)) {
          out += statusEvent(*now);
          ended = ended || jobs::isFinal(now->status);
        }
      }
    }
    if (ended) out += sseEvent("end", {{"id", id_}});
    return out;
  }

  jobs::Storage& storage_;
  jobs::Pool& pool_;
  const long id_;
  int token_ = 0;
  std::mutex mutex_;
  std::deque<jobs::Event> queue_;  // guarded by mutex_
  // next()'s own (never two calls at once)
  bool started_ = false;
  long last_done_ = 0;
  int quiet_seconds_ = 0;
};

}  // namespace

Response Api::events(const Call& c) {
  if (!storage_.experiment(c.id)) return errorResponse(404, "no experiment " + std::to_string(c.id));
  Response r;
  r.content_type = "text/event-stream";
  r.headers.emplace_back("Cache-Control", "no-cache");
  r.feed = std::make_shared<ExperimentFeed>(storage_, pool_, c.id);
  return r;
}

}  // namespace herdlab::server
