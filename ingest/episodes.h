// R2R-CE / RxR-CE episode and ground-truth files (format:
// shared/reference/r2r_format.md): parsing and validation.
//
// Validation is complete before anything is written: unit quaternions,
// goals present, reference-path endpoints equal start and goal, no duplicate
// episode ids, a gt entry per episode when a gt file is given (and the gt
// invariants), and scene paths that cannot escape the scenes root. Unknown
// keys are kept (Episode::extra_json) and warned about, never fatal.
//
// Thread safety: free functions.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "base/status.h"
#include "store/dataset.h"

namespace agnav::ingest {

struct EpisodeFileReport {
  std::vector<std::string> warnings;
  int64_t gt_matched = 0;
  std::map<std::string, int64_t> episodes_per_scene;
};

struct EpisodeParseOptions {
  double quaternion_tolerance = 1e-3;  // | |q| - 1 | allowed
  double endpoint_tolerance_m = 1e-3;  // reference path vs start/goal
  int max_errors = 20;                 // errors collected before giving up
  // Decompressed bytes read from one file before it is refused (--max-json-mb):
  // the files are streamed, never held whole, so memory stays bounded below it.
  uint64_t max_json_bytes = uint64_t(1024) << 20;
};

// Parses `episodes_path` (json.gz or plain json) and, if not empty, `gt_path`,
// each streamed (base/json_stream.h): only the parsed episodes are kept.
Result<std::vector<store::Episode>> ParseEpisodeFiles(const std::string& episodes_path,
                                                      const std::string& gt_path,
                                                      const std::string& split,
                                                      const EpisodeParseOptions& options,
                                                      EpisodeFileReport* report);

// "mp3d/X/X.glb" -> "X"; also strips "data/scene_datasets/". Rejects absolute
// paths and ".." components (they could escape the scenes root).
Result<std::string> SceneIdFromPath(const std::string& scene_path);
// The path relative to the scenes root ("data/scene_datasets/" stripped).
std::string SceneRelativePath(const std::string& scene_path);

}  // namespace agnav::ingest
