// VLN-CE episode metrics under habitat-lab's names (DESIGN.md section 7),
// under a named protocol, as pure functions of a stored trajectory: no
// simulator.
//
// vlnce (habitat-lab VLN-CE): success needs STOP and NE < d (strict); OSR
// over every dense point; TL over the dense path; nDTW over the dense path
// with repeated locations skipped; steps = low-level actions, STOP
// included; collisions = collided sub-steps.
// opennav (Open-Nav's evaluator, reference/opennav_harness.md section 5):
// D = the distance at the start and after each move (skipped when the
// position did not change); NE = the last of D; success = NE <= d, no STOP
// needed; OSR = any of D <= d; the path P = the start and the sub-steps of
// every move but the last (TL, SPL and nDTW use it, duplicates kept); SPL's
// d0 = the first of D; steps = moves; collisions = the mean collided flag
// over P's sub-steps (0 when none); SDTW (which Open-Nav does not report)
// = success x nDTW.
//
// Thread safety: free functions over values.
#pragma once

#include <string>
#include <vector>

#include "base/config.h"
#include "base/geometry.h"
#include "base/status.h"
#include "report/dtw.h"

namespace agnav::report {

// One point of the dense path (start, then every 0.25 m sub-step).
struct PathPoint {
  Vec3 position = Vec3::Zero();
  double distance_to_goal_m = 0;  // geodesic, from nav/ at run time (+inf when unreachable)
  bool collided = false;          // the sub-step that reached it collided (false for the start)
  int move = 0;                   // the move (1, 2, ...) it belongs to; 0 for the start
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

// The geodesic queries of a stored episode that ran past their search
// budget (its metrics' `nav_limit_hits`; 0 when absent or not a count).
int64_t NavLimitHits(const Json& metrics);

enum class Protocol { kVlnce, kOpenNav };
Result<Protocol> ParseProtocol(const std::string& name);  // vlnce | opennav
const char* ProtocolName(Protocol p);

struct ScoreOptions {
  Protocol protocol = Protocol::kVlnce;
  double success_distance_m = 3.0;  // (0, 100]
  DtwMethod dtw = DtwMethod::kFast;
  Status Validate() const;
  Json ToJson() const;  // {protocol, success_distance_m, dtw}
  // Keys protocol, success_distance_m, dtw; the caller finishes `reader`.
  static Result<ScoreOptions> FromConfig(ConfigReader* reader);
  // One sentence for a table's note, e.g. "vlnce: success is STOP called
  // within < 3.0 m of the goal (VLN-CE/Habitat); FastDTW radius 1".
  std::string Describe() const;
};

EpisodeMetrics Score(const Trajectory& t, const ScoreOptions& options);

// Means over episodes under the same names, plus "episodes" (the count).
// NaN in any episode makes that mean NaN (never swallowed).
Json Aggregate(const std::vector<EpisodeMetrics>& episodes);

}  // namespace agnav::report
