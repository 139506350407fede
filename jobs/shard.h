// Sharding a run over array jobs (DESIGN.md section 6): which shard this
// process is, and which episodes each shard runs. The assignment is a pure
// function of the manifest: episodes grouped by scene (a shard loads few
// scenes), balanced by episode count (a scene larger than its share is cut
// into consecutive pieces), the same for every process that reads the same
// manifest, whatever the order it was listed in.
//
// Thread safety: free functions over values.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "base/status.h"
#include "store/run_store.h"

namespace agnav::jobs {

struct Shard {
  int index = 0, count = 1;  // 0 <= index < count
  std::string source;        // where it came from: "--shard", "SLURM_ARRAY_TASK_ID", ...
  // run.sqlite for an unsharded run, else shard-<index>-of-<count>.sqlite.
  std::string StoreFileName() const;
  // The default response cache of the shard: responses.sqlite unsharded,
  // else responses-shard-<index>-of-<count>.sqlite (an array task's files
  // may live on node-local disk; `agnav merge` combines them).
  std::string CacheFileName() const;
  std::string ToString() const;  // "i/n"
};

// A shard's run store file in a run directory.
struct ShardFile {
  std::string path;
  Shard shard;
};
// The shard-<i>-of-<n>.sqlite files of `run_dir`, by n, then i.
Result<std::vector<ShardFile>> ListShardFiles(const std::string& run_dir);

// "i/n" with 0 <= i < n <= 100000.
Result<Shard> ParseShard(const std::string& text);

// The shard of this process: `flag` (--shard i/n) when given; else
// SLURM_ARRAY_TASK_ID (minus SLURM_ARRAY_TASK_MIN) of SLURM_ARRAY_TASK_COUNT;
// else JOB_COMPLETION_INDEX (Kubernetes Indexed Job) of `config_shards`;
// else AWS_BATCH_JOB_ARRAY_INDEX of AWS_BATCH_JOB_ARRAY_SIZE; else 0/1.
// Malformed or inconsistent values are errors naming the variable.
using GetEnv = std::function<const char*(const char*)>;
Result<Shard> ResolveShard(const std::string& flag, int config_shards, const GetEnv& getenv);

// The shard of each episode of `manifest` (same order), for `count` shards.
std::vector<int> AssignShards(const std::vector<store::RunEpisode>& manifest, int count);

}  // namespace agnav::jobs
