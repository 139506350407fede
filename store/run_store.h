// The run store: <run_dir>/run.sqlite (schema in docs/formats.md, "run
// store"). It holds everything a run produced, so that resuming, merging,
// re-scoring and reporting need nothing else: the resolved config and its
// SHA-256, the episode list, per episode its status, end reason and metrics,
// and per decision step (committed in one transaction) the poses, every VLM
// call, every tool call and the dense path with the geodesic distance to the
// goal at every point.
//
// Thread safety: internally locked; one RunStore may be shared by threads.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"

namespace agnav::store {

class Db;

// The schema version this build writes and reads: the last migration's
// (run_store.cc); RunStoreVersion() reads it from there, the one source.
int RunStoreVersion();

// Episode status values, stored as text.
inline constexpr const char* kEpisodePending = "pending";
inline constexpr const char* kEpisodeRunning = "running";  // started, not finished (a crash)
inline constexpr const char* kEpisodeDone = "done";
inline constexpr const char* kEpisodeFailed = "failed";  // an error ended it (see `error`)

struct RunEpisode {
  int64_t episode_id = 0;
  std::string scene_id;
  std::string status = kEpisodePending;
  std::string end_reason;      // stop | max_decisions | max_actions | error
  std::string error;           // failed: the message
  int attempts = 0;            // times it was started (crash restarts included)
  int failures = 0;            // attempts an error ended (FinishEpisode with kEpisodeFailed)
  Json metrics = nullptr;      // habitat-lab names (report/metrics.h)
  Json info = Json::object();  // start distance, reference path: what re-scoring needs
};

struct StepRecord {
  int64_t episode_id = 0;
  int step = 0;                     // decision step, from 0
  Json pose_before, pose_after;     // {"position": [x, y, z], "yaw": rad}
  Json vlm_calls = Json::array();   // per turn: cache key, tokens, latency, cost, cached...
  Json tool_calls = Json::array();  // per call: name, arguments, result, status
  Json path = Json::array();        // [[x, y, z, distance_to_goal, collided], ...] after the move
  int actions = 0;                  // low-level actions this step (turns + forwards + stop)
};

// One batch of policy.mode: batch (vlm/batch.h), as the run store keeps
// it: written with state "intent" before the batch is created, then with
// its id and each state the provider reports.
struct BatchRecord {
  int64_t seq = 0;          // the store's own id, in creation order
  int round = 0, part = 0;  // a round over the provider's limits is split into parts
  std::string intent;       // unique; sent as the batch's metadata agnav_intent
  std::string batch_id;     // "" until created
  std::string state;        // intent | validating | in_progress | finalizing | completed | failed |
                            // expired | cancelling | cancelled | abandoned (never created)
  std::vector<std::string> custom_ids;   // its requests: their cache keys
  Json request_counts = Json::object();  // {total, completed, failed}, as last reported
  std::string output_file_id, error_file_id;
  std::string created_at;  // ISO-8601 UTC, when the intent was written
  double wait_s = 0;       // from creation to the end state (or to the last poll)
  bool consumed = false;   // its answers were handed to the episodes (and cached)
};

// The leaf keys of two configs that differ, old -> new:
// "harness.rho_max_m: 3.0 -> 2.5; policy.model: (none) -> gpt-x" (at most 8).
std::string ConfigDiff(const Json& before, const Json& after);
// "2 new: 4, 5; 1 gone: 1": the ids of `after` not in `before` and those of
// `before` not in `after` (at most 5 of each listed), under the given names.
std::string EpisodeSetDiff(const std::set<int64_t>& before, const std::set<int64_t>& after,
                           const char* added_name, const char* removed_name);

class RunStore {
 public:
  static Result<std::unique_ptr<RunStore>> Open(const std::string& path, bool create);
  // For readers (rescore, report, status): no writes, no migration, no
  // journal-mode change, so it never races a run that is writing. A store
  // of an older schema whose later versions only add tables (version 2: no
  // batches) is read as it is, its missing tables as empty.
  static Result<std::unique_ptr<RunStore>> OpenReadOnly(const std::string& path);
  ~RunStore();

  // First open: stores the config and episodes. Later opens: OK when the
  // stored config hash equals `config_sha256` and the episode ids are the
  // same; otherwise InvalidArgument naming what differs.
  Status Initialise(const Json& config, const std::string& config_sha256,
                    const std::vector<RunEpisode>& episodes);
  Result<Json> Config();
  // True when any step is committed or any episode finished (done or failed).
  Result<bool> HasResults();
  Result<std::vector<RunEpisode>> Episodes();
  // The `run` table's values (config, config_sha256, run_id, manifest,
  // shard, created_at, merged_from...); absent keys are absent.
  Result<std::map<std::string, std::string>> RunInfo();
  // Sets one `run` table value (the run's identity, its shard, a merge's
  // sources); replaces an earlier one.
  Status SetRunInfo(const std::string& key, const std::string& value);

  // Marks the episode running, counts the attempt, stores `info` (start pose,
  // start distance, reference path) and drops steps of an earlier, unfinished
  // attempt (it restarts from step 0).
  Status BeginEpisode(int64_t episode_id, const Json& info);
  Status CommitStep(const StepRecord& step);
  Status FinishEpisode(const RunEpisode& episode);
  Result<std::vector<StepRecord>> LoadSteps(int64_t episode_id);
  // Merging: writes `episode` as stored elsewhere (status, attempts, metrics,
  // info as they are) with its steps, replacing what this store had for it,
  // in one transaction.
  Status PutEpisode(const RunEpisode& episode, const std::vector<StepRecord>& steps);

  // What the policy calls of all stored steps cost (`agnav status`): calls
  // sent to the model (their tokens and cost), and calls answered from the
  // cache with what they cost when they were sent (by an attempt cut short,
  // or another run sharing the cache).
  struct Usage {
    int64_t steps = 0, requests = 0, cache_hits = 0;
    int64_t prompt_tokens = 0, completion_tokens = 0;
    double cost_usd = 0, cached_cost_usd = 0;
  };
  Result<Usage> StepUsage();
  // What each episode's committed steps paid (calls sent, not answered from
  // the cache), by episode id; episodes without a priced call are absent.
  Result<std::map<int64_t, double>> EpisodeCosts();

  // policy.mode: batch: its batches (BatchRecord). AddBatch returns the seq.
  Result<int64_t> AddBatch(const BatchRecord& batch);
  Status UpdateBatch(const BatchRecord& batch);  // by seq: id, state, counts, files, wait
  Result<std::vector<BatchRecord>> Batches();    // in creation order

  const std::string& path() const { return path_; }

 private:
  RunStore(std::string path, std::unique_ptr<Db> db, int version);
  std::string path_;
  int version_;  // the schema version of the file (older only when read-only)
  std::mutex mu_;
  std::unique_ptr<Db> db_;
};

}  // namespace agnav::store
