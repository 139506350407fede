#include "ingest/dataset_info.h"

#include "nav/scene_nav.h"

namespace agnav::ingest {

Json DatasetInfo::ToJson() const {
  Json scene_list = Json::array(), split_list = Json::array();
  for (const Scene& s : scenes) {
    scene_list.push_back(
        {{"scene_id", s.scene_id},
         {"triangles", s.triangles},
         {"textures", s.textures},
         {"pack_bytes", s.pack_bytes},
         {"navmesh_source", s.navmesh_source},
         {"navmesh_file", s.navmesh_file.empty() ? Json(nullptr) : Json(s.navmesh_file)},
         {"polygons", s.polygons},
         {"islands", s.islands}});
  }
  for (const Split& s : splits) {
    split_list.push_back({{"split", s.split},
                          {"episodes", s.episodes},
                          {"geodesic_check", s.check ? s.check->ToJson() : Json(nullptr)},
                          {"error", s.error.empty() ? Json(nullptr) : Json(s.error)}});
  }
  return Json{{"dataset", dir}, {"scenes", scene_list}, {"splits", split_list}};
}

Result<DatasetInfo> DescribeDataset(store::Dataset* dataset) {
  DatasetInfo out;
  out.dir = dataset->dir();
  ASSIGN_OR_RETURN(std::vector<store::SceneRecord> scenes, dataset->ListScenes());
  for (const store::SceneRecord& r : scenes) {
    DatasetInfo::Scene s;
    s.scene_id = r.scene_id;
    s.triangles = r.triangles;
    s.textures = r.textures;
    s.pack_bytes = r.pack_bytes;
    // A damaged pack is said for its scene; the rest is still listed.
    Result<std::optional<nav::NavMeshInfo>> info =
        nav::ReadPackNavMeshInfo(dataset->PackPath(r.scene_id));
    if (!info.ok()) {
      s.navmesh_source = "unreadable";
      s.error = info.status().message();
    } else if (*info) {
      s.navmesh_source = (*info)->source;
      s.navmesh_file = (*info)->file;
      s.polygons = (*info)->polygons;
      s.islands = (*info)->islands;
    }
    out.scenes.push_back(std::move(s));
  }
  ASSIGN_OR_RETURN(auto counts, dataset->CountEpisodes());
  for (const auto& [split, n] : counts) {
    DatasetInfo::Split s;
    s.split = split;
    s.episodes = n;
    ASSIGN_OR_RETURN(std::optional<std::string> check, dataset->SplitCheck(split));
    if (check) {
      const std::string origin = dataset->dir() + ": split " + split;
      Json j = Json::parse(*check, nullptr, /*allow_exceptions=*/false);
      Result<GeodesicCheck> c = GeodesicCheck::FromJson(j, origin);
      if (c.ok()) {
        s.check = std::move(c).value();
      } else {
        s.error = c.status().message() + " (agnav dataset check computes it again)";
      }
    }
    out.splits.push_back(std::move(s));
  }
  return out;
}

Result<GeodesicCheck> RecheckSplit(store::Dataset* dataset, const std::string& split) {
  ASSIGN_OR_RETURN(std::vector<store::Episode> episodes, dataset->LoadEpisodes(split));
  if (episodes.empty()) {
    return Status::NotFound(dataset->dir() + ": split '" + split + "' holds no episodes");
  }
  return CheckGeodesics(dataset, split, episodes);
}

}  // namespace agnav::ingest
