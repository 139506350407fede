#include "tests/scene_builder.h"

#include <utility>

#include <limits>

namespace agnav::testing {

SceneBuilder::SceneBuilder() { mesh_.materials.push_back(Material{"default"}); }

SceneBuilder& SceneBuilder::Quad(std::array<float, 3> p0, std::array<float, 3> u,
                                 std::array<float, 3> v, uint32_t material) {
  uint32_t base = static_cast<uint32_t>(mesh_.vertex_count());
  const float corners[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (const auto& c : corners) {
    for (int k = 0; k < 3; ++k) mesh_.positions.push_back(p0[k] + c[0] * u[k] + c[1] * v[k]);
    mesh_.uvs.push_back(c[0]);
    mesh_.uvs.push_back(c[1]);
  }
  mesh_.indices.insert(mesh_.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  mesh_.material_ids.insert(mesh_.material_ids.end(), {material, material});
  return *this;
}

SceneBuilder& SceneBuilder::Box(std::array<float, 3> lo, std::array<float, 3> hi, uint32_t m) {
  float dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
  Quad({hi[0], lo[1], hi[2]}, {0, 0, -dz}, {0, dy, 0}, m);
  Quad({lo[0], lo[1], lo[2]}, {0, 0, dz}, {0, dy, 0}, m);
  Quad({lo[0], hi[1], hi[2]}, {dx, 0, 0}, {0, 0, -dz}, m);
  Quad({lo[0], lo[1], lo[2]}, {dx, 0, 0}, {0, 0, dz}, m);
  Quad({lo[0], lo[1], hi[2]}, {dx, 0, 0}, {0, dy, 0}, m);
  Quad({hi[0], lo[1], lo[2]}, {-dx, 0, 0}, {0, dy, 0}, m);
  return *this;
}

SceneBuilder& SceneBuilder::Room(std::array<float, 3> lo, std::array<float, 3> hi, uint32_t m) {
  const size_t first = mesh_.indices.size();
  Box(lo, hi, m);
  for (size_t i = first; i < mesh_.indices.size(); i += 3)
    std::swap(mesh_.indices[i + 1], mesh_.indices[i + 2]);
  return *this;
}

SceneBuilder& SceneBuilder::Floor(float x0, float z0, float x1, float z1, float y, uint32_t m) {
  return Quad({x0, y, z1}, {x1 - x0, 0, 0}, {0, 0, z0 - z1}, m);
}

SceneBuilder& SceneBuilder::AddMaterial(const Material& m) {
  mesh_.materials.push_back(m);
  return *this;
}

SceneBuilder& SceneBuilder::AddTexture(const Texture& t) {
  mesh_.textures.push_back(t);
  return *this;
}

SceneMesh SceneBuilder::Build() const {
  SceneMesh m = mesh_;
  float inf = std::numeric_limits<float>::infinity();
  m.meta.bounds_min = {inf, inf, inf};
  m.meta.bounds_max = {-inf, -inf, -inf};
  for (size_t i = 0; i < m.positions.size(); ++i) {
    m.meta.bounds_min[i % 3] = std::min(m.meta.bounds_min[i % 3], m.positions[i]);
    m.meta.bounds_max[i % 3] = std::max(m.meta.bounds_max[i % 3], m.positions[i]);
  }
  return m;
}

SceneMesh PillarHall(int pillars) {
  SceneBuilder b;
  b.Floor(0, 0, 0.5f * pillars + 1, 1.6f);
  for (int k = 0; k < pillars; ++k) {
    const float x = 0.5f + 0.5f * k;
    if (k % 2 == 0) {
      b.Box({x, 0, -0.1f}, {x + 0.2f, 2, 0.55f});
    } else {
      b.Box({x, 0, 1.05f}, {x + 0.2f, 2, 1.7f});
    }
  }
  return b.Build();
}

}  // namespace agnav::testing
