#include "vlm/budget.h"

#include <algorithm>
#include <chrono>
#include <thread>

#include "base/log.h"
#include "vlm/openai_policy.h"

namespace agnav::vlm {

Budget::Budget(const Options& o, std::unique_ptr<store::SpendLedger> ledger)
    : o_(o),
      limit_(o.scope == CostScope::kRun ? o.limit_usd : o.limit_usd / std::max(1, o.shards)),
      ledger_(std::move(ledger)) {}

Result<std::shared_ptr<Budget>> Budget::Open(const Options& o, const std::string& path,
                                             double paid_before_usd, bool reset) {
  if (!(o.limit_usd > 0)) return Status::InvalidArgument("policy.max_cost_usd must be > 0");
  ASSIGN_OR_RETURN(std::unique_ptr<store::SpendLedger> ledger, store::SpendLedger::Open(path));
  RETURN_IF_ERROR(ledger->Begin(o.shard, paid_before_usd, reset));
  std::shared_ptr<Budget> b(new Budget(o, std::move(ledger)));
  const bool run = o.scope == CostScope::kRun;
  ASSIGN_OR_RETURN(store::SpendLedger::Totals t, b->ledger_->Sum(o.shard, run));
  ASSIGN_OR_RETURN(store::SpendLedger::Totals own, b->ledger_->Sum(o.shard, false));
  b->now_.spent_usd = t.paid_usd;
  b->now_.reserved_usd = t.reserved_usd;
  b->now_.shard_spent_usd = own.paid_usd;
  b->now_.limit_usd = b->limit_;
  b->now_.run_limit_usd = o.limit_usd;
  if (run && o.shards > 1) {
    log::Info(
        "policy.max_cost_scope: run: the {} shards share {} of spending in {} ({} of them seen "
        "there so far, {} spent); a shard that cannot reach that file keeps its own count",
        o.shards, FormatUsd(o.limit_usd), path, t.shards, FormatUsd(t.paid_usd));
  } else if (o.shards > 1) {
    log::Info(
        "shard {}: {} of the run's {} to spend, 1/{} (policy.max_cost_scope: shard); {} spent",
        o.shard, FormatUsd(b->limit_), FormatUsd(o.limit_usd), o.shards, FormatUsd(t.paid_usd));
  }
  return b;
}

double Budget::Estimate(const PriceTable& price, double prompt_tokens, int max_tokens,
                        double discount) const {
  double completion = max_tokens, ratio = 1;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (largest_completion_ >= 0) completion = std::min<double>(max_tokens, largest_completion_);
    if (prompt_ratio_ > 0) ratio = prompt_ratio_;
  }
  return discount *
         (prompt_tokens * ratio * price.input_per_mtok + completion * price.output_per_mtok) / 1e6;
}

void Budget::SeeAnswer(double estimated_prompt, double prompt, double completion) {
  std::lock_guard<std::mutex> lock(mu_);
  if (completion >= 0) largest_completion_ = std::max(largest_completion_, completion);
  if (estimated_prompt > 0 && prompt > 0) {
    prompt_ratio_ = std::max(prompt_ratio_, std::min(100.0, prompt / estimated_prompt));  // a bound
  }
}

Status Budget::LedgerFailed(const Status& s) {
  if (error_.ok()) {
    error_ = Status::OverBudget("the spending limit (policy.max_cost_usd) cannot be checked: " +
                                s.message() + "; the run stops (nothing was marked failed)");
  }
  return error_;
}

Status Budget::Reserve(double estimate_usd, const std::function<bool()>& cancelled) {
  estimate_usd = std::max(0.0, estimate_usd);
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    if (!error_.ok()) return error_;
    if (reached_) return Status::OverBudget("budget reached: the run stops before this request");
    store::SpendLedger::Totals seen;
    Result<bool> ok =
        ledger_->Reserve(o_.shard, o_.scope == CostScope::kRun, limit_, estimate_usd, &seen);
    if (!ok.ok()) return LedgerFailed(ok.status());
    now_.spent_usd = seen.paid_usd;
    now_.reserved_usd = seen.reserved_usd + (*ok ? estimate_usd : 0);
    if (*ok) {
      own_reserved_ += estimate_usd;
      return Status::Ok();
    }
    // It would fit once this process's own requests are back: wait for them.
    if (own_reserved_ > 0 &&
        seen.paid_usd + seen.reserved_usd - own_reserved_ + estimate_usd <= limit_) {
      if (cancelled && cancelled()) return Status::Cancelled("stopping (signal)");
      lock.unlock();
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      lock.lock();
      continue;
    }
    reached_ = now_.reached = true;
    refused_usd_ = estimate_usd;
    log::Warn(
        "budget reached: {} spent and {} in flight of {} (policy.max_cost_usd{}); the next "
        "request, estimated at {}, is not sent, and the run stops when the requests in flight "
        "are back",
        FormatUsd(seen.paid_usd), FormatUsd(seen.reserved_usd), FormatUsd(limit_),
        o_.scope == CostScope::kRun ? ", the run's" : ", this shard's share",
        FormatUsd(estimate_usd));
    return Status::OverBudget("budget reached: the run stops before this request");
  }
}

void Budget::Settle(double estimate_usd, double cost_usd) {
  std::lock_guard<std::mutex> lock(mu_);
  estimate_usd = std::max(0.0, estimate_usd);
  cost_usd = std::max(0.0, cost_usd);
  own_reserved_ = std::max(0.0, own_reserved_ - estimate_usd);
  now_.spent_usd += cost_usd;
  now_.shard_spent_usd += cost_usd;
  now_.reserved_usd = std::max(0.0, now_.reserved_usd - estimate_usd);
  Status s = ledger_->Settle(o_.shard, estimate_usd, cost_usd);
  if (!s.ok()) {
    log::Warn("{}: {}", ledger_->path(), s.message());
    LedgerFailed(s);
  }
}

Budget::Snapshot Budget::Now() const {
  std::lock_guard<std::mutex> lock(mu_);
  return now_;
}

std::string Budget::DescribeLimit() const {
  if (o_.scope == CostScope::kRun && o_.shards > 1) {
    return "of the run's " + FormatUsd(limit_) + " (policy.max_cost_usd, shared by " +
           std::to_string(o_.shards) + " shards)";
  }
  if (o_.shards > 1) {
    return "of " + FormatUsd(limit_) + " (shard " + o_.shard + "'s 1/" + std::to_string(o_.shards) +
           " of policy.max_cost_usd " + FormatUsd(o_.limit_usd) + ")";
  }
  return "of " + FormatUsd(limit_) + " (policy.max_cost_usd)";
}

Status Budget::Reached() const {
  const Snapshot s = Now();
  std::string next;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!error_.ok()) return error_;
    if (refused_usd_ >= 0) next = "the next request could cost " + FormatUsd(refused_usd_) + "; ";
  }
  return Status::OverBudget(
      "budget reached: " + FormatUsd(s.spent_usd) + " of " + FormatUsd(s.limit_usd) + " spent" +
      (o_.scope == CostScope::kRun || o_.shards == 1
           ? ""
           : " (shard " + o_.shard + "'s 1/" + std::to_string(o_.shards) + " of " +
                 FormatUsd(o_.limit_usd) + ")") +
      "; raise policy.max_cost_usd and rerun (" + next + "nothing was marked failed)");
}

}  // namespace agnav::vlm
