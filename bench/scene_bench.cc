#include "bench/scene_bench.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "base/clock.h"
#include "bench/nav_bench.h"
#include "bench/render_bench.h"
#include "ingest/ingest.h"
#include "ingest/synth_apartment.h"
#include "sim/scene_session.h"

namespace agnav::bench {
namespace {

Result<Json> BenchOneScene(store::Dataset* dataset, const std::string& scene_id,
                           const BenchRenderOptions& f) {
  sim::SceneSessionOptions so;
  so.navmesh = false;  // baked below, to time it
  so.keep_mesh = true;
  Stopwatch build;
  ASSIGN_OR_RETURN(auto session, sim::SceneSession::Open(dataset, scene_id, so));
  Json j = {{"scene", scene_id}, {"scene_load_s", build.Seconds()}};
  const render::RenderScene& scene = session->render_scene();
  // Navmesh: bake time with Habitat's settings, and geodesic queries/s.
  nav::BakeStats bake;
  auto mesh = nav::NavMesh::Bake(session->mesh(), nav::NavMeshSettings{}, &bake);
  std::vector<render::Pose> poses;
  if (mesh.ok()) {
    j["navmesh_bake_s"] = bake.seconds;
    j["navmesh_polygons"] = bake.polygons;
    ASSIGN_OR_RETURN(Json geo, BenchGeodesic(**mesh, 1000, 11));
    j.update(geo);
    ASSIGN_OR_RETURN(auto points, RandomNavigablePoints(**mesh, f.poses, 5));
    uint64_t k = 0;
    for (const Vec3& p : points) poses.push_back({p, 2 * M_PI * double(k++) / f.poses});
  } else {
    j["navmesh_error"] = mesh.status().message();
    const auto& b = session->meta();
    poses.push_back({{(b.bounds_min[0] + b.bounds_max[0]) / 2, b.bounds_min[1],
                      (b.bounds_min[2] + b.bounds_max[2]) / 2},
                     0});
  }
  RenderBenchOptions ro;
  ro.rig = f.rig;
  ro.poses = poses;
  ro.min_seconds = f.min_seconds;
  ASSIGN_OR_RETURN(Json r, BenchRender(scene, ro));
  j.update(r);
  j["triangles"] = scene.triangle_count();
  return j;
}

}  // namespace

Result<std::string> WriteBenchSynthScene(const std::string& work, int64_t tris) {
  ingest::SynthOptions s;
  s.out_dir = work + "/synth";
  s.scenes = 1;
  s.seed = 7;
  s.apartment.target_tris = tris;
  ASSIGN_OR_RETURN(auto written, ingest::WriteSynthDataset(s));
  return written.scenes[0].glb_path;
}

Result<std::vector<BenchIngestInput>> DefaultBenchIngestInputs(const std::string& shared,
                                                               const std::string& work,
                                                               int64_t synth_tris,
                                                               std::vector<std::string>* skipped) {
  std::vector<BenchIngestInput> inputs;
  if (synth_tris > 0) {
    ASSIGN_OR_RETURN(std::string glb, WriteBenchSynthScene(work, synth_tris));
    inputs.push_back({glb, "y", "synth_" + std::to_string(synth_tris) + "_tris"});
  }
  const std::pair<const char*, const char*> kShared[] = {
      {"scenes/habitat_simple_room/simple_room.glb", "z"},
      {"scenes/habitat_stage_floor1/stage_floor1.glb", "y"},
      {"scenes/redwood_apartment_frag_115/frag_115.ply", "y"}};
  for (const auto& [rel, up] : kShared) {
    std::string p = shared + "/" + rel;
    if (std::filesystem::exists(p)) {
      inputs.push_back({p, up, std::filesystem::path(p).filename().string()});
    } else {
      skipped->push_back(p);
    }
  }
  return inputs;
}

Result<Json> BenchRender(const BenchRenderOptions& f) {
  RETURN_IF_ERROR(f.rig.Validate());
  Json scenes = Json::array();
  if (!f.dataset.empty()) {
    if (f.scene.empty()) return Status::InvalidArgument("a dataset needs a scene to measure");
    ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(f.dataset, /*create=*/false));
    ASSIGN_OR_RETURN(Json j, BenchOneScene(dataset.get(), f.scene, f));
    scenes.push_back(j);
  } else {
    ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(f.work + "/dataset", /*create=*/true));
    std::vector<ingest::SceneIngestRequest> todo;
    if (f.synth_tris > 0) {
      ingest::SceneIngestRequest req;
      ASSIGN_OR_RETURN(std::string glb, WriteBenchSynthScene(f.work, f.synth_tris));
      req.files = {glb};
      req.scene_id = "synth_" + std::to_string(f.synth_tris) + "_tris";
      todo.push_back(req);
    }
    std::string room = f.shared + "/scenes/habitat_simple_room/simple_room.glb";
    if (std::filesystem::exists(room)) {
      ingest::SceneIngestRequest req;
      req.files = {room};
      req.scene_id = "simple_room";
      req.import.up = "z";
      todo.push_back(req);
    }
    for (const auto& req : todo) {
      ASSIGN_OR_RETURN(auto ingested, ingest::IngestScene(dataset.get(), req));
      ASSIGN_OR_RETURN(Json j, BenchOneScene(dataset.get(), req.scene_id, f));
      scenes.push_back(j);
    }
  }
  if (scenes.empty()) return Status::InvalidArgument("nothing to benchmark");
  Json out = {{"benchmark", "render"}, {"scenes", scenes}};
  // The first scene's figures at the top level, under the documented keys.
  out["rays_per_s"] = scenes[0]["rays_per_s"];
  out["observation_ms_2t"] = scenes[0]["observation_ms_2t"];
  out["rgbd_over_raw_2t"] = scenes[0]["rgbd_over_raw_2t"];
  return out;
}

}  // namespace agnav::bench
