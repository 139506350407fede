// Pinhole cameras and the multi-view rig, shared by the renderer and the
// harness (depth queries, move_to back-projection).
//
// Frames (Habitat's): camera and agent frames have x right, y up and look
// along -z. View k of an N-view rig is the agent frame turned by 2*pi*k/N
// about +y (k increasing to the left) and raised by the camera height.
// Pixel coordinates (u, v) are in [0, 1]: u to the right, v down; pixel
// (i, j) has its centre at ((i + 0.5) / W, (j + 0.5) / H).
//
// Thread safety: values.
#pragma once

#include <array>
#include <cmath>
#include <optional>

#include "base/config.h"
#include "base/geometry.h"
#include "base/status.h"

namespace agnav::render {

using agnav::Pose;
using agnav::Vec3;

struct PinholeCamera {
  int width = 512;  // pixels, [1, 8192]
  int height = 512;
  double hfov_deg = 90;  // horizontal field of view, (0, 180); pixels are square

  double TanHalfH() const { return std::tan(hfov_deg * M_PI / 360.0); }
  double TanHalfV() const { return TanHalfH() * height / width; }
  // Camera-frame ray direction through (u, v), scaled so that its z is -1:
  // t along it equals z-depth.
  Vec3 Ray(double u, double v) const {
    return {(2 * u - 1) * TanHalfH(), (1 - 2 * v) * TanHalfV(), -1.0};
  }
  // The camera-frame point seen at (u, v) with z-depth `depth_m`.
  Vec3 BackProject(double u, double v, double depth_m) const { return Ray(u, v) * depth_m; }
  // (u, v) of a camera-frame point in front of the camera; nullopt behind it.
  std::optional<std::array<double, 2>> Project(const Vec3& p) const {
    if (p[2] >= 0) return std::nullopt;
    double x = p[0] / -p[2], y = p[1] / -p[2];
    return std::array<double, 2>{(x / TanHalfH() + 1) / 2, (1 - y / TanHalfV()) / 2};
  }
};

// `p` turned about +y by `a` radians (positive = to the left).
inline Vec3 RotateY(const Vec3& p, double a) { return YawRotation(a) * p; }

inline constexpr int kMaxViews = 36;
// views x width x height of one observation: 36 views of 1024 x 1024 fit,
// 36 of 8192 x 8192 (2.4 Gpixel) do not.
inline constexpr int64_t kMaxRigPixels = int64_t(64) << 20;

struct Rig {
  int views = 4;                  // [1, kMaxViews]
  double camera_height_m = 1.25;  // above the agent base
  PinholeCamera camera;

  // Ranges as commented above; messages name the config keys (views, width,
  // height, hfov_deg, camera_height_m).
  Status Validate() const;
  Json ToJson() const;
  // Reads those keys from `reader` (absent keys keep their defaults) and
  // validates. Leaves Finish() to the caller: the keys share a section (`sim`)
  // with others.
  static Result<Rig> FromConfig(ConfigReader* reader);

  double ViewYaw(int k) const { return 2 * M_PI * k / views; }
  // Camera-frame point of view k -> agent frame (origin at the agent base).
  Vec3 ToAgent(int k, const Vec3& cam) const {
    return YawRotation(ViewYaw(k)) * cam + camera_height_m * Vec3::UnitY();
  }
  Vec3 ToWorld(const Pose& pose, int k, const Vec3& cam) const {
    return pose.position + YawRotation(pose.yaw) * ToAgent(k, cam);
  }
  Vec3 CameraWorld(const Pose& pose) const {
    return pose.position + camera_height_m * Vec3::UnitY();
  }
  // World direction of the ray through (u, v) of view k (z-depth scaled).
  Vec3 WorldRay(const Pose& pose, int k, double u, double v) const {
    return RotateY(camera.Ray(u, v), pose.yaw + ViewYaw(k));
  }
};

}  // namespace agnav::render
