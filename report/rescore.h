// Re-scoring a run from its run store alone (DESIGN.md section 7): the
// trajectories, the geodesic distances stored at every point, the start
// distance and the reference path are all in run.sqlite, so no simulator,
// navmesh, pack or VLM is touched.
//
// Thread safety: free functions; Rescore opens the run store read-only.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "report/metrics.h"
#include "store/run_store.h"

namespace agnav::report {

// The trajectory of one stored episode: `info` as BeginEpisode stored it
// (start, start_distance_m, reference), its steps' dense paths (each step
// with a path is one move), whether it called STOP and its low-level actions.
Trajectory TrajectoryOf(const Json& info, const std::vector<store::StepRecord>& steps,
                        bool called_stop, int actions);

struct RescoredRun {
  ScoreOptions options;
  Json episodes = Json::object();  // episode id -> metrics (habitat-lab names)
  Json aggregate;                  // Aggregate over the scored episodes
  std::vector<int64_t> not_done;   // pending, running or failed: not scored
  Json ToJson() const;             // {options, episodes, aggregate, not_done}
};

// RUN_DIR/run.sqlite, or the run store file itself when given one.
std::string RunStorePath(const std::string& run_dir);
// Whether RUN_DIR holds shard files (shard-*.sqlite) and whether any of
// them (or its -wal) changed after RUN_DIR/run.sqlite was written: the one
// rule `agnav status` and every reader of a merged run use.
struct ShardState {
  bool shards = false;
  bool changed_since_merge = false;
};
ShardState ShardStateOf(const std::string& run_dir);
// That run store, opened read-only; NotFound naming it when there is none.
Result<std::unique_ptr<store::RunStore>> OpenRun(const std::string& run_dir);
// The `metrics` section of a run's stored config (runs from before
// metrics.dtw existed were scored with exact DTW), as JSON to override and
// as options.
Json StoredMetricsConfig(const Json& run_config);
Result<ScoreOptions> StoredScoreOptions(const Json& run_config, const std::string& origin);

// Scores every done episode of the run store at `run_sqlite` under `options`.
Result<RescoredRun> Rescore(const std::string& run_sqlite, const ScoreOptions& options);

}  // namespace agnav::report
