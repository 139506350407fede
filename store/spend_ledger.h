// The spending ledger of a run (policy.max_cost_usd): a small SQLite file,
// <run_dir>/spend.sqlite, holding a row per shard: what its answers cost
// (paid_usd) and what its requests in flight may still cost (reserved_usd,
// their estimates). Every shard of a run opens the same file where they
// share the run directory, so under policy.max_cost_scope: run they draw on
// one limit (the rows of the run's shard count: an earlier sharding's are
// not counted); a reservation is checked and taken in one transaction, so
// two processes never both take the last dollar.
//
// The ledger is not the bill: the run store's steps are what a report
// reads. It counts every answer paid for (a step cut short by a stop keeps
// its cost here), so a rerun starts from what was spent.
//
// Thread safety: one connection, internally locked; several processes may
// open the same file (a rollback journal, as shards on other nodes need,
// and the busy timeout serialise their writes).
#pragma once

#include <memory>
#include <mutex>
#include <string>

#include "base/status.h"

namespace agnav::store {

class Db;

class SpendLedger {
 public:
  // Creates the file when missing. A damaged one is DataLoss naming it.
  static Result<std::unique_ptr<SpendLedger>> Open(const std::string& path);
  ~SpendLedger();

  struct Totals {
    double paid_usd = 0, reserved_usd = 0;
    int shards = 0;  // rows summed
  };
  // What `path` holds for `shard`, or (`all`) for every shard of its
  // count ("i/n": the rows of "/n"; every row when `shard` is ""); NotFound
  // when there is no ledger. Read-only (agnav status).
  static Result<Totals> Read(const std::string& path, const std::string& shard, bool all);

  // Makes `shard`'s row, paid `initial_paid_usd` when it is new (what the
  // run store says was spent before the ledger existed) or `reset` (the
  // run starts over: --force-new), and clears its reservations: the
  // process holding the shard's run lock is its only writer, and one
  // killed left its reservations behind.
  Status Begin(const std::string& shard, double initial_paid_usd, bool reset = false);
  // In one transaction: when the paid and reserved of `shard` (of every
  // shard: `all`) plus `amount` stay within `limit`, reserves `amount` for
  // `shard` and returns true; false reserves nothing. *seen gets the
  // totals it checked (before the reservation).
  Result<bool> Reserve(const std::string& shard, bool all, double limit, double amount,
                       Totals* seen);
  // A request came back: its reservation `reserved` is given back and what
  // it cost, `paid`, is added.
  Status Settle(const std::string& shard, double reserved, double paid);
  // The totals of `shard`, or of every shard (`all`).
  Result<Totals> Sum(const std::string& shard, bool all);

  const std::string& path() const { return path_; }

 private:
  SpendLedger(std::string path, std::unique_ptr<Db> db);

  const std::string path_;
  std::mutex mu_;
  std::unique_ptr<Db> db_;
};

}  // namespace agnav::store
