// One scene, loaded once and shared: its pack, navmesh and Embree scene, the
// way every consumer needs them (the harness, the scheduler's scene cache,
// `agnav render`, `agnav nav`, the benches).
//
// Thread safety: a SceneSession is immutable after Open and is shared by
// const reference; each thread makes its own NavQuery with NewQuery() and its
// own render::Renderer over render_scene().
#pragma once

#include <memory>
#include <string>

#include "base/geometry.h"
#include "base/status.h"
#include "nav/navmesh.h"
#include "nav/query.h"
#include "render/renderer.h"
#include "store/dataset.h"

namespace agnav::sim {

struct SceneSessionOptions {
  bool navmesh = true;           // load the stored navmesh
  bool navmesh_required = true;  // false: a scene without one opens (has_navmesh() false)
  bool render = true;            // build the Embree scene
  bool keep_mesh = false;        // keep the SceneMesh after building (benches re-bake from it)
};

// Where a pose ended up after snapping onto the navmesh.
struct SnappedPose {
  Pose pose;
  double snapped_m = 0;  // how far it moved
};

class SceneSession {
 public:
  // Loads scene `scene_id` of `dataset`. Errors name the scene and its pack.
  static Result<std::unique_ptr<SceneSession>> Open(store::Dataset* dataset,
                                                    const std::string& scene_id,
                                                    const SceneSessionOptions& options = {});
  // From a pack already in memory (tests, synthetic scenes); `origin` names it.
  static Result<std::unique_ptr<SceneSession>> FromPack(store::ScenePack pack,
                                                        const std::string& scene_id,
                                                        const std::string& origin,
                                                        const SceneSessionOptions& options = {});
  ~SceneSession();
  SceneSession(const SceneSession&) = delete;
  SceneSession& operator=(const SceneSession&) = delete;

  const std::string& scene_id() const { return scene_id_; }
  const std::string& origin() const { return origin_; }
  bool has_navmesh() const { return navmesh_ != nullptr; }
  const nav::NavMesh& navmesh() const;  // REQUIRES: has_navmesh()
  bool has_render_scene() const { return render_ != nullptr; }
  const render::RenderScene& render_scene() const;  // REQUIRES: has_render_scene()
  // REQUIRES: options.keep_mesh.
  const SceneMesh& mesh() const;
  const SceneMeta& meta() const { return meta_; }

  // A query for the calling thread. REQUIRES: has_navmesh().
  Result<std::unique_ptr<nav::NavQuery>> NewQuery(const nav::NavQueryOptions& options = {}) const;

  // Puts `pose` on the navmesh: InvalidArgument naming the scene when no
  // navmesh point is within Habitat's search box or the nearest is farther
  // than `max_snap_m`.
  Result<SnappedPose> Snap(const nav::NavQuery& query, const Pose& pose, double max_snap_m) const;

  // Approximate resident bytes (navmesh + render scene + kept mesh), for caches.
  size_t memory_bytes() const { return memory_bytes_; }

 private:
  SceneSession() = default;
  std::string scene_id_, origin_;
  SceneMeta meta_;
  std::unique_ptr<SceneMesh> mesh_;
  std::unique_ptr<nav::NavMesh> navmesh_;
  std::unique_ptr<render::RenderScene> render_;
  size_t memory_bytes_ = 0;
};

}  // namespace agnav::sim
