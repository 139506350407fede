#include "jobs/run_plan.h"

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <thread>

#include "base/log.h"
#include "base/sha256.h"

namespace agnav::jobs {
namespace {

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

Status RemoveStore(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm"}) {
    std::error_code ec;
    std::filesystem::remove(path + suffix, ec);
    if (ec) return Status::IoError(path + suffix + ": cannot remove: " + ec.message());
  }
  return Status::Ok();
}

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

Json RunPlan::ToJson() const {
  return Json{{"run_dir", run_dir},
              {"shard", shard.ToString()},
              {"shard_source", shard.source},
              {"store", store},
              {"cache", cache},
              {"manifest_episodes", manifest_episodes},
              {"shard_episodes", shard_episodes}};
}

Result<RunPlan> PlanRun(const RunConfig& c) {
  ASSIGN_OR_RETURN(Selection s, Select(c));
  return s.plan;
}

}  // namespace agnav::jobs
