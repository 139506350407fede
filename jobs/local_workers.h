// A config's shards as local worker processes: n `agnav run CONFIG --shard
// i/n` at once on this machine, what an array job does across nodes (the
// demo runs its policies this way). Each worker logs to
// <run_dir>/shard-<i>-of-<n>.log; stop signals reach the workers (one
// process group), which commit and exit 5, and the caller learns of it.
//
// Thread safety: one call at a time per run directory.
#pragma once

#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "jobs/run.h"

namespace agnav::jobs {

struct WorkerResult {
  Shard shard;
  int exit_code = -1;  // the worker's; 128 + signal when a signal killed it
  std::string log;     // its stderr
  Json summary;        // its --json summary (RunSummary::ToJson), null if none
};

// Runs shards 0..n-1 of `config_path` as processes of `agnav` (this binary:
// /proc/self/exe) with `extra` arguments, and waits for all of them.
Result<std::vector<WorkerResult>> RunLocalShards(const std::string& agnav,
                                                 const std::string& config_path,
                                                 const std::string& run_dir, int n,
                                                 const std::vector<std::string>& extra = {});

// The path of the running executable.
std::string SelfExecutable();

}  // namespace agnav::jobs
