// The sweep kinds' job (ratio, speed, noise, generalization, evaluation, sweep): cells x
// trials, in (cell, trial) order over every worker.
#include <map>
#include <set>

#include "herdlab/jobs/results/results.h"
#include "herdlab/simcore/rng.h"
#include "job.h"

namespace herdlab::jobs {
namespace {

// ratio, speed, noise, generalization, evaluation, sweep: cells x trials.
class SweepJob : public Job {
 public:
  // A queued experiment holds no cells (a large sweep's are tens of MB): they are made
  // again from its stored spec when it starts.
  SweepJob(Pool& pool, long id, ExperimentSpec spec) : Job(pool, id, std::move(spec)) { std::vector<Cell>().swap(spec_.cells); }

  void load() override {
    if (spec_.cells.empty()) {
      const std::optional<ExperimentRow> row = retrying([&] { return storage().experiment(id_); });
      if (!row) throw std::runtime_error("experiment " + std::to_string(id_) + " is no longer stored");
      spec_.cells = parseSpec(row->resolved, pool_.controllerLookup()).cells;
    }
    // what is committed, as one bit per trial of the cells partly done: the job holds no
    // list of its trials, whatever its size
    const int cells = static_cast<int>(spec_.cells.size());
    retrying([&] {
      remaining_per_cell_.assign(spec_.cells.size(), spec_.trials);
      committed_in_.clear();
      long committed = 0;
      storage().forEachCommittedTrial(id_, [&](int cell, int trial) {
        if (cell < 0 || cell >= cells || trial < 0 || trial >= spec_.trials) return;
        std::vector<bool>& bits = committed_in_[cell];
        if (bits.empty()) bits.assign(static_cast<std::size_t>(spec_.trials), false);
        if (bits[trial]) return;
        bits[trial] = true;
        --remaining_per_cell_[cell];
        ++committed;
      });
      committed_ = committed;
    });
    skip_cell_.assign(spec_.cells.size(), false);
    for (auto it = committed_in_.begin(); it != committed_in_.end();) {
      if (remaining_per_cell_[it->first] > 0) {
        ++it;
        continue;
      }
      skip_cell_[it->first] = true;  // done: skipped whole
      it = committed_in_.erase(it);
    }
    to_run_ = spec_.totalTrials() - committed_.load();
    // cells complete before this process (e.g. killed before their aggregates)
    const auto stored = retrying([&] { return storage().cells(id_); });
    std::set<int> have;
    for (const CellRow& c : stored) have.insert(c.cell);
    for (const Cell& c : spec_.cells)
      if (remaining_per_cell_[c.index] == 0 && !have.count(c.index)) writeCell(c.index);
  }

  std::optional<Task> next() override {
    if (stopRequested()) return std::nullopt;
    // the next trial in (cell, trial) order that was not committed when loaded
    int cell = -1, trial = -1;
    while (next_cell_ < static_cast<int>(spec_.cells.size())) {
      if (skip_cell_[next_cell_] || next_trial_ >= spec_.trials) {
        ++next_cell_, next_trial_ = 0;
        continue;
      }
      const int t = next_trial_++;
      const auto partly = committed_in_.find(next_cell_);
      if (partly != committed_in_.end() && partly->second[t]) continue;
      cell = next_cell_, trial = t;
      break;
    }
    if (cell < 0) return std::nullopt;
    const Cell& c = spec_.cells[cell];
    Task t;
    t.cell = cell;
    t.trial = trial;
    t.world = &c.world;
    t.setup = {.shepherds = c.shepherds, .active = c.active, .passive = c.passive, .duration_s = spec_.duration_s,
               .controller = c.controller.values,
               .seed = trialSeed(spec_.seed, static_cast<std::uint64_t>(cell), static_cast<std::uint64_t>(trial))};
    return t;
  }

  void trialDone(const Task& task, TrialResult&& r) override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      batch_.add(rowOf(task, r));
      ++finished_;
      if (batch_.due(options()) || finished_ == to_run_) queueBatch();
    }
    commitQueued();
  }

  bool allDone() const override { return committed_.load() == spec_.totalTrials(); }

  void flush() override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      queueBatch();
    }
    commitQueued();
  }

 private:
  // under mutex_: the batch, to be committed with the aggregates of the cells it completes
  void queueBatch() {
    if (batch_.empty()) return;
    queueWrite([this, rows = batch_.take()] {
      const long done = committed_.load() + static_cast<long>(rows.size());
      retrying([&] { storage().commitTrials(id_, rows, done); });
      committed_ = done;
      for (const TrialRow& row : rows)
        if (--remaining_per_cell_[row.cell] == 0) writeCell(row.cell);
      progress(done);
    });
  }

  void writeCell(int cell) {
    CellRow c;
    c.cell = cell;
    c.vars = cellVars(spec_.cells[cell]);
    retrying([&] {
      c.stats = statsOf(storage().trials(id_, cell));
      storage().putCell(id_, c);
    });
  }

  // set by load(): cells done when loaded, the committed trials of cells partly done, and
  // how many trials were left to run
  std::vector<bool> skip_cell_;
  std::map<int, std::vector<bool>> committed_in_;
  long to_run_ = 0;
  int next_cell_ = 0, next_trial_ = 0;  // the next to hand out; guarded by the pool's mutex_
  std::vector<int> remaining_per_cell_;       // the committing thread's (load() sets it first)
  // written by the committing thread; atomic, so that the scheduler reads it without waiting for a commit
  std::atomic<long> committed_{0};
  long finished_ = 0;  // guarded by mutex_
  TrialBatch batch_;   // guarded by mutex_
};

}  // namespace

std::shared_ptr<Job> makeSweepJob(Pool& pool, long id, ExperimentSpec spec) {
  return std::shared_ptr<Job>(new SweepJob(pool, id, std::move(spec)), deleteJob);
}

}  // namespace herdlab::jobs
