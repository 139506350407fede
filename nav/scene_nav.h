// A scene's navmesh as stored in its .agscene pack (sections 'navmesh' and
// 'navmesh_info'), and how ingest makes it.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "nav/navmesh.h"
#include "store/pack.h"

namespace agnav::nav {

struct SceneNavOptions {
  NavMeshSettings settings;
  std::string import_file;  // a Habitat .navmesh to use instead of baking
};

struct SceneNavReport {
  std::string source;  // "baked" or "imported"
  std::string file;    // the imported .navmesh
  int polygons = 0, islands = 0;
  double largest_island_area_m2 = 0;
  double seconds = 0;
};

// Bakes (or imports) and stores the navmesh in `pack`.
Status AddNavMesh(const SceneNavOptions& options, store::ScenePack* pack, SceneNavReport* report);
// Loads the stored navmesh; `origin` (the pack path) names it in errors.
Result<std::unique_ptr<NavMesh>> LoadNavMesh(const store::ScenePack& pack,
                                             const std::string& origin);
// The stored navmesh of the pack file at `pack_path`, read without the
// scene's geometry; nullptr when the scene has none.
Result<std::unique_ptr<NavMesh>> ReadPackNavMesh(const std::string& pack_path);
// `agnav nav export`: the navmesh of scene `scene_id` of the dataset at
// `dataset_dir`, written to `out` in Habitat's .navmesh format byte for byte
// as the pack stores it (an imported .navmesh comes back as it was read),
// after checking that it parses. NotFound naming the dataset or the pack
// when there is no such scene or it has no navmesh; nothing is written then.
struct NavMeshExport {
  uint64_t bytes = 0;
  int polygons = 0, islands = 0;
};
Result<NavMeshExport> ExportNavMesh(const std::string& dataset_dir, const std::string& scene_id,
                                    const std::string& out);
// What AddNavMesh recorded of a stored navmesh (section 'navmesh_info').
struct NavMeshInfo {
  std::string source;  // "baked" or "imported"
  std::string file;    // the imported .navmesh ("" when baked)
  int polygons = 0, islands = 0;
};
// nullopt when the scene has no navmesh; Corruption naming the pack when the
// section is not what AddNavMesh writes.
Result<std::optional<NavMeshInfo>> ReadPackNavMeshInfo(const std::string& pack_path);
// The canonical text of the options, part of a scene's re-ingest identity.
std::string NavOptionsKey(const SceneNavOptions& options);

}  // namespace agnav::nav
