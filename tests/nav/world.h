// A navmesh baked from a test scene with its query: what the nav tests
// ask their questions of.
#pragma once

#include <memory>

#include "nav/navmesh.h"
#include "nav/query.h"
#include "store/scene_mesh.h"

namespace agnav::testing {

struct NavWorld {
  std::unique_ptr<nav::NavMesh> mesh;
  std::unique_ptr<nav::NavQuery> query;
};

// `scene` baked with the default NavMeshSettings, queried in `mode`.
inline NavWorld MakeNavWorld(const SceneMesh& scene,
                             nav::QueryMode mode = nav::QueryMode::kHabitat) {
  NavWorld w;
  w.mesh = std::move(nav::NavMesh::Bake(scene, nav::NavMeshSettings{})).value();
  nav::NavQueryOptions o;
  o.mode = mode;
  w.query = std::move(nav::NavQuery::Create(*w.mesh, o)).value();
  return w;
}

}  // namespace agnav::testing
