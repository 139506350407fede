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
  // Horizontal floor quad facing up at height y.
  SceneBuilder& Floor(float x0, float z0, float x1, float z1, float y = 0, uint32_t material = 0);
  SceneBuilder& AddMaterial(const Material& m);
  SceneBuilder& AddTexture(const Texture& t);
  SceneMesh Build() const;

 private:
  SceneMesh mesh_;
};

}  // namespace agnav::testing
