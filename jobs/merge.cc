#include "jobs/merge.h"

#include <filesystem>
#include <map>
#include <set>

#include "base/file.h"
#include "base/json.h"
#include "base/log.h"
#include "jobs/run_lock.h"
#include "jobs/shard.h"
#include "store/response_cache.h"

namespace agnav::jobs {
namespace {

namespace fs = std::filesystem;

// What merging needs of one shard file.
struct ShardRun {
  ShardFile file;
  std::unique_ptr<store::RunStore> store;
  std::map<std::string, std::string> info;
  Json config;  // info["config"], parsed
  std::vector<store::RunEpisode> episodes;
};

Result<ShardRun> OpenShard(const ShardFile& f) {
  ShardRun s;
  s.file = f;
  ASSIGN_OR_RETURN(s.store, store::RunStore::OpenReadOnly(f.path));
  ASSIGN_OR_RETURN(s.info, s.store->RunInfo());
  for (const char* key : {"run_id", "manifest", "config", "config_sha256"}) {
    if (!s.info.count(key)) {
      return Status::Unsupported(f.path + ": no '" + key +
                                 "' in its run table (written by an older agnav?): rerun its "
                                 "shard with this agnav");
    }
  }
  auto config = ParseJsonBounded(s.info["config"], f.path + ": its stored config");
  if (!config.ok() || !config->is_object()) {
    return Status::Corruption((config.ok() ? f.path + ": its stored config is not an object"
                                           : config.status().message()) +
                              "; the file is damaged: rerun its shard (agnav run --shard " +
                              f.shard.ToString() + ")");
  }
  s.config = std::move(*config);
  if (s.info.count("shard") && s.info["shard"] != f.shard.ToString()) {
    return Status::Corruption(f.path + ": holds shard " + s.info["shard"] +
                              ", not the one its name says (" + f.shard.ToString() + ")");
  }
  return s;
}

Result<std::vector<store::RunEpisode>> ParseManifest(const std::string& text,
                                                     const std::string& origin) {
  const Json j = Json::parse(text, nullptr, false);
  if (!j.is_array()) return Status::Corruption(origin + ": manifest is not a JSON array");
  std::vector<store::RunEpisode> out;
  for (const Json& e : j) {
    if (!e.is_array() || e.size() != 2 || !e[0].is_number_integer() || !e[1].is_string()) {
      return Status::Corruption(origin + ": manifest entry " + e.dump() +
                                " is not [episode_id, scene_id]");
    }
    store::RunEpisode r;
    r.episode_id = e[0].get<int64_t>();
    r.scene_id = e[1].get<std::string>();
    out.push_back(std::move(r));
  }
  return out;
}

// Removes the SQLite file `path` with the files beside it (`suffixes`).
Status RemoveStoreFiles(const std::string& path, std::initializer_list<const char*> suffixes = {
                                                     "", "-wal", "-shm", "-journal"}) {
  for (const char* suffix : suffixes) {
    std::error_code ec;
    fs::remove(path + suffix, ec);
    if (ec) return Status::IoError(path + suffix + ": cannot remove: " + ec.message());
  }
  return Status::Ok();
}

}  // namespace

Json MergeResult::ToJson() const {
  Json f = Json::array();
  for (const auto& e : failures) {
    f.push_back({{"episode_id", e.episode_id}, {"error", e.error}, {"attempts", e.attempts}});
  }
  return Json{{"run_dir", run_dir},
              {"out", out},
              {"run_id", run_id},
              {"shard_count", shard_count},
              {"shards_found", shards_found},
              {"missing_shards", missing_shards},
              {"episodes", episodes},
              {"done", done},
              {"failed", failed},
              {"unfinished", unfinished},
              {"missing_episodes", missing},
              {"failures", f},
              {"cache", cache},
              {"cache_entries_added", cache_entries_added},
              {"nothing_to_merge", nothing_to_merge}};
}

namespace {

// Every shard file of one split of the run, opened; refuses several
// splits and shards of another run.
Result<std::vector<ShardRun>> OpenShards(const std::string& run_dir,
                                         const std::vector<ShardFile>& files) {
  std::set<int> counts;
  for (const auto& f : files) counts.insert(f.shard.count);
  if (counts.size() > 1) {
    std::string list;
    for (int n : counts) list += (list.empty() ? "" : ", ") + std::to_string(n);
    return Status::InvalidArgument(run_dir + ": shard files of " + list +
                                   " shards; keep one split and remove the others");
  }
  std::vector<ShardRun> shards;
  for (const auto& f : files) {
    ASSIGN_OR_RETURN(ShardRun s, OpenShard(f));
    if (!shards.empty() && s.info["run_id"] != shards.front().info["run_id"]) {
      ShardRun& a = shards.front();
      std::string why = s.info["config_sha256"] != a.info["config_sha256"]
                            ? "its config differs: " + store::ConfigDiff(a.config, s.config)
                            : std::string("the same config over another episode manifest");
      return Status::InvalidArgument(f.path + ": a shard of another run (run id " +
                                     s.info["run_id"].substr(0, 12) + ", " + a.file.path + " has " +
                                     a.info["run_id"].substr(0, 12) + "; " + why + ")");
    }
    shards.push_back(std::move(s));
  }
  return shards;
}

// Each file must hold exactly the episodes the assignment gives its shard,
// and no episode may be in two files; fills the missing shards and the
// episodes they would hold.
Status CheckAssignment(const std::string& run_dir, const std::vector<store::RunEpisode>& manifest,
                       std::vector<ShardRun>* shards, MergeResult* r) {
  const std::vector<int> assigned = AssignShards(manifest, r->shard_count);
  std::vector<bool> present(r->shard_count, false);
  for (const auto& s : *shards) present[s.file.shard.index] = true;
  for (int i = 0; i < r->shard_count; ++i) {
    if (!present[i]) r->missing_shards.push_back(i);
  }
  r->shards_found = static_cast<int>(shards->size());
  std::map<int64_t, int> seen;  // episode -> files holding it
  for (auto& s : *shards) {
    ASSIGN_OR_RETURN(s.episodes, s.store->Episodes());
    std::set<int64_t> want, have;
    for (size_t i = 0; i < manifest.size(); ++i) {
      if (assigned[i] == s.file.shard.index) want.insert(manifest[i].episode_id);
    }
    for (const auto& e : s.episodes) {
      have.insert(e.episode_id);
      ++seen[e.episode_id];
    }
    if (want != have) {
      return Status::Corruption(s.file.path + ": holds other episodes than shard " +
                                s.file.shard.ToString() + " is assigned (" +
                                store::EpisodeSetDiff(want, have, "extra", "lacking") + ")");
    }
  }
  for (const auto& [id, n] : seen) {
    if (n > 1) {
      return Status::Corruption(run_dir + ": episode " + std::to_string(id) + " is in " +
                                std::to_string(n) + " shard files");
    }
  }
  for (size_t i = 0; i < manifest.size(); ++i) {
    if (!present[assigned[i]]) r->missing.push_back(manifest[i].episode_id);
  }
  return Status::Ok();
}

// The merged store, rebuilt beside run.sqlite as `tmp`; counts what it holds.
Status WriteMerged(const std::string& tmp, const std::vector<store::RunEpisode>& manifest,
                   std::vector<ShardRun>* shards, MergeResult* r) {
  ASSIGN_OR_RETURN(auto out, store::RunStore::Open(tmp, /*create=*/true));
  ShardRun& first = shards->front();
  RETURN_IF_ERROR(out->Initialise(first.config, first.info["config_sha256"], manifest));
  Json sources = Json::array();
  for (auto& s : *shards) {
    int done = 0;
    for (const auto& e : s.episodes) {
      ASSIGN_OR_RETURN(std::vector<store::StepRecord> steps, s.store->LoadSteps(e.episode_id));
      RETURN_IF_ERROR(out->PutEpisode(e, steps).WithContext(tmp));
      if (e.status == store::kEpisodeDone) ++done;
    }
    sources.push_back({{"file", fs::path(s.file.path).filename().string()},
                       {"shard", s.file.shard.ToString()},
                       {"episodes", s.episodes.size()},
                       {"done", done}});
  }
  for (const char* key : {"run_id", "manifest", "created_at", "max_attempts", "location"}) {
    if (first.info.count(key)) RETURN_IF_ERROR(out->SetRunInfo(key, first.info.at(key)));
  }
  RETURN_IF_ERROR(out->SetRunInfo("merged_from", sources.dump()));
  RETURN_IF_ERROR(out->SetRunInfo("shard", "merged/" + std::to_string(r->shard_count)));
  ASSIGN_OR_RETURN(std::vector<store::RunEpisode> merged, out->Episodes());
  for (const auto& e : merged) {
    if (e.status == store::kEpisodeDone) {
      ++r->done;
    } else if (e.status == store::kEpisodeFailed) {
      ++r->failed;
      r->failures.push_back(e);
    } else {
      ++r->unfinished;
    }
  }
  return Status::Ok();  // `out` closes here: its WAL is checkpointed into the file
}

// The shards' own response caches, into the run's.
Status MergeCaches(const std::string& run_dir, const std::vector<ShardFile>& files,
                   MergeResult* r) {
  std::vector<std::string> caches;
  for (const auto& f : files) {
    const std::string c = run_dir + "/" + f.shard.CacheFileName();
    if (FileExists(c)) caches.push_back(c);
  }
  if (caches.empty()) return Status::Ok();
  r->cache = run_dir + "/responses.sqlite";
  ASSIGN_OR_RETURN(auto cache, store::ResponseCache::Open(r->cache, /*create=*/true));
  for (const auto& c : caches) {
    ASSIGN_OR_RETURN(int64_t added, cache->MergeFrom(c));
    r->cache_entries_added += added;
  }
  return Status::Ok();
}

}  // namespace

Result<MergeResult> Merge(const std::string& run_dir) {
  MergeResult r;
  r.run_dir = run_dir;
  r.out = run_dir + "/run.sqlite";
  ASSIGN_OR_RETURN(std::vector<ShardFile> files, ListShardFiles(run_dir));
  std::map<std::string, std::string> existing_info;
  if (FileExists(r.out)) {
    ASSIGN_OR_RETURN(auto existing, store::RunStore::OpenReadOnly(r.out));
    ASSIGN_OR_RETURN(existing_info, existing->RunInfo());
  }
  if (files.empty()) {
    if (!FileExists(r.out)) {
      return Status::NotFound(run_dir +
                              ": no shard files (shard-<i>-of-<n>.sqlite) and no "
                              "run.sqlite: is it a run directory?");
    }
    r.nothing_to_merge = true;
    r.run_id = existing_info["run_id"];
    return r;
  }
  if (!existing_info.empty() && !existing_info.count("merged_from")) {
    return Status::InvalidArgument(r.out +
                                   ": holds an unsharded run of its own; move it away to "
                                   "merge the shard files into its place");
  }
  ASSIGN_OR_RETURN(std::vector<ShardRun> shards, OpenShards(run_dir, files));
  r.shard_count = files.front().shard.count;
  r.run_id = shards.front().info["run_id"];
  if (!existing_info.empty() && existing_info["run_id"] != r.run_id) {
    return Status::InvalidArgument(r.out + ": a merge of another run (run id " +
                                   existing_info["run_id"].substr(0, 12) +
                                   "); move it away to merge these shards");
  }
  ASSIGN_OR_RETURN(std::vector<store::RunEpisode> manifest,
                   ParseManifest(shards.front().info["manifest"], shards.front().file.path));
  r.episodes = static_cast<int>(manifest.size());
  RETURN_IF_ERROR(CheckAssignment(run_dir, manifest, &shards, &r));
  // Rebuild beside, then rename into place, holding run.sqlite's lock (a
  // second merge, or a run into run.sqlite, waits its turn or is refused).
  ASSIGN_OR_RETURN(RunLock lock, RunLock::Acquire(r.out, "", /*wait=*/false));
  const std::string tmp = r.out + ".merging";
  RETURN_IF_ERROR(RemoveStoreFiles(tmp));
  RETURN_IF_ERROR(WriteMerged(tmp, manifest, &shards, &r));
  shards.clear();
  // The old store's WAL must not outlive it: it would be applied to the new file.
  RETURN_IF_ERROR(RemoveStoreFiles(r.out, {"-wal", "-shm"}));
  RETURN_IF_ERROR(RenameDurably(tmp, r.out).WithContext(tmp));
  RETURN_IF_ERROR(MergeCaches(run_dir, files, &r));
  return r;
}

}  // namespace agnav::jobs
