// The agent's motion model, as Habitat executes it (shared/reference/
// opennav_harness.md sections 2-3): yaw about +Y, positive = left
// (counter-clockwise seen from above), forward = (-sin yaw, 0, -cos yaw).
//
// Thread safety: free functions over a caller's NavQuery.
#pragma once

#include <vector>

#include "nav/query.h"

namespace agnav::nav {

inline constexpr double kForwardStepM = 0.25;
inline constexpr double kTurnDeg = 15.0;
// The most forward steps one move_to takes (VLN-CE's episode has 500
// actions; agnav's max_actions is at most 5000).
inline constexpr int kMaxMoveSteps = 5000;

// Habitat v0 action ids, as in the gt files.
enum class Action { kStop = 0, kForward = 1, kLeft = 2, kRight = 3 };

// The agent's state is its pose: base position on the navmesh and yaw.
using AgentState = Pose;

// yaw = 2 atan2(q_y, q_w) of a pure-yaw [x, y, z, w] quaternion, wrapped.
double YawFromQuaternion(const std::array<double, 4>& xyzw);
double WrapAngle(double a);
using agnav::Forward;  // base/geometry.h

struct SubStep {
  Vec3 position = Vec3::Zero();
  bool collided = false;
};

// One discrete action; returns the forward sub-step (or none for turns/stop).
std::optional<SubStep> Apply(const NavQuery& q, Action a, AgentState* s);

// `move_to` execution: turn in place by theta (radians, left positive), then
// min(floor(rho / 0.25), kMaxMoveSteps) forward steps through the step
// filter (none for rho <= 0 or NaN). Returns every sub-step (the dense path).
std::vector<SubStep> ExecuteMove(const NavQuery& q, double theta, double rho, AgentState* s);

}  // namespace agnav::nav
