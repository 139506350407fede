#include "store/sqlite.h"

#include <sqlite3.h>

#include <utility>

namespace agnav::store {

Result<std::unique_ptr<Db>> Db::Open(const std::string& path, const Options& options) {
  int flags = options.read_only
                  ? SQLITE_OPEN_READONLY
                  : (SQLITE_OPEN_READWRITE | (options.create ? SQLITE_OPEN_CREATE : 0));
  flags |= SQLITE_OPEN_NOMUTEX;
  sqlite3* raw = nullptr;
  int rc = sqlite3_open_v2(path.c_str(), &raw, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = raw ? sqlite3_errmsg(raw) : sqlite3_errstr(rc);
    sqlite3_close(raw);
    return Status::FromCode(CodeFor(rc), path + ": cannot open database: " + msg);
  }
  std::unique_ptr<Db> db(new Db(raw, path, options.damaged_hint));
  sqlite3_busy_timeout(raw, options.busy_timeout_ms);
  sqlite3_extended_result_codes(raw, 1);
  if (!options.read_only) {
    if (options.wal) RETURN_IF_ERROR(db->ExecScript("PRAGMA journal_mode=WAL;"));
    RETURN_IF_ERROR(db->ExecScript("PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=ON;"));
  }
  if (options.check) {
    ASSIGN_OR_RETURN(std::vector<std::string> problems, db->Check(/*full=*/false, 5));
    if (!problems.empty()) {
      std::string detail = problems.front();
      if (problems.size() > 1) detail += "; and more";
      return db->Damaged("quick_check: " + detail);
    }
  }
  return db;
}

Result<std::vector<std::string>> Db::Check(bool full, int max_problems) {
  ASSIGN_OR_RETURN(Statement q,
                   Prepare(std::string(full ? "PRAGMA integrity_check(" : "PRAGMA quick_check(") +
                           std::to_string(max_problems) + ")"));
  std::vector<std::string> problems;
  while (true) {
    ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    const std::string line = q.ColumnText(0);
    if (line != "ok") problems.push_back(line);
  }
  return problems;
}

Status Db::Damaged(const std::string& detail) const {
  return Status::DataLoss(path_ + " is damaged (" + detail + ")" + hint_);
}

Db::~Db() { sqlite3_close_v2(db_); }

Status::Code Db::CodeFor(int rc) {
  switch (rc & 0xff) {  // the primary code of an extended one
    case SQLITE_OK:
    case SQLITE_ROW:
    case SQLITE_DONE:
      return Status::Code::kInternal;  // not an error: asking is a bug
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return Status::Code::kUnavailable;
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return Status::Code::kDataLoss;
    case SQLITE_FULL:  // a full disk is not a quota: exit 1, "free space and rerun"
    case SQLITE_NOMEM:
      return Status::Code::kIoError;
    case SQLITE_CONSTRAINT:
      return Status::Code::kAlreadyExists;
    case SQLITE_INTERRUPT:
      return Status::Code::kCancelled;
    case SQLITE_CANTOPEN:
      return Status::Code::kNotFound;
    case SQLITE_MISUSE:
    case SQLITE_RANGE:
      return Status::Code::kInternal;
    default:
      return Status::Code::kIoError;
  }
}

Status Db::Error(const std::string& what) const {
  const int rc = sqlite3_extended_errcode(db_);
  if ((rc & 0xff) == SQLITE_CORRUPT || (rc & 0xff) == SQLITE_NOTADB) {
    return Damaged(std::string(sqlite3_errmsg(db_)) + ", in " + what);
  }
  if ((rc & 0xff) == SQLITE_FULL) {
    return Status::IoError("disk full: free space and rerun to resume (" + path_ + ": " + what +
                           ": " + sqlite3_errmsg(db_) + ")");
  }
  return Status::FromCode(CodeFor(rc), path_ + ": " + what + ": " + sqlite3_errmsg(db_));
}

Result<Statement> Db::Prepare(std::string_view sql) {
  sqlite3_stmt* stmt = nullptr;
  int rc = sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &stmt, nullptr);
  if (rc != SQLITE_OK) return Error("cannot prepare '" + std::string(sql) + "'");
  return Statement(this, stmt);
}

Status Db::ExecScript(std::string_view sql) {
  const char* p = sql.data();
  const char* end = sql.data() + sql.size();
  while (p < end) {
    sqlite3_stmt* stmt = nullptr;
    const char* tail = nullptr;
    int rc = sqlite3_prepare_v2(db_, p, static_cast<int>(end - p), &stmt, &tail);
    if (rc != SQLITE_OK) return Error("cannot prepare script");
    if (stmt == nullptr) break;  // only whitespace/comments left
    Statement s(this, stmt);
    while (true) {
      ASSIGN_OR_RETURN(bool row, s.Step());
      if (!row) break;
    }
    p = tail;
  }
  return Status::Ok();
}

Result<int> Db::SchemaVersion(const std::string& schema_name) {
  RETURN_IF_ERROR(
      ExecScript("CREATE TABLE IF NOT EXISTS schema_version (name TEXT PRIMARY KEY, version "
                 "INTEGER NOT NULL);"));
  ASSIGN_OR_RETURN(Statement q, Prepare("SELECT version FROM schema_version WHERE name = ?"));
  q.Bind(1, schema_name);
  ASSIGN_OR_RETURN(bool row, q.Step());
  return row ? static_cast<int>(q.ColumnInt(0)) : 0;
}

Status Db::Migrate(const std::vector<Migration>& migrations, const std::string& schema_name) {
  ASSIGN_OR_RETURN(int current, SchemaVersion(schema_name));
  const int latest = migrations.empty() ? 0 : migrations.back().version;
  auto newer = [&](int version) {
    return Status::Unsupported(path_ + ": " + schema_name + " schema version " +
                               std::to_string(version) + " is newer than this agnav (" +
                               std::to_string(latest) + "); upgrade agnav");
  };
  if (current > latest) return newer(current);
  for (const Migration& m : migrations) {
    if (m.version <= current) continue;
    ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(this));
    // Another process opening the file at the same time (two shards making
    // one ledger) may have migrated it since: read the version again under
    // the write lock, or its CREATE TABLE fails here as "already exists".
    ASSIGN_OR_RETURN(current, SchemaVersion(schema_name));
    if (current > latest) return newer(current);
    if (m.version <= current) continue;  // the transaction rolls back, unused
    RETURN_IF_ERROR(ExecScript(m.sql));
    ASSIGN_OR_RETURN(Statement up,
                     Prepare("INSERT INTO schema_version(name, version) VALUES(?, ?) "
                             "ON CONFLICT(name) DO UPDATE SET version = excluded.version"));
    up.Bind(1, schema_name).Bind(2, m.version);
    RETURN_IF_ERROR(up.Run());
    RETURN_IF_ERROR(txn.Commit());
  }
  return Status::Ok();
}

void Db::SetBusyTimeout(int ms) { sqlite3_busy_timeout(db_, ms); }

int64_t Db::LastInsertRowId() const { return sqlite3_last_insert_rowid(db_); }
int Db::Changes() const { return sqlite3_changes(db_); }

Statement::Statement(Statement&& o) noexcept
    : db_(o.db_), stmt_(o.stmt_), bind_error_(o.bind_error_) {
  o.stmt_ = nullptr;
}

Statement& Statement::operator=(Statement&& o) noexcept {
  if (this != &o) {
    sqlite3_finalize(stmt_);
    db_ = o.db_;
    stmt_ = o.stmt_;
    bind_error_ = o.bind_error_;
    o.stmt_ = nullptr;
  }
  return *this;
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

Statement& Statement::Bind(int i, int64_t v) {
  int rc = sqlite3_bind_int64(stmt_, i, v);
  if (rc != SQLITE_OK) bind_error_ = rc;
  return *this;
}
Statement& Statement::Bind(int i, double v) {
  int rc = sqlite3_bind_double(stmt_, i, v);
  if (rc != SQLITE_OK) bind_error_ = rc;
  return *this;
}
Statement& Statement::Bind(int i, std::string_view v) {
  int rc = sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
  if (rc != SQLITE_OK) bind_error_ = rc;
  return *this;
}
Statement& Statement::BindBlob(int i, const void* data, size_t size) {
  int rc = sqlite3_bind_blob64(stmt_, i, data, size, SQLITE_TRANSIENT);
  if (rc != SQLITE_OK) bind_error_ = rc;
  return *this;
}
Statement& Statement::BindNull(int i) {
  int rc = sqlite3_bind_null(stmt_, i);
  if (rc != SQLITE_OK) bind_error_ = rc;
  return *this;
}

Status Statement::BindStatus() const {
  if (bind_error_ == SQLITE_OK) return Status::Ok();
  return Status::Internal(db_->path() + ": bind failed: " + sqlite3_errstr(bind_error_) + " in '" +
                          sqlite3_sql(stmt_) + "'");
}

Result<bool> Statement::Step() {
  RETURN_IF_ERROR(BindStatus());
  int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  return db_->Error(std::string("step failed in '") + sqlite3_sql(stmt_) + "'");
}

Status Statement::Run() {
  while (true) {
    ASSIGN_OR_RETURN(bool row, Step());
    if (!row) return Status::Ok();
  }
}

void Statement::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
  bind_error_ = SQLITE_OK;
}

bool Statement::IsNull(int c) const { return sqlite3_column_type(stmt_, c) == SQLITE_NULL; }
int64_t Statement::ColumnInt(int c) const { return sqlite3_column_int64(stmt_, c); }
double Statement::ColumnDouble(int c) const { return sqlite3_column_double(stmt_, c); }
std::string Statement::ColumnText(int c) const {
  const unsigned char* t = sqlite3_column_text(stmt_, c);
  return t ? std::string(reinterpret_cast<const char*>(t), sqlite3_column_bytes(stmt_, c)) : "";
}
std::string Statement::ColumnBlob(int c) const {
  const void* b = sqlite3_column_blob(stmt_, c);
  return b ? std::string(static_cast<const char*>(b), sqlite3_column_bytes(stmt_, c)) : "";
}

Result<Transaction> Transaction::Begin(Db* db) {
  RETURN_IF_ERROR(db->ExecScript("BEGIN IMMEDIATE"));
  return Transaction(db);
}

Transaction::~Transaction() {
  if (db_ != nullptr) (void)db_->ExecScript("ROLLBACK");
}

Status Transaction::Commit() {
  Status s = db_->ExecScript("COMMIT");
  if (s.ok()) db_ = nullptr;
  return s;
}

}  // namespace agnav::store
