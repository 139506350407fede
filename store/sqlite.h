// RAII SQLite wrapper: prepared statements only, WAL, busy timeout, and a
// schema-version table with ordered migrations.
//
// Thread safety: a Db is one connection; use it from one thread at a time
// (callers that share one guard it with a mutex). Several processes may open
// the same file: WAL plus the busy timeout serialise writers.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "base/status.h"

struct sqlite3;
struct sqlite3_stmt;

namespace agnav::store {

class Statement;

class Db {
 public:
  struct Options {
    bool create = true;  // create the file if missing
    bool read_only = false;
    int busy_timeout_ms = 30000;  // wait this long for another writer
    bool wal = true;              // journal_mode=WAL (not on NFS: one file per shard instead)
    // PRAGMA quick_check when opened: a file whose pages are damaged is
    // refused as DataLoss before anything reads or writes it (a full pass
    // over the file: the stores a run writes).
    bool check = false;
    // Appended to every DataLoss message: what to do about this file.
    std::string damaged_hint;
  };

  static Result<std::unique_ptr<Db>> Open(const std::string& path, const Options& options);
  ~Db();
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;

  // Prepares one statement; errors name the database file and the SQL.
  Result<Statement> Prepare(std::string_view sql);
  // Prepares and runs one or more parameterless statements (DDL, PRAGMA).
  Status ExecScript(std::string_view sql);

  // One migration brings the schema from version `version - 1` to `version`.
  struct Migration {
    int version;
    const char* sql;
  };
  // Applies the migrations newer than the stored version, each in its own
  // transaction. A database newer than the last migration is refused.
  Status Migrate(const std::vector<Migration>& migrations, const std::string& schema_name);
  Result<int> SchemaVersion(const std::string& schema_name);
  // PRAGMA integrity_check (full) or quick_check: the problems it reports,
  // at most `max_problems`; empty when the file is sound.
  Result<std::vector<std::string>> Check(bool full, int max_problems = 100);

  // Changes how long a statement waits for another writer (Options::busy_timeout_ms).
  void SetBusyTimeout(int ms);
  int64_t LastInsertRowId() const;
  int Changes() const;
  const std::string& path() const { return path_; }

  // A Status for the connection's last error, "<file>: <what>: <sqlite message>",
  // with SQLite's result code mapped: BUSY/LOCKED -> unavailable, CORRUPT/NOTADB ->
  // data loss ("<file> is damaged ...", with the damaged hint), FULL -> I/O
  // error "disk full: free space and rerun to resume", CONSTRAINT -> already
  // exists, INTERRUPT -> cancelled, CANTOPEN -> not found, anything else -> I/O error.
  Status Error(const std::string& what) const;
  static Status::Code CodeFor(int sqlite_result_code);

 private:
  Db(sqlite3* db, std::string path, std::string hint)
      : db_(db), path_(std::move(path)), hint_(std::move(hint)) {}
  Status Damaged(const std::string& detail) const;
  sqlite3* db_;
  std::string path_;
  std::string hint_;
};

// A prepared statement. Bind indices are 1-based, column indices 0-based.
class Statement {
 public:
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&& other) noexcept;
  ~Statement();

  Statement& Bind(int index, int64_t v);
  Statement& Bind(int index, int v) { return Bind(index, static_cast<int64_t>(v)); }
  Statement& Bind(int index, double v);
  Statement& Bind(int index, std::string_view v);
  Statement& Bind(int index, const char* v) { return Bind(index, std::string_view(v)); }
  Statement& BindBlob(int index, const void* data, size_t size);
  Statement& BindNull(int index);

  // true: a row is available; false: done.
  Result<bool> Step();
  // Steps to completion, for statements that return no rows.
  Status Run();
  void Reset();

  bool IsNull(int col) const;
  int64_t ColumnInt(int col) const;
  double ColumnDouble(int col) const;
  std::string ColumnText(int col) const;
  std::string ColumnBlob(int col) const;

 private:
  friend class Db;
  Statement(Db* db, sqlite3_stmt* stmt) : db_(db), stmt_(stmt) {}
  Status BindStatus() const;
  Db* db_;
  sqlite3_stmt* stmt_;
  int bind_error_ = 0;  // SQLITE_OK
};

// BEGIN IMMEDIATE on construction; rolls back unless Commit() succeeded.
class Transaction {
 public:
  static Result<Transaction> Begin(Db* db);
  Transaction(Transaction&& other) noexcept : db_(other.db_) { other.db_ = nullptr; }
  ~Transaction();
  Status Commit();

 private:
  explicit Transaction(Db* db) : db_(db) {}
  Db* db_;
};

}  // namespace agnav::store
