// herdlab's SQLite store: experiments, trials, cells, generations, runs, controllers.
//
// One writing connection in WAL mode; every write is a BEGIN IMMEDIATE transaction under
// the store's mutex, so there is one writer. A database that another process holds
// locked is waited for (retried with backoff, up to StorageOptions::busy_wait), then
// DatabaseBusy is thrown: never a failed experiment (the pool tries again), and for the
// API a 503. Reads use a pool
// of read-only connections (WAL readers do not wait for the writer, nor for each other). Migrations (schema/) are
// applied at open, each in a transaction, and recorded in PRAGMA user_version. Storage
// errors throw (SqliteError).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include "herdlab/jobs/storage/rows.h"
#include "herdlab/jobs/storage/sqlite.h"

namespace herdlab::jobs {

// Who runs an experiment: held by the one process that runs it (herdlab run, or herdlab
// serve's pool), released when it is destroyed or the process ends, however it ends. An
// open-file-description lock on byte <id> of "<db>-lock", next to the database.
class ExperimentClaim {
 public:
  explicit ExperimentClaim(int fd = -1) : fd_(fd) {}
  ~ExperimentClaim();
  ExperimentClaim(ExperimentClaim&& o) noexcept : fd_(std::exchange(o.fd_, -1)) {}
  ExperimentClaim& operator=(ExperimentClaim&& o) noexcept;
  ExperimentClaim(const ExperimentClaim&) = delete;
  ExperimentClaim& operator=(const ExperimentClaim&) = delete;

 private:
  int fd_;
};

struct ExperimentFilter {
  std::optional<std::string> kind, status;
  std::optional<std::string> name_contains;  // in any case (ASCII letters)
  std::optional<std::string> tag;            // one of its tags
  std::optional<std::string> controller;     // a controller it runs (by name) or evolves
  // each a resolved spec's field (a path of params, or world.PATH) that equals the value
  // or, a list, holds it (e.g. {"shepherds", 3}, {"parameters.init_region.side", 100})
  std::vector<std::pair<std::string, nlohmann::json>> params;
  std::optional<double> min_success;        // mean success over its stored trials at least
  std::optional<std::string> created_after;  // created at or after (ISO 8601, as stored, or a date)
  int limit = 50, offset = 0;
  // one of experimentSortFields(); experiments without a value (not started, no trial)
  // come last in either order, ties newest first
  std::string sort = "created";
  bool ascending = false;
};
// The fields GET /experiments sorts by: name, kind, status, created, started, finished,
// duration, estimate, progress, trials, mean_success, completed, median_completion_time,
// best_fitness.
const std::vector<std::string>& experimentSortFields();

struct StorageOptions {
  // how long one write waits for a database that another connection holds locked
  // before it throws DatabaseBusy
  std::chrono::milliseconds busy_wait{5000};
};

class Storage {
 public:
  // Opens or creates the database at `path` (parent directories are created), migrates
  // it and seeds the preset controllers.
  // A database whose write-ahead log is missing while its file holds none of the
  // schema (the data were in that log) is refused (SqliteError), never opened as empty.
  explicit Storage(const std::string& path, StorageOptions options = {});
  // Checkpoints: the database file alone holds everything when it is closed.
  ~Storage();
  Storage(const Storage&) = delete;
  Storage& operator=(const Storage&) = delete;
  static int schemaVersion();  // the newest migration

  long createExperiment(const std::string& name, const std::string& kind, const nlohmann::json& spec,
                        const nlohmann::json& resolved, const std::string& spec_hash, long trials_total,
                        const nlohmann::json& estimate, const Provenance& provenance = thisBuild());
  std::optional<ExperimentRow> experiment(long id);
  // A page of experiments in the filter's order, without the submitted spec (null).
  std::vector<ExperimentRow> experiments(const ExperimentFilter& filter);
  long countExperiments(const ExperimentFilter& filter);
  // The newest experiment with this resolved-spec hash.
  std::optional<long> findByHash(const std::string& hash);
  // Every experiment of this kind and name, newest first, with its specs.
  std::vector<ExperimentRow> experimentsNamed(const std::string& kind, const std::string& name);
  // Experiments still queued or running (to resume), oldest first.
  std::vector<long> unfinished();
  void setStatus(long id, Status status, const std::string& error = "");
  // A status the database did not take (it turned read-only, the disk failed a write or is
  // full): held here with the experiment's claim, and shown by every read of the row
  // (experiment(), experiments(), countByStatus(); status_stored false) in place of the
  // stored one, until it is stored: by storeHeldStatuses(), by a claim of it (resume) or
  // by a later setStatus. Deleting the experiment forgets it.
  void holdStatus(long id, Status status, const std::string& error, ExperimentClaim claim);
  // Tries to store every held status; returns how many are still held (throws nothing).
  std::size_t storeHeldStatuses();
  std::size_t heldStatuses();
  void setSummary(long id, const nlohmann::json& summary);
  // Removes an experiment and everything it owns. False if there is none.
  bool deleteExperiment(long id);
  // What a researcher writes on an experiment: each given one replaces what it had. False
  // if there is no such experiment.
  struct Labels {
    std::optional<std::string> name;
    std::optional<std::vector<std::string>> tags;
    std::optional<std::string> notes;
  };
  bool setLabels(long id, const Labels& labels);
  std::map<std::string, long> countByStatus();

  // Commits a batch of trials (one transaction) and the experiment's trials_done.
  void commitTrials(long id, const std::vector<TrialRow>& trials, long trials_done);
  // Calls fn(cell, trial) for every committed trial of the experiment (in key order).
  void forEachCommittedTrial(long id, const std::function<void(int cell, int trial)>& fn);
  std::vector<TrialRow> trials(long id, std::optional<int> cell = std::nullopt);
  // At most `limit` trials in (cell, trial) order after the position `after` (none: from
  // the first), of one cell or of all: a page of an answer that must stay bounded (-1: all).
  std::vector<TrialRow> trialsPage(long id, std::optional<int> cell, std::optional<std::pair<int, int>> after, int limit);
  std::optional<TrialRow> trial(long id, int cell, int trial);  // one stored trial
  // The trials of the cells that have no aggregate yet (an unfinished experiment's partial
  // cells), in (cell, trial) order, read by key range: the finished cells' trials are not read.
  std::vector<TrialRow> trialsOfUnfinishedCells(long id);
  // Streams every trial in (cell, trial) order without holding them all in memory. Throws
  // SqliteError when the experiment was deleted meanwhile (what was read is not all of it).
  // `stop`, asked between pages of 2,000: true ends the read early (then false is returned).
  bool forEachTrial(long id, const std::function<void(const TrialRow&)>& fn, const std::function<bool()>& stop = {});

  void putCell(long id, const CellRow& cell);
  std::vector<CellRow> cells(long id, int since = -1);

  // A generation and the experiment's trials_done, in one transaction.
  void commitGeneration(long id, const GenerationRow& g, long trials_done);
  // An evolution whose run CMA-ES stopped early runs fewer trials than its spec counts.
  void setTrialsTotal(long id, long trials_total);
  std::vector<GenerationRow> generations(long id, bool with_state = false);
  // The last committed generation of a run (with its state).
  std::optional<GenerationRow> lastGeneration(long id, int run);
  void commitRun(long id, const RunRow& r);
  std::vector<RunRow> runs(long id);

  std::vector<ControllerRow> controllers();
  std::optional<ControllerRow> controller(const std::string& name);
  // False if the name exists already.
  bool addController(const ControllerRow& c);

  // Stores an archive as a new experiment, all in one transaction; returns its id. An
  // evolved controller whose name is taken is stored as "<name>-<id>".
  long importExperiment(ExperimentArchive archive);

  // The claim to run experiment `id`; nullopt while another one holds it (another
  // process, or another claim in this one). Always granted for an in-memory database.
  // A held status of it (holdStatus) is stored first: throws what that write throws.
  std::optional<ExperimentClaim> claim(long id);

  // The estimated and actual wall seconds of the last `last` finished experiments that
  // ran for at least `min_seconds`, newest first.
  std::vector<std::pair<double, double>> estimatesAndActuals(int last, double min_seconds);
  // This machine's calibration of the cost model for this executable, if measured.
  std::optional<Calibration> calibration(const std::string& machine, const std::string& binary);
  void saveCalibration(const Calibration& c);
  // What a finished experiment's trials cost here against the calibrated model
  // (table cost_observations).
  struct CostObservation {
    long experiment_id = 0;
    std::string machine, binary, calibrated_at;
    int workers = 0;  // the pool's
    long trials = 0;
    double cpu_seconds = 0, model_seconds = 0;
  };
  void addCostObservation(const CostObservation& o);
  // cpu_seconds / model_seconds of the last `last` observations of this machine, binary,
  // calibration and number of workers, newest first.
  std::vector<double> costRatios(const std::string& machine, const std::string& binary, const std::string& calibrated_at,
                                 int workers, int last);

  std::string integrityCheck();
  std::string path() const { return path_; }

  // Copies what the write-ahead log holds into the database file, so that a copy of the
  // file alone holds every committed experiment (done when an experiment ends, by the
  // server when it has been idle, and at close). `truncate` also empties the log,
  // waiting briefly for readers. True when the file holds every commit.
  bool checkpoint(bool truncate = false);
  // Whether anything was committed since the last complete checkpoint, and how long ago
  // the last commit was.
  bool uncheckpointed() const { return uncheckpointed_.load(); }
  std::chrono::steady_clock::duration sinceLastWrite() const;
  // A consistent copy of the database file `src`, as one file `dest`, while it is in use
  // (SQLite's online backup; `src` is only read: not migrated, not changed). Throws
  // SqliteError.
  static void backup(const std::string& src, const std::string& dest);
  // Throws SqliteError when `path` is in WAL mode, its log is missing and the file holds
  // no table (the data were in that log): opening it would start an empty database.
  static void refuseLostLog(const std::string& path);

  static std::string now();  // ISO 8601 UTC with milliseconds

 private:
  // a read connection from the pool for the lease's lifetime (the writer's, under its
  // lock, for an in-memory database)
  class ReadLease {
   public:
    explicit ReadLease(Storage& s);
    ~ReadLease();
    ReadLease(ReadLease&& o) noexcept
        : storage_(o.storage_), db_(std::exchange(o.db_, nullptr)), writer_lock_(std::move(o.writer_lock_)) {}
    ReadLease(const ReadLease&) = delete;
    Database& db() { return *db_; }

   private:
    Storage* storage_;
    Database* db_ = nullptr;
    std::unique_lock<std::mutex> writer_lock_;
  };
  ReadLease readLease();

  struct HeldStatus {
    Status status = Status::kFailed;
    std::string error;
    ExperimentClaim claim;
  };
  std::mutex held_mutex_;  // guards held_ (taken alone, never around a write)
  std::map<long, HeldStatus> held_;
  // the experiment at the statement's row, a held status in place of the stored one
  ExperimentRow experimentAt(Statement& s, bool with_spec = true);
  std::string filterSql(const ExperimentFilter& f);  // WHERE ..., with held statuses in place

  void migrate();
  long busyTimeoutMs() const;  // SQLite's own wait per statement (at most busy_wait)
  // Every write: `fn` under the writer's lock, in one BEGIN IMMEDIATE transaction that is
  // committed when it returns (rolled back if it throws); returns what `fn` returns.
  // While the database is busy (another process writes, or holds `BEGIN EXCLUSIVE`) the
  // whole transaction is tried again, with the lock released between tries and a
  // growing pause, until options_.busy_wait has passed; then DatabaseBusy is thrown.
  template <typename Fn>
  auto write(Fn&& fn) {
    const auto give_up = std::chrono::steady_clock::now() + options_.busy_wait;
    for (std::chrono::milliseconds pause{10};; pause = std::min(pause * 2, std::chrono::milliseconds(500))) {
      try {
        return writeOnce(fn);
      } catch (const DatabaseBusy&) {
        if (std::chrono::steady_clock::now() + pause > give_up) throw;
      }
      std::this_thread::sleep_for(pause);
    }
  }
  template <typename Fn>
  auto writeOnce(Fn& fn) {
    std::lock_guard<std::mutex> lock(mutex_);
    Transaction tx(*db_);
    if constexpr (std::is_void_v<std::invoke_result_t<Fn&>>) {
      fn();
      tx.commit();
      wrote();
    } else {
      auto result = fn();
      tx.commit();
      wrote();
      return result;
    }
  }
  void wrote() {
    uncheckpointed_ = true;
    last_write_ns_ = std::chrono::steady_clock::now().time_since_epoch().count();
  }
  // statements of the writes above, without the lock or a transaction (write() holds both)
  void insertTrials(long id, const std::vector<TrialRow>& trials);
  void setTrialsDone(long id, long trials_done);
  void storeWallSeconds(long id);  // of a running experiment: wall_seconds up to now
  void storeCompletionMedian(long id);  // over the trials stored now (the list's median)
  void insertCell(long id, const CellRow& c);
  void insertGeneration(long id, const GenerationRow& g);
  void insertRun(long id, const RunRow& r);
  bool insertController(const ControllerRow& c);
  std::string path_;
  const StorageOptions options_;
  std::mutex mutex_;  // the writer: guards db_ (and every statement on it)
  std::unique_ptr<Database> db_;
  // experiments this object set running: since when, and their wall_seconds then (mutex_)
  std::map<long, std::pair<std::chrono::steady_clock::time_point, double>> running_;
  std::atomic<bool> uncheckpointed_{false};
  std::atomic<std::int64_t> last_write_ns_{0};  // steady_clock, of the last commit
  std::mutex readers_mutex_;  // guards readers_ (idle read connections)
  std::vector<std::unique_ptr<Database>> readers_;
};

}  // namespace herdlab::jobs
