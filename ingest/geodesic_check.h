// The proof that a dataset's navmeshes are the ones its episodes were made
// on: R2R-CE and RxR-CE episode files carry `info.geodesic_distance`, the
// start-to-goal distance habitat-sim computed on MP3D's shipped navmeshes.
// Ingest recomputes it on each scene's stored navmesh with habitat's queries
// (nav/query.h, QueryMode::kHabitat) and reports how many agree; on the
// shipped navmeshes every one of them should. A mismatch is reported, never
// refused: the figure is stored with the split (`agnav dataset info`).
//
// Thread safety: functions over a caller's Dataset (which locks itself).
#pragma once

#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "store/dataset.h"

namespace agnav::ingest {

inline constexpr double kGeodesicToleranceM = 0.01;

struct GeodesicMismatch {
  int64_t episode_id = 0;
  std::string scene_id;
  double file_m = 0;   // info.geodesic_distance
  double agnav_m = 0;  // recomputed (+inf: no path)
};

struct GeodesicCheck {
  std::string split;
  std::string query = "habitat";
  double tolerance_m = kGeodesicToleranceM;
  int64_t episodes = 0;                 // in the split
  int64_t with_distance = 0;            // that carry info.geodesic_distance
  int64_t checked = 0;                  // ... and whose scene has a navmesh
  int64_t within = 0;                   // ... that agree within tolerance_m
  int64_t no_path = 0;                  // ... where agnav finds no path (+inf)
  std::vector<GeodesicMismatch> worst;  // the largest differences first, at most kMaxListed
  // Of every episode whose scene has a navmesh (ids, at most kMaxListed each, with counts).
  int64_t start_not_navigable = 0, goal_not_navigable = 0, different_islands = 0;
  std::vector<int64_t> start_not_navigable_ids, goal_not_navigable_ids, different_islands_ids;
  std::vector<std::string> scenes_without_navmesh;  // not ingested, or ingested without one
  // Scenes whose navmesh could not be read ("<scene>: <why>"): not checked either.
  std::vector<std::string> scene_errors;
  int64_t episodes_not_checked = 0;  // in those scenes, or with no goal
  std::string checked_at;            // ISO-8601 UTC

  static constexpr size_t kMaxListed = 10;

  bool all_agree() const { return checked > 0 && within == checked; }
  // "1839/1839 episodes within 1 cm of info.geodesic_distance (habitat queries)".
  std::string Headline() const;
  // The headline and what else a user must see (mismatches, navigability),
  // one line each, for the terminal.
  std::vector<std::string> Lines() const;
  Json ToJson() const;
  static Result<GeodesicCheck> FromJson(const Json& j, const std::string& origin);
};

// Checks every episode of `episodes` (the split `split` as stored) against
// the navmeshes of their scenes in `dataset`, and stores the result with the
// split. Episodes of scenes without a navmesh, or whose navmesh cannot be
// read, are counted, not checked: the check never refuses a split. Errors
// only when the dataset itself cannot be read.
Result<GeodesicCheck> CheckGeodesics(store::Dataset* dataset, const std::string& split,
                                     const std::vector<store::Episode>& episodes);

}  // namespace agnav::ingest
