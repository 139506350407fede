// `agnav bench report`: re-scoring a run of synthetic trajectories against
// merely reading them from its run store, in one run (DESIGN.md section 7:
// re-scoring must stay cheap next to I/O).
#pragma once

#include <string>

#include "base/config.h"
#include "base/status.h"

namespace agnav::bench {

struct BenchReportOptions {
  int episodes = 10000;     // synthetic episodes written to the run store
  int steps = 6;            // moves per episode
  int points_per_step = 8;  // dense points per move (0.25 m sub-steps)
  std::string work = "bench-work";
};

// Keys: episodes, points, write_s, read_s, rescore_s (vlnce, FastDTW),
// rescore_exact_s, episodes_per_s, rescore_over_read, intervals_s (the 95%
// bootstrap intervals of 7 metrics at 10,000 resamples), compare_s (a paired
// comparison of the run with its exact-DTW self), aggregate_ci95.
Result<Json> BenchReport(const BenchReportOptions& options);

}  // namespace agnav::bench
