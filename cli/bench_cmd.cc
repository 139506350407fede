// agnav bench ingest
#include <cmath>
#include <filesystem>

#include "base/clock.h"
#include "cli/command.h"
#include "ingest/ingest.h"
#include "ingest/ingest_bench.h"
#include "ingest/synth_apartment.h"
#include "nav/nav_bench.h"
#include "render/render_bench.h"

namespace agnav::cli {
namespace {

// The default benchmark scene: one synthetic apartment of about `tris` triangles.
Result<std::string> WriteBenchSynthScene(const std::string& work, int64_t tris) {
  ingest::SynthOptions s;
  s.out_dir = work + "/synth";
  s.scenes = 1;
  s.seed = 7;
  s.apartment.target_tris = tris;
  ASSIGN_OR_RETURN(auto written, ingest::WriteSynthDataset(s));
  return written.scenes[0].glb_path;
}

struct BenchIngestFlags {
  std::vector<std::string> files;
  std::string up = "y", shared = "../shared/data", work = "bench-work";
  int64_t synth_tris = 1'000'000;
  int repeats = 3;
};

struct BenchRenderFlags {
  std::string dataset, scene, shared = "../shared/data", work = "bench-work";
  int64_t synth_tris = 1'000'000;
  double min_seconds = 1.0;
  int poses = 8;
  render::Rig rig;
};

Result<Json> BenchOneScene(store::Dataset* dataset, const std::string& scene_id,
                           const BenchRenderFlags& f) {
  ASSIGN_OR_RETURN(store::ScenePack pack, dataset->LoadScene(scene_id));
  Json j = {{"scene", scene_id}};
  // Navmesh: bake time with Habitat's settings, and geodesic queries/s.
  nav::BakeStats bake;
  auto mesh = nav::NavMesh::Bake(pack.mesh, nav::NavMeshSettings{}, &bake);
  std::vector<render::Pose> poses;
  if (mesh.ok()) {
    j["navmesh_bake_s"] = bake.seconds;
    j["navmesh_polygons"] = bake.polygons;
    ASSIGN_OR_RETURN(Json geo, nav::BenchGeodesic(**mesh, 1000, 11));
    j.update(geo);
    uint64_t k = 0;
    for (const nav::Vec3& p : nav::RandomNavigablePoints(**mesh, f.poses, 5)) {
      poses.push_back({p, 2 * M_PI * double(k++) / f.poses});
    }
  } else {
    j["navmesh_error"] = mesh.status().message();
    const auto& b = pack.mesh.meta;
    poses.push_back({{(b.bounds_min[0] + b.bounds_max[0]) / 2, b.bounds_min[1],
                      (b.bounds_min[2] + b.bounds_max[2]) / 2},
                     0});
  }
  Stopwatch build;
  ASSIGN_OR_RETURN(auto scene, render::RenderScene::Build(pack.mesh, "scene " + scene_id));
  j["embree_build_s"] = build.Seconds();
  render::RenderBenchOptions ro;
  ro.rig = f.rig;
  ro.poses = poses;
  ro.min_seconds = f.min_seconds;
  ASSIGN_OR_RETURN(Json r, render::BenchRender(*scene, ro));
  j.update(r);
  std::fprintf(
      stderr,
      "%s: %llu tris; rgbd %.2f / raw %.2f Mrays/s at 1 thread (%.2fx), %.2f / %.2f at 2 (%.2fx); "
      "observation %.1f ms (2 threads)\n",
      scene_id.c_str(), (unsigned long long)scene->triangle_count(),
      r["rays_per_s"]["rgbd_1t"].get<double>() / 1e6, r["rays_per_s"]["raw_1t"].get<double>() / 1e6,
      r["rgbd_over_raw_1t"].get<double>(), r["rays_per_s"]["rgbd_2t"].get<double>() / 1e6,
      r["rays_per_s"]["raw_2t"].get<double>() / 1e6, r["rgbd_over_raw_2t"].get<double>(),
      r["observation_ms_2t"].get<double>());
  if (mesh.ok()) {
    std::fprintf(stderr, "  navmesh bake %.3f s (%d polygons); %.0f geodesic queries/s\n",
                 bake.seconds, bake.polygons, j["geodesic_queries_per_s"].get<double>());
  }
  return j;
}

}  // namespace

void AddBenchCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  CLI::App* bench =
      app->add_subcommand("bench", "benchmarks (figures as ratios against a baseline)");
  bench->require_subcommand(1);
  auto f = std::make_shared<BenchIngestFlags>();
  CLI::App* ing = bench->add_subcommand("ingest", "pack size and load time vs Assimp import");
  ing->add_option("files", f->files, "mesh files (default: a synth scene and the shared meshes)")
      ->check(CLI::ExistingFile);
  ing->add_option("--up", f->up, "up axis of the given files")->check(CLI::IsMember({"y", "z"}));
  ing->add_option("--shared", f->shared, "shared data directory for the default inputs")
      ->capture_default_str();
  ing->add_option("--synth-tris", f->synth_tris, "triangles of the default synth scene (0 = none)")
      ->capture_default_str();
  ing->add_option("--work", f->work, "scratch directory")->capture_default_str();
  ing->add_option("--repeats", f->repeats, "timed repetitions (median)")->capture_default_str();
  Bind(ing, flags, exit_code, [f]() -> Result<Outcome> {
    ingest::BenchIngestOptions opt;
    opt.work_dir = f->work + "/dataset";
    opt.repeats = f->repeats;
    for (const auto& file : f->files) opt.inputs.push_back({file, f->up, ""});
    if (f->files.empty()) {
      if (f->synth_tris > 0) {
        ASSIGN_OR_RETURN(std::string glb, WriteBenchSynthScene(f->work, f->synth_tris));
        opt.inputs.push_back({glb, "y", "synth_" + std::to_string(f->synth_tris) + "_tris"});
      }
      const std::pair<const char*, const char*> kShared[] = {
          {"scenes/habitat_simple_room/simple_room.glb", "z"},
          {"scenes/habitat_stage_floor1/stage_floor1.glb", "y"},
          {"scenes/redwood_apartment_frag_115/frag_115.ply", "y"}};
      for (const auto& [rel, up] : kShared) {
        std::string p = f->shared + "/" + rel;
        if (std::filesystem::exists(p)) {
          opt.inputs.push_back({p, up, std::filesystem::path(p).filename().string()});
        } else {
          std::fprintf(stderr, "bench ingest: %s not found, skipped (see --shared)\n", p.c_str());
        }
      }
    }
    if (opt.inputs.empty()) return Status::InvalidArgument("nothing to benchmark");
    ASSIGN_OR_RETURN(Json j, ingest::BenchIngest(opt));
    for (const auto& s : j["scenes"]) {
      std::fprintf(stderr,
                   "%-28s %9lld tris  src %10lld B  pack %10lld B (%.2fx)  ingest %.3f s  "
                   "load %.4f s vs assimp %.4f s  speedup %.1fx\n",
                   s["label"].get<std::string>().c_str(), (long long)s["triangles"].get<int64_t>(),
                   (long long)s["source_bytes"].get<int64_t>(),
                   (long long)s["pack_bytes"].get<int64_t>(),
                   s["pack_to_source_size"].get<double>(), s["ingest_s"].get<double>(),
                   s["pack_load_s"].get<double>(), s["assimp_import_s"].get<double>(),
                   s["load_speedup"].get<double>());
    }
    return Outcome{j};
  });

  auto rf = std::make_shared<BenchRenderFlags>();
  CLI::App* ren =
      bench->add_subcommand("render", "RGB-D rig vs raw Embree packets; navmesh bake and queries");
  ren->add_option("--dataset", rf->dataset, "dataset of the scene to measure");
  ren->add_option("--scene", rf->scene, "scene id (with --dataset)");
  ren->add_option("--shared", rf->shared, "shared data directory for the default scenes")
      ->capture_default_str();
  ren->add_option("--synth-tris", rf->synth_tris, "triangles of the default synth scene (0 = none)")
      ->capture_default_str();
  ren->add_option("--work", rf->work, "scratch directory")->capture_default_str();
  ren->add_option("--min-seconds", rf->min_seconds, "time spent per measurement")
      ->capture_default_str();
  ren->add_option("--poses", rf->poses, "random navigable poses cycled through")
      ->capture_default_str();
  AddRigSizeFlags(ren, &rf->rig);
  Bind(ren, flags, exit_code, [rf]() -> Result<Outcome> {
    Json scenes = Json::array();
    if (!rf->dataset.empty()) {
      if (rf->scene.empty()) return Status::InvalidArgument("--dataset needs --scene");
      ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(rf->dataset, /*create=*/false));
      ASSIGN_OR_RETURN(Json j, BenchOneScene(dataset.get(), rf->scene, *rf));
      scenes.push_back(j);
    } else {
      ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(rf->work + "/dataset", /*create=*/true));
      std::vector<std::pair<std::string, ingest::SceneIngestRequest>> todo;
      if (rf->synth_tris > 0) {
        ingest::SceneIngestRequest req;
        ASSIGN_OR_RETURN(std::string glb, WriteBenchSynthScene(rf->work, rf->synth_tris));
        req.files = {glb};
        req.scene_id = "synth_" + std::to_string(rf->synth_tris) + "_tris";
        todo.emplace_back(req.scene_id, req);
      }
      std::string room = rf->shared + "/scenes/habitat_simple_room/simple_room.glb";
      if (std::filesystem::exists(room)) {
        ingest::SceneIngestRequest req;
        req.files = {room};
        req.scene_id = "simple_room";
        req.import.up = "z";
        todo.emplace_back(req.scene_id, req);
      } else {
        std::fprintf(stderr, "bench render: %s not found, skipped (see --shared)\n", room.c_str());
      }
      for (const auto& [id, req] : todo) {
        ASSIGN_OR_RETURN(auto ingested, ingest::IngestScene(dataset.get(), req));
        ASSIGN_OR_RETURN(Json j, BenchOneScene(dataset.get(), id, *rf));
        scenes.push_back(j);
      }
    }
    if (scenes.empty()) return Status::InvalidArgument("nothing to benchmark");
    Json out = {{"benchmark", "render"}, {"scenes", scenes}};
    // The first scene's figures at the top level, under the documented keys.
    out["rays_per_s"] = scenes[0]["rays_per_s"];
    out["observation_ms_2t"] = scenes[0]["observation_ms_2t"];
    out["rgbd_over_raw_2t"] = scenes[0]["rgbd_over_raw_2t"];
    return Outcome{out};
  });
}

}  // namespace agnav::cli
