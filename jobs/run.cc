#include "jobs/run.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <thread>

#include "base/clock.h"
#include "base/file.h"
#include "base/log.h"
#include "base/progress.h"
#include "base/redact.h"
#include "base/sha256.h"
#include "base/stop_signal.h"
#include "base/thread_pool.h"
#include "base/utf8.h"
#include "jobs/episode_sets.h"
#include "jobs/run_lock.h"
#include "jobs/scene_cache.h"
#include "jobs/shard.h"
#include "report/metrics.h"
#include "report/rescore.h"
#include "sim/episode_facts.h"
#include "store/run_store.h"
#include "vlm/batch.h"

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
  ASSIGN_OR_RETURN(ConfigReader jobs, r.Child("jobs"));
  RETURN_IF_ERROR(jobs.Get("shards", &c.shards));
  if (jobs.Has("parallel") && root["jobs"]["parallel"].is_string()) {
    std::string text;
    RETURN_IF_ERROR(jobs.Get("parallel", &text));
    if (text != "auto" && text != "all") {
      return Status::InvalidArgument(origin + ": jobs.parallel must be an integer in [1, 1024], " +
                                     "auto or all, not '" + text + "'");
    }
    c.parallel = text == "auto" ? kAutoParallel : kAllParallel;
  } else {
    RETURN_IF_ERROR(jobs.Get("parallel", &c.parallel));
    if (c.parallel < 1 || c.parallel > 1024) {
      return Status::InvalidArgument(origin + ": jobs.parallel must be in [1, 1024], auto or all");
    }
  }
  RETURN_IF_ERROR(jobs.Get("max_parallel", &c.max_parallel));
  if (c.max_parallel < 1 || c.max_parallel > 1024) {
    return Status::InvalidArgument(origin + ": jobs.max_parallel must be in [1, 1024]");
  }
  RETURN_IF_ERROR(jobs.Get("max_attempts", &c.max_attempts));
  RETURN_IF_ERROR(jobs.Get("scene_cache_mb", &c.scene_cache_mb));
  RETURN_IF_ERROR(jobs.Get("store_dir", &c.store_dir));
  RETURN_IF_ERROR(jobs.Finish());
  if (c.shards < 0 || c.shards > 100000) {
    return Status::InvalidArgument(origin + ": jobs.shards must be in [0, 100000]");
  }
  if (c.max_attempts < 1)
    return Status::InvalidArgument(origin + ": jobs.max_attempts must be >= 1");
  if (c.scene_cache_mb < 0) {
    return Status::InvalidArgument(origin + ": jobs.scene_cache_mb must be >= 0");
  }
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

namespace {

// Adds a committed step's policy calls to the summary.
void CountCalls(const store::StepRecord& s, RunSummary* out) {
  for (const Json& call : s.vlm_calls) {
    if (call.value("cached", false)) {
      ++out->cache_hits;
      continue;
    }
    const Json& usage = call.value("usage", Json::object());
    if (!usage.is_object() || usage.empty()) continue;  // scripted policies send nothing
    if (usage.value("finish_reason", Json()) == "length") ++out->truncated_answers;
    ++out->requests;
    out->attempts += call.value("attempts", 1);
    out->prompt_tokens += usage.value("prompt_tokens", 0);
    out->completion_tokens += usage.value("completion_tokens", 0);
    out->cost_usd += usage.value("cost_usd", 0.0);
  }
}

// "steps 514, 3 in flight, 1.23M tokens, 210 cached, $3.41, 2 failed" for the progress line.
std::string ProgressDetail(const RunSummary& s, int in_flight) {
  char buf[192];
  const double tokens = static_cast<double>(s.prompt_tokens + s.completion_tokens);
  const char* unit = tokens >= 1e6 ? "M" : (tokens >= 1e3 ? "k" : "");
  const double scaled = tokens >= 1e6 ? tokens / 1e6 : (tokens >= 1e3 ? tokens / 1e3 : tokens);
  std::snprintf(buf, sizeof(buf), "steps %d, %d in flight, %.*f%s tokens, %lld cached, $%.2f",
                s.decision_steps, in_flight, unit[0] ? 2 : 0, scaled, unit,
                static_cast<long long>(s.cache_hits), s.cost_usd);
  std::string out = buf;
  if (s.failed > 0) out += ", " + std::to_string(s.failed) + " failed";
  return out;
}

// The episodes of the config, in the dataset's order; errors name the config.
Result<std::vector<store::Episode>> SelectEpisodes(const RunConfig& c, store::Dataset* dataset) {
  ASSIGN_OR_RETURN(std::vector<store::Episode> all, dataset->LoadEpisodes(c.split));
  std::vector<store::Episode> episodes;
  if (c.episodes.empty()) {
    episodes = std::move(all);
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
  if (episodes.empty()) {
    return Status::InvalidArgument(c.origin + ": no episodes in split " + c.split);
  }
  return episodes;
}

// The run's identity beyond its config: every shard of it stores the full
// manifest and the run id (SHA-256 of config hash and manifest), so `agnav
// merge` can check the shards belong together and recompute the assignment.
Status StoreIdentity(store::RunStore* store, const std::string& config_sha,
                     const std::vector<store::Episode>& manifest, const Shard& shard,
                     int max_attempts) {
  Json m = Json::array();
  for (const auto& e : manifest) m.push_back(Json::array({e.episode_id, e.scene_id}));
  const std::string manifest_text = m.dump();
  const std::string run_id = Sha256Hex(std::string_view(config_sha + "\n" + manifest_text));
  ASSIGN_OR_RETURN(auto info, store->RunInfo());
  if (info.count("merged_from")) {
    return Status::InvalidArgument(
        store->path() + ": a merge of the run's shards, not a store to run into; run the shards " +
        "(--shard i/n) and agnav merge again, or use another run_dir");
  }
  auto it = info.find("run_id");
  if (it != info.end() && it->second != run_id) {
    return Status::InvalidArgument(
        store->path() + ": holds run " + it->second.substr(0, 12) + ", but this config and the " +
        "dataset's episodes make run " + run_id.substr(0, 12) +
        " (the split's episodes changed); use another run_dir, or --force-new to start over");
  }
  if (it == info.end()) {
    RETURN_IF_ERROR(store->SetRunInfo("run_id", run_id));
    RETURN_IF_ERROR(store->SetRunInfo("manifest", manifest_text));
    RETURN_IF_ERROR(store->SetRunInfo("shard", shard.ToString()));
  }
  return store->SetRunInfo("max_attempts", std::to_string(max_attempts));
}

// The rate limiter of this process: the run's limits split over its
// shards (policy.limits_per: run), or the process's own.
std::shared_ptr<vlm::RateLimiter> ShardLimiter(const vlm::OpenAiOptions& o, const Shard& shard,
                                               const vlm::OpenAiHooks& hooks) {
  const double share = o.limits_per == vlm::LimitsPer::kRun ? 1.0 / shard.count : 1.0;
  if (share < 1 && (o.requests_per_minute > 0 || o.tokens_per_minute > 0)) {
    log::Info(
        "shard {}: {:g} requests and {:g} tokens a minute, 1/{} of the run's limits "
        "(policy.limits_per: run)",
        shard.ToString(), o.requests_per_minute * share, o.tokens_per_minute * share, shard.count);
  }
  return std::make_shared<vlm::RateLimiter>(o.requests_per_minute * share,
                                            o.tokens_per_minute * share, hooks.sleep, hooks.clock);
}

Status RemoveStore(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm"}) {
    std::error_code ec;
    std::filesystem::remove(path + suffix, ec);
    if (ec) return Status::IoError(path + suffix + ": cannot remove: " + ec.message());
  }
  return Status::Ok();
}

// Opens the run store. One that holds no results yet (no committed step, no
// finished episode: its first request was refused, say, and the user fixed
// the config) takes a changed config instead of refusing it: nothing of the
// old config is lost.
Result<std::unique_ptr<store::RunStore>> OpenStore(const std::string& path,
                                                   const std::string& config_sha) {
  ASSIGN_OR_RETURN(auto store, store::RunStore::Open(path, true));
  ASSIGN_OR_RETURN(auto info, store->RunInfo());
  auto sha = info.find("config_sha256");
  if (sha == info.end() || sha->second == config_sha || info.count("merged_from")) return store;
  ASSIGN_OR_RETURN(bool results, store->HasResults());
  if (results) return store;  // Initialise names what differs
  log::Info("{}: holds no results yet; it starts over with the changed config", path);
  store.reset();
  RETURN_IF_ERROR(RemoveStore(path));
  return store::RunStore::Open(path, true);
}

// Writes the answers the cache kept in memory (a busy shared cache, an I/O
// error), trying for a while before giving up with an error that says so.
Status FlushCache(store::ResponseCache* cache) {
  Status s;
  for (int attempt = 0; attempt < 10; ++attempt) {
    s = cache->Flush();
    if (s.ok()) return s;
    std::this_thread::sleep_for(std::chrono::seconds(1));
  }
  return s.WithContext(cache->path() + ": could not write the cache; the answers named are lost " +
                       "when this process ends, and a resume asks for them again");
}

// The files a process of the config writes for `shard`.
void PlanFiles(const RunConfig& c, const Shard& shard, RunPlan* plan) {
  const std::string dir = c.store_dir.empty() ? c.run_dir : c.store_dir;
  plan->run_dir = c.run_dir;
  plan->shard = shard;
  plan->store = dir + "/" + shard.StoreFileName();
  const bool cached =
      c.policy.type == agent::PolicyType::kOpenAi && c.cache_mode != vlm::CacheMode::kOff;
  plan->cache =
      !cached ? "" : (c.cache_path.empty() ? dir + "/" + shard.CacheFileName() : c.cache_path);
}

}  // namespace

Json RunPlan::ToJson() const {
  return Json{{"run_dir", run_dir},
              {"shard", shard.ToString()},
              {"shard_source", shard.source},
              {"store", store},
              {"cache", cache},
              {"manifest_episodes", manifest_episodes},
              {"shard_episodes", shard_episodes}};
}

namespace {

// The config's episodes and this process's shard of them (jobs/shard.h).
struct Selection {
  std::unique_ptr<store::Dataset> dataset;
  std::vector<store::Episode> manifest, mine;
  Shard shard;
  RunPlan plan;
};

Result<Selection> Select(const RunConfig& c) {
  Selection s;
  ASSIGN_OR_RETURN(s.dataset, store::Dataset::Open(c.dataset, /*create=*/false));
  ASSIGN_OR_RETURN(s.manifest, SelectEpisodes(c, s.dataset.get()));
  ASSIGN_OR_RETURN(s.shard,
                   ResolveShard(c.shard, c.shards, [](const char* v) { return std::getenv(v); }));
  std::vector<store::RunEpisode> ids(s.manifest.size());
  for (size_t i = 0; i < s.manifest.size(); ++i) {
    ids[i] = {s.manifest[i].episode_id, s.manifest[i].scene_id};
  }
  const std::vector<int> assigned = AssignShards(ids, s.shard.count);
  for (size_t i = 0; i < s.manifest.size(); ++i) {
    if (assigned[i] == s.shard.index) s.mine.push_back(s.manifest[i]);
  }
  PlanFiles(c, s.shard, &s.plan);
  s.plan.manifest_episodes = static_cast<int>(s.manifest.size());
  s.plan.shard_episodes = static_cast<int>(s.mine.size());
  return s;
}

}  // namespace

Result<RunPlan> PlanRun(const RunConfig& c) {
  ASSIGN_OR_RETURN(Selection s, Select(c));
  return s.plan;
}

namespace {

// One `agnav run` process: setup (the selection, the shared hooks, the run
// lock, the cache, the store), the workers keeping `jobs.parallel` episodes
// in flight, and the finish (flush, stop reason, aggregate). The workers
// share one render pool, one scene cache and the rate limiter.
class RunSession {
 public:
  RunSession(const RunConfig& c, bool show_progress, const vlm::OpenAiHooks& hooks)
      : c_(c), show_progress_(show_progress), shared_(hooks) {}
  // Batch mode: the rounds (perhaps the caller's) let go of the store first.
  ~RunSession() {
    if (shared_.batch) shared_.batch->Detach();
  }

  Result<RunSummary> Execute() {
    RETURN_IF_ERROR(Setup());
    PlanTodo();
    progress_->AddSkipped(summary_.skipped + skipped_failed_);
    render_pool_ = render::NewRenderPool(c_.render.threads);
    scenes_ = std::make_unique<SceneCache>(selection_.dataset.get(),
                                           static_cast<size_t>(c_.scene_cache_mb) << 20);
    const bool all = c_.parallel == kAllParallel;
    // Batch mode: rounds, not rate limits, set the pace (every episode
    // thread takes part in them, so none may be held back).
    auto_parallel_ = c_.parallel == kAutoParallel && !shared_.batch;
    const int wanted =
        all ? int(todo_.size()) : (c_.parallel == kAutoParallel ? c_.max_parallel : c_.parallel);
    const int k = std::max(1, std::min<int>(wanted, int(todo_.size())));
    // auto: one until an answer's latency is known; a policy with no rate
    // limits to use (oracle, random, replay) runs them all.
    target_ = auto_parallel_ && shared_.limiter ? 1 : k;
    if (shared_.batch) shared_.batch->SetWorkers(k);
    {
      std::vector<std::thread> threads;
      std::thread monitor([this] { WatchProvider(); });
      auto work = [this] {
        Worker();
        if (shared_.batch) shared_.batch->Leave();
      };
      for (int i = 1; i < k; ++i) threads.emplace_back(work);
      work();
      for (auto& t : threads) t.join();
      {
        std::lock_guard<std::mutex> lock(mu_);
        workers_done_ = true;
      }
      watch_cv_.notify_all();
      monitor.join();
    }
    return Finish();
  }

  // While the workers run: an outage of the provider (vlm/endpoint.h) on
  // the progress line and in the store (`agnav status` shows it), cleared
  // when the provider answers again. Left in the store when the run ends
  // waiting (exit 7), so status says since when.
  void WatchProvider() {
    if (!shared_.gate) return;
    vlm::RequestGate::OutageState shown;
    std::unique_lock<std::mutex> lock(mu_);
    while (!workers_done_) {
      lock.unlock();
      const vlm::RequestGate::OutageState now = shared_.gate->outage();
      if (now.on != shown.on || now.probes != shown.probes) {
        const std::string text = now.on ? "waiting for the provider since " + now.since_utc + " (" +
                                              std::to_string(now.probes) + " probes)"
                                        : "";
        Status s = store_->SetRunInfo(
            "provider_outage",
            now.on ? Json{{"since", now.since_utc}, {"probes", now.probes}}.dump() : "");
        if (!s.ok()) log::Warn("{}: {}", store_path_, s.message());
        {
          std::lock_guard<std::mutex> g(mu_);
          provider_wait_ = text;
          progress_->SetDetail(Detail());
        }
        progress_->Refresh();
        shown = now;
      }
      lock.lock();
      watch_cv_.wait_for(lock, std::chrono::milliseconds(250));
    }
  }

  // jobs.parallel: auto. From the latency of the step's model calls (a
  // moving average) and the tokens they used: enough episodes in flight to
  // send at the run's limits (each episode has one request out at a time),
  // a quarter more for the harness's own time, at most jobs.max_parallel;
  // with no limit set, jobs.max_parallel. REQUIRES: mu_ held.
  void Retarget(const store::StepRecord& s) {
    for (const Json& call : s.vlm_calls) {
      if (call.value("cached", false)) continue;
      const Json& lat = call.value("latency_s", Json());
      if (!lat.is_number() || !(lat.get<double>() >= 0)) continue;
      latency_s_ = latency_s_ < 0 ? lat.get<double>() : 0.8 * latency_s_ + 0.2 * lat.get<double>();
      const Json& usage = call.value("usage", Json());
      if (usage.is_object()) {
        const double t = usage.value("prompt_tokens", 0.0) + usage.value("completion_tokens", 0.0);
        if (t > 0) tokens_per_call_ = tokens_per_call_ < 0 ? t : 0.8 * tokens_per_call_ + 0.2 * t;
      }
    }
    const int most = std::min<int>(c_.max_parallel, int(todo_.size()));
    if (latency_s_ < 0) {
      // Only answers from the cache so far (a resume, a replay): they use no
      // limit, so as many as allowed; the first real call sets the pace.
      if (target_ != most && !s.vlm_calls.empty()) {
        target_ = most;
        slots_cv_.notify_all();
      }
      return;
    }
    if (!shared_.limiter) return;
    double rate = -1;  // requests a second the limits allow
    if (shared_.limiter->requests_per_minute() > 0)
      rate = shared_.limiter->requests_per_minute() / 60;
    if (shared_.limiter->tokens_per_minute() > 0 && tokens_per_call_ > 0) {
      const double by_tokens = shared_.limiter->tokens_per_minute() / 60 / tokens_per_call_;
      rate = rate < 0 ? by_tokens : std::min(rate, by_tokens);
    }
    const int want = rate < 0 ? most : int(std::ceil(rate * (latency_s_ + 0.05) * 1.25));
    const int target = std::max(1, std::min(most, want));
    if (target != target_) {
      log::Debug("jobs.parallel auto: {} episodes in flight ({:.2f} s a request)", target,
                 latency_s_);
      target_ = target;
      slots_cv_.notify_all();
    }
  }

  // The progress line's detail. REQUIRES: mu_ held.
  std::string Detail() const {
    std::string d = ProgressDetail(summary_, in_flight_);
    if (shared_.limiter && shared_.limiter->requests_per_minute() > 0 && run_time_.Seconds() > 1) {
      char buf[96];
      std::snprintf(buf, sizeof(buf), ", %.0f requests/min (limit %g)",
                    double(summary_.requests) * 60 / run_time_.Seconds(),
                    shared_.limiter->requests_per_minute());
      d += buf;
    }
    if (auto_parallel_) d += " (jobs.parallel auto: " + std::to_string(target_) + ")";
    if (!provider_wait_.empty()) d += ", " + provider_wait_;
    return d;
  }

 private:
  bool ShouldStop() const { return stopping_.load() || StopSignal() != 0; }

  // Everything before the first episode; a policy that cannot be made (a
  // missing API key) stops the run before anything is written.
  Status Setup() {
    summary_.run_dir = c_.run_dir;
    ASSIGN_OR_RETURN(selection_, Select(c_));
    const Shard& shard = selection_.shard;
    if (shard.count > 1) {
      log::Info("shard {} (from {}): {} of {} episodes", shard.ToString(), shard.source,
                selection_.mine.size(), selection_.manifest.size());
    }
    summary_.shard = shard.ToString();
    if (c_.policy.type == agent::PolicyType::kOpenAi) {
      if (!shared_.limiter) shared_.limiter = ShardLimiter(c_.policy.openai, shard, shared_);
      if (!shared_.gate) {
        shared_.gate = std::make_shared<vlm::RequestGate>(c_.policy.openai.Outage(), shared_.sleep,
                                                          shared_.clock);
      }
    }
    auto outer = shared_.cancelled;
    shared_.cancelled = [outer, this] { return ShouldStop() || (outer && outer()); };
    if (!shared_.abandon) shared_.abandon = [] { return StopSignalCount() >= 2; };
    mode_ = c_.cache_mode;
    RETURN_IF_ERROR(MakeDirs(c_.run_dir));
    if (!c_.store_dir.empty()) RETURN_IF_ERROR(MakeDirs(c_.store_dir));
    const RunPlan& plan = selection_.plan;
    // One writer per store: the lock sits in the run directory even when the
    // store is on node-local disk, so a requeued task and its original meet.
    ASSIGN_OR_RETURN(RunLock lock, RunLock::Acquire(plan.store, c_.run_dir, c_.wait_for_lock,
                                                    [this] { return ShouldStop(); }));
    lock_.emplace(std::move(lock));
    if (c_.policy.type == agent::PolicyType::kOpenAi && mode_ != vlm::CacheMode::kOff) {
      // A shard's own cache unless one is configured (merge combines them).
      if (mode_ == vlm::CacheMode::kReplay && !FileExists(plan.cache)) {
        return Status::NotFound(c_.origin + ": cache.mode is replay but " + plan.cache +
                                " does not exist");
      }
      ASSIGN_OR_RETURN(cache_, store::ResponseCache::Open(plan.cache, /*create=*/true));
    }
    const bool batch = c_.policy.type == agent::PolicyType::kOpenAi &&
                       c_.policy.openai.mode == vlm::PolicyMode::kBatch &&
                       mode_ != vlm::CacheMode::kReplay;
    if (batch && !shared_.batch) {
      vlm::BatchHooks bh;
      bh.transport = shared_.transport;
      bh.sleep = shared_.sleep;
      bh.cancelled = shared_.cancelled;
      ASSIGN_OR_RETURN(shared_.batch, vlm::BatchRounds::Open(c_.policy.openai, bh));
    }
    if (!batch) shared_.batch.reset();
    RETURN_IF_ERROR(c_.policy.Make(c_.harness.tools, shared_, cache_, mode_).status());
    RETURN_IF_ERROR(OpenRunStore());
    // Batches an earlier start left in flight are polled, never sent again.
    if (shared_.batch) RETURN_IF_ERROR(shared_.batch->Attach(store_.get()));
    return Status::Ok();
  }

  // The store, initialised with this process's episodes and the run's identity.
  Status OpenRunStore() {
    store_path_ = selection_.plan.store;
    summary_.store = store_path_;
    if (c_.force_new && FileExists(store_path_)) {
      log::Warn("{}: --force-new: discarding the run store (the response cache is kept)",
                store_path_);
      RETURN_IF_ERROR(RemoveStore(store_path_));
    }
    const Json config = c_.ToJson();
    const std::string config_sha = Sha256Hex(std::string_view(config.dump()));
    ASSIGN_OR_RETURN(store_, OpenStore(store_path_, config_sha));
    std::vector<store::RunEpisode> mine;
    for (const auto& e : selection_.mine) {
      store::RunEpisode r;
      r.episode_id = e.episode_id;
      r.scene_id = e.scene_id;
      r.info = {{"instruction", e.instruction_text}};
      mine.push_back(r);
    }
    RETURN_IF_ERROR(store_->Initialise(config, config_sha, mine));
    RETURN_IF_ERROR(StoreIdentity(store_.get(), config_sha, selection_.manifest, selection_.shard,
                                  c_.max_attempts));
    RETURN_IF_ERROR(store_->SetRunInfo("location", c_.LocationJson().dump()));
    RETURN_IF_ERROR(store_->SetRunInfo("provider_outage", ""));  // an earlier start's
    ASSIGN_OR_RETURN(std::vector<store::RunEpisode> state, store_->Episodes());
    for (auto& e : state) status_[e.episode_id] = e;
    return Status::Ok();
  }

  // What to run: not done, and not failed out of its attempts.
  void PlanTodo() {
    summary_.episodes = static_cast<int>(selection_.mine.size());
    for (const store::Episode& ep : selection_.mine) {
      const store::RunEpisode& rec = status_[ep.episode_id];
      if (rec.status == store::kEpisodeDone) {
        ++summary_.skipped;
        ++summary_.done;
      } else if (rec.status == store::kEpisodeFailed && rec.failures >= c_.max_attempts) {
        ++summary_.failed;
        ++summary_.failed_final;
        ++skipped_failed_;
        summary_.failures.emplace_back(ep.episode_id, rec.error);
      } else {
        todo_.push_back(&ep);
      }
    }
    if (skipped_failed_ > 0) {
      log::Warn(
          "{}: {} episodes failed {} times and are not tried again (agnav status {} lists "
          "them; --set jobs.max_attempts=N allows more)",
          store_path_, skipped_failed_, c_.max_attempts, c_.run_dir);
    }
    Progress::Options po;
    po.enabled = show_progress_;
    progress_ = std::make_unique<Progress>("episodes", selection_.mine.size(), po);
  }

  // The harness over one episode, each step committed as it ends.
  // *nav_limit_hits: the geodesic queries whose search ran past its budget
  // (nav/query.h).
  Result<agent::EpisodeResult> PlayEpisode(const store::Episode& ep, store::RunEpisode* rec,
                                           std::vector<store::StepRecord>* steps,
                                           Status* store_error, int64_t* nav_limit_hits) {
    auto stored = [store_error](Status s) {
      if (!s.ok()) *store_error = s;
      return s;
    };
    ASSIGN_OR_RETURN(std::shared_ptr<const sim::SceneSession> session,
                     scenes_->Acquire(ep.scene_id));
    ASSIGN_OR_RETURN(std::unique_ptr<nav::NavQuery> query, session->NewQuery(c_.nav));
    render::Renderer renderer(session->render_scene(), c_.render, render_pool_.get());
    // What re-scoring needs: the snapped start, d0 and the reference path.
    nav::Snap start = query->SnapPoint(ep.start_position);
    rec->info.update(sim::EpisodeFacts(ep, *query, start.found ? start.point : ep.start_position));
    RETURN_IF_ERROR(stored(store_->BeginEpisode(ep.episode_id, rec->info)));
    ASSIGN_OR_RETURN(std::unique_ptr<vlm::Policy> policy,
                     c_.policy.Make(c_.harness.tools, shared_, cache_, mode_));
    Result<agent::EpisodeResult> result = agent::RunEpisode(
        *session, *query, ep, c_.harness, policy.get(), &renderer,
        [&](const store::StepRecord& s) -> Status {
          RETURN_IF_ERROR(stored(store_->CommitStep(s)));
          steps->push_back(s);
          {
            std::lock_guard<std::mutex> lock(mu_);
            CountCalls(s, &summary_);
            ++summary_.decision_steps;
            if (auto_parallel_) Retarget(s);
            progress_->SetDetail(Detail());
          }
          progress_->Refresh();
          if (ShouldStop())
            return Status::Cancelled("stopped after step " + std::to_string(s.step));
          return Status::Ok();
        });
    *nav_limit_hits = query->limit_hits();
    return result;
  }

  // Runs one episode to its end (true: done or failed) or to a stop
  // (false: left running); only store errors and quota errors are
  // returned, and they stop the run.
  Result<bool> RunOne(const store::Episode& ep) {
    store::RunEpisode rec;
    {
      std::lock_guard<std::mutex> lock(mu_);
      rec = status_[ep.episode_id];
    }
    std::vector<store::StepRecord> steps;
    Status store_error;  // the run store failing stops the run (the disk is full, say)
    // A bug must not take the process down (the episode would then fail the
    // same way on every resume, never reaching max_attempts).
    Result<agent::EpisodeResult> result = Status::Internal("not run");
    int64_t nav_limit_hits = 0;
    try {
      result = PlayEpisode(ep, &rec, &steps, &store_error, &nav_limit_hits);
    } catch (const std::exception& e) {
      result = Status::Internal(std::string("internal error: ") + e.what());
    } catch (...) {
      result = Status::Internal("internal error: an unknown exception");
    }
    if (!result.ok()) {
      const Status& st = result.status();
      if (st.code() == Status::Code::kCancelled && ShouldStop()) {
        return false;  // left running: it restarts, replayed from the cache
      }
      if (!store_error.ok() || st.code() == Status::Code::kResourceExhausted ||
          st.code() == Status::Code::kRefused || st.code() == Status::Code::kDataLoss ||
          st.code() == Status::Code::kUnreachable) {
        // The store, the quota, a refusal of every request, an outage past
        // policy.outage_wait_s or a damaged file (the cache, the dataset):
        // stop now; the episode is not charged and restarts on the next start.
        stopping_ = true;
        return st;
      }
      rec.status = store::kEpisodeFailed;
      rec.end_reason = "error";
      rec.error = ValidUtf8(Redact(st.message()));
      rec.metrics = nullptr;
      ++rec.failures;  // as FinishEpisode counts it
      log::Error("episode {}: {}", ep.episode_id, rec.error);
    } else {
      report::Trajectory t =
          report::TrajectoryOf(rec.info, steps, result->called_stop, result->actions);
      rec.status = store::kEpisodeDone;
      rec.end_reason = result->end_reason;
      rec.metrics = report::Score(t, c_.score).ToJson();
      // The trajectory's own facts, so re-scoring under another protocol needs nothing else.
      rec.metrics["actions"] = result->actions;
      rec.metrics["called_stop"] = result->called_stop;
      rec.metrics["decision_steps"] = result->decision_steps;
      rec.metrics["counters"] = result->counters;
      // Queries habitat-sim would have answered "no path" for its search
      // budget (agnav status and the report's notes count them).
      if (nav_limit_hits > 0) rec.metrics["nav_limit_hits"] = nav_limit_hits;
    }
    rec.episode_id = ep.episode_id;
    RETURN_IF_ERROR(store_->FinishEpisode(rec));
    std::lock_guard<std::mutex> lock(mu_);
    if (rec.status == store::kEpisodeDone) {
      ++summary_.done;
    } else {
      ++summary_.failed;
      summary_.failures.emplace_back(ep.episode_id, rec.error);
      if (rec.failures >= c_.max_attempts) ++summary_.failed_final;
    }
    status_[ep.episode_id] = rec;
    return true;
  }

  void Worker() {
    while (!ShouldStop()) {
      // No new episode starts while the provider is out.
      if (shared_.gate) {
        Status held = shared_.gate->HoldWhileOutage([this] { return ShouldStop(); });
        if (held.code() == Status::Code::kUnreachable) {
          std::lock_guard<std::mutex> lock(mu_);
          stopping_ = true;
          if (fatal_.ok()) fatal_ = held;
          return;
        }
        if (!held.ok()) return;
      }
      {
        // jobs.parallel: auto: no more in flight than the rate limits can use.
        std::unique_lock<std::mutex> lock(mu_);
        while (in_flight_ >= target_ && !ShouldStop()) {
          slots_cv_.wait_for(lock, std::chrono::milliseconds(200));
        }
        if (ShouldStop()) return;
        ++in_flight_;
      }
      const size_t i = next_++;
      if (i >= todo_.size()) {
        std::lock_guard<std::mutex> lock(mu_);
        --in_flight_;
        slots_cv_.notify_all();
        return;
      }
      Result<bool> finished = RunOne(*todo_[i]);
      std::lock_guard<std::mutex> lock(mu_);
      --in_flight_;
      slots_cv_.notify_all();
      if (!finished.ok()) {
        stopping_ = true;  // no worker starts or pays for anything more
        if (fatal_.ok()) fatal_ = finished.status();
      }
      progress_->SetDetail(Detail());
      if (finished.ok() && *finished) progress_->Add();
    }
  }

  // The flush, the stop reason and the aggregate over every done episode,
  // including those of earlier starts.
  Result<RunSummary> Finish() {
    progress_->Finish();
    if (cache_ && fatal_.code() != Status::Code::kDataLoss) {
      RETURN_IF_ERROR(FlushCache(cache_.get()));
    }
    RETURN_IF_ERROR(fatal_);
    if (StopSignal() != 0) {
      summary_.stopped_by = StopSignalName(StopSignal());
      log::Warn("{}: stopped by {}; every committed step is kept, rerun to resume", store_path_,
                summary_.stopped_by);
    }
    ASSIGN_OR_RETURN(std::vector<store::RunEpisode> state, store_->Episodes());
    std::vector<report::EpisodeMetrics> done;
    for (const auto& e : state) {
      if (e.status == store::kEpisodePending || e.status == store::kEpisodeRunning) {
        ++summary_.unfinished;
      }
      if (e.status != store::kEpisodeDone || e.metrics.is_null()) continue;
      done.push_back(report::EpisodeMetrics::FromJson(e.metrics));
    }
    summary_.aggregate = report::Aggregate(done);
    if (shared_.batch) {
      const vlm::BatchRounds::Stats b = shared_.batch->stats();
      summary_.batch_rounds = b.rounds;
      summary_.batch_requests = b.requests;
      summary_.batch_resumed = b.resumed;
      summary_.batch_wait_s = b.wait_s;
    }
    return summary_;
  }

  const RunConfig& c_;
  const bool show_progress_;
  vlm::OpenAiHooks shared_;  // the caller's hooks, with the run's limiter, gate and stop
  RunSummary summary_;
  Selection selection_;
  vlm::CacheMode mode_ = vlm::CacheMode::kOff;
  std::shared_ptr<store::ResponseCache> cache_;
  std::optional<RunLock> lock_;
  std::string store_path_;
  std::unique_ptr<store::RunStore> store_;
  std::vector<const store::Episode*> todo_;
  int skipped_failed_ = 0;
  std::unique_ptr<Progress> progress_;
  std::unique_ptr<ThreadPool> render_pool_;
  std::unique_ptr<SceneCache> scenes_;
  std::atomic<bool> stopping_{false};  // a fatal error or a stop signal: no new work
  std::mutex mu_;  // guards summary_, status_, fatal_, in_flight_, provider_wait_, workers_done_
  std::condition_variable watch_cv_;
  std::map<int64_t, store::RunEpisode> status_;
  Status fatal_;
  int in_flight_ = 0;
  std::string provider_wait_;         // "waiting for the provider since T (N probes)", or ""
  std::condition_variable slots_cv_;  // in_flight_ fell below target_, or target_ changed
  bool auto_parallel_ = false;
  int target_ = 1;               // episodes in flight at most (guarded by mu_)
  double latency_s_ = -1;        // moving average of a model call's latency (-1: none yet)
  double tokens_per_call_ = -1;  // ... and of its tokens
  Stopwatch run_time_;
  bool workers_done_ = false;
  std::atomic<size_t> next_{0};
};

}  // namespace

Result<RunSummary> Run(const RunConfig& c, bool show_progress, const vlm::OpenAiHooks& hooks) {
  RunSession session(c, show_progress, hooks);
  return session.Execute();
}

}  // namespace agnav::jobs
