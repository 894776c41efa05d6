#include "cli_run.h"

#include <atomic>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

#include "cli_common.h"
#include "herdlab/jobs/results/archive.h"
#include "herdlab/jobs/storage/identity.h"
#include "herdlab/jobs/running/pool.h"
#include "herdlab/jobs/service/experiments.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/spec/spec.h"
#include "herdlab/jobs/storage/storage.h"
#include "herdlab/jobs/estimate/correction.h"
#include "herdlab/jobs/estimate/estimate.h"
#include "progress.h"
#ifdef HERDLAB_HAVE_MPI
#include "herdlab/jobs/running/mpi.h"
#endif

namespace herdlab::cli {
namespace {

struct RunFlags {
  std::string spec_path;
  std::string db = "data/herdlab.db";
  int threads = 2;
  bool threads_given = false;
  std::string command = "run";
  std::optional<long> experiment;  // herdlab resume ID: the stored experiment, not a spec file
  std::string me() const { return "herdlab " + command + ": "; }
  std::string csv_dir, out;
  bool estimate_only = false;
};

bool writeFile(const std::string& path, const std::function<void(std::ostream&)>& fill) {
  std::ofstream out(path, std::ios::binary);
  fill(out);
  out.flush();
  if (!out) {
    std::cerr << "herdlab run: cannot write " << path << "\n";
    return false;
  }
  return true;
}

// Worker threads that stand for other MPI ranks (rank 0 only); null in one process.
#ifdef HERDLAB_HAVE_MPI
using Farm = jobs::mpi::Farm;
#else
// without MPI there is never a farm; this only lets the code below compile unchanged
struct Farm {
  int workers() const { return 0; }
  TrialResult run(int, const WorldConfig&, const TrialSetup&, const StopPredicate&) { return {}; }
  void pump(const std::function<bool()>&) {}
  std::vector<long> trialsByRank() { return {}; }
};
#endif

// The spec to run: the stored experiment's own resolved spec (herdlab resume) or the file's.
std::optional<nlohmann::json> specToRun(const RunFlags& f, jobs::Storage* storage) {
  if (!f.experiment) return readJsonFile(f.command, f.spec_path);
  std::optional<jobs::ExperimentRow> row;
  if (storage) row = storage->experiment(*f.experiment);
  if (!row) {
    std::cerr << f.me() << "no experiment " << *f.experiment << " in " << f.db << "\n";
    return std::nullopt;
  }
  return row->resolved;
}

// Says that an experiment of this same spec, resolved under older defaults, stays apart.
void noteResolvedDifferently(const RunFlags& f, jobs::Storage& storage, const nlohmann::json& spec_json,
                             const jobs::ExperimentSpec& spec, const jobs::ControllerLookup& lookup) {
  for (long older : jobs::resolvedDifferently(storage, spec_json, spec, lookup))
    std::cerr << f.me() << "note: experiment " << older
              << " was submitted with this same spec but resolved under older defaults; it stays as it is"
                 " (herdlab resume " << older << " finishes it), and this run is a new experiment\n";
}

// Resumes experiment `id` unless it is done; false if another process runs it.
bool resumeUnlessDone(const RunFlags& f, jobs::Pool& pool, jobs::Storage& storage, long id) {
  const jobs::ExperimentRow row = *storage.experiment(id);
  if (row.status == jobs::Status::kDone) {
    std::cerr << f.me() << "experiment " << id << " (same spec) is done already; writing its results\n";
    return true;
  }
  std::cerr << f.me() << "resuming experiment " << id << ": " << row.trials_done << " of " << row.trials_total
            << " trials committed\n";
  jobs::Experiments experiments(storage, pool);
  if (const auto resumed = experiments.resume(id); !resumed) {
    std::cerr << f.me() << resumed.refusal().message << " (" << f.db << "); not running it twice\n";
    return false;
  }
  return true;
}

// Waits for experiment `id`, with a progress line: committed trials, generations, and a
// tick per trial this process finishes on top of the `before` committed when it took the
// experiment up (read before that: a short one may be done by the time this starts, and
// counting its trials again read "200% 2/1 trials"). Under MPI, this thread moves the messages.
void waitWithProgress(const RunFlags& f, jobs::Pool& pool, jobs::Storage& storage, long id, long before, Farm* farm) {
  Progress progress("herdlab " + f.command, storage.experiment(id)->trials_total, before);
  progress.committed(before);
  const int token = pool.subscribe([&](const jobs::Event& e) {
    if (e.experiment != id) return;
    if (e.type == jobs::Event::Type::kProgress || e.type == jobs::Event::Type::kGeneration) {
      if (e.total > 0) progress.total(e.total);
      if (e.type == jobs::Event::Type::kProgress) progress.committed(e.done);
    }
    if (e.type == jobs::Event::Type::kGeneration)
      progress.note("run " + std::to_string(e.data["run"].get<int>() + 1) + " gen " +
                    std::to_string(e.data["generation"].get<int>()) + ": best " + std::to_string(e.data["best"].get<double>()));
  });
  std::atomic<bool> stop{false};
  std::thread ticker([&] {
    long seen = 0;
    while (!stop.load()) {
      const long now = pool.stats().trials_done;
      for (; seen < now; ++seen) progress.tick();
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    const long now = pool.stats().trials_done;
    for (; seen < now; ++seen) progress.tick();
  });
  if (farm) {
    std::atomic<bool> finished{false};
    std::thread waiter([&] {
      pool.wait(id);
      finished = true;
    });
    farm->pump([&] { return finished.load(); });
    waiter.join();
  } else {
    pool.wait(id);
  }
  stop = true;
  ticker.join();
  pool.unsubscribe(token);
  progress.line();
}

// Runs the experiment of `spec` to its end on a pool: the stored one of the same resolved
// spec (resumed, or done already), or a new one. Its id, or nullopt on failure.
std::optional<long> runToEnd(const RunFlags& f, jobs::Storage& storage, const nlohmann::json& spec_json,
                             const jobs::ExperimentSpec& spec, const jobs::ControllerLookup& lookup, int workers, Farm* farm) {
  // the same resolved spec is the same experiment: resume it, or reuse its results
  std::optional<long> id = f.experiment ? f.experiment : jobs::findExperiment(storage, spec, lookup);
  if (!id) noteResolvedDifferently(f, storage, spec_json, spec, lookup);
  jobs::PoolOptions options;
  options.workers = workers;
  if (farm)
    options.run_trial = [farm](int worker, const WorldConfig& world, const TrialSetup& setup, const StopPredicate& stop) {
      return farm->run(worker, world, setup, stop);
    };
  jobs::Pool pool(storage, options);
  long before = 0;
  if (id) {
    if (const std::optional<jobs::ExperimentRow> row = storage.experiment(*id)) before = row->trials_done;
    if (!resumeUnlessDone(f, pool, storage, *id)) return std::nullopt;
  } else {
    id = pool.submit(spec_json);
    std::cerr << f.me() << "experiment " << *id << " (" << spec.totalTrials() << " trials) in " << f.db << "\n";
  }
  waitWithProgress(f, pool, storage, *id, before, farm);
  std::cerr << f.me() << "ran " << pool.stats().trials_done << " trials in this process\n";
  if (farm) {
    std::cerr << f.me() << "trials by rank:";
    for (long n : farm->trialsByRank()) std::cerr << ' ' << n;
    std::cerr << "\n";
  }
  return id;
}

// The results of experiment `id`: printed, and written to --csv and --out if given.
int writeResults(const RunFlags& f, jobs::Storage& storage, long id, const jobs::ControllerLookup& lookup) {
  const jobs::ExperimentRow row = *storage.experiment(id);
  const jobs::ExperimentSpec stored = jobs::parseSpec(row.resolved, lookup);
  bool ok = true;
  if (!f.csv_dir.empty()) {
    const std::string dir = f.csv_dir + "/";
    ok &= writeFile(dir + "trials.csv", [&](std::ostream& o) { jobs::writeTrialsCsv(storage, row, stored, o); });
    if (!stored.evolution)
      ok &= writeFile(dir + "cells.csv", [&](std::ostream& o) { jobs::writeCellsCsv(storage, row, stored, o); });
    else
      ok &= writeFile(dir + "generations.csv", [&](std::ostream& o) { jobs::writeGenerationsCsv(storage, row, o); });
  }
  nlohmann::json results = jobs::resultsToJson(storage, row);
  results["experiment"] = jobs::experimentToJson(row);
  // the file also carries everything herdlab import needs
  if (!f.out.empty())
    ok &= writeFile(f.out, [&](std::ostream& o) {
      nlohmann::json file = results;
      if (row.status == jobs::Status::kDone) file["archive"] = jobs::archiveToJson(storage, row);
      o << file.dump() << "\n";
    });
  std::cout << results.dump(2) << "\n";
  if (row.status != jobs::Status::kDone) {
    std::cerr << f.me() << "experiment " << id << " ended " << jobs::statusName(row.status)
              << (row.error.empty() ? "" : ": " + row.error) << "\n";
    return kExitFailure;
  }
  return ok ? kExitOk : kExitFailure;
}

int runExperiment(const RunFlags& f, Farm* farm) {
  // stored controller names resolve against the database, if there is one already; an
  // invalid spec writes nothing, not even a new database
  std::unique_ptr<jobs::Storage> storage;
  if (std::filesystem::exists(f.db)) storage = std::make_unique<jobs::Storage>(f.db);
  const std::optional<nlohmann::json> spec_json = specToRun(f, storage.get());
  if (!spec_json) return kExitUsage;
  jobs::ControllerLookup lookup = [&](const std::string& name) -> std::optional<Controller> {
    if (!storage) return std::nullopt;
    if (auto c = storage->controller(name)) return c->values;
    return std::nullopt;
  };
  const int workers = farm ? farm->workers() : f.threads;
  std::optional<jobs::ExperimentSpec> spec;
  try {
    spec = jobs::parseSpec(*spec_json, lookup);
  } catch (const jobs::ValidationError& e) {
    // herdlab resume has no spec file: its experiment's stored spec is what is invalid
    const std::string where = f.experiment ? "experiment " + std::to_string(*f.experiment) + "'s stored spec" : f.spec_path;
    for (const auto& p : e.problems()) std::cerr << f.me() << where << ": " << (p.pointer.empty() ? "/" : p.pointer) << ": " << p.problem << "\n";
    return kExitUsage;
  }
  if (f.estimate_only) {
    // this machine's calibration, from the database if there is one (and stored there),
    // corrected by the experiments finished there on as many workers
    const jobs::CostModel model = storage ? jobs::correctedModelFor(*storage, workers) : jobs::costModelHere();
    std::cout << jobs::estimateToJson(jobs::estimate(*spec, workers, model)).dump(2) << "\n";
    return kExitOk;
  }
  if (!f.csv_dir.empty()) std::filesystem::create_directories(f.csv_dir);
  if (!storage) storage = std::make_unique<jobs::Storage>(f.db);
  const std::optional<long> id = runToEnd(f, *storage, *spec_json, *spec, lookup, workers, farm);
  if (!id) return kExitFailure;
  return writeResults(f, *storage, *id, lookup);
}

#ifdef HERDLAB_HAVE_MPI
// Under mpirun/srun: rank 0 runs the experiment, the other ranks run its trials.
int runUnderMpi(const RunFlags& f) {
  // one thread per rank unless told otherwise: MPI users start a rank per core
  const int threads = f.threads_given ? f.threads : 1;
  std::optional<jobs::mpi::Session> session;
  try {
    session.emplace();
  } catch (const std::exception& e) {
    std::cerr << f.me() << "MPI: " << e.what() << "\n";
    return kExitFailure;
  }
  const std::vector<int> threads_by_rank = session->exchangeThreads(threads);
  if (session->rank() != 0) {
    jobs::mpi::serveTrials(threads);
    return kExitOk;
  }
  Farm farm(threads_by_rank);
  std::cerr << f.me() << "MPI, " << session->size() << " ranks, " << farm.workers() << " worker threads\n";
  return runExperiment(f, &farm);  // then ~Farm releases the other ranks
}
#endif

int runRun(const RunFlags& f) {
  if (f.threads < 1 || f.threads > 1024) {
    std::cerr << f.me() << "--threads: must be an integer in [1, 1024]\n";
    return kExitUsage;
  }
#ifdef HERDLAB_HAVE_MPI
  if (jobs::mpi::launched()) return runUnderMpi(f);
#endif
  return runExperiment(f, nullptr);
}

}  // namespace

namespace {
// The flags run and resume share; returns --threads, whose default depends on MPI.
CLI::Option* addRunFlags(CLI::App* cmd, RunFlags& f) {
  cmd->add_option("--db", f.db, "SQLite database (created if missing; shared with herdlab serve)")->capture_default_str();
  CLI::Option* threads = cmd->add_option("--threads", f.threads,
                                         "Worker threads (same results for any count); under MPI per rank, default 1")
                             ->capture_default_str();
  cmd->add_option("--csv", f.csv_dir, "Write trials.csv, cells.csv (or generations.csv) into this directory");
  cmd->add_option("--out", f.out, "Write the JSON results to this file, with everything herdlab import needs (they are also printed)");
  return threads;
}
}  // namespace

std::function<int()> addResumeCommand(CLI::App& app) {
  auto f = std::make_shared<RunFlags>();
  f->command = "resume";
  CLI::App* cmd = app.add_subcommand("resume", "Finish a stored experiment by its id (no spec file needed), as herdlab run would");
  cmd->add_option("id", f->experiment, "The experiment's id in --db")->required()->check(wholeNumber(1, std::numeric_limits<long>::max()));
  CLI::Option* threads = addRunFlags(cmd, *f);
  return [f, threads] {
    f->threads_given = threads->count() > 0;
    return runRun(*f);
  };
}

std::function<int()> addRunCommand(CLI::App& app) {
  auto f = std::make_shared<RunFlags>();
  CLI::App* cmd = app.add_subcommand("run", "Run an experiment spec (docs/model.md §7) to completion, resuming it if it was interrupted");
  cmd->add_option("spec", f->spec_path, "The experiment spec (JSON file)")->required();
  CLI::Option* threads = addRunFlags(cmd, *f);
  cmd->add_flag("--estimate", f->estimate_only, "Print the cost (trials, simulated and wall seconds) and exit");
  return [f, threads] {
    f->threads_given = threads->count() > 0;
    return runRun(*f);
  };
}

}  // namespace herdlab::cli
