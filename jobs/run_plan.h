// What one `agnav run` process works on and where (jobs/run.cc): the
// config's episodes and this process's shard of them, the files it writes
// (RunPlan), and its run store: opened (or started over while it holds no
// results) and given the run's identity; and the response cache flushed.
//
// Thread safety: free functions; the stores are the caller's.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "base/status.h"
#include "jobs/run.h"
#include "jobs/shard.h"
#include "store/dataset.h"
#include "store/response_cache.h"
#include "store/run_store.h"

namespace agnav::jobs {

// The config's episodes and this process's shard of them (jobs/shard.h).
struct Selection {
  std::unique_ptr<store::Dataset> dataset;
  std::vector<store::Episode> manifest, mine;
  Shard shard;
  RunPlan plan;
};
// Errors name the config.
Result<Selection> Select(const RunConfig& c);

// The run's identity beyond its config: every shard of it stores the full
// manifest and the run id (SHA-256 of config hash and manifest), so `agnav
// merge` can check the shards belong together and recompute the assignment.
Status StoreIdentity(store::RunStore* store, const std::string& config_sha,
                     const std::vector<store::Episode>& manifest, const Shard& shard,
                     int max_attempts);

// Removes the store file `path` with its -wal and -shm files.
Status RemoveStore(const std::string& path);

// Opens the run store. One that holds no results yet (no committed step, no
// finished episode: its first request was refused, say, and the user fixed
// the config) takes a changed config instead of refusing it: nothing of the
// old config is lost.
Result<std::unique_ptr<store::RunStore>> OpenStore(const std::string& path,
                                                   const std::string& config_sha);

// Writes the answers the cache kept in memory (a busy shared cache, an I/O
// error), trying for a while before giving up with an error that says so.
Status FlushCache(store::ResponseCache* cache);

}  // namespace agnav::jobs
