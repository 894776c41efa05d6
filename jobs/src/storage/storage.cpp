#include "herdlab/jobs/storage/storage.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <cstdio>
#include <map>
#include <tuple>

#include "herdlab/jobs/storage/migrations.h"

namespace herdlab::jobs {

using nlohmann::json;

namespace {
// SQLite's own wait for a lock, per statement; write() tries again after it, up to
// StorageOptions::busy_wait in all
constexpr int kBusyTimeoutMs = 1000;

const char* kStatusNames[] = {"queued", "running", "done", "failed", "cancelled"};

json parseOr(const std::string& text, json fallback = nullptr) {
  if (text.empty()) return fallback;
  return json::parse(text, nullptr, false);
}

Controller controllerFrom(const std::string& text) {
  Controller c{};
  const json j = json::parse(text);
  for (std::size_t k = 0; k < 8 && k < j.size(); ++k) c[k] = j[k].get<double>();
  return c;
}

// The JSON path (SQLite's) of a filter's field of the resolved spec: "world.passive.mu"
// -> $.world.passive.mu, "shepherds" -> $.params.shepherds, and a sweep's world field
// "parameters.init_region.side" -> $.params.parameters."init_region.side" (one key).
// Paths hold only letters, digits, '_' and '.' (Api checks), and are bound, never spliced.
std::string specPath(const std::string& field) {
  if (field.rfind("world.", 0) == 0) return "$." + field;
  if (field.rfind("parameters.", 0) == 0) return "$.params.parameters.\"" + field.substr(11) + "\"";
  return "$.params." + field;
}

// `status_sql`: the condition on the status (?2). Parameters: ?1 kind, ?2 status, ?3 name,
// ?4 and ?5 the page, ?6 tag, ?7 controller, ?8 least mean success, ?9 created after,
// then a path and its value per params filter from ?10.
std::string filterSql(const ExperimentFilter& f, const std::string& status_sql = "status = ?2") {
  std::string where = " WHERE 1";
  if (f.kind) where += " AND kind = ?1";
  if (f.status) where += " AND " + status_sql;
  if (f.name_contains) where += " AND instr(lower(name), lower(?3)) > 0";
  if (f.tag) where += " AND EXISTS (SELECT 1 FROM json_each(tags) WHERE value = ?6)";
  if (f.controller)
    where +=
        " AND (json_extract(resolved, '$.params.controller.name') = ?7"
        " OR json_extract(resolved, '$.params.controller_name') = ?7"
        " OR EXISTS (SELECT 1 FROM json_each(resolved, '$.params.controllers') WHERE json_extract(value, '$.name') = ?7))";
  if (f.min_success) where += " AND stored_trials > 0 AND success_sum / stored_trials >= ?8";
  if (f.created_after) where += " AND created_at >= ?9";
  for (std::size_t i = 0; i < f.params.size(); ++i) {
    std::string path = "?", value = "?";  // (not "?" + std::to_string(): GCC 12's -Wrestrict false positive)
    path += std::to_string(10 + 2 * i);
    value += std::to_string(11 + 2 * i);
    // a value, or a list holding it (json_each of a value is that value)
    where += " AND EXISTS (SELECT 1 FROM json_each(resolved, " + path + ") WHERE value = " + value + ")";
  }
  return where;
}

void bindFilter(Statement& s, const ExperimentFilter& f) {
  if (f.kind) s.bind(1, *f.kind);
  if (f.status) s.bind(2, *f.status);
  if (f.name_contains) s.bind(3, *f.name_contains);
  if (f.tag) s.bind(6, *f.tag);
  if (f.controller) s.bind(7, *f.controller);
  if (f.min_success) s.bind(8, *f.min_success);
  if (f.created_after) s.bind(9, *f.created_after);
  for (std::size_t i = 0; i < f.params.size(); ++i) {
    const int at = 10 + 2 * static_cast<int>(i);
    s.bind(at, specPath(f.params[i].first));
    const nlohmann::json& v = f.params[i].second;
    if (v.is_number()) s.bind(at + 1, v.get<double>());
    else if (v.is_boolean()) s.bind(at + 1, v.get<bool>() ? 1 : 0);
    else s.bind(at + 1, v.is_string() ? v.get<std::string>() : v.dump());
  }
}

// each sort field's SQL expression (a fixed list: nothing from the request reaches SQL)
const std::vector<std::pair<std::string, std::string>>& sortExpressions() {
  static const std::vector<std::pair<std::string, std::string>> e = {
      {"name", "name COLLATE NOCASE"},
      {"kind", "kind"},
      {"status", "status"},
      {"created", "id"},
      {"started", "started_at"},
      {"finished", "finished_at"},
      {"duration", "(julianday(coalesce(finished_at, strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))) - julianday(started_at))"},
      {"estimate", "json_extract(estimate, '$.wall_seconds')"},
      {"progress", "(CAST(trials_done AS REAL) / max(trials_total, 1))"},
      {"trials", "trials_total"},
      {"mean_success", "(success_sum / nullif(stored_trials, 0))"},
      {"completed", "(CAST(completed_trials AS REAL) / nullif(stored_trials, 0))"},
      {"median_completion_time", "(CASE WHEN completion_median_of = stored_trials THEN completion_median END)"},
      {"best_fitness", "best_fitness"},
  };
  return e;
}

constexpr const char* kExperimentColumns =
    "id, name, kind, spec, resolved, spec_hash, status, created_at, started_at, finished_at, trials_total, "
    "trials_done, estimate, error, summary, resumed_at, resumed_done, herdlab_version, git_commit, box2d_version, compiler, "
    "wall_seconds, stored_trials, success_sum, completed_trials, best_fitness, completion_median, completion_median_of, tags, notes";

// Listings skip the submitted spec (with the resolved one, the largest columns; the
// resolved spec gives the list its key parameters).
ExperimentRow readExperiment(Statement& s, bool with_spec = true) {
  ExperimentRow r;
  r.id = static_cast<long>(s.columnInt(0));
  r.name = s.columnText(1);
  r.kind = s.columnText(2);
  if (with_spec) r.spec = parseOr(s.columnText(3));
  r.resolved = parseOr(s.columnText(4));
  r.spec_hash = s.columnText(5);
  r.status = statusFromName(s.columnText(6)).value_or(Status::kFailed);
  r.created_at = s.columnText(7);
  r.started_at = s.columnText(8);
  r.finished_at = s.columnText(9);
  r.trials_total = static_cast<long>(s.columnInt(10));
  r.trials_done = static_cast<long>(s.columnInt(11));
  r.estimate = parseOr(s.columnText(12));
  r.error = s.columnText(13);
  r.summary = parseOr(s.columnText(14));
  r.resumed_at = s.columnText(15);
  r.resumed_done = static_cast<long>(s.columnInt(16));
  if (!s.columnIsNull(17))
    r.provenance = Provenance{s.columnText(17), s.columnText(18), s.columnText(19), s.columnText(20)};
  if (!s.columnIsNull(21)) r.wall_seconds = s.columnDouble(21);
  // the list's aggregates (migration 7), kept as trials and generations are committed
  r.stored_trials = static_cast<long>(s.columnInt(22));
  if (r.stored_trials > 0) {
    r.mean_success = s.columnDouble(23) / static_cast<double>(r.stored_trials);
    r.completed_share = static_cast<double>(s.columnInt(24)) / static_cast<double>(r.stored_trials);
  }
  r.best_fitness = s.columnOptionalDouble(25);
  r.median_current = !s.columnIsNull(27) && s.columnInt(27) == r.stored_trials;
  if (r.median_current) r.median_completion_time = s.columnOptionalDouble(26);
  const nlohmann::json tags = parseOr(s.columnText(28));
  if (tags.is_array())
    for (const nlohmann::json& t : tags)
      if (t.is_string()) r.tags.push_back(t.get<std::string>());
  r.notes = s.columnText(29);
  return r;
}

constexpr const char* kGenerationColumns =
    "run, generation, best, median, mean, sigma, best_so_far, best_so_far_fitness, mean_values, mean_eval_trials, "
    "mean_eval_fitness, mean_eval_success";

// columns: kGenerationColumns, then state
GenerationRow readGeneration(Statement& s, bool with_state) {
  GenerationRow g;
  g.run = static_cast<int>(s.columnInt(0));
  g.generation = static_cast<int>(s.columnInt(1));
  g.best = s.columnDouble(2);
  g.median = s.columnDouble(3);
  g.mean = s.columnDouble(4);
  g.sigma = s.columnDouble(5);
  g.best_so_far = controllerFrom(s.columnText(6));
  g.best_so_far_fitness = s.columnDouble(7);
  if (!s.columnIsNull(8)) g.mean_values = controllerFrom(s.columnText(8));
  if (!s.columnIsNull(9))
    g.mean_evaluation = MeanEvaluation{static_cast<int>(s.columnInt(9)), s.columnDouble(10), s.columnDouble(11)};
  if (with_state) g.state = json::parse(s.columnText(12));
  return g;
}

TrialRow readTrial(Statement& s) {
  TrialRow t;
  t.cell = static_cast<int>(s.columnInt(0));
  t.trial = static_cast<int>(s.columnInt(1));
  t.seed = std::stoull(s.columnText(2));
  t.success = s.columnDouble(3);
  t.completion_time = s.columnOptionalDouble(4);
  t.fitness = s.columnDouble(5);
  t.warning = s.columnText(6);
  return t;
}
}  // namespace

const char* statusName(Status s) { return kStatusNames[static_cast<int>(s)]; }
std::optional<Status> statusFromName(const std::string& s) {
  for (int i = 0; i < 5; ++i)
    if (s == kStatusNames[i]) return static_cast<Status>(i);
  return std::nullopt;
}
bool isFinal(Status s) { return s == Status::kDone || s == Status::kFailed || s == Status::kCancelled; }

std::string Storage::now() {
  const auto t = std::chrono::system_clock::now();
  const std::time_t secs = std::chrono::system_clock::to_time_t(t);
  const long ms = static_cast<long>(std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count() % 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  char out[48];
  std::snprintf(out, sizeof out, "%s.%03ldZ", buf, ms);
  return out;
}

Storage::ReadLease::ReadLease(Storage& s) : storage_(&s) {
  if (s.path_ == ":memory:") {
    // one in-memory database per connection: read through the writer's
    writer_lock_ = std::unique_lock<std::mutex>(s.mutex_);
    db_ = s.db_.get();
    return;
  }
  std::lock_guard<std::mutex> lock(s.readers_mutex_);
  if (!s.readers_.empty()) {
    db_ = s.readers_.back().release();
    s.readers_.pop_back();
  }
  if (!db_) {
    db_ = new Database(s.path_);
    db_->exec("PRAGMA busy_timeout = " + std::to_string(s.busyTimeoutMs()));
    db_->exec("PRAGMA query_only = ON");
  }
}

Storage::ReadLease::~ReadLease() {
  if (writer_lock_.owns_lock() || !db_) return;
  std::lock_guard<std::mutex> lock(storage_->readers_mutex_);
  storage_->readers_.emplace_back(db_);
}

Storage::ReadLease Storage::readLease() { return ReadLease(*this); }

long Storage::busyTimeoutMs() const { return std::min<long>(kBusyTimeoutMs, static_cast<long>(options_.busy_wait.count())); }

int Storage::schemaVersion() { return migrations().empty() ? 0 : migrations().back().version; }

// A database file in WAL mode whose log is gone while the file holds no schema: every
// commit was in that log (never checkpointed), and opening it would start an empty
// database in its place. Read from the file's header (sqlite.org/fileformat.html: bytes
// 18-19 are 2 in WAL mode, 40-43 the schema cookie, 60-63 the user version).
void Storage::refuseLostLog(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec) || std::filesystem::exists(path + "-wal", ec)) return;
  unsigned char header[100] = {};
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return;
  const std::size_t n = std::fread(header, 1, sizeof header, f);
  std::fclose(f);
  if (n < sizeof header || std::memcmp(header, "SQLite format 3", 16) != 0) return;
  auto word = [&](int at) {
    return (std::uint32_t(header[at]) << 24) | (std::uint32_t(header[at + 1]) << 16) | (std::uint32_t(header[at + 2]) << 8) | header[at + 3];
  };
  const bool wal = header[18] == 2 && header[19] == 2;
  if (wal && word(40) == 0 && word(60) == 0)
    throw SqliteError("database " + path + " is in WAL mode but its write-ahead log (" + path +
                      "-wal) is missing, and the file alone holds no table: its data were in that log. "
                      "Put the log back beside it (or restore a backup made with `herdlab backup`); "
                      "herdlab does not start an empty database in its place (if it never held anything, delete it)");
}

Storage::Storage(const std::string& path, StorageOptions options) : path_(path), options_(options) {
  if (path != ":memory:") {
    const std::filesystem::path parent = std::filesystem::path(path).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent);
    refuseLostLog(path);
  }
  db_ = std::make_unique<Database>(path);
  db_->exec("PRAGMA busy_timeout = " + std::to_string(busyTimeoutMs()));
  db_->exec("PRAGMA journal_mode = WAL");
  db_->exec("PRAGMA synchronous = NORMAL");
  db_->exec("PRAGMA foreign_keys = ON");
  migrate();
  uncheckpointed_ = true;
  // the list's median of experiments that ended before migration 7, or whose trials
  // changed since (an import), once
  write([&] {
    std::vector<long> stale;
    {
      Statement q(*db_, "SELECT id FROM experiments WHERE status IN ('done', 'failed', 'cancelled') "
                        "AND completion_median_of IS NOT stored_trials");
      while (q.step()) stale.push_back(static_cast<long>(q.columnInt(0)));
    }
    for (long id : stale) storeCompletionMedian(id);
  });
  // the presets of docs/model.md §5, always present
  for (const NamedController& p : presetControllers()) {
    ControllerRow c{p.name, p.values, "preset", std::nullopt, p.description, now()};
    addController(c);
  }
}

Storage::~Storage() {
  try {
    checkpoint();  // never waits; closing the last connection also empties the log
  } catch (const std::exception&) {
    // closing the last connection checkpoints too; a database that cannot be written
    // keeps its log, which the next open reads
  }
}

bool Storage::checkpoint(bool truncate) {
  if (path_ == ":memory:") return true;
  std::lock_guard<std::mutex> lock(mutex_);
  // (a commit after this one sets it again)
  uncheckpointed_ = false;
  const bool all = db_->checkpoint(truncate ? Database::Checkpoint::kTruncate : Database::Checkpoint::kPassive);
  if (!all) uncheckpointed_ = true;
  return all;
}

std::chrono::steady_clock::duration Storage::sinceLastWrite() const {
  return std::chrono::steady_clock::now().time_since_epoch() - std::chrono::steady_clock::duration(last_write_ns_.load());
}

void Storage::backup(const std::string& src, const std::string& dest) {
  refuseLostLog(src);
  Database db(src, /*read_only=*/true);
  db.exec("PRAGMA busy_timeout = " + std::to_string(kBusyTimeoutMs));
  db.backupTo(dest);
}

void Storage::migrate() {
  std::lock_guard<std::mutex> lock(mutex_);
  auto userVersion = [&] {
    Statement v(*db_, "PRAGMA user_version");
    v.step();
    return static_cast<int>(v.columnInt(0));
  };
  const int current = userVersion();
  if (current > schemaVersion())
    throw SqliteError("database " + path_ + " has schema version " + std::to_string(current) +
                      ", newer than this herdlab (" + std::to_string(schemaVersion()) + ")");
  if (current == schemaVersion()) return;
  // a migration may rebuild a table that others reference (003): with foreign keys on,
  // dropping the old one would delete every row that points to it. The pragma has no
  // effect inside a transaction, so it is set around them; each migration checks that
  // every reference still holds before it commits.
  db_->exec("PRAGMA foreign_keys = OFF");
  struct KeysBackOn {
    Database& db;
    ~KeysBackOn() {
      try {
        db.exec("PRAGMA foreign_keys = ON");
      } catch (...) {
      }
    }
  } keys_back_on{*db_};
  for (const Migration& m : migrations()) {
    Transaction tx(*db_);
    // read again under the write lock: another process may have migrated meanwhile
    if (m.version <= userVersion()) continue;
    db_->exec(m.sql);
    Statement check(*db_, "PRAGMA foreign_key_check");
    if (check.step()) throw SqliteError("migration " + m.name + " broke a reference in table " + check.columnText(0));
    db_->exec("PRAGMA user_version = " + std::to_string(m.version));
    tx.commit();
  }
}

long Storage::createExperiment(const std::string& name, const std::string& kind, const json& spec,
                               const json& resolved, const std::string& spec_hash, long trials_total,
                               const json& estimate, const Provenance& provenance) {
  return write([&] {
    Statement s(*db_,
                "INSERT INTO experiments (name, kind, spec, resolved, spec_hash, status, created_at, trials_total, estimate, "
                "herdlab_version, git_commit, box2d_version, compiler) "
                "VALUES (?1, ?2, ?3, ?4, ?5, 'queued', ?6, ?7, ?8, ?9, ?10, ?11, ?12)");
    s.bind(1, name).bind(2, kind).bind(3, spec.dump()).bind(4, resolved.dump()).bind(5, spec_hash).bind(6, now());
    s.bind(7, trials_total).bind(8, estimate.dump());
    s.bind(9, provenance.herdlab_version).bind(10, provenance.git_commit).bind(11, provenance.box2d_version);
    s.bind(12, provenance.compiler);
    s.run();
    return static_cast<long>(db_->lastInsertId());
  });
}

std::optional<ExperimentRow> Storage::experiment(long id) {
  ReadLease lease = readLease();
  Statement s(lease.db(), (std::string("SELECT ") + kExperimentColumns + " FROM experiments WHERE id = ?1").c_str());
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return experimentAt(s);
}

const std::vector<std::string>& experimentSortFields() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& [name, sql] : sortExpressions()) n.push_back(name);
    return n;
  }();
  return names;
}

std::vector<ExperimentRow> Storage::experiments(const ExperimentFilter& f) {
  std::string expr = "id";
  for (const auto& [name, sql] : sortExpressions())
    if (name == f.sort) expr = sql;
  const std::string order = " ORDER BY " + expr + " IS NULL, " + expr + (f.ascending ? " ASC" : " DESC") + ", id DESC";
  ReadLease lease = readLease();
  const std::string sql = std::string("SELECT ") + kExperimentColumns + " FROM experiments" +
                          filterSql(f) + order + " LIMIT ?4 OFFSET ?5";
  Statement s(lease.db(), sql.c_str());
  bindFilter(s, f);
  s.bind(4, f.limit).bind(5, f.offset);
  std::vector<ExperimentRow> out;
  while (s.step()) {
    out.push_back(experimentAt(s, false));
  }
  return out;
}

std::string Storage::filterSql(const ExperimentFilter& f) {
  std::lock_guard<std::mutex> lock(held_mutex_);
  if (!f.status || held_.empty()) return herdlab::jobs::filterSql(f);
  // a held status counts, not the stored one it stands in for (ids are numbers: no text
  // from a request reaches the SQL)
  std::string held, held_here;
  for (const auto& [id, h] : held_) {
    if (!held.empty()) held += ',';
    held += std::to_string(id);
    if (statusName(h.status) != *f.status) continue;
    if (!held_here.empty()) held_here += ',';
    held_here += std::to_string(id);
  }
  return herdlab::jobs::filterSql(f, "((status = ?2 AND id NOT IN (" + held + ")) OR id IN (" + held_here + "))");
}

ExperimentRow Storage::experimentAt(Statement& s, bool with_spec) {
  ExperimentRow row = readExperiment(s, with_spec);
  std::lock_guard<std::mutex> lock(held_mutex_);
  const auto it = held_.find(row.id);
  if (it == held_.end()) return row;
  row.status = it->second.status;
  row.error = it->second.error;
  row.status_stored = false;
  return row;
}

void Storage::holdStatus(long id, Status status, const std::string& error, ExperimentClaim claim) {
  std::lock_guard<std::mutex> lock(held_mutex_);
  held_[id] = HeldStatus{status, error, std::move(claim)};
}

std::size_t Storage::heldStatuses() {
  std::lock_guard<std::mutex> lock(held_mutex_);
  return held_.size();
}

std::size_t Storage::storeHeldStatuses() {
  std::vector<std::tuple<long, Status, std::string>> todo;
  {
    std::lock_guard<std::mutex> lock(held_mutex_);
    for (const auto& [id, h] : held_) todo.emplace_back(id, h.status, h.error);
  }
  for (const auto& [id, status, error] : todo) {
    try {
      setStatus(id, status, error);  // (forgets it, and its claim, once stored)
    } catch (const std::exception&) {
      // still refused: tried again at the next call
    }
  }
  return heldStatuses();
}

long Storage::countExperiments(const ExperimentFilter& f) {
  ReadLease lease = readLease();
  const std::string sql = "SELECT count(*) FROM experiments" + filterSql(f);
  Statement s(lease.db(), sql.c_str());
  bindFilter(s, f);
  s.step();
  return static_cast<long>(s.columnInt(0));
}

std::optional<long> Storage::findByHash(const std::string& hash) {
  ReadLease lease = readLease();
  Statement s(lease.db(), "SELECT id FROM experiments WHERE spec_hash = ?1 ORDER BY id DESC LIMIT 1");
  s.bind(1, hash);
  if (!s.step()) return std::nullopt;
  return static_cast<long>(s.columnInt(0));
}

std::vector<ExperimentRow> Storage::experimentsNamed(const std::string& kind, const std::string& name) {
  ReadLease lease = readLease();
  const std::string sql = std::string("SELECT ") + kExperimentColumns +
                          " FROM experiments WHERE kind = ?1 AND name = ?2 ORDER BY id DESC";
  Statement s(lease.db(), sql.c_str());
  s.bind(1, kind).bind(2, name);
  std::vector<ExperimentRow> out;
  while (s.step()) {
    out.push_back(experimentAt(s));
  }
  return out;
}

std::vector<long> Storage::unfinished() {
  ReadLease lease = readLease();
  Statement s(lease.db(), "SELECT id FROM experiments WHERE status IN ('queued', 'running') ORDER BY id");
  std::vector<long> out;
  while (s.step()) out.push_back(static_cast<long>(s.columnInt(0)));
  return out;
}

void Storage::setStatus(long id, Status status, const std::string& error) {
  write([&] {
    // the time it runs: from here to its last commit or status change (wall_seconds)
    if (status == Status::kRunning) {
      Statement base(*db_, "SELECT coalesce(wall_seconds, 0) FROM experiments WHERE id = ?1");
      base.bind(1, id);
      running_[id] = {std::chrono::steady_clock::now(), base.step() ? base.columnDouble(0) : 0.0};
    } else {
      storeWallSeconds(id);  // (forgotten below, once this has been committed)
    }
    const char* sql =
        status == Status::kRunning
            ? "UPDATE experiments SET status = ?2, started_at = coalesce(started_at, ?3), resumed_at = ?3, "
              "resumed_done = trials_done, error = NULL WHERE id = ?1"
        : isFinal(status) ? "UPDATE experiments SET status = ?2, finished_at = ?3, error = ?4 WHERE id = ?1"
                          : "UPDATE experiments SET status = ?2, finished_at = NULL, error = NULL WHERE id = ?1";
    Statement s(*db_, sql);
    s.bind(1, id).bind(2, statusName(status));
    if (status != Status::kQueued) s.bind(3, now());
    if (isFinal(status)) {
      if (error.empty()) s.bindNull(4);
      else s.bind(4, error);
    }
    s.run();
    if (isFinal(status)) storeCompletionMedian(id);
  });
  {
    // stored: a status held for it is out of date (and its claim, if any, goes with it)
    std::lock_guard<std::mutex> held_lock(held_mutex_);
    held_.erase(id);
  }
  if (status != Status::kRunning) {
    std::lock_guard<std::mutex> lock(mutex_);
    running_.erase(id);
  }
  // an experiment that ended is in the database file itself, not only in the log
  if (isFinal(status)) {
    try {
      checkpoint();
    } catch (const SqliteError&) {
      // the next checkpoint (idle, or at close) copies it
    }
  }
}

void Storage::storeCompletionMedian(long id) {
  std::vector<std::optional<double>> times;
  {
    Statement t(*db_, "SELECT completion_time FROM trials WHERE experiment_id = ?1");
    t.bind(1, id);
    while (t.step()) times.push_back(t.columnOptionalDouble(0));
  }
  Statement s(*db_, "UPDATE experiments SET completion_median = ?2, completion_median_of = ?3 WHERE id = ?1");
  s.bind(1, id).bind(2, quantileWithNever(times, 0.5)).bind(3, static_cast<long>(times.size()));
  s.run();
}

void Storage::setSummary(long id, const json& summary) {
  write([&] {
    Statement s(*db_, "UPDATE experiments SET summary = ?2 WHERE id = ?1");
    s.bind(1, id).bind(2, summary.dump());
    s.run();
  });
}

bool Storage::deleteExperiment(long id) {
  const bool deleted = write([&] {
    Statement s(*db_, "DELETE FROM experiments WHERE id = ?1");
    s.bind(1, id);
    s.run();
    return db_->changes() > 0;
  });
  std::lock_guard<std::mutex> lock(held_mutex_);
  held_.erase(id);
  return deleted;
}

bool Storage::setLabels(long id, const Labels& labels) {
  return write([&] {
    Statement s(*db_,
                "UPDATE experiments SET name = coalesce(?2, name), tags = coalesce(?3, tags), notes = coalesce(?4, notes) "
                "WHERE id = ?1");
    s.bind(1, id);
    if (labels.name) s.bind(2, *labels.name);
    if (labels.tags) s.bind(3, nlohmann::json(*labels.tags).dump());
    if (labels.notes) s.bind(4, *labels.notes);
    s.run();
    return db_->changes() > 0;
  });
}

std::map<std::string, long> Storage::countByStatus() {
  ReadLease lease = readLease();
  std::map<std::string, long> out;
  for (const char* n : kStatusNames) out[n] = 0;
  Statement s(lease.db(), "SELECT status, count(*) FROM experiments GROUP BY status");
  while (s.step()) out[s.columnText(0)] = static_cast<long>(s.columnInt(1));
  // a held status in place of the stored one it stands in for
  std::lock_guard<std::mutex> held_lock(held_mutex_);
  for (const auto& [id, h] : held_) {
    Statement stored(lease.db(), "SELECT status FROM experiments WHERE id = ?1");
    stored.bind(1, id);
    if (!stored.step()) continue;
    --out[stored.columnText(0)];
    ++out[statusName(h.status)];
  }
  return out;
}

void Storage::commitTrials(long id, const std::vector<TrialRow>& trials, long trials_done) {
  write([&] {
    insertTrials(id, trials);
    setTrialsDone(id, trials_done);
    storeWallSeconds(id);
  });
}

void Storage::setTrialsDone(long id, long trials_done) {
  Statement up(*db_, "UPDATE experiments SET trials_done = ?2 WHERE id = ?1");
  up.bind(1, id).bind(2, trials_done);
  up.run();
}

void Storage::storeWallSeconds(long id) {
  const auto it = running_.find(id);
  if (it == running_.end()) return;
  const double s = it->second.second + std::chrono::duration<double>(std::chrono::steady_clock::now() - it->second.first).count();
  Statement up(*db_, "UPDATE experiments SET wall_seconds = ?2 WHERE id = ?1");
  up.bind(1, id).bind(2, s);
  up.run();
}

std::vector<std::pair<double, double>> Storage::estimatesAndActuals(int last, double min_seconds) {
  ReadLease lease = readLease();
  Statement s(lease.db(),
              "SELECT json_extract(estimate, '$.wall_seconds'), wall_seconds FROM experiments "
              "WHERE status = 'done' AND wall_seconds >= ?2 AND json_valid(estimate) "
              "AND json_type(estimate, '$.wall_seconds') IN ('real', 'integer') ORDER BY finished_at DESC, id DESC LIMIT ?1");
  s.bind(1, last).bind(2, min_seconds);
  std::vector<std::pair<double, double>> out;
  while (s.step()) out.emplace_back(s.columnDouble(0), s.columnDouble(1));
  return out;
}

std::optional<Calibration> Storage::calibration(const std::string& machine, const std::string& binary) {
  ReadLease lease = readLease();
  Statement s(lease.db(), "SELECT model FROM calibrations WHERE machine = ?1 AND binary = ?2");
  s.bind(1, machine).bind(2, binary);
  if (!s.step()) return std::nullopt;
  try {
    return Calibration::fromJson(json::parse(s.columnText(0)));
  } catch (const std::exception&) {
    return std::nullopt;  // unreadable: measured again
  }
}

void Storage::saveCalibration(const Calibration& c) {
  write([&] {
    Statement s(*db_, "INSERT OR REPLACE INTO calibrations (machine, binary, measured_at, model) VALUES (?1, ?2, ?3, ?4)");
    s.bind(1, c.machine).bind(2, c.binary).bind(3, c.measured_at).bind(4, c.toJson().dump());
    s.run();
  });
}

void Storage::addCostObservation(const CostObservation& o) {
  write([&] {
    Statement s(*db_,
                "INSERT INTO cost_observations (experiment_id, machine, binary, calibrated_at, observed_at, workers, "
                "trials, cpu_seconds, model_seconds) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)");
    s.bind(1, o.experiment_id).bind(2, o.machine).bind(3, o.binary).bind(4, o.calibrated_at).bind(5, now());
    s.bind(6, o.workers).bind(7, o.trials).bind(8, o.cpu_seconds).bind(9, o.model_seconds);
    s.run();
  });
}

std::vector<double> Storage::costRatios(const std::string& machine, const std::string& binary,
                                        const std::string& calibrated_at, int workers, int last) {
  ReadLease lease = readLease();
  Statement s(lease.db(),
              "SELECT cpu_seconds / model_seconds FROM cost_observations WHERE machine = ?1 AND binary = ?2 "
              "AND calibrated_at = ?3 AND workers = ?4 AND model_seconds > 0 ORDER BY id DESC LIMIT ?5");
  s.bind(1, machine).bind(2, binary).bind(3, calibrated_at).bind(4, workers).bind(5, static_cast<long>(last));
  std::vector<double> out;
  while (s.step()) out.push_back(s.columnDouble(0));
  return out;
}

void Storage::insertTrials(long id, const std::vector<TrialRow>& trials) {
  Statement ins(*db_,
                "INSERT INTO trials (experiment_id, cell, trial, seed, success, completion_time, fitness, warning) "
                "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)");
  for (const TrialRow& t : trials) {
    ins.bind(1, id).bind(2, t.cell).bind(3, t.trial).bind(4, std::to_string(t.seed)).bind(5, t.success);
    ins.bind(6, t.completion_time).bind(7, t.fitness);
    if (t.warning.empty()) ins.bindNull(8);
    else ins.bind(8, t.warning);
    ins.run();
  }
}

void Storage::forEachCommittedTrial(long id, const std::function<void(int cell, int trial)>& fn) {
  ReadLease lease = readLease();
  Statement s(lease.db(), "SELECT cell, trial FROM trials WHERE experiment_id = ?1 ORDER BY cell, trial");
  s.bind(1, id);
  while (s.step()) fn(static_cast<int>(s.columnInt(0)), static_cast<int>(s.columnInt(1)));
}

std::vector<TrialRow> Storage::trials(long id, std::optional<int> cell) {
  return trialsPage(id, cell, std::nullopt, -1);  // (LIMIT -1: no limit)
}

std::vector<TrialRow> Storage::trialsPage(long id, std::optional<int> cell, std::optional<std::pair<int, int>> after, int limit) {
  std::vector<TrialRow> out;
  ReadLease lease = readLease();
  // a seek on the key (experiment_id, cell, trial), whichever page is asked for
  Statement s(lease.db(), cell ? "SELECT cell, trial, seed, success, completion_time, fitness, warning FROM trials "
                                 "WHERE experiment_id = ?1 AND cell = ?2 AND (cell, trial) > (?3, ?4) ORDER BY cell, trial LIMIT ?5"
                               : "SELECT cell, trial, seed, success, completion_time, fitness, warning FROM trials "
                                 "WHERE experiment_id = ?1 AND (cell, trial) > (?3, ?4) ORDER BY cell, trial LIMIT ?5");
  s.bind(1, id);
  if (cell) s.bind(2, *cell);
  s.bind(3, after ? after->first : -1).bind(4, after ? after->second : -1).bind(5, static_cast<long>(limit));
  while (s.step()) out.push_back(readTrial(s));
  return out;
}

std::optional<TrialRow> Storage::trial(long id, int cell, int trial) {
  ReadLease lease = readLease();
  Statement s(lease.db(), "SELECT cell, trial, seed, success, completion_time, fitness, warning FROM trials "
                          "WHERE experiment_id = ?1 AND cell = ?2 AND trial = ?3");
  s.bind(1, id).bind(2, cell).bind(3, trial);
  if (!s.step()) return std::nullopt;
  return readTrial(s);
}

std::vector<TrialRow> Storage::trialsOfUnfinishedCells(long id) {
  std::vector<TrialRow> out;
  ReadLease lease = readLease();
  std::set<int> finished;
  {
    Statement c(lease.db(), "SELECT cell FROM cells WHERE experiment_id = ?1");
    c.bind(1, id);
    while (c.step()) finished.insert(static_cast<int>(c.columnInt(0)));
  }
  Statement last(lease.db(), "SELECT max(cell) FROM trials WHERE experiment_id = ?1");  // the key's second column: a seek
  last.bind(1, id);
  if (!last.step() || last.columnIsNull(0)) return out;
  const int top = static_cast<int>(last.columnInt(0));
  // each run of cells without an aggregate, read by key range: finished cells are skipped
  Statement s(lease.db(), "SELECT cell, trial, seed, success, completion_time, fitness, warning FROM trials "
                          "WHERE experiment_id = ?1 AND cell BETWEEN ?2 AND ?3 ORDER BY cell, trial");
  for (int from = 0; from <= top;) {
    if (finished.count(from)) {
      ++from;
      continue;
    }
    int to = from;
    while (to + 1 <= top && !finished.count(to + 1)) ++to;
    s.reset();
    s.bind(1, id).bind(2, from).bind(3, to);
    while (s.step()) out.push_back(readTrial(s));
    from = to + 1;
  }
  return out;
}

bool Storage::forEachTrial(long id, const std::function<void(const TrialRow&)>& fn, const std::function<bool()>& stop) {
  // pages of 2,000 rows by key, so memory stays flat and the lock is not held throughout
  std::optional<std::pair<int, int>> after;
  for (;;) {
    if (stop && stop()) return false;
    const std::vector<TrialRow> page = trialsPage(id, std::nullopt, after, 2000);
    if (page.empty()) break;
    for (const TrialRow& t : page) fn(t);
    after = {page.back().cell, page.back().trial};
  }
  // deleted while it was read: what was read is not the whole of it
  if (!experiment(id)) throw SqliteError("experiment " + std::to_string(id) + " was deleted while its trials were read");
  return true;
}

void Storage::putCell(long id, const CellRow& c) {
  write([&] {
    insertCell(id, c);
  });
}

void Storage::insertCell(long id, const CellRow& c) {
  Statement s(*db_,
              "INSERT OR REPLACE INTO cells (experiment_id, cell, vars, trials, mean_success, std_success, completed, "
              "completion_q1, completion_median, completion_q3, mean_fitness) "
              "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)");
  s.bind(1, id).bind(2, c.cell).bind(3, c.vars.dump()).bind(4, c.stats.trials).bind(5, c.stats.mean_success);
  s.bind(6, c.stats.std_success).bind(7, c.stats.completed).bind(8, c.stats.completion_q1);
  s.bind(9, c.stats.completion_median).bind(10, c.stats.completion_q3).bind(11, c.stats.mean_fitness);
  s.run();
}

std::vector<CellRow> Storage::cells(long id, int since) {
  ReadLease lease = readLease();
  Statement s(lease.db(),
              "SELECT cell, vars, trials, mean_success, std_success, completed, completion_q1, completion_median, "
              "completion_q3, mean_fitness FROM cells WHERE experiment_id = ?1 AND cell > ?2 ORDER BY cell");
  s.bind(1, id).bind(2, since);
  std::vector<CellRow> out;
  while (s.step()) {
    CellRow c;
    c.cell = static_cast<int>(s.columnInt(0));
    c.vars = nlohmann::ordered_json::parse(s.columnText(1));
    c.stats.trials = static_cast<int>(s.columnInt(2));
    c.stats.mean_success = s.columnDouble(3);
    c.stats.std_success = s.columnDouble(4);
    c.stats.completed = static_cast<int>(s.columnInt(5));
    c.stats.completion_q1 = s.columnOptionalDouble(6);
    c.stats.completion_median = s.columnOptionalDouble(7);
    c.stats.completion_q3 = s.columnOptionalDouble(8);
    c.stats.mean_fitness = s.columnDouble(9);
    out.push_back(std::move(c));
  }
  return out;
}

void Storage::commitGeneration(long id, const GenerationRow& g, long trials_done) {
  write([&] {
    insertGeneration(id, g);
    setTrialsDone(id, trials_done);
    storeWallSeconds(id);
  });
}

void Storage::setTrialsTotal(long id, long trials_total) {
  write([&] {
    Statement up(*db_, "UPDATE experiments SET trials_total = ?2 WHERE id = ?1");
    up.bind(1, id).bind(2, trials_total);
    up.run();
  });
}

void Storage::insertGeneration(long id, const GenerationRow& g) {
  Statement s(*db_,
              "INSERT INTO generations (experiment_id, run, generation, best, median, mean, sigma, best_so_far, "
              "best_so_far_fitness, mean_values, mean_eval_trials, mean_eval_fitness, mean_eval_success, state) "
              "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14)");
  s.bind(1, id).bind(2, g.run).bind(3, g.generation).bind(4, g.best).bind(5, g.median).bind(6, g.mean);
  s.bind(7, g.sigma).bind(8, json(g.best_so_far).dump()).bind(9, g.best_so_far_fitness);
  if (g.mean_values) s.bind(10, json(*g.mean_values).dump());
  if (const auto& m = g.mean_evaluation) s.bind(11, m->trials).bind(12, m->mean_fitness).bind(13, m->mean_success);
  s.bind(14, g.state.dump());
  s.run();
}

std::vector<GenerationRow> Storage::generations(long id, bool with_state) {
  ReadLease lease = readLease();
  const std::string sql = std::string("SELECT ") + kGenerationColumns + (with_state ? ", state" : ", NULL") +
                          " FROM generations WHERE experiment_id = ?1 ORDER BY run, generation";
  Statement s(lease.db(), sql.c_str());
  s.bind(1, id);
  std::vector<GenerationRow> out;
  while (s.step()) out.push_back(readGeneration(s, with_state));
  return out;
}

std::optional<GenerationRow> Storage::lastGeneration(long id, int run) {
  ReadLease lease = readLease();
  const std::string sql = std::string("SELECT ") + kGenerationColumns +
                          ", state FROM generations WHERE experiment_id = ?1 AND run = ?2 ORDER BY generation DESC LIMIT 1";
  Statement s(lease.db(), sql.c_str());
  s.bind(1, id).bind(2, run);
  if (!s.step()) return std::nullopt;
  return readGeneration(s, true);
}

void Storage::commitRun(long id, const RunRow& r) {
  write([&] {
    insertRun(id, r);
  });
}

void Storage::insertRun(long id, const RunRow& r) {
  Statement s(*db_, "INSERT INTO runs (experiment_id, run, outcome) VALUES (?1, ?2, ?3)");
  s.bind(1, id).bind(2, r.run).bind(3, r.outcome.dump());
  s.run();
}

std::vector<RunRow> Storage::runs(long id) {
  ReadLease lease = readLease();
  Statement s(lease.db(), "SELECT run, outcome FROM runs WHERE experiment_id = ?1 ORDER BY run");
  s.bind(1, id);
  std::vector<RunRow> out;
  while (s.step()) out.push_back({static_cast<int>(s.columnInt(0)), json::parse(s.columnText(1))});
  return out;
}

std::vector<ControllerRow> Storage::controllers() {
  ReadLease lease = readLease();
  Statement s(lease.db(),
              "SELECT name, controller, source, experiment_id, description, created_at FROM controllers "
              "ORDER BY CASE source WHEN 'preset' THEN 0 ELSE 1 END, created_at, name");
  std::vector<ControllerRow> out;
  while (s.step()) {
    ControllerRow c;
    c.name = s.columnText(0);
    c.values = controllerFrom(s.columnText(1));
    c.source = s.columnText(2);
    if (!s.columnIsNull(3)) c.experiment_id = static_cast<long>(s.columnInt(3));
    c.description = s.columnText(4);
    c.created_at = s.columnText(5);
    out.push_back(std::move(c));
  }
  return out;
}

std::optional<ControllerRow> Storage::controller(const std::string& name) {
  for (ControllerRow& c : controllers())
    if (c.name == name) return c;
  return std::nullopt;
}

bool Storage::addController(const ControllerRow& c) {
  return write([&] {
    return insertController(c);
  });
}

bool Storage::insertController(const ControllerRow& c) {
  Statement s(*db_,
              "INSERT OR IGNORE INTO controllers (name, controller, source, experiment_id, description, created_at) "
              "VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
  s.bind(1, c.name).bind(2, json(c.values).dump()).bind(3, c.source);
  if (c.experiment_id) s.bind(4, *c.experiment_id);
  else s.bindNull(4);
  s.bind(5, c.description).bind(6, c.created_at.empty() ? now() : c.created_at);
  s.run();
  return db_->changes() > 0;
}

long Storage::importExperiment(ExperimentArchive a) {
  return write([&] {
    const ExperimentRow& e = a.experiment;
    Statement s(*db_,
                "INSERT INTO experiments (name, kind, spec, resolved, spec_hash, status, created_at, started_at, finished_at, "
                "trials_total, trials_done, estimate, summary, error, herdlab_version, git_commit, box2d_version, compiler) "
                "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18)");
    s.bind(1, e.name).bind(2, e.kind).bind(3, e.spec.dump()).bind(4, e.resolved.dump()).bind(5, e.spec_hash);
    s.bind(6, statusName(e.status)).bind(7, e.created_at);
    auto textOrNull = [&](int i, const std::string& v) {
      if (v.empty()) s.bindNull(i);
      else s.bind(i, v);
    };
    textOrNull(8, e.started_at);
    textOrNull(9, e.finished_at);
    s.bind(10, e.trials_total).bind(11, e.trials_done).bind(12, e.estimate.dump());
    s.bindNull(13);
    textOrNull(14, e.error);
    // the archive's provenance, or none (an archive from before herdlab recorded it)
    const Provenance none;
    const Provenance& p = e.provenance ? *e.provenance : none;
    textOrNull(15, p.herdlab_version);
    textOrNull(16, p.git_commit);
    textOrNull(17, p.box2d_version);
    textOrNull(18, p.compiler);
    s.run();
    const long id = static_cast<long>(db_->lastInsertId());
    insertTrials(id, a.trials);
    storeCompletionMedian(id);
    for (const CellRow& c : a.cells) insertCell(id, c);
    for (const GenerationRow& g : a.generations) insertGeneration(id, g);
    for (const RunRow& r : a.runs) insertRun(id, r);
    json summary = e.summary;
    if (a.controller) {
      ControllerRow c = *a.controller;
      c.experiment_id = id;
      // a name taken already (e.g. by the same study run here) gets the new id, as in a rerun
      if (!insertController(c)) {
        c.name.push_back('-');  // (not name += "-" + ...: GCC 12 warns wrongly, -Wrestrict)
        c.name += std::to_string(id);
        insertController(c);
      }
      if (summary.contains("final_controller")) summary["final_controller"]["name"] = c.name;
    }
    Statement sum(*db_, "UPDATE experiments SET summary = ?2 WHERE id = ?1");
    sum.bind(1, id);
    if (summary.is_null()) sum.bindNull(2);
    else sum.bind(2, summary.dump());
    sum.run();
    return id;
  });
}

ExperimentClaim::~ExperimentClaim() {
  if (fd_ >= 0) close(fd_);
}

ExperimentClaim& ExperimentClaim::operator=(ExperimentClaim&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) close(fd_);
    fd_ = std::exchange(o.fd_, -1);
  }
  return *this;
}

std::optional<ExperimentClaim> Storage::claim(long id) {
  std::optional<std::pair<Status, std::string>> held;
  {
    std::lock_guard<std::mutex> lock(held_mutex_);
    if (const auto it = held_.find(id); it != held_.end()) held.emplace(it->second.status, it->second.error);
  }
  // its held status first (this process holds its claim till then); throws if still refused
  if (held) setStatus(id, held->first, held->second);
  if (path_ == ":memory:") return ExperimentClaim();
  const std::string lock_path = path_ + "-lock";
  const int fd = open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot open " + lock_path + ": " + std::strerror(errno));
  struct flock fl {};
  fl.l_type = F_WRLCK;
  fl.l_whence = SEEK_SET;
  fl.l_start = static_cast<off_t>(id);
  fl.l_len = 1;
  if (fcntl(fd, F_OFD_SETLK, &fl) == 0) return ExperimentClaim(fd);
  const int err = errno;
  close(fd);
  if (err == EAGAIN || err == EACCES) return std::nullopt;
  throw std::runtime_error("cannot lock " + lock_path + ": " + std::strerror(err));
}

std::string Storage::integrityCheck() {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s(*db_, "PRAGMA integrity_check");
  std::string out;
  while (s.step()) {
    if (!out.empty()) out += '\n';
    out += s.columnText(0);
  }
  return out;
}

json Calibration::toJson() const {
  return {{"machine", machine}, {"binary", binary}, {"measured_at", measured_at}, {"bodies", bodies},
          {"factors", factors}, {"two_worker_efficiency", two_worker_efficiency}};
}

Calibration Calibration::fromJson(const json& j) {
  Calibration c;
  c.machine = j.at("machine").get<std::string>();
  c.binary = j.at("binary").get<std::string>();
  c.measured_at = j.at("measured_at").get<std::string>();
  c.bodies = j.at("bodies").get<std::vector<int>>();
  c.factors = j.at("factors").get<std::vector<double>>();
  c.two_worker_efficiency = j.at("two_worker_efficiency").get<double>();
  if (c.bodies.size() != c.factors.size() || !std::is_sorted(c.bodies.begin(), c.bodies.end()))
    throw std::invalid_argument("a calibration's bodies and factors do not match");
  for (double f : c.factors)
    if (!(f > 0) || !std::isfinite(f)) throw std::invalid_argument("a calibration factor is not positive");
  return c;
}

}  // namespace herdlab::jobs
