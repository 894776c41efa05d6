#include "herdlab/jobs/storage/sqlite.h"

#include <sqlite3.h>

namespace herdlab::jobs {

namespace {
// SqliteError, or DatabaseBusy for the result codes that mean "locked by someone else"
[[noreturn]] void fail(int rc, const std::string& message) {
  const int primary = rc & 0xff;
  if (primary == SQLITE_BUSY || primary == SQLITE_LOCKED) throw DatabaseBusy(message);
  if (primary == SQLITE_FULL) throw DiskFull(message);
  if (primary == SQLITE_READONLY || primary == SQLITE_IOERR) throw WriteRefused(message);
  throw SqliteError(message);
}
}  // namespace

Database::Database(const std::string& path, bool read_only) {
  const int flags = (read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE) | SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw SqliteError("cannot open database " + path + ": " + msg);
  }
  sqlite3_extended_result_codes(db_, 1);
}

Database::~Database() { sqlite3_close_v2(db_); }

void Database::exec(const std::string& sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    const std::string msg = err ? err : sqlite3_errmsg(db_);
    sqlite3_free(err);
    fail(rc, "SQL failed (" + sql.substr(0, 60) + "): " + msg);
  }
}

long long Database::lastInsertId() const { return sqlite3_last_insert_rowid(db_); }

bool Database::checkpoint(Checkpoint mode) {
  int log_frames = 0, copied = 0;
  const int rc = sqlite3_wal_checkpoint_v2(db_, nullptr, mode == Checkpoint::kTruncate ? SQLITE_CHECKPOINT_TRUNCATE : SQLITE_CHECKPOINT_PASSIVE,
                                           &log_frames, &copied);
  if ((rc & 0xff) == SQLITE_BUSY) return false;  // someone held it: the next one copies the rest
  if (rc != SQLITE_OK) fail(rc, std::string("checkpoint failed: ") + sqlite3_errmsg(db_));
  return log_frames <= 0 || copied == log_frames;
}

void Database::backupTo(const std::string& dest) {
  sqlite3* out = nullptr;
  int rc = sqlite3_open_v2(dest.c_str(), &out, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  struct Close {
    sqlite3*& db;
    ~Close() { sqlite3_close_v2(db); }
  } close{out};
  if (rc != SQLITE_OK) throw SqliteError("cannot open " + dest + ": " + (out ? sqlite3_errmsg(out) : "out of memory"));
  sqlite3_busy_timeout(out, 1000);
  sqlite3_backup* b = sqlite3_backup_init(out, "main", db_, "main");
  if (!b) throw SqliteError("cannot back up into " + dest + ": " + sqlite3_errmsg(out));
  // all pages in one step, under one read snapshot: in WAL mode writers go on meanwhile
  // (copied in steps, every commit of theirs would start the copy again); a lock is
  // waited for, up to about a minute in all
  int waits = 0;
  do {
    rc = sqlite3_backup_step(b, -1);
    if (rc == SQLITE_BUSY || rc == SQLITE_LOCKED) sqlite3_sleep(20), ++waits;
  } while ((rc == SQLITE_BUSY || rc == SQLITE_LOCKED) && waits < 3000);
  sqlite3_backup_finish(b);
  if (rc != SQLITE_DONE) throw SqliteError("backup into " + dest + " failed: " + sqlite3_errstr(rc));
  // the copy is one file: no write-ahead log beside it
  char* err = nullptr;
  if (sqlite3_exec(out, "PRAGMA journal_mode = DELETE", nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : sqlite3_errmsg(out);
    sqlite3_free(err);
    throw SqliteError("backup into " + dest + ": " + msg);
  }
}
int Database::changes() const { return sqlite3_changes(db_); }

Statement::Statement(Database& db, const char* sql) : db_(db.handle()), sql_(sql) {
  if (const int rc = sqlite3_prepare_v2(db_, sql, -1, &stmt_, nullptr); rc != SQLITE_OK)
    fail(rc, "cannot prepare (" + sql_.substr(0, 60) + "): " + sqlite3_errmsg(db_));
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

#define HERDLAB_BIND(call)                                                                    \
  if ((call) != SQLITE_OK) throw SqliteError("cannot bind parameter " + std::to_string(i) + \
                                             " of (" + sql_.substr(0, 60) + "): " + sqlite3_errmsg(db_));

Statement& Statement::bind(int i, long long v) {
  HERDLAB_BIND(sqlite3_bind_int64(stmt_, i, v));
  return *this;
}
Statement& Statement::bind(int i, double v) {
  HERDLAB_BIND(sqlite3_bind_double(stmt_, i, v));
  return *this;
}
Statement& Statement::bind(int i, const std::string& v) {
  HERDLAB_BIND(sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  return *this;
}
Statement& Statement::bind(int i, std::optional<double> v) { return v ? bind(i, *v) : bindNull(i); }
Statement& Statement::bindNull(int i) {
  HERDLAB_BIND(sqlite3_bind_null(stmt_, i));
  return *this;
}
#undef HERDLAB_BIND

bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  fail(rc, "SQL failed (" + sql_.substr(0, 60) + "): " + sqlite3_errmsg(db_));
}

void Statement::run() {
  while (step()) {
  }
  reset();
}

void Statement::reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

long long Statement::columnInt(int i) const { return sqlite3_column_int64(stmt_, i); }
double Statement::columnDouble(int i) const { return sqlite3_column_double(stmt_, i); }
std::string Statement::columnText(int i) const {
  const unsigned char* t = sqlite3_column_text(stmt_, i);
  return t ? std::string(reinterpret_cast<const char*>(t), static_cast<std::size_t>(sqlite3_column_bytes(stmt_, i))) : std::string();
}
bool Statement::columnIsNull(int i) const { return sqlite3_column_type(stmt_, i) == SQLITE_NULL; }
std::optional<double> Statement::columnOptionalDouble(int i) const {
  if (columnIsNull(i)) return std::nullopt;
  return columnDouble(i);
}

Transaction::Transaction(Database& db) : db_(db) { db_.exec("BEGIN IMMEDIATE"); }

Transaction::~Transaction() {
  if (!done_) {
    try {
      db_.exec("ROLLBACK");
    } catch (...) {
      // the transaction is gone already (e.g. SQLite rolled it back itself)
    }
  }
}

void Transaction::commit() {
  if (done_) throw SqliteError("transaction already finished");
  done_ = true;
  db_.exec("COMMIT");
}

}  // namespace herdlab::jobs
