// R2R-CE-format episodes for the synthetic apartments: start and goal on the
// navmesh in different rooms, geodesic distance in [4, 18] m (like the real
// subset), a reference path of room-level waypoints (start, the doors
// passed, goal), ground-truth actions from a shortest-path follower with
// 0.25 m / 15 degree steps stopping within 0.5 m of the goal (as VLN-CE's gt),
// and an English instruction generated from the path: rooms passed, turns,
// signs and a landmark to stop at.
//
// Deterministic for a seed; output files have the JSON shapes of
// shared/data/r2r_ce (gzipped) and go through `agnav ingest episodes`.
#pragma once

#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "ingest/synth_apartment.h"
#include "nav/query.h"

namespace agnav::ingest {

struct EpisodeGenOptions {
  double min_geodesic_m = 4.0;
  double max_geodesic_m = 18.0;
  double goal_radius_m = 3.0;    // success radius written into goals[]
  double follower_stop_m = 0.5;  // the gt follower stops this close to the goal
  int max_actions = 500;
  int max_tries = 400;  // start/goal draws per episode before giving up
};

struct SynthEpisode {
  Json episode;  // R2R-CE episode object
  Json gt;       // {locations, forward_steps, actions}
};

// Generates `count` episodes in one apartment whose navmesh `query` covers.
// `scene_path` is written as the episodes' scene_id; ids start at `first_id`.
Result<std::vector<SynthEpisode>> GenerateEpisodes(const Apartment& apt, const nav::NavQuery& query,
                                                   const std::string& scene_path, int count,
                                                   int64_t first_id, uint64_t seed,
                                                   const EpisodeGenOptions& options);

// The instruction for a path through `rooms` (exposed for tests).
struct PathDescription {
  int start_room = -1, goal_room = -1;
  double start_turn_rad = 0;  // from the start heading to the first path direction
  struct Passage {
    int from_room, to_room, door;
    double turn_rad;   // heading change at the door (left positive)
    std::string sign;  // text of the sign beside the door in from_room, if any
  };
  std::vector<Passage> passages;
  std::string landmark;  // object type near the goal, if any
};
std::string DescribePath(const Apartment& apt, const PathDescription& path, uint64_t seed);

}  // namespace agnav::ingest
