// `agnav import trajectories`: trajectories produced elsewhere (Habitat,
// VLN-CE's inference mode, another harness) scored on one table with agnav
// runs. Input is VLN-CE's inference format,
//   {"<episode_id>": [{"position": [x, y, z], "heading": h, "stop": b}, ...]}
// one state for the start and one per low-level action. Geodesic distances
// come from the dataset's navmeshes (the Embree scene is not built); each
// state after the start counts as one action (steps_taken), "stop" on the
// last one as STOP; the format has no collision flags, so collisions are
// unknown (NaN). With a run directory the trajectories are also stored as a
// run (one decision step per episode), so report, rescore and export work
// on it like on any other run.
//
// Thread safety: free functions.
#pragma once

#include <string>

#include "base/config.h"
#include "base/status.h"
#include "report/metrics.h"

namespace agnav::review {

struct ImportOptions {
  std::string file;     // the trajectories (json or json.gz)
  std::string dataset;  // dataset directory
  std::string split;    // the episodes' split
  std::string run_dir;  // optional: store as a run here (must not hold another run)
  report::ScoreOptions score;
};

// Keys: episodes (id -> metrics), aggregate, run_dir (when stored).
// Errors name the file and the episode (an id not in the split, a state
// without a position, a scene without a navmesh).
Result<Json> ImportTrajectories(const ImportOptions& options);

}  // namespace agnav::review
