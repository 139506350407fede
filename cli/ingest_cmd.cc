// agnav ingest scene | episodes | mp3d
#include "cli/command.h"
#include "ingest/ingest.h"

namespace agnav::cli {
namespace {

struct SceneFlags {
  std::vector<std::string> files;
  std::string id, dataset, up = "y";
  double scale = 1.0;
  bool allow_missing_textures = false, force = false;
  NavMeshFlags nav;
};

struct EpisodeFlags {
  std::string file, gt, split, dataset;
};

// --replace and --max-json-mb of the commands that ingest episode files.
void AddEpisodeIngestFlags(CLI::App* cmd, ingest::EpisodeIngestOptions* o) {
  cmd->add_flag("--replace", o->replace,
                "replace the split even when the file lists no episodes or drops some it holds");
  cmd->add_option_function<uint64_t>(
         "--max-json-mb", [o](uint64_t mb) { o->max_json_bytes = mb << 20; },
         "refuse an episode or gt file that inflates past this many MB (default 1024)")
      ->check(CLI::Range(uint64_t(1), uint64_t(1) << 20));
}

void PrintScene(const ingest::SceneIngestResult& r) {
  std::fprintf(stderr,
               "scene %s: %s%llu triangles, %llu vertices, %llu textures, %llu degenerate dropped\n"
               "  bounds [%.3f %.3f %.3f] .. [%.3f %.3f %.3f] m; source %llu B -> pack %llu B\n",
               r.scene_id.c_str(), r.skipped ? "(unchanged, skipped) " : "",
               (unsigned long long)r.triangles, (unsigned long long)r.vertices,
               (unsigned long long)r.textures, (unsigned long long)r.degenerate_dropped,
               r.bounds_min[0], r.bounds_min[1], r.bounds_min[2], r.bounds_max[0], r.bounds_max[1],
               r.bounds_max[2], (unsigned long long)r.source_bytes,
               (unsigned long long)r.pack_bytes);
}

void PrintNavMesh(const ingest::SceneIngestResult& r) {
  if (r.has_navmesh) {
    std::fprintf(stderr, "  navmesh %s%s%s: %d polygons, %d islands", r.navmesh.source.c_str(),
                 r.navmesh.file.empty() ? "" : " from ", r.navmesh.file.c_str(), r.navmesh.polygons,
                 r.navmesh.islands);
    if (r.navmesh.largest_island_area_m2 > 0) {
      std::fprintf(stderr, ", largest %.1f m^2", r.navmesh.largest_island_area_m2);
    }
    std::fprintf(stderr, "\n");
  } else {
    std::fprintf(stderr, "  no navmesh\n");
  }
  if (!r.navmesh_note.empty()) std::fprintf(stderr, "  %s\n", r.navmesh_note.c_str());
}

void PrintEpisodes(const ingest::EpisodeIngestResult& r) {
  std::fprintf(stderr, "split %s: %lld episodes, %lld with ground truth, %zu scenes\n",
               r.split.c_str(), (long long)r.episodes, (long long)r.gt_matched, r.scenes.size());
  for (const auto& [scene, n] : r.scenes)
    std::fprintf(stderr, "  %-16s %lld\n", scene.c_str(), (long long)n);
  if (!r.scenes_not_ingested.empty()) {
    std::fprintf(stderr, "  %zu scene(s) not ingested yet\n", r.scenes_not_ingested.size());
  }
  PrintGeodesicCheck(r.geodesic_check);
}

}  // namespace

void AddIngestCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  CLI::App* ingest = app->add_subcommand("ingest", "import scenes and episodes into a dataset");
  ingest->require_subcommand(1);

  auto sf = std::make_shared<SceneFlags>();
  CLI::App* scene = ingest->add_subcommand("scene", "import mesh file(s) as one scene");
  scene->add_option("files", sf->files, "mesh files (glb, gltf, obj, ply, dae, ...)")
      ->required()
      ->check(CLI::ExistingFile);
  scene->add_option("--id", sf->id, "scene id (letters, digits, _ and -)")->required();
  scene->add_option("--dataset", sf->dataset, "dataset directory")->required();
  scene
      ->add_option(
          "--up", sf->up,
          "up axis of the file as Assimp reads it: y (glTF), z (MP3D), or x, -x, -y, -z (scans)")
      ->check(CLI::IsMember({"x", "y", "z", "+x", "+y", "+z", "-x", "-y", "-z"}))
      ->capture_default_str();
  scene->add_option("--scale", sf->scale, "source units to metres")->capture_default_str();
  scene->add_flag("--allow-missing-textures", sf->allow_missing_textures,
                  "use the base colour when a texture file is missing");
  scene->add_flag("--force", sf->force, "re-ingest even if the source is unchanged");
  sf->nav.Add(scene, /*allow_import=*/true);
  Bind(scene, flags, exit_code, [sf]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(sf->dataset, /*create=*/true));
    ingest::SceneIngestRequest req;
    req.files = sf->files;
    req.scene_id = sf->id;
    req.import.up = sf->up;
    req.import.scale = sf->scale;
    req.import.allow_missing_textures = sf->allow_missing_textures;
    req.force = sf->force;
    RETURN_IF_ERROR(sf->nav.Fill(&req.navmesh, &req.bake_navmesh));
    req.navmesh_beside = sf->nav.import_beside();
    ASSIGN_OR_RETURN(auto r, ingest::IngestScene(dataset.get(), req));
    PrintScene(r);
    PrintNavMesh(r);
    return Outcome{r.ToJson()};
  });

  auto ef = std::make_shared<EpisodeFlags>();
  CLI::App* eps = ingest->add_subcommand("episodes", "import an R2R-CE/RxR-CE episode file");
  eps->add_option("file", ef->file, "episodes .json.gz")->required()->check(CLI::ExistingFile);
  eps->add_option("--gt", ef->gt, "ground-truth *_gt.json.gz")->check(CLI::ExistingFile);
  eps->add_option("--split", ef->split, "split name, e.g. val_unseen")->required();
  eps->add_option("--dataset", ef->dataset, "dataset directory")->required();
  auto eopts = std::make_shared<ingest::EpisodeIngestOptions>();
  AddEpisodeIngestFlags(eps, eopts.get());
  Bind(eps, flags, exit_code, [ef, eopts]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(auto r,
                     ingest::IngestEpisodesInto(ef->dataset, ef->file, ef->gt, ef->split, *eopts));
    PrintEpisodes(r);
    return Outcome{r.ToJson()};
  });

  auto mf = std::make_shared<ingest::Mp3dIngestRequest>();
  auto mdataset = std::make_shared<std::string>();
  auto mnav = std::make_shared<NavMeshFlags>();
  CLI::App* mp3d = ingest->add_subcommand("mp3d", "ingest episodes and every MP3D scene they use");
  mp3d->add_option("--scenes-root", mf->scenes_root, "directory holding mp3d/<id>/<id>.glb")
      ->required()
      ->check(CLI::ExistingDirectory);
  mp3d->add_option("--episodes", mf->episodes_path, "episodes .json.gz")
      ->required()
      ->check(CLI::ExistingFile);
  mp3d->add_option("--gt", mf->gt_path, "ground-truth *_gt.json.gz")->check(CLI::ExistingFile);
  mp3d->add_option("--split", mf->split, "split name")->capture_default_str();
  mp3d->add_option("--dataset", *mdataset, "dataset directory")->required();
  mp3d->add_option("--jobs,-j", mf->jobs, "scenes imported in parallel")->capture_default_str();
  mp3d->add_flag("--force", mf->force, "re-ingest unchanged scenes too");
  AddEpisodeIngestFlags(mp3d, &mf->episodes);
  mp3d->add_flag("--allow-missing-textures", mf->allow_missing_textures,
                 "use base colours where textures are missing");
  mp3d->add_flag("--bake", mf->bake,
                 "bake every scene's navmesh with Habitat's settings instead of importing "
                 "mp3d/<id>/<id>.navmesh (the navmesh every published number used)");
  mp3d->add_flag("--bake-missing", mf->bake_missing,
                 "bake only the scenes that have no .navmesh beside their .glb");
  mnav->Add(mp3d, /*allow_import=*/false);
  Bind(mp3d, flags, exit_code, [mf, mdataset, mnav]() -> Result<Outcome> {
    RETURN_IF_ERROR(mnav->Fill(&mf->navmesh, &mf->bake_navmesh));
    ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(*mdataset, /*create=*/true));
    ASSIGN_OR_RETURN(auto r, ingest::IngestMp3d(dataset.get(), *mf));
    for (const auto& s : r.scenes) {
      PrintScene(s);
      PrintNavMesh(s);
    }
    PrintEpisodes(r.episodes);
    for (const auto& m : r.missing) std::fprintf(stderr, "missing scene: %s\n", m.c_str());
    for (const auto& f : r.failed) std::fprintf(stderr, "failed: %s\n", f.c_str());
    for (const auto& s : r.without_navmesh) {
      std::fprintf(stderr,
                   "no navmesh: scene %s (no .navmesh beside its .glb: --bake-missing "
                   "bakes one)\n",
                   s.c_str());
    }
    Outcome o{r.ToJson()};
    if (!r.missing.empty() || !r.failed.empty() || !r.without_navmesh.empty()) {
      o.exit_code = kExitPartial;
    }
    return o;
  });
}

}  // namespace agnav::cli
