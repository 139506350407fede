#include "store/spend_ledger.h"

#include <chrono>
#include <thread>

#include "base/file.h"
#include "store/sqlite.h"

namespace agnav::store {
namespace {

const std::vector<Db::Migration>& LedgerMigrations() {
  static const std::vector<Db::Migration> kMigrations = {
      {1,
       "CREATE TABLE spend (shard TEXT PRIMARY KEY, paid_usd REAL NOT NULL DEFAULT 0, "
       "reserved_usd REAL NOT NULL DEFAULT 0, updated_at TEXT NOT NULL DEFAULT "
       "(strftime('%Y-%m-%dT%H:%M:%SZ','now')))"},
  };
  return kMigrations;
}

std::string Hint(const std::string& path) {
  return "remove " + path + " and rerun: the limit then counts from what the run store says " +
         "was spent";
}

// `all`: the rows of every shard of `shard`'s count ("/n"; an earlier
// sharding's rows are not this run's to count), or of every row when
// `shard` is "".
Result<SpendLedger::Totals> SumRows(Db* db, const std::string& shard, bool all) {
  const size_t slash = shard.find('/');
  const bool every = all && (shard.empty() || slash == std::string::npos);
  ASSIGN_OR_RETURN(
      Statement q,
      db->Prepare(every ? "SELECT total(paid_usd), total(reserved_usd), count(*) FROM spend"
                  : all ? "SELECT total(paid_usd), total(reserved_usd), count(*) FROM spend "
                          "WHERE substr(shard, instr(shard, '/')) = ?1"
                        : "SELECT total(paid_usd), total(reserved_usd), count(*) FROM spend "
                          "WHERE shard = ?1"));
  if (!every) q.Bind(1, all ? shard.substr(slash) : shard);
  ASSIGN_OR_RETURN(bool row, q.Step());
  SpendLedger::Totals t;
  if (row) {
    t.paid_usd = q.ColumnDouble(0);
    t.reserved_usd = q.ColumnDouble(1);
    t.shards = static_cast<int>(q.ColumnInt(2));
  }
  return t;
}

}  // namespace

SpendLedger::SpendLedger(std::string path, std::unique_ptr<Db> db)
    : path_(std::move(path)), db_(std::move(db)) {}

SpendLedger::~SpendLedger() = default;

Result<std::unique_ptr<SpendLedger>> SpendLedger::Open(const std::string& path) {
  Db::Options o;
  o.create = true;
  o.check = true;
  // A rollback journal, not WAL: shards on other nodes share the file, and
  // WAL's index is shared memory, one host's.
  o.wal = false;
  o.damaged_hint = Hint(path);
  // Shards starting together make the file at once: one of them sets WAL
  // mode or the schema while another opens it, which SQLite answers BUSY
  // without waiting. A few tries.
  Status last;
  for (int attempt = 0; attempt < 50; ++attempt) {
    if (attempt > 0) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    Result<std::unique_ptr<Db>> db = Db::Open(path, o);
    if (db.ok()) last = (*db)->Migrate(LedgerMigrations(), "spend_ledger");
    if (db.ok() && last.ok()) {
      return std::unique_ptr<SpendLedger>(new SpendLedger(path, std::move(*db)));
    }
    if (!db.ok()) last = db.status();
    if (last.code() != Status::Code::kUnavailable) break;
  }
  return last;
}

Result<SpendLedger::Totals> SpendLedger::Read(const std::string& path, const std::string& shard,
                                              bool all) {
  if (!FileExists(path)) return Status::NotFound(path + ": no spending ledger");
  Db::Options o;
  o.create = false;
  o.read_only = true;
  o.wal = false;
  o.damaged_hint = Hint(path);
  ASSIGN_OR_RETURN(std::unique_ptr<Db> db, Db::Open(path, o));
  ASSIGN_OR_RETURN(int version, db->SchemaVersion("spend_ledger"));
  if (version != 1) {
    return Status::Unsupported(path + ": spending ledger version " + std::to_string(version) +
                               ", this build reads version 1");
  }
  return SumRows(db.get(), shard, all);
}

Status SpendLedger::Begin(const std::string& shard, double initial_paid_usd, bool reset) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q, db_->Prepare("INSERT INTO spend (shard, paid_usd) VALUES (?1, ?2) "
                                             "ON CONFLICT(shard) DO UPDATE SET reserved_usd = 0, "
                                             "paid_usd = CASE WHEN ?3 THEN ?2 ELSE paid_usd END, "
                                             "updated_at = strftime('%Y-%m-%dT%H:%M:%SZ','now')"));
  q.Bind(1, shard).Bind(2, initial_paid_usd).Bind(3, reset ? 1 : 0);
  return q.Run();
}

Result<bool> SpendLedger::Reserve(const std::string& shard, bool all, double limit, double amount,
                                  Totals* seen) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Transaction t, Transaction::Begin(db_.get()));
  ASSIGN_OR_RETURN(*seen, SumRows(db_.get(), shard, all));
  if (seen->paid_usd + seen->reserved_usd + amount > limit) return false;  // rolled back
  ASSIGN_OR_RETURN(Statement q, db_->Prepare("UPDATE spend SET reserved_usd = reserved_usd + ?2, "
                                             "updated_at = strftime('%Y-%m-%dT%H:%M:%SZ','now') "
                                             "WHERE shard = ?1"));
  q.Bind(1, shard).Bind(2, amount);
  RETURN_IF_ERROR(q.Run());
  RETURN_IF_ERROR(t.Commit());
  return true;
}

Status SpendLedger::Settle(const std::string& shard, double reserved, double paid) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q,
                   db_->Prepare("UPDATE spend SET reserved_usd = max(0, reserved_usd - ?2), "
                                "paid_usd = paid_usd + ?3, "
                                "updated_at = strftime('%Y-%m-%dT%H:%M:%SZ','now') "
                                "WHERE shard = ?1"));
  q.Bind(1, shard).Bind(2, reserved).Bind(3, paid);
  return q.Run();
}

Result<SpendLedger::Totals> SpendLedger::Sum(const std::string& shard, bool all) {
  std::lock_guard<std::mutex> lock(mu_);
  return SumRows(db_.get(), shard, all);
}

}  // namespace agnav::store
