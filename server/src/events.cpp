// GET /experiments/{id}/events: Server-Sent Events (status, progress, generation; end
// when the experiment ends, or when the server stops, so that no client is cut off
// mid-stream).
#include <algorithm>
#include <condition_variable>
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
}  // namespace

Response Api::events(const Call& c) {
  const long id = c.id;
  if (!storage_.experiment(id)) return errorResponse(404, "no experiment " + std::to_string(id));
  Response r;
  r.content_type = "text/event-stream";
  r.headers.emplace_back("Cache-Control", "no-cache");
  jobs::Storage& storage = storage_;
  jobs::Pool& pool = pool_;
  r.stream = [&storage, &pool, id](Sink& sink) {
    std::mutex m;
    std::condition_variable cv;
    std::deque<jobs::Event> queue;  // guarded by m
    // subscribe first, then read the state: nothing falls between the two
    const int token = pool.subscribe([&](const jobs::Event& e) {
      if (e.experiment != id) return;
      std::lock_guard<std::mutex> lock(m);
      queue.push_back(e);
      cv.notify_one();
    });
    struct Unsubscribe {
      jobs::Pool& pool;
      int token;
      ~Unsubscribe() { pool.unsubscribe(token); }
    } unsubscribe{pool, token};
    auto row = storage.experiment(id);
    if (!row) return;
    auto statusEvent = [&](const jobs::ExperimentRow& e) {
      json j = jobs::experimentToJson(e);
      return sseEvent("status", {{"id", id}, {"status", j["status"]}, {"progress", j["progress"]}, {"error", j["error"]}});
    };
    if (!sink.write("retry: 2000\n\n" + statusEvent(*row))) return;
    if (jobs::isFinal(row->status)) {
      sink.write(sseEvent("end", {{"id", id}, {"status", jobs::statusName(row->status)}}));
      return;
    }
    int idle = 0;
    long last_done = row->trials_done;
    for (;;) {
      std::unique_lock<std::mutex> lock(m);
      cv.wait_for(lock, std::chrono::milliseconds(250), [&] { return !queue.empty(); });
      std::deque<jobs::Event> batch;
      batch.swap(queue);
      lock.unlock();
      if (sink.stopping()) {
        // the server stops (the experiment resumes at its next start): say so, and end
        sink.write(sseEvent("end", {{"id", id}, {"reason", "the server is stopping"}}));
        return;
      }
      if (batch.empty()) {
        if (++idle % 4 != 0) continue;  // once a second:
        // another process may be running it (herdlab run, MPI rank 0, on this database):
        // its commits are the events then
        if (auto now = storage.experiment(id); now && (now->trials_done != last_done || jobs::isFinal(now->status))) {
          last_done = now->trials_done;
          std::string out = sseEvent("progress", progressJson(id, now->trials_done, now->trials_total, &*now));
          if (jobs::isFinal(now->status)) out += statusEvent(*now) + sseEvent("end", {{"id", id}});
          if (!sink.write(out) || jobs::isFinal(now->status)) return;
          continue;
        }
        // a comment now and then keeps proxies open and notices clients that left
        if (idle % 60 == 0 && !sink.write(": keep-alive\n\n")) return;
        continue;
      }
      idle = 0;
      std::string out;
      bool final = false;
      // the batch's last progress carries the ETA (one read of the experiment per batch)
      const auto last_progress = std::find_if(batch.rbegin(), batch.rend(), [](const jobs::Event& e) { return e.type == jobs::Event::Type::kProgress; });
      for (const jobs::Event& e : batch) {
        if (e.type == jobs::Event::Type::kProgress) {
          std::optional<jobs::ExperimentRow> latest;
          if (&e == &*last_progress) latest = storage.experiment(id);
          out += sseEvent("progress", progressJson(id, e.done, e.total, latest ? &*latest : nullptr));
          last_done = e.done;
        } else if (e.type == jobs::Event::Type::kGeneration) {
          out += sseEvent("generation", e.data);
        } else if (e.type == jobs::Event::Type::kStatus) {
          if (auto now = storage.experiment(id)) {
            out += statusEvent(*now);
            final = jobs::isFinal(now->status);
          }
        }
      }
      if (final) out += sseEvent("end", {{"id", id}});
      if (!sink.write(out) || final) return;
    }
  };
  return r;
}

}  // namespace herdlab::server
