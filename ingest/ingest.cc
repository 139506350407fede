#include "ingest/ingest.h"

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <iterator>
#include <set>
#include <thread>

#include "base/clock.h"
#include "base/file.h"
#include "base/log.h"
#include "base/progress.h"
#include "store/pack.h"

namespace agnav::ingest {
namespace {

namespace fs = std::filesystem;

std::string FullOptionsKey(const SceneIngestRequest& req) {
  return OptionsKey(req.import) + ";" +
         (req.bake_navmesh ? nav::NavOptionsKey(req.navmesh) : "navmesh=none");
}

// Texture files plus an imported .navmesh: inputs whose change means re-ingest.
std::vector<std::string> Dependencies(const SceneIngestRequest& req,
                                      std::vector<std::string> textures) {
  if (req.bake_navmesh && !req.navmesh.import_file.empty())
    textures.push_back(req.navmesh.import_file);
  return textures;
}

// True when the stored pack came from the same sources with the same options.
// A database error is an error, not "changed": re-ingesting over a dataset we
// cannot read would hide the problem.
Result<bool> IsUnchanged(store::Dataset* dataset, const SceneIngestRequest& req,
                         SceneIngestResult* out) {
  ASSIGN_OR_RETURN(std::optional<store::SceneRecord> rec, dataset->FindScene(req.scene_id));
  if (!rec.has_value()) return false;
  const store::SceneRecord& r = *rec;
  if (r.options_key != FullOptionsKey(req) || r.source_paths != req.files) return false;
  std::vector<uint32_t> sections;
  auto meta = store::ReadPackMeta(dataset->PackPath(req.scene_id), &sections);
  if (!meta.ok()) return false;  // missing or corrupt pack: rebuild it
  // The pack's own options, not only the record's: a re-ingest with new
  // options that crashed between storing the record and publishing the
  // pack left the old pack under the new record.
  if (meta->options_key != r.options_key) return false;
  auto sha = SourceSha256(req.files, Dependencies(req, meta->dependency_paths));
  if (!sha.ok() || *sha != r.source_sha256 || meta->source_sha256 != r.source_sha256) return false;
  out->vertices = r.vertices;
  out->triangles = r.triangles;
  out->textures = r.textures;
  out->materials = r.materials;
  out->degenerate_dropped = r.degenerate_dropped;
  out->bounds_min = r.bounds_min;
  out->bounds_max = r.bounds_max;
  out->source_bytes = r.source_bytes;
  out->pack_bytes = r.pack_bytes;
  return true;
}

// The request with its navmesh source decided: a .navmesh beside the mesh
// imported when asked for and there; *note says what was decided instead.
SceneIngestRequest ResolveNavMeshSource(const SceneIngestRequest& request, std::string* note) {
  SceneIngestRequest req = request;
  if (!req.bake_navmesh || !req.navmesh_beside) return req;
  const std::string beside = NavMeshBeside(req.files[0]);
  if (FileExists(beside)) {
    req.navmesh.import_file = beside;
  } else if (req.bake_missing) {
    *note = "no " + beside + ": baked with Habitat's settings";
  } else {
    req.bake_navmesh = false;
    *note = "no " + beside + ": no navmesh (--bake-missing bakes one)";
  }
  return req;
}

// What the stored pack's navmesh is (a skipped scene's summary).
Status DescribeStoredNavMesh(const std::string& pack_path, SceneIngestResult* out) {
  ASSIGN_OR_RETURN(std::optional<nav::NavMeshInfo> info, nav::ReadPackNavMeshInfo(pack_path));
  if (!info) return Status::Ok();
  out->has_navmesh = true;
  out->navmesh.source = info->source;
  out->navmesh.file = info->file;
  out->navmesh.polygons = info->polygons;
  out->navmesh.islands = info->islands;
  return Status::Ok();
}

}  // namespace

Json SceneIngestResult::ToJson() const {
  return Json{
      {"scene_id", scene_id},
      {"skipped", skipped},
      {"vertices", vertices},
      {"triangles", triangles},
      {"textures", textures},
      {"materials", materials},
      {"vertex_colors", vertex_colors},
      {"uvs", uvs},
      {"degenerate_dropped", degenerate_dropped},
      {"bounds_min", bounds_min},
      {"bounds_max", bounds_max},
      {"source_bytes", source_bytes},
      {"pack_bytes", pack_bytes},
      {"pack_path", pack_path},
      {"seconds", seconds},
      {"warnings", warnings},
      {"navmesh", has_navmesh
                      ? Json{{"source", navmesh.source},
                             {"file", navmesh.file.empty() ? Json(nullptr) : Json(navmesh.file)},
                             {"polygons", navmesh.polygons},
                             {"islands", navmesh.islands},
                             {"largest_island_area_m2", navmesh.largest_island_area_m2},
                             {"seconds", navmesh.seconds}}
                      : Json(nullptr)},
      {"navmesh_source", has_navmesh ? navmesh.source : "none"},
      {"navmesh_note", navmesh_note.empty() ? Json(nullptr) : Json(navmesh_note)}};
}

std::string NavMeshBeside(const std::string& mesh_file) {
  return fs::path(mesh_file).replace_extension(".navmesh").string();
}

Json EpisodeIngestResult::ToJson() const {
  return Json{{"split", split},
              {"episodes", episodes},
              {"scenes", scenes},
              {"gt_matched", gt_matched},
              {"warnings", warnings},
              {"scenes_not_ingested", scenes_not_ingested},
              {"geodesic_check", geodesic_check.ToJson()},
              {"seconds", seconds}};
}

Json Mp3dIngestResult::ToJson() const {
  Json scene_list = Json::array();
  for (const auto& s : scenes) scene_list.push_back(s.ToJson());
  return Json{{"episodes", episodes.ToJson()},
              {"scenes", scene_list},
              {"missing", missing},
              {"failed", failed},
              {"without_navmesh", without_navmesh},
              {"seconds", seconds}};
}

Status ValidateSceneId(const std::string& id) {
  if (id.empty() || id.size() > 128)
    return Status::InvalidArgument("scene id must be 1-128 characters");
  for (char c : id) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) {
      return Status::InvalidArgument("scene id '" + id +
                                     "' may only hold letters, digits, '_' and '-'");
    }
  }
  return Status::Ok();
}

Result<SceneIngestResult> IngestScene(store::Dataset* dataset, const SceneIngestRequest& request) {
  Stopwatch timer;
  RETURN_IF_ERROR(ValidateSceneId(request.scene_id));
  RETURN_IF_ERROR(request.import.Validate());
  if (request.files.empty())
    return Status::InvalidArgument("scene " + request.scene_id + ": no mesh file");
  SceneIngestResult out;
  SceneIngestRequest req = ResolveNavMeshSource(request, &out.navmesh_note);
  out.scene_id = req.scene_id;
  out.pack_path = dataset->PackPath(req.scene_id);
  bool unchanged = false;
  if (!req.force) {
    ASSIGN_OR_RETURN(unchanged, IsUnchanged(dataset, req, &out));
  }
  if (unchanged) {
    out.skipped = true;
    RETURN_IF_ERROR(DescribeStoredNavMesh(out.pack_path, &out));
    out.seconds = timer.Seconds();
    log::Info("scene {}: unchanged source, nothing to do", req.scene_id);
    return out;
  }
  SceneImportReport report;
  auto mesh = ImportScene(req.files, req.import, &report);
  if (!mesh.ok()) return mesh.status().WithContext("scene " + req.scene_id);
  store::ScenePack pack;
  pack.mesh = std::move(mesh).value();
  if (req.bake_navmesh) {
    Status s = nav::AddNavMesh(req.navmesh, &pack, &out.navmesh);
    if (!s.ok() && !req.navmesh.import_file.empty()) return s.WithContext("scene " + req.scene_id);
    if (!s.ok()) {
      out.warnings.push_back("scene " + req.scene_id + ": no navmesh: " + s.message());
      log::Warn("{}", out.warnings.back());
    } else {
      out.has_navmesh = true;
    }
  }
  pack.mesh.meta.options_key = FullOptionsKey(req);
  std::vector<std::string> deps = Dependencies(req, pack.mesh.meta.dependency_paths);
  ASSIGN_OR_RETURN(pack.mesh.meta.source_sha256, SourceSha256(req.files, deps));
  const SceneMesh& m = pack.mesh;
  // The pack goes to a temporary name and is published (renamed over the old
  // one) only after its record commits: a failed upsert leaves the dataset as
  // it was, with no orphan pack. A crash between commit and rename leaves the
  // old pack, whose checksum no longer matches the record: the next ingest redoes it.
  const std::string staged = out.pack_path + ".staged";
  auto stats = store::WritePack(staged, pack);
  if (!stats.ok()) return stats.status().WithContext("scene " + req.scene_id);
  auto discard = [&](const Status& why) {
    std::error_code ignored;
    fs::remove(staged, ignored);
    return why.WithContext("scene " + req.scene_id);
  };

  store::SceneRecord rec;
  rec.scene_id = req.scene_id;
  rec.pack_file = "scenes/" + req.scene_id + ".agscene";
  rec.source_paths = req.files;
  rec.source_sha256 = m.meta.source_sha256;
  rec.options_key = m.meta.options_key;
  rec.vertices = m.vertex_count();
  rec.triangles = m.triangle_count();
  rec.textures = m.textures.size();
  rec.materials = m.materials.size();
  rec.degenerate_dropped = m.meta.degenerate_dropped;
  for (int k = 0; k < 3; ++k) {
    rec.bounds_min[k] = m.meta.bounds_min[k];
    rec.bounds_max[k] = m.meta.bounds_max[k];
  }
  rec.source_bytes = m.meta.source_bytes;
  rec.pack_bytes = stats->file_bytes;
  rec.ingested_at = UtcNowIso8601();
  if (Status s = dataset->UpsertScene(rec); !s.ok()) return discard(s);
  Status published = RenameDurably(staged, out.pack_path);
  if (!published.ok()) return discard(published.WithContext("cannot publish the pack"));

  out.vertices = rec.vertices;
  out.triangles = rec.triangles;
  out.textures = rec.textures;
  out.materials = rec.materials;
  out.degenerate_dropped = rec.degenerate_dropped;
  out.vertex_colors = !m.colors.empty();
  out.uvs = !m.uvs.empty();
  out.bounds_min = rec.bounds_min;
  out.bounds_max = rec.bounds_max;
  out.source_bytes = rec.source_bytes;
  out.pack_bytes = rec.pack_bytes;
  out.warnings.insert(out.warnings.begin(), report.warnings.begin(), report.warnings.end());
  if (report.non_triangle_primitives_dropped > 0) {
    out.warnings.push_back(std::to_string(report.non_triangle_primitives_dropped) +
                           " point/line primitives dropped");
  }
  out.seconds = timer.Seconds();
  log::Info("scene {}: {} triangles, {} textures, {} degenerate dropped, pack {} bytes ({:.2f} s)",
            out.scene_id, out.triangles, out.textures, out.degenerate_dropped, out.pack_bytes,
            out.seconds);
  return out;
}

namespace {

// Refuses a replacement of `split` that would empty it or drop episodes it
// holds, unless `replace`.
Status CheckReplacement(store::Dataset* dataset, const std::string& split,
                        const std::vector<store::Episode>& episodes, const std::string& file,
                        bool replace) {
  if (replace) return Status::Ok();
  if (episodes.empty()) {
    return Status::InvalidArgument(file +
                                   ": lists no episodes; nothing was written (pass "
                                   "--replace to empty split " +
                                   split + ")");
  }
  ASSIGN_OR_RETURN(std::vector<store::Episode> held, dataset->LoadEpisodes(split));
  std::set<int64_t> now, kept;
  for (const auto& e : held) now.insert(e.episode_id);
  for (const auto& e : episodes) kept.insert(e.episode_id);
  std::vector<int64_t> dropped;
  std::set_difference(now.begin(), now.end(), kept.begin(), kept.end(),
                      std::back_inserter(dropped));
  if (dropped.empty()) return Status::Ok();
  std::string few;
  for (size_t i = 0; i < dropped.size() && i < 5; ++i) {
    few += (i ? ", " : "") + std::to_string(dropped[i]);
  }
  return Status::InvalidArgument(file + ": would drop " + std::to_string(dropped.size()) +
                                 " of the " + std::to_string(now.size()) + " episodes split " +
                                 split + " holds (" + few + (dropped.size() > 5 ? ", ..." : "") +
                                 "); nothing was written (pass --replace to replace the split)");
}

// Stores validated episodes and summarises them.
Result<EpisodeIngestResult> StoreEpisodes(store::Dataset* dataset, const std::string& split,
                                          const std::vector<store::Episode>& episodes,
                                          const EpisodeFileReport& report, const Stopwatch& timer) {
  RETURN_IF_ERROR(dataset->ReplaceSplit(split, episodes));
  EpisodeIngestResult out;
  out.split = split;
  out.episodes = static_cast<int64_t>(episodes.size());
  out.scenes = report.episodes_per_scene;
  out.gt_matched = report.gt_matched;
  out.warnings = report.warnings;
  for (const auto& [scene, n] : out.scenes) {
    ASSIGN_OR_RETURN(std::optional<store::SceneRecord> rec, dataset->FindScene(scene));
    if (!rec.has_value()) out.scenes_not_ingested.push_back(scene);
  }
  ASSIGN_OR_RETURN(out.geodesic_check, CheckGeodesics(dataset, split, episodes));
  out.seconds = timer.Seconds();
  log::Info("split {}: {} episodes over {} scenes, {} with ground truth", split, out.episodes,
            out.scenes.size(), out.gt_matched);
  return out;
}

}  // namespace

namespace {

Result<std::vector<store::Episode>> ParseForIngest(const std::string& episodes_path,
                                                   const std::string& gt_path,
                                                   const std::string& split,
                                                   const EpisodeIngestOptions& options,
                                                   EpisodeFileReport* report) {
  if (split.empty()) return Status::InvalidArgument("--split must not be empty");
  EpisodeParseOptions po;
  po.max_json_bytes = options.max_json_bytes;
  return ParseEpisodeFiles(episodes_path, gt_path, split, po, report);
}

}  // namespace

Result<EpisodeIngestResult> IngestEpisodes(store::Dataset* dataset,
                                           const std::string& episodes_path,
                                           const std::string& gt_path, const std::string& split,
                                           const EpisodeIngestOptions& options) {
  Stopwatch timer;
  EpisodeFileReport report;
  ASSIGN_OR_RETURN(std::vector<store::Episode> episodes,
                   ParseForIngest(episodes_path, gt_path, split, options, &report));
  RETURN_IF_ERROR(CheckReplacement(dataset, split, episodes, episodes_path, options.replace));
  return StoreEpisodes(dataset, split, episodes, report, timer);
}

Result<EpisodeIngestResult> IngestEpisodesInto(const std::string& dataset_dir,
                                               const std::string& episodes_path,
                                               const std::string& gt_path, const std::string& split,
                                               const EpisodeIngestOptions& options) {
  Stopwatch timer;
  EpisodeFileReport report;
  ASSIGN_OR_RETURN(std::vector<store::Episode> episodes,
                   ParseForIngest(episodes_path, gt_path, split, options, &report));
  ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(dataset_dir, /*create=*/true));
  RETURN_IF_ERROR(CheckReplacement(dataset.get(), split, episodes, episodes_path, options.replace));
  return StoreEpisodes(dataset.get(), split, episodes, report, timer);
}

Result<Mp3dIngestResult> IngestMp3d(store::Dataset* dataset, const Mp3dIngestRequest& req) {
  Stopwatch timer;
  Mp3dIngestResult out;
  if (req.jobs < 1) return Status::InvalidArgument("--jobs must be at least 1");
  // Episodes first: they are validated completely and say which scenes we need.
  EpisodeFileReport report;
  ASSIGN_OR_RETURN(
      std::vector<store::Episode> episodes,
      ParseForIngest(req.episodes_path, req.gt_path, req.split, req.episodes, &report));
  RETURN_IF_ERROR(
      CheckReplacement(dataset, req.split, episodes, req.episodes_path, req.episodes.replace));
  std::map<std::string, std::string> scene_files;  // id -> path
  for (const auto& e : episodes) {
    if (scene_files.count(e.scene_id)) continue;
    fs::path p = fs::path(req.scenes_root) / SceneRelativePath(e.scene_path);
    if (!FileExists(p.string())) {
      fs::path alt = fs::path(req.scenes_root) / "mp3d" / e.scene_id / (e.scene_id + ".glb");
      if (FileExists(alt.string())) p = alt;
    }
    scene_files[e.scene_id] = p.string();
  }
  std::vector<std::pair<std::string, std::string>> todo;
  for (const auto& [id, path] : scene_files) {
    if (FileExists(path)) {
      todo.emplace_back(id, path);
    } else {
      out.missing.push_back(id + " (" + path + ")");
      log::Warn("scene {}: {} not found", id, path);
    }
  }
  std::vector<Result<SceneIngestResult>> results(todo.size(), Status::Internal("not run"));
  std::atomic<size_t> next{0};
  Progress progress("scenes", todo.size());
  auto worker = [&] {
    for (size_t i = next++; i < todo.size(); i = next++) {
      SceneIngestRequest sreq;
      sreq.files = {todo[i].second};
      sreq.scene_id = todo[i].first;
      sreq.import.up = "z";
      sreq.import.allow_missing_textures = req.allow_missing_textures;
      sreq.force = req.force;
      sreq.navmesh.settings = req.navmesh.settings;
      sreq.bake_navmesh = req.bake_navmesh;
      sreq.navmesh_beside = !req.bake;
      sreq.bake_missing = req.bake || req.bake_missing;
      results[i] = IngestScene(dataset, sreq);
      progress.Add();
    }
  };
  std::vector<std::thread> threads;
  for (int t = 0; t < std::min<int>(req.jobs, std::max<size_t>(1, todo.size())); ++t) {
    threads.emplace_back(worker);
  }
  for (auto& t : threads) t.join();
  progress.Finish();
  for (auto& r : results) {
    if (r.ok()) {
      if (req.bake_navmesh && !r->has_navmesh) out.without_navmesh.push_back(r->scene_id);
      out.scenes.push_back(std::move(r).value());
    } else {
      out.failed.push_back(r.status().message());
      log::Error("{}", r.status().message());
    }
  }
  ASSIGN_OR_RETURN(out.episodes, StoreEpisodes(dataset, req.split, episodes, report, timer));
  out.seconds = timer.Seconds();
  return out;
}

Json SynthIngestResult::ToJson() const {
  Json scene_list = Json::array();
  for (size_t i = 0; i < written.scenes.size(); ++i) {
    const SynthSceneFile& f = written.scenes[i];
    Json j = {{"scene_id", f.scene_id},   {"glb", f.glb_path}, {"layout", f.layout_path},
              {"triangles", f.triangles}, {"bytes", f.bytes},  {"rooms", f.rooms},
              {"doors", f.doors},         {"signs", f.signs},  {"objects", f.objects},
              {"episodes", f.episodes}};
    if (i < scenes.size()) j["ingest"] = scenes[i].ToJson();
    scene_list.push_back(j);
  }
  Json out = {{"scenes", scene_list},
              {"dataset", dataset_dir.empty() ? Json(nullptr) : Json(dataset_dir)},
              {"episodes", written.episodes}};
  if (written.episodes > 0) {
    out["episodes_file"] = written.episodes_path;
    out["gt_file"] = written.gt_path;
  }
  if (episodes) out["ingest_episodes"] = episodes->ToJson();
  return out;
}

Result<SynthIngestResult> SynthAndIngest(const SynthOptions& options,
                                         const std::string& dataset_dir) {
  SynthIngestResult out;
  ASSIGN_OR_RETURN(out.written, WriteSynthDataset(options));
  if (dataset_dir.empty()) return out;
  out.dataset_dir = dataset_dir;
  ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(dataset_dir, /*create=*/true));
  for (const SynthSceneFile& f : out.written.scenes) {
    SceneIngestRequest req;
    req.files = {f.glb_path};
    req.scene_id = f.scene_id;
    req.import.up = "y";
    ASSIGN_OR_RETURN(SceneIngestResult r, IngestScene(dataset.get(), req));
    out.scenes.push_back(std::move(r));
  }
  if (out.written.episodes > 0) {
    ASSIGN_OR_RETURN(out.episodes, IngestEpisodes(dataset.get(), out.written.episodes_path,
                                                  out.written.gt_path, options.split));
  }
  return out;
}

}  // namespace agnav::ingest
