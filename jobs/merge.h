// `agnav merge RUN_DIR`: the shards of a run (shard-<i>-of-<n>.sqlite,
// jobs/shard.h) combined into <run_dir>/run.sqlite, which rescore, export
// and report read. What each shard has done is jobs/status.h.
//
// Merging is a rebuild from the shard files, so it is idempotent and may be
// repeated while shards are still running (each merge reflects what they
// had committed). It refuses shard files of another run (run id: SHA-256 of
// the config and the full episode manifest) or of another shard count, and
// checks that every manifest episode is in exactly the shard the assignment
// gives it. The merged store is written beside and renamed into place: a
// failed merge leaves the old run.sqlite as it was.
//
// Thread safety: one merge at a time per run directory (it holds the run lock).
#pragma once

#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "store/run_store.h"

namespace agnav::jobs {

struct MergeResult {
  std::string run_dir;
  std::string out;  // <run_dir>/run.sqlite
  std::string run_id;
  int shard_count = 0;  // n of shard-<i>-of-<n>
  int shards_found = 0;
  std::vector<int> missing_shards;           // indices without a file
  int episodes = 0;                          // of the manifest
  int done = 0, failed = 0, unfinished = 0;  // unfinished: pending or running
  std::vector<int64_t> missing;              // episodes of missing shards
  std::vector<store::RunEpisode> failures;   // id, error, attempts
  std::string cache;                         // merged response cache ("" when no shard had one)
  int64_t cache_entries_added = 0;
  bool nothing_to_merge = false;  // an unsharded run: run.sqlite is the run
  Json ToJson() const;
};

Result<MergeResult> Merge(const std::string& run_dir);

}  // namespace agnav::jobs
