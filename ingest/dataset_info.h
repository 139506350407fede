// `agnav dataset info|check`: what a dataset holds, read back: each scene
// with where its navmesh came from, each split with its episode count and
// the check of its episodes against the navmeshes (ingest/geodesic_check.h).
//
// Thread safety: functions over a caller's Dataset (which locks itself).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "ingest/geodesic_check.h"
#include "store/dataset.h"

namespace agnav::ingest {

struct DatasetInfo {
  struct Scene {
    std::string scene_id;
    uint64_t triangles = 0, textures = 0, pack_bytes = 0;
    std::string navmesh_source = "none";  // imported | baked | none | unreadable
    std::string navmesh_file;             // the imported .navmesh
    int polygons = 0, islands = 0;
    std::string error;  // why the pack's navmesh could not be described
  };
  struct Split {
    std::string split;
    int64_t episodes = 0;
    std::optional<GeodesicCheck> check;  // none stored (an older dataset), or damaged
    std::string error;                   // why the stored check could not be read
  };
  std::string dir;
  std::vector<Scene> scenes;
  std::vector<Split> splits;
  Json ToJson() const;
};

Result<DatasetInfo> DescribeDataset(store::Dataset* dataset);

// Checks the split as stored again (after scenes were ingested or
// re-ingested) and stores the result.
Result<GeodesicCheck> RecheckSplit(store::Dataset* dataset, const std::string& split);

}  // namespace agnav::ingest
