// `agnav bench replay`: a finished run replayed entirely from its response
// cache (cache.mode replay: no model, zero HTTP requests) at several
// --parallel values, episodes/s and steps/s each, against the recording
// run of the same episodes as the baseline, measured in the same process.
//
// The run is an openai-policy run over synthetic apartments, recorded once
// against a scripted in-process model (the transport hook: it looks around
// with query_depth, walks with move_to, and stops after a few steps that
// depend on the episode), so replaying it exercises everything a resumed or
// re-scored paid run does: rendering, image encoding and hashing, the cache
// envelope, SQLite lookups and the run store's commits.
#pragma once

#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"

namespace agnav::bench {

struct BenchReplayOptions {
  std::string work = "bench-work";  // scratch directory (dataset, runs, cache)
  int scenes = 4;
  int episodes = 100;
  int seed = 1;
  int width = 512, height = 512;  // each of the 4 views
  std::vector<int> parallel = {1, 2, 4, 8};
};

// Keys: episodes, steps, model_calls, record {seconds, episodes_per_s,
// steps_per_s}, replay [{parallel, seconds, episodes_per_s, steps_per_s,
// http_requests, cache_hits, speedup_vs_parallel_1, vs_record}],
// identical_results (every replay's metrics equal the recording's).
Result<Json> BenchReplay(const BenchReplayOptions& options);

}  // namespace agnav::bench
