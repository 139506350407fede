// Builds small SceneMeshes from boxes and quads for closed-form tests.
#pragma once

#include <array>

#include "store/scene_mesh.h"

namespace agnav::testing {

class SceneBuilder {
 public:
  SceneBuilder();
  // Quad p0, p0+u, p0+u+v, p0+v; front face = u x v. UVs (0,0)..(1,1) over it
  // in OpenGL convention (v = 0 at p0's edge).
  SceneBuilder& Quad(std::array<float, 3> p0, std::array<float, 3> u, std::array<float, 3> v,
                     uint32_t material = 0);
  // Axis-aligned box, all six faces outward.
  SceneBuilder& Box(std::array<float, 3> lo, std::array<float, 3> hi, uint32_t material = 0);
  // The same box with its faces inward: a room seen from inside (the
  // renderer culls back faces, as habitat-sim does).
  SceneBuilder& Room(std::array<float, 3> lo, std::array<float, 3> hi, uint32_t material = 0);
  // Horizontal floor quad facing up at height y.
  SceneBuilder& Floor(float x0, float z0, float x1, float z1, float y = 0, uint32_t material = 0);
  SceneBuilder& AddMaterial(const Material& m);
  SceneBuilder& AddTexture(const Texture& t);
  SceneMesh Build() const;

 private:
  SceneMesh mesh_;
};

// A hall 1.6 m wide and 0.5 * pillars + 1 m long along +x from the origin,
// cut into many navmesh polygons by pillars on alternate sides (one every
// 0.5 m from x = 0.5): its corridor crosses more than habitat-sim's 256
// polygons from end to end (at 300 pillars).
SceneMesh PillarHall(int pillars);

}  // namespace agnav::testing
