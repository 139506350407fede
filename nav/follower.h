// Habitat's ShortestPathFollower, as VLN-CE's ground truth uses it: discrete
// actions (0.25 m forward, 15 degree turns) that follow the geodesic path to a
// goal and STOP within `stop_m` of it.
//
// Thread safety: free functions over a caller's NavQuery.
#pragma once

#include <vector>

#include "base/status.h"
#include "nav/motion.h"

namespace agnav::nav {

struct FollowerOptions {
  double stop_m = 0.5;    // STOP once the geodesic distance is below this, (0, inf)
  int max_actions = 500;  // VLN-CE's episode limit, including the STOP
  int max_stuck = 8;      // consecutive collided forward steps before giving up
};

struct FollowedPath {
  std::vector<Vec3> locations;  // start, then the position after every forward step
  std::vector<int> actions;     // Action ids; the last is kStop
};

// The next discrete action from `s` towards `goal`: kStop within stop_m,
// else a turn towards the first path corner at least 0.1 m away, else
// kForward. NotFound when the goal is unreachable from `s`.
Result<Action> NextShortestPathAction(const NavQuery& q, const AgentState& s, const Vec3& goal,
                                      const FollowerOptions& options);

// Follows the shortest path from `start` (heading `yaw`) with discrete
// actions (fewer than max_actions, STOP included). NotFound when the goal is
// unreachable; DeadlineExceeded when it gets stuck or runs out of actions.
Result<FollowedPath> FollowShortestPath(const NavQuery& q, const Vec3& start, double yaw,
                                        const Vec3& goal, const FollowerOptions& options);

// Heading (yaw, radians) that looks from `from` towards `to` in the ground plane.
double HeadingTowards(const Vec3& from, const Vec3& to);

}  // namespace agnav::nav
