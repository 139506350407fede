#include "review/import.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <map>

#include "base/file.h"
#include "base/sha256.h"
#include "report/rescore.h"
#include "sim/episode_facts.h"
#include "sim/scene_session.h"
#include "store/dataset.h"
#include "store/run_store.h"

namespace agnav::review {

namespace {

// One episode of the file, validated.
struct Item {
  const store::Episode* episode;
  std::vector<Vec3> positions;
  std::vector<double> headings;
  bool stop = false;
};

// One episode scored on its scene's navmesh, as it will be stored.
struct Scored {
  std::string scene_id;
  Json info;
  std::vector<store::StepRecord> steps;  // one per state after the start
  int actions = 0;
  bool stop = false;
  report::EpisodeMetrics metrics;
  Json metrics_json;  // collisions: null (the format has no collision flags)
};

// Every episode of the file against the split, before touching a navmesh
// or a run directory.
Result<std::vector<Item>> ParseItems(const Json& doc, const ImportOptions& o,
                                     const std::map<int64_t, const store::Episode*>& by_id) {
  std::vector<Item> items;
  for (const auto& [key, states] : doc.items()) {
    const std::string where = o.file + ": episode " + key;
    char* end = nullptr;
    const long long id = std::strtoll(key.c_str(), &end, 10);
    if (end == key.c_str() || *end != '\0') return Status::InvalidArgument(where + ": not an id");
    auto it = by_id.find(id);
    if (it == by_id.end()) {
      return Status::NotFound(where + ": not in split '" + o.split + "' of " + o.dataset);
    }
    if (!states.is_array() || states.empty()) {
      return Status::InvalidArgument(where + ": needs a non-empty list of states");
    }
    Item item{it->second, {}, {}, false};
    for (size_t i = 0; i < states.size(); ++i) {
      const Json& s = states[i];
      const Json p = s.is_object() ? s.value("position", Json()) : Json();
      if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() ||
          !p[2].is_number()) {
        return Status::InvalidArgument(where + ": state " + std::to_string(i) +
                                       " has no position [x, y, z]");
      }
      item.positions.push_back({p[0].get<double>(), p[1].get<double>(), p[2].get<double>()});
      item.headings.push_back(s.value("heading", 0.0));
      item.stop = s.value("stop", false);
    }
    items.push_back(std::move(item));
  }
  return items;
}

// A step per state, so each action is its own move (the format does not
// group them) in this scoring and in any re-scoring of the run.
Scored ScoreItem(const Item& item, const nav::NavQuery& query, const ImportOptions& o) {
  const store::Episode& ep = *item.episode;
  std::vector<Vec3> goals;
  for (const auto& g : ep.goals) goals.push_back(g.position);
  Scored s;
  s.scene_id = ep.scene_id;
  s.info = sim::EpisodeFacts(ep, query, item.positions[0]);
  s.info["instruction"] = ep.instruction_text;
  s.info["imported_from"] = o.file;
  for (size_t i = 1; i < item.positions.size(); ++i) {
    store::StepRecord step;
    step.episode_id = ep.episode_id;
    step.step = static_cast<int>(i) - 1;
    step.pose_before = {{"position", item.positions[i - 1]}, {"yaw", item.headings[i - 1]}};
    step.pose_after = {{"position", item.positions[i]}, {"yaw", item.headings[i]}};
    const Vec3& p = item.positions[i];
    const nav::GeodesicPath g = query.Geodesic(p, goals);
    // No collision flags in the format: false here, collisions NaN below.
    step.path.push_back(
        {p[0], p[1], p[2], g.reachable ? g.distance_m : std::numeric_limits<double>::infinity(),
         false});
    step.actions = static_cast<int>(i);  // the running total, as runs store it
    s.steps.push_back(std::move(step));
  }
  s.actions = static_cast<int>(item.positions.size()) - 1;
  s.stop = item.stop;
  s.metrics = report::Score(report::TrajectoryOf(s.info, s.steps, s.stop, s.actions), o.score);
  s.metrics.collisions = std::numeric_limits<double>::quiet_NaN();
  s.metrics_json = s.metrics.ToJson();
  s.metrics_json["collisions"] = nullptr;  // unknown
  return s;
}

// The scored episodes as a run: its identity is the file's content and the scoring.
Status StoreAsRun(const std::map<int64_t, Scored>& scored, const std::string& file_text,
                  const ImportOptions& o) {
  std::error_code ec;
  std::filesystem::create_directories(o.run_dir, ec);
  if (ec) return Status::IoError(o.run_dir + ": cannot create: " + ec.message());
  ASSIGN_OR_RETURN(auto store, store::RunStore::Open(o.run_dir + "/run.sqlite", true));
  Json config = {{"source", "import"},
                 {"file", o.file},
                 {"file_sha256", Sha256Hex(std::string_view(file_text))},
                 {"dataset", o.dataset},
                 {"split", o.split},
                 {"run_dir", o.run_dir},
                 {"policy", {{"type", "imported"}}},
                 {"harness", Json::object()},
                 {"metrics", o.score.ToJson()}};
  std::vector<store::RunEpisode> manifest;
  for (const auto& [id, s] : scored) {
    store::RunEpisode r;
    r.episode_id = id;
    r.scene_id = s.scene_id;
    manifest.push_back(r);
  }
  RETURN_IF_ERROR(store->Initialise(config, Sha256Hex(std::string_view(config.dump())), manifest));
  for (const auto& [id, s] : scored) {
    RETURN_IF_ERROR(store->BeginEpisode(id, s.info));
    for (const store::StepRecord& step : s.steps) RETURN_IF_ERROR(store->CommitStep(step));
    store::RunEpisode r;
    r.episode_id = id;
    r.scene_id = s.scene_id;
    r.status = store::kEpisodeDone;
    r.end_reason = s.stop ? "stop" : "imported";
    r.info = s.info;
    r.metrics = s.metrics_json;
    r.metrics["actions"] = s.actions;
    r.metrics["called_stop"] = s.stop;
    RETURN_IF_ERROR(store->FinishEpisode(r));
  }
  return Status::Ok();
}

}  // namespace

Result<Json> ImportTrajectories(const ImportOptions& o) {
  RETURN_IF_ERROR(o.score.Validate());
  ASSIGN_OR_RETURN(std::string text, ReadGzipFile(o.file, /*allow_plain=*/true));
  Json doc = Json::parse(text, nullptr, false);
  if (!doc.is_object()) {
    return Status::InvalidArgument(o.file + ": not a JSON object of episode id -> states");
  }
  ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(o.dataset, false));
  ASSIGN_OR_RETURN(std::vector<store::Episode> all, dataset->LoadEpisodes(o.split));
  std::map<int64_t, const store::Episode*> by_id;
  for (const auto& e : all) by_id[e.episode_id] = &e;
  ASSIGN_OR_RETURN(std::vector<Item> items, ParseItems(doc, o, by_id));
  // Scene by scene: the distance of every state to the goals.
  std::map<std::string, std::vector<const Item*>> by_scene;
  for (const Item& item : items) by_scene[item.episode->scene_id].push_back(&item);
  sim::SceneSessionOptions so;
  so.render = false;
  std::map<int64_t, Scored> scored;
  for (const auto& [scene, list] : by_scene) {
    ASSIGN_OR_RETURN(auto session, sim::SceneSession::Open(dataset.get(), scene, so));
    ASSIGN_OR_RETURN(auto query, session->NewQuery());
    for (const Item* item : list) scored[item->episode->episode_id] = ScoreItem(*item, *query, o);
  }
  Json episodes = Json::object();
  std::vector<report::EpisodeMetrics> list;
  for (const auto& [id, s] : scored) {
    episodes[std::to_string(id)] = s.metrics_json;
    list.push_back(s.metrics);
  }
  Json out = {{"episodes", episodes}, {"aggregate", report::Aggregate(list)}};
  if (o.run_dir.empty()) return out;
  RETURN_IF_ERROR(StoreAsRun(scored, text, o));
  out["run_dir"] = o.run_dir;
  return out;
}

}  // namespace agnav::review
