// The one point and pose type of agnav, in the world frame of DESIGN.md
// section 3 (Habitat's): metres, +Y up, the agent looks along its local -Z,
// yaw about +Y with positive = left (counter-clockwise seen from above).
//
// Thread safety: values.
#pragma once

#include <array>

namespace agnav {

using Vec3 = std::array<double, 3>;  // metres

struct Pose {
  Vec3 position{};  // agent base (on the navmesh)
  double yaw = 0;   // radians, wrapped to (-pi, pi] by the motion model
};

}  // namespace agnav
