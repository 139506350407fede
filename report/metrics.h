// VLN-CE episode metrics under habitat-lab's names (DESIGN.md section 7,
// protocol `vlnce`), as pure functions of a stored trajectory: no simulator.
//
// Thread safety: free functions over values.
#pragma once

#include <string>
#include <vector>

#include "base/config.h"
#include "base/geometry.h"
#include "report/dtw.h"

namespace agnav::report {

// One point of the dense path (start, then every 0.25 m sub-step).
struct PathPoint {
  Vec3 position{};
  double distance_to_goal_m = 0;  // geodesic, from nav/ at run time (+inf when unreachable)
  bool collided = false;          // the sub-step that reached it collided (false for the start)
};

struct Trajectory {
  std::vector<PathPoint> path;  // at least the start
  bool called_stop = false;
  int steps_taken = 0;          // low-level actions, STOP included (as habitat counts them)
  double start_distance_m = 0;  // d0: geodesic start -> goal
  std::vector<Vec3> reference;  // gt locations (or the reference path)
};

struct EpisodeMetrics {
  double distance_to_goal = 0;  // NE
  double success = 0;           // SR
  double oracle_success = 0;    // OSR
  double spl = 0;
  double ndtw = 0;
  double sdtw = 0;
  double path_length = 0;  // TL
  double steps_taken = 0;
  double collisions = 0;  // collided sub-steps
  Json ToJson() const;    // habitat-lab names
  // The inverse of ToJson; a missing key reads as NaN (and so shows in Aggregate).
  static EpisodeMetrics FromJson(const Json& j);
};

// Protocol vlnce: success needs STOP and NE < success_distance_m (strict);
// OSR over every dense point; DTW exact (FastDTW comes with the report issue).
EpisodeMetrics ComputeVlnce(const Trajectory& t, double success_distance_m = 3.0);

// Means over episodes under the same names, plus "episodes" (the count).
// NaN in any episode makes that mean NaN (never swallowed).
Json Aggregate(const std::vector<EpisodeMetrics>& episodes);

}  // namespace agnav::report
