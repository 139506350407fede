// `agnav run CONFIG.yaml`: a config's episodes, one after another, into its
// run directory (<run_dir>/run.sqlite), resumable: finished episodes are
// skipped, an unfinished one restarts from its first step.
//
// Thread safety: one Run at a time per run directory.
#pragma once

#include <string>
#include <vector>

#include "agent/harness.h"
#include "agent/policy_factory.h"
#include "base/config.h"
#include "base/status.h"
#include "jobs/shard.h"
#include "nav/query.h"
#include "report/metrics.h"
#include "vlm/cached_policy.h"
#include "vlm/openai_policy.h"

namespace agnav::jobs {

// A run config (DESIGN.md section 8). Each section is read by the module
// that owns it: `sim` by sim/, `harness` by agent/ (HarnessConfig, which
// holds the sim options it runs on), `render` by render/, `policy` by the
// policy factory (agent/policy_factory.h), `metrics` by report/, `nav` by
// nav/ (nav/query.h); `jobs` and `cache` by jobs/.
inline constexpr int kAutoParallel = 0;  // RunConfig::parallel for `jobs.parallel: auto`
inline constexpr int kAllParallel = -1;  // ... and for `jobs.parallel: all`

struct RunConfig {
  // --- What changes results: the run's identity (ToJson). ---
  std::string split = "val_unseen";
  std::vector<int64_t> episodes;  // empty = all of the split
  agent::HarnessConfig harness;   // `sim` and `harness`
  render::RenderOptions render;   // its identity keys (not render.threads)
  agent::PolicyConfig policy;     // its identity keys (not an openai policy's transport)
  report::ScoreOptions score;     // `metrics`: protocol, success distance, DTW
  nav::NavQueryOptions nav;       // `nav`: query (habitat | large), allow_sliding

  // --- Where things are and how fast they go: not the identity. ---
  std::string origin;   // the config file, for messages
  std::string dataset;  // dataset directory
  std::string run_dir;
  // `agnav run --force-new`: discard the run directory's run store (not its
  // response cache: answers already paid for are reused) and start over.
  // Not a config key.
  bool force_new = false;
  // `agnav run --wait`: when another process holds the run store's lock
  // (jobs/run_lock.h), wait for it instead of refusing. Not a config key.
  bool wait_for_lock = false;
  // Sharding (jobs/shard.h): `--shard i/n`, or the array job's environment;
  // `jobs.shards` gives n where the environment has only an index
  // (Kubernetes). Every shard is the same run.
  std::string shard;
  int shards = 0;
  // `jobs`: episodes in flight in this process (VLM calls take seconds,
  // rendering milliseconds), the memory the shared scene cache may keep, and
  // how many times an episode that failed (the API refused it, its scene
  // would not load) is tried in all before it is reported failed for good.
  // jobs.parallel: auto (kAutoParallel) keeps as many episodes in flight
  // as the run's rate limits can use, from the model latency it measures,
  // up to jobs.max_parallel (memory-bounded: each episode in flight holds
  // its views and conversation). jobs.parallel: all (kAllParallel) keeps
  // every episode of the shard in flight: what policy.mode: batch wants, so
  // that a round holds one request per unfinished episode (vlm/batch.h).
  int parallel = 1;
  int max_parallel = 32;  // [1, 1024]
  int max_attempts = 3;
  int64_t scene_cache_mb = 4096;
  // `jobs.stop_grace_s`: after the first stop signal, model calls under way
  // are waited for this long, then abandoned (nothing is marked failed; a
  // rerun asks again), so a stalled provider never holds a stop past a
  // scheduler's grace period (Kubernetes' 30 s default, our manifests' 120
  // s) into its SIGKILL. [0, 3600].
  double stop_grace_s = 20;
  // `jobs.store_dir` / `--store-dir`: where this process writes its run
  // store and default cache file instead of run_dir (an array task's
  // node-local disk; container/slurm/agnav-array.sbatch copies them back).
  std::string store_dir;
  // `cache`: the response cache of openai policies (default
  // <run_dir>/responses.sqlite). A run may be resumed or replayed from the
  // cache without becoming another run.
  std::string cache_path;
  vlm::CacheMode cache_mode = vlm::CacheMode::kReadWrite;

  // The run's identity, canonical: what changes results (split, episodes,
  // sim, harness, render, the policy's model and sampling, metrics). Its
  // SHA-256 is the config hash a resumed run must match. Not in it: where
  // things are and how fast they go (dataset and run directory, the
  // policy's transport: base URL, key variable, timeouts, retries, rate
  // limits, prices, response cap; `cache`; `jobs`), so a run moved from
  // node-local scratch, or resumed with a longer timeout, stays the run.
  Json ToJson() const;
  // The rest, stored beside the identity and updated at every start:
  // {dataset, run_dir, policy: transport keys}.
  Json LocationJson() const;
  // Reads the keys of DESIGN.md section 8 that this build knows; unknown keys
  // are errors, naming the file that set them when `sources` says.
  static Result<RunConfig> FromJson(const Json& root, const std::string& origin,
                                    std::shared_ptr<const ConfigSources> sources = nullptr);
};

// Loads CONFIG.yaml (with its bases, base/config.h) and applies `--set
// key=value` overrides: the merged tree (`agnav run --print-config`), and
// the config read from it.
Result<Json> LoadRunConfigJson(const std::string& path, const std::vector<std::string>& sets,
                               ConfigSources* sources = nullptr);
Result<RunConfig> LoadRunConfig(const std::string& path, const std::vector<std::string>& sets);

// Where a process of the config writes, and what it runs: `agnav run
// --plan` prints it (the sbatch template reads it).
struct RunPlan {
  std::string run_dir;
  Shard shard;
  std::string store;  // its run store file
  std::string cache;  // its response cache file ("" when the policy uses none)
  int manifest_episodes = 0, shard_episodes = 0;
  Json ToJson() const;
};
Result<RunPlan> PlanRun(const RunConfig& config);

struct RunSummary {
  std::string run_dir;
  std::string shard = "0/1";  // this process's shard
  std::string store;          // its run store file
  int episodes = 0, done = 0, failed = 0, skipped = 0;
  int failed_final = 0;  // failed out of their attempts (not retried again)
  int unfinished = 0;    // left pending or running (a stop signal)
  // Set when a stop signal ended the run early: its name ("SIGTERM").
  // Every committed step is kept; the next start resumes.
  std::string stopped_by;
  std::vector<std::pair<int64_t, std::string>> failures;  // episode, error
  int decision_steps = 0;
  // Policy calls of this invocation: sent to the model (requests, incl.
  // retries as attempts) or answered from the cache, their tokens and cost.
  int64_t requests = 0, attempts = 0, cache_hits = 0;
  int64_t prompt_tokens = 0, completion_tokens = 0;
  double cost_usd = 0;
  // Answers that ended with finish_reason "length": the completion budget
  // (policy.max_tokens) ran out, often before a tool call.
  int64_t truncated_answers = 0;
  // policy.mode: batch: the rounds this invocation ran, the request lines
  // they sent, their summed wait, and the answers taken from batches an
  // earlier start left in flight.
  int batch_rounds = 0;
  int64_t batch_requests = 0, batch_resumed = 0;
  double batch_wait_s = 0;
  Json aggregate;  // report::Aggregate over done episodes
  Json ToJson() const;
};

// Runs the config's episodes (this process's shard of them), `parallel` at
// a time on one render pool and one scene cache; progress on stderr when
// `progress` is set. `hooks` reach the openai policy (tests inject a
// transport, or in batch mode the rounds; empty = libcurl, and rounds of
// the run's own). A policy that reports ResourceExhausted
// (quota) stops the run with that error, leaving the episodes in flight
// unfinished for the next start; other episode errors mark the episode
// failed (retried on later starts up to max_attempts) and the run goes on.
// A stop signal (base/stop_signal.h) ends it after the steps in flight are
// committed, with RunSummary::stopped_by set.
Result<RunSummary> Run(const RunConfig& config, bool progress, const vlm::OpenAiHooks& hooks = {});

}  // namespace agnav::jobs
