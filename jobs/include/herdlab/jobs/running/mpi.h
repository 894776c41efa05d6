// herdlab run under MPI (mpirun, srun): rank 0 runs the experiment as one process does
// (the Pool, the database, the CSV files) but some of its pool's workers stand for the
// threads of the other ranks. A worker hands its trial to its rank and waits for the
// result, so every rank thread takes the next trial as soon as it is free (dynamic load
// balancing: self-scheduling, one trial at a time). Trials are pure functions of
// (world, setup) and the messages carry every double bit for bit (CBOR), so the results
// equal one process's, byte for byte.
//
// Only the calling (main) thread makes MPI calls (MPI_THREAD_FUNNELED): pool workers queue
// their trials and Farm::pump() moves the messages.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "herdlab/simcore/trial.h"

namespace herdlab::jobs::mpi {

struct Outgoing;  // an MPI send in flight (mpi.cpp)

// Whether an MPI launcher started this process (Open MPI's mpirun, or PMI/PMIx as
// srun sets them).
bool launched();

// MPI_Init_thread .. MPI_Finalize. Throws std::runtime_error if MPI cannot start.
class Session {
 public:
  Session();
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }
  // Collective: every rank passes its thread count; returns all of them, by rank.
  std::vector<int> exchangeThreads(int threads) const;

 private:
  int rank_ = 0, size_ = 1;
};

// Ranks > 0: runs the trials rank 0 sends, `threads` at a time, until rank 0 releases
// them. Returns the number of trials run.
long serveTrials(int threads);

// Rank 0. Workers 0 .. threads[0]-1 run here; the next threads[1] stand for rank 1's
// threads, and so on.
class Farm {
 public:
  explicit Farm(std::vector<int> threads_per_rank);
  ~Farm();  // release()
  Farm(const Farm&) = delete;
  Farm& operator=(const Farm&) = delete;

  int workers() const { return static_cast<int>(rank_of_worker_.size()); }
  // PoolOptions::run_trial. From pool workers; blocks until the trial's result is back.
  // If `stop` turns true first, returns a cancelled result (the rank's answer is dropped).
  TrialResult run(int worker, const WorldConfig& world, const TrialSetup& setup, const StopPredicate& stop);
  // Main thread: sends queued trials and receives results until `done()` is true (asked
  // at least every millisecond).
  void pump(const std::function<bool()>& done);
  // Main thread: tells every rank to stop and waits until each has (idempotent).
  void release();
  // Trials finished so far, by rank.
  std::vector<long> trialsByRank();

 private:
  struct Request;
  void sendQueued();
  bool receiveOne();

  std::vector<int> rank_of_worker_;
  int ranks_ = 1;
  std::mutex mutex_;
  std::condition_variable queued_cv_;
  std::deque<std::shared_ptr<Request>> outbox_;
  std::map<std::uint64_t, std::shared_ptr<Request>> waiting_;  // sent, by id
  std::uint64_t next_id_ = 1;
  std::vector<long> done_by_rank_;
  std::vector<std::unique_ptr<Outgoing>> sending_;  // main thread only
  bool released_ = false;
};

}  // namespace herdlab::jobs::mpi
