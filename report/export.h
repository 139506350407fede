// A run's trajectories and metrics in other tools' formats (read from
// run.sqlite only).
//
// vlnce: VLN-CE's inference format, what its leaderboard takes:
//   {"<episode_id>": [{"position": [x, y, z], "heading": h, "stop": b}, ...]}
// one entry for the start and one per low-level action after it (each
// 15-degree turn in place, each forward sub-step, STOP last with "stop":
// true), heading = yaw mod 2 pi (habitat's heading_from_quaternion). jsonl: one line per episode
// with its id, scene, status, end reason and every stored metric.
//
// Thread safety: free functions.
#pragma once

#include <string>

#include "base/config.h"
#include "base/status.h"

namespace agnav::report {

enum class ExportFormat { kVlnce, kJsonl };
Result<ExportFormat> ParseExportFormat(const std::string& name);  // vlnce | jsonl

// The export of the run store at `run_sqlite`; episodes not done are left
// out of vlnce (they have no final state) and kept in jsonl with their status.
Result<std::string> ExportRun(const std::string& run_sqlite, ExportFormat format);

}  // namespace agnav::report
