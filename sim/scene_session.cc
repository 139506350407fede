#include "sim/scene_session.h"

#include <cstdio>

#include "nav/scene_nav.h"

namespace agnav::sim {

SceneSession::~SceneSession() = default;

Result<std::unique_ptr<SceneSession>> SceneSession::Open(store::Dataset* dataset,
                                                         const std::string& scene_id,
                                                         const SceneSessionOptions& options) {
  ASSIGN_OR_RETURN(store::ScenePack pack, dataset->LoadScene(scene_id));
  return FromPack(std::move(pack), scene_id, dataset->PackPath(scene_id), options);
}

Result<std::unique_ptr<SceneSession>> SceneSession::FromPack(store::ScenePack pack,
                                                             const std::string& scene_id,
                                                             const std::string& origin,
                                                             const SceneSessionOptions& options) {
  std::unique_ptr<SceneSession> s(new SceneSession());
  s->scene_id_ = scene_id;
  s->origin_ = origin;
  s->meta_ = pack.mesh.meta;
  if (options.navmesh) {
    auto mesh = nav::LoadNavMesh(pack, origin);
    if (mesh.ok()) {
      s->navmesh_ = std::move(mesh).value();
      auto it = pack.extra_sections.find(static_cast<uint32_t>(store::SectionType::kNavmesh));
      s->memory_bytes_ += it->second.size();
    } else if (options.navmesh_required || mesh.status().code() != Status::Code::kNotFound) {
      return mesh.status().WithContext("scene " + scene_id);
    }
  }
  if (options.render) {
    ASSIGN_OR_RETURN(s->render_, render::RenderScene::Build(pack.mesh, "scene " + scene_id));
    s->memory_bytes_ += s->render_->memory_bytes();
  }
  if (options.keep_mesh) {
    const SceneMesh& m = pack.mesh;
    s->memory_bytes_ += m.positions.size() * 4 + m.indices.size() * 4 + m.uvs.size() * 4 +
                        m.colors.size() + m.material_ids.size() * 4;
    for (const auto& t : m.textures) s->memory_bytes_ += t.bytes.size();
    s->mesh_ = std::make_unique<SceneMesh>(std::move(pack.mesh));
  }
  return s;
}

const nav::NavMesh& SceneSession::navmesh() const {
  CHECK(navmesh_ != nullptr);
  return *navmesh_;
}

const render::RenderScene& SceneSession::render_scene() const {
  CHECK(render_ != nullptr);
  return *render_;
}

const SceneMesh& SceneSession::mesh() const {
  CHECK(mesh_ != nullptr);
  return *mesh_;
}

Result<std::unique_ptr<nav::NavQuery>> SceneSession::NewQuery(
    const nav::NavQueryOptions& options) const {
  if (!navmesh_) return Status::NotFound("scene " + scene_id_ + " has no navmesh");
  return nav::NavQuery::Create(*navmesh_, options);
}

Result<SnappedPose> SceneSession::Snap(const nav::NavQuery& query, const Pose& pose,
                                       double max_snap_m) const {
  char where[160];
  std::snprintf(where, sizeof(where), "scene %s: pose (%.3f, %.3f, %.3f)", scene_id_.c_str(),
                pose.position[0], pose.position[1], pose.position[2]);
  nav::Snap s = query.SnapPoint(pose.position);
  if (!s.found) {
    return Status::InvalidArgument(std::string(where) +
                                   " is off the navmesh (none within 2 m horizontally, 4 m "
                                   "vertically)");
  }
  if (s.distance_m > max_snap_m) {
    char buf[160];
    std::snprintf(buf, sizeof(buf), " is %.3f m from the navmesh (more than max_snap_m %.3f m)",
                  s.distance_m, max_snap_m);
    return Status::InvalidArgument(std::string(where) + buf);
  }
  return SnappedPose{Pose{s.point, pose.yaw}, s.distance_m};
}

}  // namespace agnav::sim
