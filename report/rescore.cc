#include "report/rescore.h"

#include <cmath>
#include <filesystem>
#include <limits>

#include "base/log.h"

namespace agnav::report {

Trajectory TrajectoryOf(const Json& info, const std::vector<store::StepRecord>& steps,
                        bool called_stop, int actions) {
  Trajectory t;
  t.start_distance_m = info.value("start_distance_m", 0.0);
  t.path.push_back({info.value("start", Vec3(Vec3::Zero())), t.start_distance_m, false, 0});
  int move = 0;
  for (const auto& s : steps) {
    if (!s.path.empty()) ++move;
    for (const Json& p : s.path) {
      t.path.push_back({{p[0].get<double>(), p[1].get<double>(), p[2].get<double>()},
                        p[3].is_number() ? p[3].get<double>() : INFINITY,
                        p[4].get<bool>(),
                        move});
    }
  }
  t.called_stop = called_stop;
  t.steps_taken = actions;
  if (info.contains("reference")) {
    for (const Json& p : info["reference"]) t.reference.push_back(p.get<Vec3>());
  }
  return t;
}

std::string RunStorePath(const std::string& run_dir) {
  return std::filesystem::is_directory(run_dir) ? run_dir + "/run.sqlite" : run_dir;
}

ShardState ShardStateOf(const std::string& run_dir) {
  ShardState s;
  if (!std::filesystem::is_directory(run_dir)) return s;
  std::error_code ec;
  const auto merged = std::filesystem::last_write_time(run_dir + "/run.sqlite", ec);
  const bool have_merged = !ec;
  for (const auto& e : std::filesystem::directory_iterator(run_dir, ec)) {
    const std::string name = e.path().filename().string();
    const auto ends = [&](const std::string& suffix) {
      return name.size() > suffix.size() &&
             name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
    };
    if (name.rfind("shard-", 0) != 0 || !(ends(".sqlite") || ends(".sqlite-wal"))) continue;
    s.shards = true;
    std::error_code e2;
    const auto t = std::filesystem::last_write_time(e.path(), e2);
    if (have_merged && !e2 && t > merged) s.changed_since_merge = true;
  }
  return s;
}

Result<std::unique_ptr<store::RunStore>> OpenRun(const std::string& run_dir) {
  const std::string path = RunStorePath(run_dir);
  // A sharded run is read once merged (jobs/merge.h); say so rather than "no run store".
  const ShardState state = ShardStateOf(run_dir);
  const bool shards = state.shards, newer = state.changed_since_merge;
  if (!std::filesystem::exists(path)) {
    if (shards) {
      return Status::NotFound(run_dir + ": a sharded run not merged yet: agnav merge " + run_dir);
    }
    return Status::NotFound(path + ": no run store (is " + run_dir + " a run directory?)");
  }
  if (newer) {
    log::Warn("{}: shard files changed after the last merge; agnav merge {} brings them in",
              run_dir, run_dir);
  }
  return store::RunStore::OpenReadOnly(path);
}

Json StoredMetricsConfig(const Json& run_config) {
  Json m = run_config.value("metrics", Json::object());
  if (m.is_object() && !m.contains("dtw")) m["dtw"] = "exact";
  return m;
}

Result<ScoreOptions> StoredScoreOptions(const Json& run_config, const std::string& origin) {
  const Json m = StoredMetricsConfig(run_config);
  ConfigReader reader(m, origin, "metrics");
  return ScoreOptions::FromConfig(&reader);
}

Json RescoredRun::ToJson() const {
  return Json{{"options", options.ToJson()},
              {"episodes", episodes},
              {"aggregate", aggregate},
              {"not_done", not_done}};
}

Result<RescoredRun> Rescore(const std::string& run_sqlite, const ScoreOptions& options) {
  RETURN_IF_ERROR(options.Validate());
  ASSIGN_OR_RETURN(auto store, OpenRun(run_sqlite));
  ASSIGN_OR_RETURN(std::vector<store::RunEpisode> episodes, store->Episodes());
  // Imported trajectories carry no collision flags (review/import.h).
  ASSIGN_OR_RETURN(Json config, store->Config());
  const bool imported = config.value("source", "") == "import";
  RescoredRun out;
  out.options = options;
  std::vector<EpisodeMetrics> scored;
  for (const store::RunEpisode& e : episodes) {
    if (e.status != store::kEpisodeDone) {
      out.not_done.push_back(e.episode_id);
      continue;
    }
    ASSIGN_OR_RETURN(std::vector<store::StepRecord> steps, store->LoadSteps(e.episode_id));
    const Json& stored = e.metrics.is_object() ? e.metrics : Json::object();
    // Runs written before "actions" and "called_stop" were stored: the
    // vlnce steps_taken and the end reason say the same.
    const int actions = static_cast<int>(stored.value("actions", stored.value("steps_taken", 0.0)));
    const bool called_stop = stored.value("called_stop", e.end_reason == "stop");
    EpisodeMetrics m = Score(TrajectoryOf(e.info, steps, called_stop, actions), options);
    if (imported) m.collisions = std::numeric_limits<double>::quiet_NaN();
    Json j = m.ToJson();
    if (imported) j["collisions"] = nullptr;  // unknown, as the import said
    out.episodes[std::to_string(e.episode_id)] = j;
    scored.push_back(m);
  }
  out.aggregate = Aggregate(scored);
  return out;
}

}  // namespace agnav::report
