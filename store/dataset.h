// The dataset store: <dataset>/dataset.sqlite (scenes and episodes) next to
// <dataset>/scenes/<scene_id>.agscene packs.
//
// Thread safety: internally locked; one Dataset may be shared by threads.
#pragma once

#include <array>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "base/geometry.h"
#include "base/status.h"
#include "store/pack.h"

namespace agnav::store {

class Db;

struct SceneRecord {
  std::string scene_id;
  std::string pack_file;  // relative to the dataset dir: scenes/<id>.agscene
  std::vector<std::string> source_paths;
  std::string source_sha256;
  std::string options_key;  // canonical ingest options
  uint64_t vertices = 0, triangles = 0, textures = 0, materials = 0, degenerate_dropped = 0;
  Vec3 bounds_min = Vec3::Zero(), bounds_max = Vec3::Zero();
  uint64_t source_bytes = 0, pack_bytes = 0;
  std::string ingested_at;  // ISO-8601 UTC
};

struct Goal {
  Vec3 position = Vec3::Zero();
  double radius = 3.0;
};

// One navigation episode in agnav's frame (= Habitat's: metres, +Y up).
struct Episode {
  std::string split;
  int64_t episode_id = 0;
  int64_t trajectory_id = -1;  // -1 when the source has none
  std::string scene_id;        // id of an ingested scene (file stem of scene_path)
  std::string scene_path;      // as in the source file, e.g. mp3d/X/X.glb
  std::string instruction_text;
  std::vector<int64_t> instruction_tokens;  // may be empty
  Vec3 start_position = Vec3::Zero();
  std::array<double, 4> start_rotation = {0, 0, 0, 1};  // [x, y, z, w]
  std::vector<Goal> goals;
  std::optional<double> geodesic_distance;  // info.geodesic_distance, metres
  std::vector<Vec3> reference_path;
  bool has_gt = false;
  std::vector<Vec3> gt_locations;
  std::vector<int> gt_actions;    // 0 STOP, 1 FORWARD, 2 LEFT, 3 RIGHT
  std::string extra_json = "{}";  // source keys agnav does not interpret, kept verbatim
};

class Dataset {
 public:
  // Opens <dir>/dataset.sqlite, creating the directory and schema if `create`.
  static Result<std::unique_ptr<Dataset>> Open(const std::string& dir, bool create);
  ~Dataset();

  const std::string& dir() const { return dir_; }
  std::string PackPath(const std::string& scene_id) const;  // absolute/joined path
  std::string ScenesDir() const;

  Status UpsertScene(const SceneRecord& scene);
  Result<std::optional<SceneRecord>> FindScene(const std::string& scene_id);
  Result<std::vector<SceneRecord>> ListScenes();
  // Reads the pack of an ingested scene; errors name the scene and the pack.
  Result<ScenePack> LoadScene(const std::string& scene_id);

  // Replaces every episode of `split` with `episodes` in one transaction:
  // on any error the split is left exactly as it was.
  Status ReplaceSplit(const std::string& split, const std::vector<Episode>& episodes);
  Result<std::vector<Episode>> LoadEpisodes(const std::string& split);
  Result<std::vector<std::string>> ListSplits();
  // Episode counts by split.
  Result<std::map<std::string, int64_t>> CountEpisodes();
  // A split's check of its episodes against the scenes' navmeshes
  // (ingest/geodesic_check.h), as JSON text; nullopt when none is stored.
  // ReplaceSplit drops it with the episodes it was of.
  Status PutSplitCheck(const std::string& split, const std::string& check_json);
  Result<std::optional<std::string>> SplitCheck(const std::string& split);

 private:
  Dataset(std::string dir, std::unique_ptr<Db> db);
  std::string dir_;
  std::mutex mu_;
  std::unique_ptr<Db> db_;
};

}  // namespace agnav::store
