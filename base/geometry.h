// The one point and pose type of agnav, in the world frame of DESIGN.md
// section 3 (Habitat's): metres, +Y up, the agent looks along its local -Z,
// yaw about +Y with positive = left (counter-clockwise seen from above).
//
// Points are Eigen vectors, so geometry reads as geometry (`a - b`,
// `.norm()`, `YawRotation(a) * p`); the render loops keep their own SIMD
// layout and convert at their edge. A Vec3 is zero unless given: Eigen
// leaves its vectors uninitialised, agnav's structs do not. In JSON a Vec3
// is [x, y, z].
//
// Thread safety: values.
#pragma once

// glibc's <resolv.h> (which cpp-httplib includes) defines _res as a macro,
// and Eigen names parameters _res: hide the macro from Eigen's headers.
#pragma push_macro("_res")
#undef _res
#include <Eigen/Core>
#include <Eigen/Geometry>
#pragma pop_macro("_res")
#include <nlohmann/json.hpp>

#include <cmath>

namespace agnav {

using Vec3 = Eigen::Vector3d;  // metres

// Rotation about +y by `a` radians (positive = to the left, counter-clockwise
// seen from above): Eigen::AngleAxisd(a, Vec3::UnitY()), written out so that
// y stays exactly y (the axis-angle formula gives cos a + (1 - cos a) for 1).
inline Eigen::Matrix3d YawRotation(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d r;
  r << c, 0, s,  //
      0, 1, 0,   //
      -s, 0, c;
  return r;
}

// The agent's forward direction at `yaw` (its local -z): (-sin yaw, 0, -cos yaw).
inline Vec3 Forward(double yaw) { return {-std::sin(yaw), 0, -std::cos(yaw)}; }

// The distance between `a` and `b`.
inline double Distance(const Vec3& a, const Vec3& b) { return (a - b).norm(); }

// The distance between `a` and `b` in the floor plane (x, z).
inline double PlanarDistance(const Vec3& a, const Vec3& b) {
  return std::hypot(a.x() - b.x(), a.z() - b.z());
}

struct Pose {
  Vec3 position = Vec3::Zero();  // agent base (on the navmesh)
  double yaw = 0;                // radians, wrapped to (-pi, pi] by the motion model
};

}  // namespace agnav

// [x, y, z] in JSON; reading needs an array of at least three numbers
// (nlohmann's own errors otherwise, as for std::array).
template <>
struct nlohmann::adl_serializer<agnav::Vec3> {
  static void to_json(nlohmann::json& j, const agnav::Vec3& v) {
    j = nlohmann::json::array({v.x(), v.y(), v.z()});
  }
  static void from_json(const nlohmann::json& j, agnav::Vec3& v) {
    v = agnav::Vec3(j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>());
  }
};
