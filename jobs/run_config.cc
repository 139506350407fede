// The run config (jobs/run.h RunConfig): its identity, its location, the
// keys of DESIGN.md section 8 read by the modules that own them, and the
// summary a run returns.
#include <filesystem>
#include <set>

#include "base/config.h"
#include "jobs/episode_sets.h"
#include "jobs/run.h"

namespace agnav::jobs {

Json RunConfig::ToJson() const {
  Json h = harness.ToJson();
  return Json{{"split", split},
              {"episodes", episodes.empty() ? Json("all") : Json(episodes)},
              {"sim", h["sim"]},
              {"harness", h["harness"]},
              {"render", render.ToJson()},
              {"policy", policy.ToJson()},
              {"metrics", score.ToJson()},
              {"nav", nav.ToJson()}};
}

Json RunConfig::LocationJson() const {
  Json j = {{"dataset", dataset}, {"run_dir", run_dir}};
  if (policy.type == agent::PolicyType::kOpenAi) j["policy"] = policy.openai.TransportJson();
  return j;
}

namespace {

// The `jobs` section (jobs/run.h RunConfig).
Status ReadJobs(const Json& root, ConfigReader* r, RunConfig* c) {
  ASSIGN_OR_RETURN(ConfigReader jobs, r->Child("jobs"));
  RETURN_IF_ERROR(jobs.Get("shards", &c->shards));
  if (jobs.Has("parallel") && root["jobs"]["parallel"].is_string()) {
    std::string text;
    RETURN_IF_ERROR(jobs.Get("parallel", &text));
    if (text != "auto" && text != "all") {
      return Status::InvalidArgument(c->origin +
                                     ": jobs.parallel must be an integer in [1, 1024], " +
                                     "auto or all, not '" + text + "'");
    }
    c->parallel = text == "auto" ? kAutoParallel : kAllParallel;
  } else {
    RETURN_IF_ERROR(jobs.Get("parallel", &c->parallel));
    if (c->parallel < 1 || c->parallel > 1024) {
      return Status::InvalidArgument(c->origin +
                                     ": jobs.parallel must be in [1, 1024], auto or all");
    }
  }
  RETURN_IF_ERROR(jobs.Get("max_parallel", &c->max_parallel));
  if (c->max_parallel < 1 || c->max_parallel > 1024) {
    return Status::InvalidArgument(c->origin + ": jobs.max_parallel must be in [1, 1024]");
  }
  RETURN_IF_ERROR(jobs.Get("max_attempts", &c->max_attempts));
  RETURN_IF_ERROR(jobs.Get("scene_cache_mb", &c->scene_cache_mb));
  RETURN_IF_ERROR(jobs.Get("store_dir", &c->store_dir));
  RETURN_IF_ERROR(jobs.Get("stop_grace_s", &c->stop_grace_s));
  RETURN_IF_ERROR(jobs.Finish());
  if (c->shards < 0 || c->shards > 100000) {
    return Status::InvalidArgument(c->origin + ": jobs.shards must be in [0, 100000]");
  }
  if (!(c->stop_grace_s >= 0 && c->stop_grace_s <= 3600)) {
    return Status::InvalidArgument(c->origin + ": jobs.stop_grace_s must be in [0, 3600]");
  }
  if (c->max_attempts < 1)
    return Status::InvalidArgument(c->origin + ": jobs.max_attempts must be >= 1");
  if (c->scene_cache_mb < 0) {
    return Status::InvalidArgument(c->origin + ": jobs.scene_cache_mb must be >= 0");
  }
  return Status::Ok();
}

}  // namespace

Result<RunConfig> RunConfig::FromJson(const Json& root, const std::string& origin,
                                      std::shared_ptr<const ConfigSources> sources) {
  RunConfig c;
  c.origin = origin;
  ConfigReader r(root, origin, "", sources);
  RETURN_IF_ERROR(r.Get("dataset", &c.dataset));
  RETURN_IF_ERROR(r.Get("split", &c.split));
  RETURN_IF_ERROR(r.Get("run_dir", &c.run_dir));
  // 'all', a list of episode ids, a built-in set or a file of ids (relative
  // to the config file that set it).
  if (r.Has("episodes") && root["episodes"].is_string()) {
    std::string value;
    RETURN_IF_ERROR(r.Get("episodes", &value));
    const std::string file =
        sources && sources->count("episodes") ? sources->at("episodes") : origin;
    const std::string dir =
        file == "--set" ? std::string() : std::filesystem::path(file).parent_path().string();
    ASSIGN_OR_RETURN(c.episodes, ResolveEpisodeSet(value, dir, file));
  } else {
    RETURN_IF_ERROR(r.Get("episodes", &c.episodes));
    // An explicit empty selection is not "all" (empty means all inside).
    if (r.Has("episodes") && root["episodes"].is_array() && c.episodes.empty()) {
      return Status::InvalidArgument(origin + ": key 'episodes' is an empty list: list episode " +
                                     "ids, or write 'all' for the whole split");
    }
    std::set<int64_t> unique(c.episodes.begin(), c.episodes.end());
    if (unique.size() != c.episodes.size()) {
      return Status::InvalidArgument(origin + ": key 'episodes' lists an episode twice");
    }
  }
  if (c.dataset.empty()) return Status::InvalidArgument(origin + ": key 'dataset' is required");
  if (c.run_dir.empty()) return Status::InvalidArgument(origin + ": key 'run_dir' is required");
  ASSIGN_OR_RETURN(ConfigReader sim_section, r.Child("sim"));
  ASSIGN_OR_RETURN(sim::SimOptions sim_options, sim::SimOptions::FromConfig(&sim_section));
  RETURN_IF_ERROR(sim_section.Finish());
  ASSIGN_OR_RETURN(ConfigReader harness, r.Child("harness"));
  ASSIGN_OR_RETURN(c.harness, agent::HarnessConfig::FromConfig(sim_options, &harness));
  RETURN_IF_ERROR(harness.Finish());
  ASSIGN_OR_RETURN(ConfigReader render, r.Child("render"));
  ASSIGN_OR_RETURN(c.render, render::RenderOptions::FromConfig(&render));
  RETURN_IF_ERROR(render.Finish());
  c.harness.depth_range_m = c.render.max_depth_m;  // what the prompts say of depth images
  ASSIGN_OR_RETURN(ConfigReader policy, r.Child("policy"));
  ASSIGN_OR_RETURN(c.policy, agent::PolicyConfig::FromConfig(&policy));
  RETURN_IF_ERROR(policy.Finish());
  RETURN_IF_ERROR(ReadJobs(root, &r, &c));
  ASSIGN_OR_RETURN(ConfigReader cache, r.Child("cache"));
  RETURN_IF_ERROR(cache.Get("path", &c.cache_path));
  RETURN_IF_ERROR(cache.GetEnum<vlm::CacheMode>("mode", vlm::kCacheModes, &c.cache_mode));
  RETURN_IF_ERROR(cache.Finish());
  ASSIGN_OR_RETURN(ConfigReader nav_section, r.Child("nav"));
  ASSIGN_OR_RETURN(c.nav, nav::NavQueryOptions::FromConfig(&nav_section));
  RETURN_IF_ERROR(nav_section.Finish());
  ASSIGN_OR_RETURN(ConfigReader metrics, r.Child("metrics"));
  ASSIGN_OR_RETURN(c.score, report::ScoreOptions::FromConfig(&metrics));
  RETURN_IF_ERROR(metrics.Finish());
  RETURN_IF_ERROR(r.Finish());
  return c;
}

Result<Json> LoadRunConfigJson(const std::string& path, const std::vector<std::string>& sets,
                               ConfigSources* sources) {
  ASSIGN_OR_RETURN(Json root, LoadConfigFile(path, sources));
  for (const auto& s : sets) {
    RETURN_IF_ERROR(ApplyOverride(&root, s).WithContext(path));
    if (sources != nullptr) (*sources)[s.substr(0, s.find('='))] = "--set";
  }
  return root;
}

Result<RunConfig> LoadRunConfig(const std::string& path, const std::vector<std::string>& sets) {
  auto sources = std::make_shared<ConfigSources>();
  ASSIGN_OR_RETURN(Json root, LoadRunConfigJson(path, sets, sources.get()));
  return RunConfig::FromJson(root, path, sources);
}

Json RunSummary::ToJson() const {
  Json f = Json::array();
  for (const auto& [id, error] : failures) f.push_back({{"episode_id", id}, {"error", error}});
  return Json{{"run_dir", run_dir},
              {"shard", shard},
              {"store", store},
              {"episodes", episodes},
              {"done", done},
              {"failed", failed},
              {"failed_final", failed_final},
              {"unfinished", unfinished},
              {"skipped", skipped},
              {"stopped_by", stopped_by},
              {"failures", f},
              {"decision_steps", decision_steps},
              {"requests", requests},
              {"attempts", attempts},
              {"cache_hits", cache_hits},
              {"prompt_tokens", prompt_tokens},
              {"completion_tokens", completion_tokens},
              {"cost_usd", cost_usd},
              {"truncated_answers", truncated_answers},
              {"batch_rounds", batch_rounds},
              {"batch_requests", batch_requests},
              {"batch_resumed", batch_resumed},
              {"batch_wait_s", batch_wait_s},
              {"aggregate", aggregate}};
}

}  // namespace agnav::jobs
