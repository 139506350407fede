#include "nav/motion.h"

#include <cmath>

namespace agnav::nav {

double WrapAngle(double a) {
  a = std::fmod(a, 2 * M_PI);
  if (a <= -M_PI) a += 2 * M_PI;
  if (a > M_PI) a -= 2 * M_PI;
  return a;
}

double YawFromQuaternion(const std::array<double, 4>& q) {
  return WrapAngle(2 * std::atan2(q[1], q[3]));
}

std::optional<SubStep> Apply(const NavQuery& q, Action a, AgentState* s) {
  switch (a) {
    case Action::kStop:
      return std::nullopt;
    case Action::kLeft:
      s->yaw = WrapAngle(s->yaw + kTurnDeg * M_PI / 180);
      return std::nullopt;
    case Action::kRight:
      s->yaw = WrapAngle(s->yaw - kTurnDeg * M_PI / 180);
      return std::nullopt;
    case Action::kForward: {
      const Vec3 to = s->position + kForwardStepM * Forward(s->yaw);
      StepResult r = q.TryStep(s->position, to);
      s->position = r.position;
      return SubStep{r.position, r.collided};
    }
  }
  return std::nullopt;
}

std::vector<SubStep> ExecuteMove(const NavQuery& q, double theta, double rho, AgentState* s) {
  s->yaw = WrapAngle(s->yaw + theta);
  std::vector<SubStep> steps;
  // At most kMaxMoveSteps: a huge (or infinite) rho must not overflow the count.
  const double whole = rho > 0 ? std::floor(rho / kForwardStepM + 1e-9) : 0;
  const int n = whole >= kMaxMoveSteps ? kMaxMoveSteps : static_cast<int>(whole);
  for (int i = 0; i < n; ++i) steps.push_back(*Apply(q, Action::kForward, s));
  return steps;
}

}  // namespace agnav::nav
