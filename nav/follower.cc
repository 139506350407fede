#include "nav/follower.h"

#include <cmath>

namespace agnav::nav {

double HeadingTowards(const Vec3& from, const Vec3& to) {
  const Vec3 d = to - from;  // along Forward(yaw) = (-sin yaw, 0, -cos yaw)
  return std::atan2(-d.x(), -d.z());
}

Result<Action> NextShortestPathAction(const NavQuery& q, const AgentState& s, const Vec3& goal,
                                      const FollowerOptions& o) {
  GeodesicPath p = q.Geodesic(s.position, {goal});
  if (!p.reachable) {
    return Status::NotFound(p.partial ? "the goal is beyond the path search budget"
                                      : "the goal is not reachable on the navmesh");
  }
  if (p.distance_m < o.stop_m) return Action::kStop;
  // Aim at the first path corner at least 0.1 m away.
  Vec3 target = p.points.back();
  for (size_t i = 1; i < p.points.size(); ++i) {
    if (PlanarDistance(p.points[i], s.position) > 0.1) {
      target = p.points[i];
      break;
    }
  }
  const double half_turn = kTurnDeg * M_PI / 180 / 2;
  double diff = WrapAngle(HeadingTowards(s.position, target) - s.yaw);
  if (diff > half_turn) return Action::kLeft;
  if (diff < -half_turn) return Action::kRight;
  return Action::kForward;
}

Result<FollowedPath> FollowShortestPath(const NavQuery& q, const Vec3& start, double yaw,
                                        const Vec3& goal, const FollowerOptions& o) {
  AgentState s{start, yaw};
  FollowedPath out;
  out.locations.assign(1, start);
  int stuck = 0;
  // max_actions - 1 actions at most, so an episode replaying them stays under the limit.
  while (static_cast<int>(out.actions.size()) < o.max_actions - 1) {
    ASSIGN_OR_RETURN(Action a, NextShortestPathAction(q, s, goal, o));
    out.actions.push_back(static_cast<int>(a));
    if (a == Action::kStop) return out;
    auto step = Apply(q, a, &s);
    if (step) {
      out.locations.push_back(step->position);
      stuck = step->collided ? stuck + 1 : 0;
      if (stuck > o.max_stuck) {
        return Status::DeadlineExceeded("the follower is stuck against a wall");
      }
    }
  }
  return Status::DeadlineExceeded("the follower did not reach the goal within " +
                                  std::to_string(o.max_actions) + " actions");
}

}  // namespace agnav::nav
