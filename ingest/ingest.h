// Ingest operations behind `agnav ingest scene|episodes|mp3d`: import, pack,
// record in the dataset store. Results are plain structs the CLI prints.
//
// Thread safety: IngestScene may run concurrently for different scene ids on
// one Dataset (the Dataset locks itself).
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "base/config.h"
#include "base/geometry.h"
#include "base/status.h"
#include "ingest/episodes.h"
#include "ingest/geodesic_check.h"
#include "ingest/scene_import.h"
#include "ingest/synth_apartment.h"
#include "nav/scene_nav.h"
#include "store/dataset.h"

namespace agnav::ingest {

struct SceneIngestRequest {
  std::vector<std::string> files;
  std::string scene_id;  // letters, digits, '_' and '-'
  SceneImportOptions import;
  nav::SceneNavOptions navmesh;  // bake with these settings, or import a .navmesh
  bool bake_navmesh = true;      // false: no navmesh (rendering only)
  // `--navmesh auto` and `ingest mp3d`: import <stem>.navmesh beside
  // files[0] when it is there (as habitat-sim loads MP3D's); without one,
  // bake when `bake_missing`, else leave the scene without a navmesh.
  bool navmesh_beside = false;
  bool bake_missing = true;
  bool force = false;  // re-ingest even if the source is unchanged
};

// <dir>/<stem>.navmesh for a mesh file <dir>/<stem>.<ext>.
std::string NavMeshBeside(const std::string& mesh_file);

struct SceneIngestResult {
  std::string scene_id;
  bool skipped = false;  // unchanged source: nothing was done
  uint64_t vertices = 0, triangles = 0, textures = 0, materials = 0, degenerate_dropped = 0;
  bool vertex_colors = false, uvs = false;
  Vec3 bounds_min = Vec3::Zero(), bounds_max = Vec3::Zero();
  uint64_t source_bytes = 0, pack_bytes = 0;
  double seconds = 0;
  std::string pack_path;
  std::vector<std::string> warnings;
  bool has_navmesh = false;
  nav::SceneNavReport navmesh;  // also for a skipped scene: what its pack holds
  std::string navmesh_note;     // e.g. why a scene has none, or was baked
  Json ToJson() const;
};

Status ValidateSceneId(const std::string& id);
Result<SceneIngestResult> IngestScene(store::Dataset* dataset, const SceneIngestRequest& request);

struct EpisodeIngestResult {
  std::string split;
  int64_t episodes = 0;
  std::map<std::string, int64_t> scenes;  // scene id -> episode count
  int64_t gt_matched = 0;
  std::vector<std::string> warnings;
  std::vector<std::string> scenes_not_ingested;  // referenced but not (yet) in the dataset
  // info.geodesic_distance recomputed on the scenes' navmeshes (stored with the split).
  GeodesicCheck geodesic_check;
  double seconds = 0;
  Json ToJson() const;
};

struct EpisodeIngestOptions {
  // Replacing a split is refused when the new file lists no episodes, or
  // would drop episodes the split holds (a wrong or cut file), unless set.
  bool replace = false;
  uint64_t max_json_bytes = uint64_t(1024) << 20;  // per file, decompressed (--max-json-mb)
};

// Validates everything (the files are streamed, memory bounded by what is
// kept), then replaces the split in one transaction; nothing is written
// when anything is refused.
Result<EpisodeIngestResult> IngestEpisodes(store::Dataset* dataset,
                                           const std::string& episodes_path,
                                           const std::string& gt_path, const std::string& split,
                                           const EpisodeIngestOptions& options = {});
// The same into the dataset directory `dataset_dir`, which is created only
// once the files are found good.
Result<EpisodeIngestResult> IngestEpisodesInto(const std::string& dataset_dir,
                                               const std::string& episodes_path,
                                               const std::string& gt_path, const std::string& split,
                                               const EpisodeIngestOptions& options = {});

struct Mp3dIngestRequest {
  std::string scenes_root;  // holds mp3d/<id>/<id>.glb
  std::string episodes_path, gt_path, split = "val_unseen";
  EpisodeIngestOptions episodes;
  int jobs = 1;  // scenes imported in parallel
  bool force = false;
  bool allow_missing_textures = false;
  // Each scene's navmesh is mp3d/<id>/<id>.navmesh, as shipped and as
  // habitat-sim loads it; `bake` bakes every scene with `navmesh.settings`
  // instead, `bake_missing` only those without a .navmesh (the others are
  // left without one, and named).
  nav::SceneNavOptions navmesh;  // settings for baking (import_file is not used here)
  bool bake = false;
  bool bake_missing = false;
  bool bake_navmesh = true;  // false: no navmesh at all (--no-navmesh)
};

struct Mp3dIngestResult {
  EpisodeIngestResult episodes;
  std::vector<SceneIngestResult> scenes;     // ingested or skipped
  std::vector<std::string> missing;          // scene files not found under the root
  std::vector<std::string> failed;           // error messages of scenes that failed
  std::vector<std::string> without_navmesh;  // ingested, but no .navmesh beside and none baked
  double seconds = 0;
  Json ToJson() const;
};

Result<Mp3dIngestResult> IngestMp3d(store::Dataset* dataset, const Mp3dIngestRequest& request);

// `agnav synth` and the demo: writes the synthetic apartments and episodes of
// `options` and, when `dataset_dir` is not empty, ingests every scene (Y-up,
// navmesh baked) and the episode split into it.
struct SynthIngestResult {
  SynthOutput written;
  std::string dataset_dir;                // empty: nothing ingested
  std::vector<SceneIngestResult> scenes;  // one per written scene when ingested
  std::optional<EpisodeIngestResult> episodes;
  Json ToJson() const;
};
Result<SynthIngestResult> SynthAndIngest(const SynthOptions& options,
                                         const std::string& dataset_dir);

}  // namespace agnav::ingest
