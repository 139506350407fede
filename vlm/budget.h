// policy.max_cost_usd: a spending limit. A request is sent only when what
// the run has paid, what its requests in flight may cost (their
// estimates) and this request's estimate stay within the limit; else the
// run stops cleanly (Status::OverBudget, exit 8: "budget reached: $X of $Y
// spent; raise policy.max_cost_usd and rerun"), nothing marked failed, and
// a rerun with a higher limit resumes where it stopped.
//
// A request's estimate is what it could cost, judged from what answers so
// far cost, not what it usually does: its prompt as agnav estimates the
// provider counts it (vlm/tokens.h), times the largest ratio of a billed
// prompt to its estimate seen so far (1 until an answer comes), at the
// uncached input price; plus the largest completion seen so far
// (policy.max_tokens until one is) at the output price. A batch round
// reserves its requests' estimates together before it is sent.
//
// What is paid is kept in the run's ledger (store/spend_ledger.h). Shards
// split the limit as they split rate limits, each its own 1/n; under
// policy.max_cost_scope: run they share the whole limit through the
// ledger file in the run directory.
//
// The limit and the prices are neither part of the run's identity nor of
// a cache key: a cache hit costs nothing and never reaches the budget.
//
// Thread safety: internally locked; one per run process, shared by every
// episode's policy.
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "base/status.h"
#include "store/spend_ledger.h"

namespace agnav::vlm {

struct PriceTable;

// policy.max_cost_scope.
enum class CostScope { kShard, kRun };

class Budget {
 public:
  struct Options {
    double limit_usd = 0;  // the run's limit (> 0)
    CostScope scope = CostScope::kShard;
    std::string shard = "0/1";  // this process's ("i/n")
    int shards = 1;
  };
  // Opens `ledger` (its row for the shard begun at `paid_before_usd`, what
  // the run store says was spent before the ledger existed).
  // `reset`: the run starts over (--force-new): the shard's row restarts
  // at `paid_before_usd`.
  static Result<std::shared_ptr<Budget>> Open(const Options& options, const std::string& ledger,
                                              double paid_before_usd, bool reset = false);

  // A request estimated at `estimate_usd` may go: reserved, OK. When it
  // would fit once this process's own requests in flight are back, it
  // waits for them (Cancelled when `cancelled` says so); when it cannot
  // fit, OverBudget, and every later Reserve is refused too. A ledger that
  // cannot be read or written stops the run the same way (OverBudget,
  // naming the file and its error): a limit that cannot be checked is not
  // kept.
  Status Reserve(double estimate_usd, const std::function<bool()>& cancelled = nullptr);
  // It came back: the reservation given back, `cost_usd` paid (0 for an
  // attempt that got no answer).
  void Settle(double estimate_usd, double cost_usd);
  // The estimate of a request of `prompt_tokens` (policy.max_tokens
  // `max_tokens`) at `price`, `discount` applied (batch mode).
  double Estimate(const PriceTable& price, double prompt_tokens, int max_tokens,
                  double discount = 1) const;
  // An answer to a prompt estimated at `estimated_prompt` tokens billed
  // `prompt` and `completion` tokens: later estimates take it in.
  void SeeAnswer(double estimated_prompt, double prompt, double completion);

  struct Snapshot {
    double spent_usd = 0;        // paid, by this scope (the shard's, or the run's)
    double reserved_usd = 0;     // in flight, by this scope
    double shard_spent_usd = 0;  // paid by this shard
    double limit_usd = 0;        // this scope's limit
    double run_limit_usd = 0;    // policy.max_cost_usd
    bool reached = false;        // a request was refused
  };
  // As of the last reservation or settlement (no I/O).
  Snapshot Now() const;
  // "of $2.50 (shard 0/4's 1/4 of policy.max_cost_usd $10.00)" and the like.
  std::string DescribeLimit() const;
  // "budget reached: $X of $Y spent; raise policy.max_cost_usd and rerun"
  // with the ledger's figures now.
  Status Reached() const;
  const std::string& ledger_path() const { return ledger_->path(); }

 private:
  Budget(const Options& o, std::unique_ptr<store::SpendLedger> ledger);

  // A ledger failure as the status that stops the run. REQUIRES: mu_ held.
  Status LedgerFailed(const Status& s);

  const Options o_;
  const double limit_;  // this scope's
  std::unique_ptr<store::SpendLedger> ledger_;
  mutable std::mutex mu_;
  Snapshot now_;                    // what Now() says
  double own_reserved_ = 0;         // this process's requests in flight
  double refused_usd_ = -1;         // the estimate of the request refused (-1: none)
  double largest_completion_ = -1;  // -1: none seen
  double prompt_ratio_ = -1;        // the largest billed prompt over its estimate (-1: none seen)
  bool reached_ = false;
  Status error_;  // the ledger's, once met
};

}  // namespace agnav::vlm
