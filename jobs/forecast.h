// `agnav run CONFIG --plan`'s forecast (issue 33): what the selected
// episodes (this process's shard) will cost before anything is sent, and
// what a comparison bought with them can tell apart. It owns the priors (a
// finished run's stores, read-only, or the paper's protocol with stated
// assumptions), the projection of per-episode figures to totals with a
// P10-P90 range, what a resume of the config's own run dir still costs, the
// wall time at the config's rate limits, the cache's disk, and the power of
// a paired McNemar comparison (report/power.h). Cost is never part of the
// run's identity or of a cache key: a forecast only reads.
//
// Thread safety: free functions over values; the stores it reads may be
// written by a run meanwhile (they are opened read-only, as jobs/status.h
// reads them).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "jobs/run.h"

namespace agnav::jobs {

// One finished episode of a prior: what running it afresh takes. Calls a
// run answered from its cache count as requests too (with the usage they
// had when they were sent): a run of other episodes sends them all.
struct EpisodeUse {
  int64_t episode_id = 0;
  int decisions = 0;              // decision steps
  int64_t requests = 0;           // model calls that carry usage
  int64_t prompt_tokens = 0;      // input as billed, images as the provider counts them
  int64_t cached_tokens = 0;      // of prompt_tokens: the cached prefix (billed at its rate)
  int64_t completion_tokens = 0;  // output, reasoning included
  double latency_s = 0;           // summed over its calls, seconds
  int success = -1;               // metrics.success: 1 or 0; -1 when not recorded
};

// Where a forecast's per-episode figures come from.
struct Prior {
  std::string name;  // "run DIR (20 finished episodes)" or "the paper's protocol ..."
  bool paper = false;
  std::vector<EpisodeUse> episodes;  // the per-episode distribution (not empty)
  double cache_bytes_per_request = 0;
  // figure -> where its number comes from (the paper, the config, an
  // assumption, the --like run): printed with the forecast.
  Json sources = Json::object();
};

// The finished (done) episodes of run directory `dir`: its run.sqlite
// when that is the only store or a merge, else its shard stores; each
// opened read-only. Cache bytes per answer: the size of its responses*.sqlite
// files (with their -wal) over the distinct answers its steps name.
// Errors name `dir` or the file: no such directory, not a run directory, a
// store that cannot be read; never an exception.
Result<std::vector<EpisodeUse>> ReadRunEpisodes(const std::string& dir,
                                                double* cache_bytes_per_request = nullptr);
// `--like DIR`: ReadRunEpisodes as a prior; InvalidArgument naming `dir`
// when none of its finished episodes made a model call.
Result<Prior> RunPrior(const std::string& dir);
// The paper's protocol (AgenticNav section 3: N views, the map image,
// query_depth before move_to; Table 1's SR) on this config's views, image
// sizes, prompts and tools, and `episodes`' instructions and geodesic
// distances; every number the paper does not give is an assumption named
// in `sources`.
Result<Prior> PaperPrior(const RunConfig& c, const std::vector<store::Episode>& episodes);

// A total over `count` episodes drawn from a prior's per-episode values:
// `mid` = count x their mean; [p10, p90] the 10th and 90th percentiles of
// a two-level bootstrap (fixed seed, 2000 rounds): resample the n prior
// values (the uncertainty of their mean), then draw `count` episodes from
// that resample and sum (the variation of the episodes themselves; past
// 1000 episodes the sum's normal approximation, mean count m*, sd
// sqrt(count) s*, stands in for the draw). A prior of one value has no
// spread: p10 = p90 = mid.
struct Total {
  double mid = 0, p10 = 0, p90 = 0;
  Json ToJson() const;
};
// REQUIRES: count >= 0. An empty `values` gives zeros.
Total PredictSum(const std::vector<double>& values, int64_t count);

// The run's progress line: from the per-episode costs seen so far (USD,
// finished episodes of this invocation) and `episodes_left`, the projected
// total spend `spent` + PredictSum(per_episode_cost, episodes_left), with
// its P10-P90. `known` is false (and the figures `spent`) while no episode
// has finished.
struct CostProjection {
  bool known = false;
  double total = 0, p10 = 0, p90 = 0;  // USD
};
CostProjection ProjectCost(const std::vector<double>& per_episode_cost, int episodes_left,
                           double spent);

// `agnav run --plan`'s flags beside the plan's own.
struct ForecastOptions {
  std::string like_dir;     // --like: the prior; "" = the paper's
  std::string compare_dir;  // --compare-to: the run a paired SR comparison is against
  double detect = 0;        // --detect: an SR difference in (0, 1); 0 = not asked
};

struct Forecast {
  RunPlan plan;
  std::string prior;               // Prior::name
  Json sources = Json::object();   // Prior::sources
  std::string zero_cost_reason;    // set when the config sends nothing (oracle, random, replay)
  int episodes = 0;                // selected: this shard's
  int done = 0, failed_final = 0;  // of them, in the config's own run store
  int episodes_to_go = 0;          // what a (resumed) start still runs
  std::string resume_note;         // how the own store was read, in words
  Total requests, prompt_tokens, cached_tokens, completion_tokens;  // the whole selection
  Total cost_online, cost_batch;                                    // USD, the whole selection
  Total requests_to_go, cost_to_go_online, cost_to_go_batch;        // the episodes to go
  Total episode_cost;      // one episode: mid = mean, [p10, p90] the prior's percentiles
  double wall_s = 0;       // the episodes to go, online, at the rate limits
  std::string wall_bound;  // which of requests_per_minute, tokens_per_minute, latency governs
  int in_flight = 0;       // episodes in flight the wall time assumes
  double cache_bytes = 0, cache_bytes_to_go = 0;
  Json power;  // null when neither --compare-to nor --detect was given
  Json ToJson() const;
  // The forecast in words, one line each, no empty line (the plan's
  // key=value lines come first; container/slurm/agnav-array.sbatch reads
  // every line of --plan's output).
  std::vector<std::string> Lines() const;
};

// Selects the config's episodes (jobs/run_plan.h) and forecasts this
// process's shard of them. Errors: the config's (as PlanRun's), and a
// --like or --compare-to directory that cannot be read (naming it). The
// config's own run store, when it cannot be read or holds another run, is
// said in resume_note and the episodes counted to go: the plan still prints.
Result<Forecast> ForecastRun(const RunConfig& c, const ForecastOptions& o);

}  // namespace agnav::jobs
