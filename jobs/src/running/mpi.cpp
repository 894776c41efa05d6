#include "herdlab/jobs/json_values.h"
#include "herdlab/jobs/running/mpi.h"

#include <mpi.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "herdlab/jobs/spec/problems.h"
#include "herdlab/jobs/spec/world_json.h"

namespace herdlab::jobs::mpi {

using nlohmann::json;
using Bytes = std::vector<std::uint8_t>;

namespace {

// Message tags. Rank 0 -> rank r: kTask, then one kStop. Rank r -> rank 0: kResult, then
// one kStopped after its last result (messages between two ranks arrive in order).
enum Tag : int { kTask = 1, kResult = 2, kStop = 3, kStopped = 4 };

constexpr auto kPoll = std::chrono::milliseconds(1);

Bytes encodeTask(std::uint64_t id, const WorldConfig& world, const TrialSetup& s) {
  const json j = {{"id", id},
                  {"world", worldToJson(world)},
                  {"setup",
                   {{"m", s.shepherds}, {"na", s.active}, {"np", s.passive}, {"duration", s.duration_s},
                    {"controller", s.controller}, {"seed", s.seed}, {"trajectory_every", s.trajectory_every}}}};
  return json::to_cbor(j);  // doubles as 8 bytes: exact
}

TrialSetup decodeSetup(const json& j) {
  TrialSetup s;
  s.shepherds = j.at("m").get<int>();
  s.active = j.at("na").get<int>();
  s.passive = j.at("np").get<int>();
  s.duration_s = j.at("duration").get<double>();
  s.controller = j.at("controller").get<Controller>();
  s.seed = j.at("seed").get<std::uint64_t>();
  s.trajectory_every = j.at("trajectory_every").get<int>();
  return s;
}

// What the pool stores of a trial: seed, success, completion time, F, warning.
Bytes encodeResult(std::uint64_t id, const TrialResult& r, const std::string& error) {
  json j = {{"id", id},
            {"seed", r.seed},
            {"success", r.metrics.success},
            {"completion", orNull(r.metrics.completion_time)},
            {"fitness", r.metrics.fitness},
            {"warning", r.warning},
            {"cancelled", r.cancelled}};
  if (!error.empty()) j["error"] = error;
  return json::to_cbor(j);
}

TrialResult decodeResult(const json& j) {
  TrialResult r;
  r.seed = j.at("seed").get<std::uint64_t>();
  r.metrics.success = j.at("success").get<double>();
  if (!j.at("completion").is_null()) r.metrics.completion_time = j.at("completion").get<double>();
  r.metrics.fitness = j.at("fitness").get<double>();
  r.warning = j.at("warning").get<std::string>();
  r.cancelled = j.at("cancelled").get<bool>();
  return r;
}

// A probed message, received whole.
Bytes receive(const MPI_Status& probed) {
  int count = 0;
  MPI_Get_count(&probed, MPI_BYTE, &count);
  Bytes bytes(static_cast<std::size_t>(count));
  MPI_Recv(bytes.data(), count, MPI_BYTE, probed.MPI_SOURCE, probed.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return bytes;
}

}  // namespace

// An Isend in flight, with its buffer.
struct Outgoing {
  Bytes bytes;
  MPI_Request request = MPI_REQUEST_NULL;
};

namespace {

void post(std::vector<std::unique_ptr<Outgoing>>& sending, Bytes bytes, int rank, int tag) {
  auto o = std::make_unique<Outgoing>();
  o->bytes = std::move(bytes);
  MPI_Isend(o->bytes.data(), static_cast<int>(o->bytes.size()), MPI_BYTE, rank, tag, MPI_COMM_WORLD, &o->request);
  sending.push_back(std::move(o));
}

void reap(std::vector<std::unique_ptr<Outgoing>>& sending) {
  std::erase_if(sending, [](const std::unique_ptr<Outgoing>& o) {
    int flag = 0;
    MPI_Test(&o->request, &flag, MPI_STATUS_IGNORE);
    return flag != 0;
  });
}

void waitAll(std::vector<std::unique_ptr<Outgoing>>& sending) {
  for (auto& o : sending) MPI_Wait(&o->request, MPI_STATUS_IGNORE);
  sending.clear();
}

}  // namespace

bool launched() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (std::getenv(v)) return true;
  return false;
}

Session::Session() {
  int provided = 0;
  if (MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
    throw std::runtime_error("MPI_Init_thread failed");
  if (provided < MPI_THREAD_FUNNELED) {
    MPI_Finalize();
    throw std::runtime_error("this MPI library cannot be used with threads (MPI_THREAD_FUNNELED)");
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

Session::~Session() { MPI_Finalize(); }

std::vector<int> Session::exchangeThreads(int threads) const {
  std::vector<int> all(static_cast<std::size_t>(size_));
  MPI_Allgather(&threads, 1, MPI_INT, all.data(), 1, MPI_INT, MPI_COMM_WORLD);
  return all;
}

// ---- ranks > 0 ----

namespace {

// What a rank's receiving thread and its worker threads share.
struct TrialQueue {
  std::mutex mutex;
  std::condition_variable task_cv, result_cv;
  std::deque<json> tasks;
  std::deque<Bytes> results;
  bool closing = false;                 // guarded by mutex: no more tasks
  std::atomic<bool> stop_trials{false}; // rank 0 has stopped: end running trials
  long ran = 0;
};

// The world of the last task, parsed once for the many trials in a row that share it.
struct WorldCache {
  json world_json;
  WorldConfig world;

  const WorldConfig& of(const json& task_world) {
    if (task_world != world_json) {
      WorldConfig w;
      Problems problems;
      applyWorldJson(task_world, w, "/world", problems);
      if (!problems.empty()) throw std::invalid_argument(problems.front().pointer + ": " + problems.front().problem);
      world = w;
      world_json = task_world;
    }
    return world;
  }
};

// One task's trial, as the result message (with the error, if it failed).
Bytes runTask(const json& task, WorldCache& worlds, const std::atomic<bool>& stop_trials) {
  const std::uint64_t id = task.at("id").get<std::uint64_t>();
  TrialResult r;
  std::string error;
  try {
    r = runTrial(worlds.of(task.at("world")), decodeSetup(task.at("setup")), [&] { return stop_trials.load(); });
  } catch (const std::exception& e) {
    error = e.what();
    if (error.empty()) error = "trial failed";
  }
  return encodeResult(id, r, error);
}

// A worker thread: tasks off the queue, results onto it, until closing.
void workTrials(TrialQueue& q) {
  WorldCache worlds;
  for (;;) {
    json task;
    {
      std::unique_lock<std::mutex> lock(q.mutex);
      q.task_cv.wait(lock, [&] { return q.closing || !q.tasks.empty(); });
      if (q.closing) return;
      task = std::move(q.tasks.front());
      q.tasks.pop_front();
    }
    Bytes bytes = runTask(task, worlds, q.stop_trials);
    std::lock_guard<std::mutex> lock(q.mutex);
    ++q.ran;
    q.results.push_back(std::move(bytes));
    q.result_cv.notify_all();
  }
}

// Queues every task rank 0 has sent so far; true once it has sent kStop.
bool receiveTasks(TrialQueue& q) {
  int flag = 0;
  MPI_Status status;
  while (MPI_Iprobe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status), flag) {
    Bytes bytes = receive(status);
    if (status.MPI_TAG == kStop) return true;
    json task = json::from_cbor(bytes, true, false);
    if (task.is_discarded() || !task.is_object() || !task.contains("id") || !task["id"].is_number_unsigned()) {
      // rank 0 would wait for its answer forever: a bug, so stop the whole job
      std::cerr << "herdlab: MPI rank got a malformed task message\n";
      MPI_Abort(MPI_COMM_WORLD, 1);
    }
    std::lock_guard<std::mutex> lock(q.mutex);
    q.tasks.push_back(std::move(task));
    q.task_cv.notify_one();
  }
  return false;
}

// Sends the results finished so far (waiting a moment for one unless `stop`).
void sendResults(TrialQueue& q, std::vector<std::unique_ptr<Outgoing>>& sending, bool stop) {
  std::deque<Bytes> ready;
  {
    std::unique_lock<std::mutex> lock(q.mutex);
    if (!stop && q.results.empty()) q.result_cv.wait_for(lock, kPoll, [&] { return !q.results.empty(); });
    ready.swap(q.results);
  }
  for (Bytes& b : ready) post(sending, std::move(b), 0, kResult);
  reap(sending);
}

}  // namespace

long serveTrials(int threads) {
  TrialQueue q;
  std::vector<std::thread> pool;
  for (int i = 0; i < std::max(1, threads); ++i) pool.emplace_back([&q] { workTrials(q); });
  std::vector<std::unique_ptr<Outgoing>> sending;
  bool stop = false;
  while (!stop) {
    stop = receiveTasks(q);
    sendResults(q, sending, stop);
  }
  // rank 0 is done: whatever still runs was abandoned
  {
    std::lock_guard<std::mutex> lock(q.mutex);
    q.closing = true;
    q.stop_trials = true;
  }
  q.task_cv.notify_all();
  for (std::thread& t : pool) t.join();
  waitAll(sending);
  MPI_Send(nullptr, 0, MPI_BYTE, 0, kStopped, MPI_COMM_WORLD);
  return q.ran;
}

// ---- rank 0 ----

struct Farm::Request {
  std::uint64_t id = 0;
  int rank = 0;
  Bytes payload;
  bool done = false;
  TrialResult result;
  std::string error;
  std::condition_variable cv;
};

Farm::Farm(std::vector<int> threads_per_rank) : ranks_(static_cast<int>(threads_per_rank.size())) {
  for (int r = 0; r < ranks_; ++r)
    for (int t = 0; t < std::max(1, threads_per_rank[r]); ++t) rank_of_worker_.push_back(r);
  done_by_rank_.assign(static_cast<std::size_t>(ranks_), 0);
}

Farm::~Farm() {
  try {
    release();
  } catch (...) {
  }
}

TrialResult Farm::run(int worker, const WorldConfig& world, const TrialSetup& setup, const StopPredicate& stop) {
  const int rank = rank_of_worker_.at(static_cast<std::size_t>(worker));
  if (rank == 0) {
    TrialResult r = runTrial(world, setup, stop);
    std::lock_guard<std::mutex> lock(mutex_);
    if (!r.cancelled) ++done_by_rank_[0];
    return r;
  }
  auto req = std::make_shared<Request>();
  req->rank = rank;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    req->id = next_id_++;
  }
  req->payload = encodeTask(req->id, world, setup);
  std::unique_lock<std::mutex> lock(mutex_);
  outbox_.push_back(req);
  waiting_[req->id] = req;
  queued_cv_.notify_all();
  while (!req->cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return req->done; })) {
    if (stop && stop()) {
      waiting_.erase(req->id);  // its answer, if it comes, is dropped
      TrialResult cancelled;
      cancelled.cancelled = true;
      return cancelled;
    }
  }
  if (!req->error.empty()) throw std::runtime_error("rank " + std::to_string(rank) + ": " + req->error);
  return std::move(req->result);
}

void Farm::sendQueued() {
  std::deque<std::shared_ptr<Request>> out;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    out.swap(outbox_);
  }
  for (auto& req : out) post(sending_, std::move(req->payload), req->rank, kTask);
}

bool Farm::receiveOne() {
  int flag = 0;
  MPI_Status status;
  MPI_Iprobe(MPI_ANY_SOURCE, kResult, MPI_COMM_WORLD, &flag, &status);
  if (!flag) return false;
  const json j = json::from_cbor(receive(status), true, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("id") || !j["id"].is_number_unsigned()) {
    // its trial's worker would wait forever: a bug, so stop the whole job
    std::cerr << "herdlab: MPI rank 0 got a malformed result message from rank " << status.MPI_SOURCE << "\n";
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  const std::uint64_t id = j["id"].get<std::uint64_t>();
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = waiting_.find(id);
  if (it == waiting_.end()) return true;  // abandoned
  Request& req = *it->second;
  try {
    if (j.contains("error")) req.error = j["error"].get<std::string>();
    else req.result = decodeResult(j);
  } catch (const json::exception& e) {
    req.error = std::string("malformed result: ") + e.what();  // fails this experiment, not the process
  }
  if (!req.result.cancelled && req.error.empty()) ++done_by_rank_[static_cast<std::size_t>(status.MPI_SOURCE)];
  req.done = true;
  req.cv.notify_all();
  waiting_.erase(it);
  return true;
}

void Farm::pump(const std::function<bool()>& done) {
  while (!done()) {
    sendQueued();
    while (receiveOne()) {
    }
    reap(sending_);
    std::unique_lock<std::mutex> lock(mutex_);
    queued_cv_.wait_for(lock, kPoll, [&] { return !outbox_.empty(); });
  }
}

void Farm::release() {
  if (released_) return;
  released_ = true;
  for (int r = 1; r < ranks_; ++r) MPI_Send(nullptr, 0, MPI_BYTE, r, kStop, MPI_COMM_WORLD);
  // results still on their way are dropped; each rank says when it has stopped
  int stopped = 0;
  while (stopped < ranks_ - 1) {
    MPI_Status status;
    MPI_Probe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &status);
    receive(status);
    if (status.MPI_TAG == kStopped) ++stopped;
  }
  waitAll(sending_);
}

std::vector<long> Farm::trialsByRank() {
  std::lock_guard<std::mutex> lock(mutex_);
  return done_by_rank_;
}

}  // namespace herdlab::jobs::mpi
