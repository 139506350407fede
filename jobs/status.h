// `agnav status RUN_DIR`: what each run store of a run directory (its
// shards, else run.sqlite) has done, and whether the merge is stale.
//
// Thread safety: only reads; safe while the run's shards are writing.
#pragma once

#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "store/run_store.h"

namespace agnav::jobs {

// One run store file of a run directory.
struct StoreStatus {
  std::string file;
  std::string shard;  // "i/n"; "merged" or "all" for run.sqlite
  int episodes = 0, pending = 0, running = 0, done = 0, failed = 0;
  int failed_final = 0;  // failed and out of attempts (jobs.max_attempts)
  store::RunStore::Usage usage;
  // Geodesic queries whose search ran past habitat-sim's budget (answered
  // "no path", as habitat-sim answers them; nav/query.h), and in how many
  // finished episodes.
  int64_t nav_limit_hits = 0;
  int nav_limit_episodes = 0;
  std::vector<store::RunEpisode> failures;  // with their errors
  std::vector<int64_t> in_progress;         // running: in flight now, or cut short
  // "waiting for the provider since T (N probes)" while the process writing
  // the store waits out an outage, "16 requests waiting 2:40, oldest since
  // T" while its requests wait long for answers, "stopped while waiting for
  // the provider ..." when no process holds the store (killed with -9, or
  // ended waiting: exit 5 or 7); "" otherwise.
  std::string provider_wait;
  std::string writer;  // the run lock's holder ("host=H pid=P started=T") when asked, or ""
  // policy.mode: batch: the rounds and request lines recorded, and the
  // latest batch {round, part, batch_id, state, request_counts, wait_s,
  // created_at} (null when none), with batch_line saying it in words.
  int batch_rounds = 0;
  int64_t batch_requests = 0;
  Json last_batch;
  std::string batch_line;
  std::vector<double> episode_costs;  // what each done episode's steps paid (USD)
  double max_cost_usd = 0;            // policy.max_cost_usd of the last start (0: none)
  std::string max_cost_scope;         // its policy.max_cost_scope
  Json ToJson() const;
};

// The run's spending (`agnav status`, the progress line): what was paid
// (the ledger's, store/spend_ledger.h, where the run has one: it counts
// answers of steps cut short too; else the stores'), the limit, and the
// projected total with its P10-P90 range from the cost of the episodes
// done (jobs/forecast.h ProjectCost).
struct SpendStatus {
  double spent_usd = 0;
  double limit_usd = 0;  // 0: no limit
  std::string scope;     // "shard" or "run" when limited
  bool projected = false;
  double projected_usd = 0, p10_usd = 0, p90_usd = 0;
  std::string line;  // "spent $3.41 of $10.00 (policy.max_cost_usd), projected $7.20 ($6.10-$8.30)"
  Json ToJson() const;
};

struct RunStatus {
  std::string run_dir;
  std::string run_id;
  int manifest_episodes = 0;
  int shard_count = 0;              // 0: unsharded
  std::vector<int> missing_shards;  // no file yet (never started)
  std::vector<StoreStatus> stores;  // the shards, else run.sqlite
  StoreStatus total;                // over `stores`
  bool merged = false;              // run.sqlite is a merge of the shards
  bool merge_stale = false;         // a shard changed after the merge
  SpendStatus spend;
  Json ToJson() const;
};

// Failures are final when out of the attempts the last start allowed
// (jobs.max_attempts, kept in the store).
Result<RunStatus> InspectRun(const std::string& run_dir);

// "spent $3.41 of $10.00 (policy.max_cost_usd), projected $7.20
// ($6.10-$8.30)": each part only when known.
std::string DescribeSpend(double spent_usd, double limit_usd, bool projected, double total_usd,
                          double p10_usd, double p90_usd);

}  // namespace agnav::jobs
