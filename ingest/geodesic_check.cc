#include "ingest/geodesic_check.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "base/clock.h"
#include "base/log.h"
#include "nav/query.h"
#include "nav/scene_nav.h"

namespace agnav::ingest {
namespace {

// inf (no path) is stored as null.
Json Metres(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

void Note(int64_t id, int64_t* count, std::vector<int64_t>* ids) {
  ++*count;
  if (ids->size() < GeodesicCheck::kMaxListed) ids->push_back(id);
}

std::string Ids(const std::vector<int64_t>& ids, int64_t count) {
  std::string s;
  for (int64_t id : ids) s += (s.empty() ? "" : ", ") + std::to_string(id);
  if (count > static_cast<int64_t>(ids.size())) s += ", ...";
  return s;
}

std::string Format(const char* fmt, double a) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, a);
  return buf;
}

// One scene's episodes against its navmesh; mismatches go to *mismatches.
void CheckScene(const nav::NavQuery& q, const std::vector<const store::Episode*>& episodes,
                GeodesicCheck* out, std::vector<GeodesicMismatch>* mismatches) {
  for (const store::Episode* e : episodes) {
    std::vector<Vec3> goals;
    for (const store::Goal& g : e->goals) goals.push_back(g.position);
    if (goals.empty()) {  // nothing to measure (ingest refuses such episodes)
      ++out->episodes_not_checked;
      continue;
    }
    if (!q.IsNavigable(e->start_position)) {
      Note(e->episode_id, &out->start_not_navigable, &out->start_not_navigable_ids);
    }
    bool goal_navigable = !goals.empty(), same_island = false;
    const int start_island = q.IslandAt(e->start_position);
    for (const Vec3& g : goals) {
      goal_navigable = goal_navigable && q.IsNavigable(g);
      same_island = same_island || (start_island >= 0 && q.IslandAt(g) == start_island);
    }
    if (!goal_navigable) {
      Note(e->episode_id, &out->goal_not_navigable, &out->goal_not_navigable_ids);
    }
    if (!same_island) Note(e->episode_id, &out->different_islands, &out->different_islands_ids);
    if (!e->geodesic_distance) continue;
    ++out->checked;
    const double d = q.Geodesic(e->start_position, goals).distance_m;
    if (!std::isfinite(d)) ++out->no_path;
    if (std::abs(d - *e->geodesic_distance) <= out->tolerance_m) {
      ++out->within;
    } else {
      mismatches->push_back({e->episode_id, e->scene_id, *e->geodesic_distance, d});
    }
  }
}

}  // namespace

std::string GeodesicCheck::Headline() const {
  if (with_distance == 0) {
    return "split " + split + ": no episode carries info.geodesic_distance: nothing to check";
  }
  if (checked == 0) {
    return "split " + split + ": info.geodesic_distance not checked: the " +
           std::to_string(episodes_not_checked) + " episodes' " +
           std::to_string(scenes_without_navmesh.size()) +
           " scenes have no navmesh yet (ingest them, then agnav dataset check)";
  }
  std::string s = "split " + split + ": " + std::to_string(within) + "/" + std::to_string(checked) +
                  " episodes within " + Format("%g", tolerance_m * 100) +
                  " cm of info.geodesic_distance (" + query + " queries on the scenes' navmeshes)";
  if (episodes_not_checked > 0) {
    s += "; " + std::to_string(episodes_not_checked) + " not checked (" +
         std::to_string(scenes_without_navmesh.size()) + " scenes without a navmesh)";
  }
  return s;
}

std::vector<std::string> GeodesicCheck::Lines() const {
  std::vector<std::string> lines = {Headline()};
  if (checked > 0 && within < checked) {
    lines.push_back("  " + std::to_string(checked - within) +
                    " differ (the navmesh is not the one the episodes were made on?); the "
                    "largest:");
    for (const GeodesicMismatch& m : worst) {
      lines.push_back(
          "    episode " + std::to_string(m.episode_id) + " (" + m.scene_id + "): file " +
          Format("%.4f", m.file_m) + " m, agnav " +
          (std::isfinite(m.agnav_m) ? Format("%.4f", m.agnav_m) + " m" : std::string("no path")));
    }
  }
  auto list = [&](const char* what, int64_t n, const std::vector<int64_t>& ids) {
    if (n > 0) lines.push_back("  " + std::to_string(n) + " " + what + ": " + Ids(ids, n));
  };
  list("starts not navigable", start_not_navigable, start_not_navigable_ids);
  list("with a goal not navigable", goal_not_navigable, goal_not_navigable_ids);
  list("with no goal on the start's island", different_islands, different_islands_ids);
  if (!scenes_without_navmesh.empty()) {
    std::string scenes;
    for (const auto& s : scenes_without_navmesh) scenes += (scenes.empty() ? "" : ", ") + s;
    lines.push_back("  not checked, no navmesh: " + scenes);
  }
  for (const auto& e : scene_errors) lines.push_back("  not checked, navmesh unreadable: " + e);
  return lines;
}

Json GeodesicCheck::ToJson() const {
  Json w = Json::array();
  for (const auto& m : worst) {
    w.push_back({{"episode_id", m.episode_id},
                 {"scene_id", m.scene_id},
                 {"file_m", m.file_m},
                 {"agnav_m", Metres(m.agnav_m)}});
  }
  return Json{{"split", split},
              {"query", query},
              {"tolerance_m", tolerance_m},
              {"episodes", episodes},
              {"with_distance", with_distance},
              {"checked", checked},
              {"within", within},
              {"no_path", no_path},
              {"worst", w},
              {"start_not_navigable", start_not_navigable},
              {"start_not_navigable_ids", start_not_navigable_ids},
              {"goal_not_navigable", goal_not_navigable},
              {"goal_not_navigable_ids", goal_not_navigable_ids},
              {"different_islands", different_islands},
              {"different_islands_ids", different_islands_ids},
              {"scenes_without_navmesh", scenes_without_navmesh},
              {"scene_errors", scene_errors},
              {"episodes_not_checked", episodes_not_checked},
              {"checked_at", checked_at},
              {"headline", Headline()}};
}

Result<GeodesicCheck> GeodesicCheck::FromJson(const Json& j, const std::string& origin) {
  GeodesicCheck c;
  try {
    c.split = j.at("split").get<std::string>();
    c.query = j.at("query").get<std::string>();
    c.tolerance_m = j.at("tolerance_m").get<double>();
    c.episodes = j.at("episodes").get<int64_t>();
    c.with_distance = j.at("with_distance").get<int64_t>();
    c.checked = j.at("checked").get<int64_t>();
    c.within = j.at("within").get<int64_t>();
    c.no_path = j.at("no_path").get<int64_t>();
    for (const Json& m : j.at("worst")) {
      const Json& a = m.at("agnav_m");
      c.worst.push_back({m.at("episode_id").get<int64_t>(), m.at("scene_id").get<std::string>(),
                         m.at("file_m").get<double>(),
                         a.is_null() ? std::numeric_limits<double>::infinity() : a.get<double>()});
    }
    c.start_not_navigable = j.at("start_not_navigable").get<int64_t>();
    c.start_not_navigable_ids = j.at("start_not_navigable_ids").get<std::vector<int64_t>>();
    c.goal_not_navigable = j.at("goal_not_navigable").get<int64_t>();
    c.goal_not_navigable_ids = j.at("goal_not_navigable_ids").get<std::vector<int64_t>>();
    c.different_islands = j.at("different_islands").get<int64_t>();
    c.different_islands_ids = j.at("different_islands_ids").get<std::vector<int64_t>>();
    c.scenes_without_navmesh = j.at("scenes_without_navmesh").get<std::vector<std::string>>();
    c.scene_errors = j.at("scene_errors").get<std::vector<std::string>>();
    c.episodes_not_checked = j.at("episodes_not_checked").get<int64_t>();
    c.checked_at = j.at("checked_at").get<std::string>();
  } catch (const Json::exception& e) {
    return Status::Corruption(origin + ": the split's geodesic check is damaged: " + e.what());
  }
  return c;
}

Result<GeodesicCheck> CheckGeodesics(store::Dataset* dataset, const std::string& split,
                                     const std::vector<store::Episode>& episodes) {
  GeodesicCheck out;
  out.split = split;
  out.episodes = static_cast<int64_t>(episodes.size());
  std::map<std::string, std::vector<const store::Episode*>> by_scene;
  for (const store::Episode& e : episodes) {
    by_scene[e.scene_id].push_back(&e);
    if (e.geodesic_distance) ++out.with_distance;
  }
  std::vector<GeodesicMismatch> mismatches;
  for (const auto& [scene, eps] : by_scene) {
    ASSIGN_OR_RETURN(std::optional<store::SceneRecord> rec, dataset->FindScene(scene));
    Result<std::unique_ptr<nav::NavMesh>> mesh = std::unique_ptr<nav::NavMesh>();
    if (rec) mesh = nav::ReadPackNavMesh(dataset->PackPath(scene));
    Result<std::unique_ptr<nav::NavQuery>> q = Status::NotFound("no navmesh");
    if (mesh.ok() && *mesh) q = nav::NavQuery::Create(**mesh);
    if (!q.ok()) {
      if (mesh.ok() && !*mesh) {
        out.scenes_without_navmesh.push_back(scene);
      } else {
        out.scene_errors.push_back(scene + ": " +
                                   (mesh.ok() ? q.status() : mesh.status()).message());
      }
      out.episodes_not_checked += static_cast<int64_t>(eps.size());
      continue;
    }
    CheckScene(**q, eps, &out, &mismatches);
  }
  // The largest differences first (no path first of all), then by id.
  const size_t listed = std::min(mismatches.size(), GeodesicCheck::kMaxListed);
  std::partial_sort(mismatches.begin(), mismatches.begin() + listed, mismatches.end(),
                    [](const GeodesicMismatch& a, const GeodesicMismatch& b) {
                      const double da = std::abs(a.agnav_m - a.file_m),
                                   db = std::abs(b.agnav_m - b.file_m);
                      if (da != db) return da > db;
                      return a.episode_id < b.episode_id;
                    });
  mismatches.resize(listed);
  out.worst = std::move(mismatches);
  out.checked_at = UtcNowIso8601();
  // The episodes are stored already; a check that cannot be stored is
  // said, not a failure of the ingest.
  if (Status stored = dataset->PutSplitCheck(split, out.ToJson().dump()); !stored.ok()) {
    log::Warn("split {}: the geodesic check was not stored: {}", split, stored.message());
  }
  return out;
}

}  // namespace agnav::ingest
