#include "nav/scene_nav.h"

#include "base/clock.h"
#include "base/file.h"
#include "base/sha256.h"
#include "store/dataset.h"

namespace agnav::nav {

std::string NavOptionsKey(const SceneNavOptions& o) {
  if (!o.import_file.empty()) return "navmesh=import";
  return "navmesh=bake:" + o.settings.ToJson().dump();
}

Status AddNavMesh(const SceneNavOptions& o, store::ScenePack* pack, SceneNavReport* report) {
  Stopwatch timer;
  std::unique_ptr<NavMesh> mesh;
  Json info;
  std::string imported_bytes;
  if (!o.import_file.empty()) {
    ASSIGN_OR_RETURN(imported_bytes, ReadFile(o.import_file));
    ASSIGN_OR_RETURN(mesh, NavMesh::FromNavMeshSet(imported_bytes, o.import_file));
    info = {{"source", "imported"},
            {"file", o.import_file},
            {"sha256", Sha256Hex(std::string_view(imported_bytes))}};
    report->source = "imported";
    report->file = o.import_file;
  } else {
    BakeStats stats;
    ASSIGN_OR_RETURN(mesh, NavMesh::Bake(pack->mesh, o.settings, &stats));
    info = {{"source", "baked"},
            {"settings", o.settings.ToJson()},
            {"grid", {stats.grid_width, stats.grid_height}}};
    report->source = "baked";
  }
  report->polygons = mesh->polygon_count();
  report->islands = mesh->island_count();
  for (int i = 0; i < mesh->island_count(); ++i) {
    report->largest_island_area_m2 = std::max(report->largest_island_area_m2, mesh->IslandArea(i));
  }
  info["polygons"] = report->polygons;
  info["islands"] = report->islands;
  // An imported file is kept as it is (re-exported byte for byte, as
  // habitat-sim would load it); the polygons habitat disables are disabled
  // again at every load.
  pack->extra_sections[static_cast<uint32_t>(store::SectionType::kNavmesh)] =
      imported_bytes.empty() ? mesh->ToNavMeshSet() : std::move(imported_bytes);
  pack->extra_sections[static_cast<uint32_t>(store::SectionType::kNavmeshInfo)] = info.dump();
  report->seconds = timer.Seconds();
  return Status::Ok();
}

Result<std::unique_ptr<NavMesh>> LoadNavMesh(const store::ScenePack& pack,
                                             const std::string& origin) {
  auto it = pack.extra_sections.find(static_cast<uint32_t>(store::SectionType::kNavmesh));
  if (it == pack.extra_sections.end()) {
    return Status::NotFound(origin +
                            ": the scene has no navmesh (re-ingest it, or give --navmesh FILE)");
  }
  return NavMesh::FromNavMeshSet(it->second, origin + ": section 'navmesh'");
}

Result<std::unique_ptr<NavMesh>> ReadPackNavMesh(const std::string& pack_path) {
  ASSIGN_OR_RETURN(
      std::optional<std::string> bytes,
      store::ReadPackSection(pack_path, static_cast<uint32_t>(store::SectionType::kNavmesh)));
  if (!bytes) return std::unique_ptr<NavMesh>();
  return NavMesh::FromNavMeshSet(*bytes, pack_path + ": section 'navmesh'");
}

Result<NavMeshExport> ExportNavMesh(const std::string& dataset_dir, const std::string& scene_id,
                                    const std::string& out) {
  ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(dataset_dir, /*create=*/false));
  ASSIGN_OR_RETURN(std::optional<store::SceneRecord> rec, dataset->FindScene(scene_id));
  if (!rec) return Status::NotFound(dataset_dir + ": no scene " + scene_id);
  const std::string pack = dataset->PackPath(scene_id);
  ASSIGN_OR_RETURN(
      std::optional<std::string> bytes,
      store::ReadPackSection(pack, static_cast<uint32_t>(store::SectionType::kNavmesh)));
  if (!bytes) return Status::NotFound(pack + ": scene " + scene_id + " has no navmesh");
  ASSIGN_OR_RETURN(auto mesh, NavMesh::FromNavMeshSet(*bytes, pack + ": section 'navmesh'"));
  RETURN_IF_ERROR(WriteFileAtomic(out, *bytes));
  return NavMeshExport{bytes->size(), mesh->polygon_count(), mesh->island_count()};
}

Result<std::optional<NavMeshInfo>> ReadPackNavMeshInfo(const std::string& pack_path) {
  ASSIGN_OR_RETURN(
      std::optional<std::string> bytes,
      store::ReadPackSection(pack_path, static_cast<uint32_t>(store::SectionType::kNavmeshInfo)));
  if (!bytes) return std::optional<NavMeshInfo>();
  const Json j = Json::parse(*bytes, nullptr, /*allow_exceptions=*/false);
  auto text = [&](const char* key) {
    return j.is_object() && j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : "";
  };
  auto count = [&](const char* key) {
    return j.is_object() && j.contains(key) && j[key].is_number_integer() ? j[key].get<int>() : -1;
  };
  NavMeshInfo info{text("source"), text("file"), count("polygons"), count("islands")};
  if ((info.source != "baked" && info.source != "imported") || info.polygons < 0 ||
      info.islands < 0) {
    return Status::Corruption(pack_path + ": section 'navmesh_info' is not what ingest writes");
  }
  return std::optional<NavMeshInfo>(std::move(info));
}

}  // namespace agnav::nav
