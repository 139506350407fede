#include "jobs/run.h"

#include <cstdio>
#include <filesystem>
#include <map>

#include "base/file.h"
#include "base/log.h"
#include "base/progress.h"
#include "base/sha256.h"
#include "jobs/shard.h"
#include "report/metrics.h"
#include "report/rescore.h"
#include "store/run_store.h"

namespace agnav::jobs {

Json RunConfig::ToJson() const {
  Json h = harness.ToJson();
  return Json{{"dataset", dataset},
              {"split", split},
              {"episodes", episodes.empty() ? Json("all") : Json(episodes)},
              {"run_dir", run_dir},
              {"sim", h["sim"]},
              {"harness", h["harness"]},
              {"render", render.ToJson()},
              {"policy", policy.ToJson()},
              {"metrics", score.ToJson()}};
}

Result<RunConfig> RunConfig::FromJson(const Json& root, const std::string& origin) {
  RunConfig c;
  c.origin = origin;
  ConfigReader r(root, origin);
  RETURN_IF_ERROR(r.Get("dataset", &c.dataset));
  RETURN_IF_ERROR(r.Get("split", &c.split));
  RETURN_IF_ERROR(r.Get("run_dir", &c.run_dir));
  // 'all' or a list of episode ids.
  if (r.Has("episodes") && root["episodes"].is_string()) {
    std::string all;
    RETURN_IF_ERROR(r.Get("episodes", &all));
    if (all != "all") {
      return Status::InvalidArgument(origin + ": key 'episodes' must be 'all' or a list of ids");
    }
  } else {
    RETURN_IF_ERROR(r.Get("episodes", &c.episodes));
  }
  if (c.dataset.empty()) return Status::InvalidArgument(origin + ": key 'dataset' is required");
  if (c.run_dir.empty()) return Status::InvalidArgument(origin + ": key 'run_dir' is required");
  ASSIGN_OR_RETURN(ConfigReader sim, r.Child("sim"));
  ASSIGN_OR_RETURN(ConfigReader harness, r.Child("harness"));
  ASSIGN_OR_RETURN(c.harness, agent::HarnessConfig::FromConfig(&sim, &harness));
  RETURN_IF_ERROR(sim.Finish());
  RETURN_IF_ERROR(harness.Finish());
  ASSIGN_OR_RETURN(ConfigReader render, r.Child("render"));
  ASSIGN_OR_RETURN(c.render, render::RenderOptions::FromConfig(&render));
  RETURN_IF_ERROR(render.Finish());
  ASSIGN_OR_RETURN(ConfigReader policy, r.Child("policy"));
  ASSIGN_OR_RETURN(c.policy, PolicyConfig::FromConfig(&policy));
  RETURN_IF_ERROR(policy.Finish());
  ASSIGN_OR_RETURN(ConfigReader jobs, r.Child("jobs"));
  RETURN_IF_ERROR(jobs.Get("shards", &c.shards));
  RETURN_IF_ERROR(jobs.Finish());
  if (c.shards < 0 || c.shards > 100000) {
    return Status::InvalidArgument(origin + ": jobs.shards must be in [0, 100000]");
  }
  ASSIGN_OR_RETURN(ConfigReader cache, r.Child("cache"));
  RETURN_IF_ERROR(cache.Get("path", &c.cache_path));
  RETURN_IF_ERROR(cache.Get("mode", &c.cache_mode));
  RETURN_IF_ERROR(cache.Finish());
  RETURN_IF_ERROR(cache.InContext(agent::ParseCacheMode(c.cache_mode).status()));
  ASSIGN_OR_RETURN(ConfigReader metrics, r.Child("metrics"));
  ASSIGN_OR_RETURN(c.score, report::ScoreOptions::FromConfig(&metrics));
  RETURN_IF_ERROR(metrics.Finish());
  RETURN_IF_ERROR(r.Finish());
  return c;
}

RunConfig DemoRunConfig(const std::string& dataset, const std::string& split,
                        const std::string& run_dir, const std::string& policy) {
  RunConfig c;
  c.origin = "agnav demo";
  c.dataset = dataset;
  c.split = split;
  c.run_dir = run_dir;
  c.policy.type = policy;
  c.policy.seed = 1;
  return c;
}

Result<RunConfig> LoadRunConfig(const std::string& path, const std::vector<std::string>& sets) {
  ASSIGN_OR_RETURN(Json root, LoadConfigFile(path));
  for (const auto& s : sets) RETURN_IF_ERROR(ApplyOverride(&root, s).WithContext(path));
  return RunConfig::FromJson(root, path);
}

Json PolicyConfig::ToJson() const {
  if (type == "openai") {
    Json j = openai.ToJson();
    j["type"] = type;
    return j;
  }
  if (type == "random")
    return Json{{"type", type}, {"seed", seed}, {"stop_probability", stop_probability}};
  return Json{{"type", type}, {"oracle_stop_m", oracle_stop_m}};
}

Result<PolicyConfig> PolicyConfig::FromConfig(ConfigReader* r) {
  PolicyConfig p;
  RETURN_IF_ERROR(r->Get("type", &p.type));
  if (p.type == "random") {
    int64_t seed = 0;
    RETURN_IF_ERROR(r->Get("seed", &seed));
    p.seed = static_cast<uint64_t>(seed);
    RETURN_IF_ERROR(r->Get("stop_probability", &p.stop_probability));
  } else if (p.type == "oracle") {
    RETURN_IF_ERROR(r->Get("oracle_stop_m", &p.oracle_stop_m));
  } else if (p.type == "openai") {
    ASSIGN_OR_RETURN(p.openai, agent::OpenAiOptions::FromConfig(r));
  } else {
    return Status::InvalidArgument(r->origin() + ": " + r->KeyPath("type") +
                                   " must be oracle, random or openai, not '" + p.type + "'");
  }
  return p;
}

Result<std::unique_ptr<agent::Policy>> PolicyConfig::Make(
    const agent::ToolConfig& tools, const agent::OpenAiHooks& hooks,
    std::shared_ptr<store::ResponseCache> cache, agent::CacheMode mode) const {
  if (type == "random") return agent::NewRandomPolicy(seed, stop_probability);
  if (type == "openai") {
    std::unique_ptr<agent::Policy> inner;
    if (mode != agent::CacheMode::kReplay) {
      ASSIGN_OR_RETURN(inner, agent::NewOpenAiPolicy(openai, hooks));
    }
    if (mode == agent::CacheMode::kOff) return inner;
    return agent::NewCachedPolicy(std::move(inner), openai, std::move(cache), mode);
  }
  agent::OracleOptions o;
  o.stop_m = oracle_stop_m;
  o.tools = tools;
  return agent::NewOraclePolicy(o);
}

Json RunSummary::ToJson() const {
  return Json{{"run_dir", run_dir},
              {"shard", shard},
              {"episodes", episodes},
              {"done", done},
              {"failed", failed},
              {"skipped", skipped},
              {"decision_steps", decision_steps},
              {"requests", requests},
              {"attempts", attempts},
              {"cache_hits", cache_hits},
              {"prompt_tokens", prompt_tokens},
              {"completion_tokens", completion_tokens},
              {"cost_usd", cost_usd},
              {"aggregate", aggregate}};
}

namespace {

// Adds a committed step's policy calls to the summary.
void CountCalls(const store::StepRecord& s, RunSummary* out) {
  for (const Json& call : s.vlm_calls) {
    if (call.value("cached", false)) {
      ++out->cache_hits;
      continue;
    }
    const Json& usage = call.value("usage", Json::object());
    if (usage.empty()) continue;  // scripted policies send nothing
    ++out->requests;
    out->attempts += call.value("attempts", 1);
    out->prompt_tokens += usage.value("prompt_tokens", 0);
    out->completion_tokens += usage.value("completion_tokens", 0);
    out->cost_usd += usage.value("cost_usd", 0.0);
  }
}

}  // namespace

namespace {

// "steps 514 (+3), 1.23M tokens, 210 cached, $3.41, 2 failed" for the progress line.
std::string ProgressDetail(const RunSummary& s, size_t episode_steps) {
  char buf[160];
  const double tokens = static_cast<double>(s.prompt_tokens + s.completion_tokens);
  const char* unit = tokens >= 1e6 ? "M" : (tokens >= 1e3 ? "k" : "");
  const double scaled = tokens >= 1e6 ? tokens / 1e6 : (tokens >= 1e3 ? tokens / 1e3 : tokens);
  std::snprintf(buf, sizeof(buf), "steps %d (+%zu), %.*f%s tokens, %lld cached, $%.2f",
                s.decision_steps, episode_steps, unit[0] ? 2 : 0, scaled, unit,
                static_cast<long long>(s.cache_hits), s.cost_usd);
  std::string out = buf;
  if (s.failed > 0) out += ", " + std::to_string(s.failed) + " failed";
  return out;
}

}  // namespace

Result<RunSummary> Run(const RunConfig& c, bool show_progress, const agent::OpenAiHooks& hooks) {
  RunSummary summary;
  summary.run_dir = c.run_dir;
  ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(c.dataset, /*create=*/false));
  ASSIGN_OR_RETURN(std::vector<store::Episode> all, dataset->LoadEpisodes(c.split));
  std::vector<store::Episode> episodes;
  if (c.episodes.empty()) {
    episodes = all;
  } else {
    std::map<int64_t, const store::Episode*> by_id;
    for (const auto& e : all) by_id[e.episode_id] = &e;
    for (int64_t id : c.episodes) {
      auto it = by_id.find(id);
      if (it == by_id.end()) {
        return Status::InvalidArgument(c.origin + ": episode " + std::to_string(id) +
                                       " is not in split " + c.split);
      }
      episodes.push_back(*it->second);
    }
  }
  if (episodes.empty())
    return Status::InvalidArgument(c.origin + ": no episodes in split " + c.split);
  // This process's shard of them (jobs/shard.h): its own run store file.
  ASSIGN_OR_RETURN(Shard shard,
                   ResolveShard(c.shard, c.shards, [](const char* v) { return std::getenv(v); }));
  if (shard.count > 1) {
    std::vector<store::RunEpisode> manifest(episodes.size());
    for (size_t i = 0; i < episodes.size(); ++i) {
      manifest[i] = {episodes[i].episode_id, episodes[i].scene_id};
    }
    const std::vector<int> assigned = AssignShards(manifest, shard.count);
    std::vector<store::Episode> mine;
    for (size_t i = 0; i < episodes.size(); ++i) {
      if (assigned[i] == shard.index) mine.push_back(std::move(episodes[i]));
    }
    episodes = std::move(mine);
    log::Info("shard {}/{} (from {}): {} episodes", shard.index, shard.count, shard.source,
              episodes.size());
  }
  summary.shard = std::to_string(shard.index) + "/" + std::to_string(shard.count);
  // One rate limiter for all episodes; a policy that cannot be made (a
  // missing API key) stops the run before anything is written.
  agent::OpenAiHooks shared = hooks;
  if (!shared.limiter && c.policy.type == "openai") {
    shared.limiter = std::make_shared<agent::RateLimiter>(
        c.policy.openai.requests_per_minute, c.policy.openai.tokens_per_minute, shared.sleep);
  }
  ASSIGN_OR_RETURN(agent::CacheMode mode, agent::ParseCacheMode(c.cache_mode));
  std::shared_ptr<store::ResponseCache> cache;
  RETURN_IF_ERROR(MakeDirs(c.run_dir));
  if (c.policy.type == "openai" && mode != agent::CacheMode::kOff) {
    std::string path = c.cache_path.empty() ? c.run_dir + "/responses.sqlite" : c.cache_path;
    if (mode == agent::CacheMode::kReplay && !FileExists(path)) {
      return Status::NotFound(c.origin + ": cache.mode is replay but " + path + " does not exist");
    }
    ASSIGN_OR_RETURN(cache, store::ResponseCache::Open(path, /*create=*/true));
  }
  RETURN_IF_ERROR(c.policy.Make(c.harness.tools, shared, cache, mode).status());
  const std::string store_path = c.run_dir + "/" + shard.StoreFileName();
  if (c.force_new && FileExists(store_path)) {
    log::Warn("{}: --force-new: discarding the run store (the response cache is kept)", store_path);
    for (const char* suffix : {"", "-wal", "-shm"}) {
      std::error_code ec;
      std::filesystem::remove(store_path + suffix, ec);
      if (ec) return Status::IoError(store_path + suffix + ": cannot remove: " + ec.message());
    }
  }
  ASSIGN_OR_RETURN(auto store, store::RunStore::Open(store_path, true));
  const Json config = c.ToJson();
  std::vector<store::RunEpisode> manifest;
  for (const auto& e : episodes) {
    store::RunEpisode r;
    r.episode_id = e.episode_id;
    r.scene_id = e.scene_id;
    r.info = {{"instruction", e.instruction_text}};
    manifest.push_back(r);
  }
  RETURN_IF_ERROR(store->Initialise(config, Sha256Hex(std::string_view(config.dump())), manifest));
  ASSIGN_OR_RETURN(std::vector<store::RunEpisode> state, store->Episodes());
  std::map<int64_t, store::RunEpisode> status;
  for (auto& s : state) status[s.episode_id] = s;

  summary.episodes = static_cast<int>(episodes.size());
  Progress::Options po;
  po.enabled = show_progress;
  Progress progress("episodes", episodes.size(), po);
  std::unique_ptr<sim::SceneSession> session;
  std::unique_ptr<render::Renderer> renderer;
  std::unique_ptr<nav::NavQuery> query;
  for (const store::Episode& ep : episodes) {
    store::RunEpisode& rec = status[ep.episode_id];
    if (rec.status == store::kEpisodeDone) {
      ++summary.skipped;
      ++summary.done;
      progress.AddSkipped();
      continue;
    }
    if (!session || session->scene_id() != ep.scene_id) {
      query.reset();
      renderer.reset();
      session.reset();
      ASSIGN_OR_RETURN(session, sim::SceneSession::Open(dataset.get(), ep.scene_id));
      renderer = std::make_unique<render::Renderer>(session->render_scene(), c.render);
      ASSIGN_OR_RETURN(query, session->NewQuery());
    }
    // What re-scoring needs: the snapped start, d0 and the reference path.
    nav::Snap start = query->SnapPoint(ep.start_position);
    std::vector<Vec3> goals;
    for (const auto& g : ep.goals) goals.push_back(g.position);
    nav::GeodesicPath d0 = query->Geodesic(ep.start_position, goals);
    rec.info["start"] = start.found ? start.point : ep.start_position;
    rec.info["start_distance_m"] = d0.reachable ? d0.distance_m : ep.geodesic_distance.value_or(0);
    rec.info["reference"] = ep.has_gt ? ep.gt_locations : ep.reference_path;
    RETURN_IF_ERROR(store->BeginEpisode(ep.episode_id, rec.info));
    ASSIGN_OR_RETURN(std::unique_ptr<agent::Policy> policy,
                     c.policy.Make(c.harness.tools, shared, cache, mode));
    std::vector<store::StepRecord> steps;
    auto result = agent::RunEpisode(*session, *query, ep, c.harness, policy.get(), renderer.get(),
                                    [&](const store::StepRecord& s) {
                                      steps.push_back(s);
                                      CountCalls(s, &summary);
                                      RETURN_IF_ERROR(store->CommitStep(s));
                                      progress.SetDetail(ProgressDetail(summary, steps.size()));
                                      progress.Refresh();
                                      return Status::Ok();
                                    });
    if (!result.ok() && result.status().code() == Status::Code::kResourceExhausted) {
      return result.status();  // quota: stop now; the episode restarts on the next start
    }
    if (!result.ok()) {
      rec.status = store::kEpisodeFailed;
      rec.end_reason = "error";
      rec.error = result.status().message();
      rec.metrics = nullptr;
      log::Error("{}", rec.error);
      ++summary.failed;
    } else {
      report::Trajectory t =
          report::TrajectoryOf(rec.info, steps, result->called_stop, result->actions);
      report::EpisodeMetrics m = report::Score(t, c.score);
      rec.status = store::kEpisodeDone;
      rec.end_reason = result->end_reason;
      rec.metrics = m.ToJson();
      // The trajectory's own facts, so re-scoring under another protocol needs nothing else.
      rec.metrics["actions"] = result->actions;
      rec.metrics["called_stop"] = result->called_stop;
      rec.metrics["decision_steps"] = result->decision_steps;
      rec.metrics["counters"] = result->counters;
      summary.decision_steps += result->decision_steps;
      ++summary.done;
    }
    RETURN_IF_ERROR(store->FinishEpisode(rec));
    progress.Add();
  }
  progress.Finish();
  // The aggregate covers every done episode, including those of earlier runs.
  ASSIGN_OR_RETURN(state, store->Episodes());
  std::vector<report::EpisodeMetrics> done;
  for (const auto& e : state) {
    if (e.status != store::kEpisodeDone || e.metrics.is_null()) continue;
    done.push_back(report::EpisodeMetrics::FromJson(e.metrics));
  }
  summary.aggregate = report::Aggregate(done);
  return summary;
}

}  // namespace agnav::jobs
