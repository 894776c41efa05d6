// A thin RAII layer over SQLite 3: a connection, prepared statements and transactions.
// Failures throw SqliteError naming the statement and SQLite's message; a database that
// another connection holds locked (SQLITE_BUSY, SQLITE_LOCKED) throws DatabaseBusy, so
// that callers can wait and try again instead of failing.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

struct sqlite3;
struct sqlite3_stmt;

namespace herdlab::jobs {

class SqliteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The database is locked by another connection (another process's write, or its
// `BEGIN EXCLUSIVE`) for longer than the connection's busy timeout.
class DatabaseBusy : public SqliteError {
 public:
  using SqliteError::SqliteError;
};

// The disk holding the database (or its log) is full (SQLITE_FULL): nothing was written.
class DiskFull : public SqliteError {
 public:
  using SqliteError::SqliteError;
};

// The database did not take a write for a reason that may pass (SQLITE_READONLY: its file or
// folder turned read-only; SQLITE_IOERR: the disk failed a write or a sync): nothing of that
// transaction was stored, and the same write may succeed later.
class WriteRefused : public SqliteError {
 public:
  using SqliteError::SqliteError;
};

class Database {
 public:
  // Opens (creating if missing) the database file; ":memory:" for an in-memory one.
  // `read_only`: opens a file that is there, to read it only (nothing is created or changed).
  explicit Database(const std::string& path, bool read_only = false);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  void exec(const std::string& sql);
  sqlite3* handle() { return db_; }
  long long lastInsertId() const;
  int changes() const;  // rows changed by the last statement
  // A WAL checkpoint of this connection's database: kPassive copies what it can without
  // waiting for anyone; kTruncate waits (busy timeout) for readers and writers, copies
  // all and empties the log. True when every frame of the log is in the database file.
  enum class Checkpoint { kPassive, kTruncate };
  bool checkpoint(Checkpoint mode);
  // A consistent copy of the whole database into the file `dest` (SQLite's online backup
  // API: pages are copied while others go on writing, and copied again if they change).
  void backupTo(const std::string& dest);

 private:
  sqlite3* db_ = nullptr;
};

class Statement {
 public:
  Statement(Database& db, const char* sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Parameters are 1-based, as in SQLite.
  Statement& bind(int i, long long v);
  Statement& bind(int i, int v) { return bind(i, static_cast<long long>(v)); }
  Statement& bind(int i, long v) { return bind(i, static_cast<long long>(v)); }
  Statement& bind(int i, double v);
  Statement& bind(int i, const std::string& v);
  Statement& bind(int i, const char* v) { return bind(i, std::string(v)); }
  Statement& bind(int i, std::optional<double> v);
  Statement& bindNull(int i);

  // Advances; true while there is a row.
  bool step();
  // Runs to completion (for statements without rows).
  void run();
  void reset();

  long long columnInt(int i) const;
  double columnDouble(int i) const;
  std::string columnText(int i) const;
  bool columnIsNull(int i) const;
  std::optional<double> columnOptionalDouble(int i) const;

 private:
  sqlite3_stmt* stmt_ = nullptr;
  sqlite3* db_ = nullptr;
  std::string sql_;
};

// BEGIN IMMEDIATE on construction (the write lock at once, so one writer); rolls back
// in the destructor unless commit() was called. commit() twice, or after a failed
// commit, throws.
class Transaction {
 public:
  explicit Transaction(Database& db);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Database& db_;
  bool done_ = false;
};

}  // namespace herdlab::jobs
