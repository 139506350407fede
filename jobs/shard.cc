#include "jobs/shard.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <regex>

namespace agnav::jobs {
namespace {

// A non-negative integer, or -1.
long long ParseIndex(const char* text) {
  if (text == nullptr || *text == '\0') return -1;
  char* end = nullptr;
  const long long v = std::strtoll(text, &end, 10);
  return (*end == '\0' && v >= 0) ? v : -1;
}

Result<Shard> Make(long long index, long long count, const std::string& source) {
  if (count < 1 || count > 100000 || index < 0 || index >= count) {
    return Status::InvalidArgument(source + ": shard " + std::to_string(index) + " of " +
                                   std::to_string(count) + " is not 0 <= i < n <= 100000");
  }
  return Shard{static_cast<int>(index), static_cast<int>(count), source};
}

}  // namespace

std::string Shard::StoreFileName() const {
  if (count == 1) return "run.sqlite";
  return "shard-" + std::to_string(index) + "-of-" + std::to_string(count) + ".sqlite";
}

std::string Shard::CacheFileName() const {
  if (count == 1) return "responses.sqlite";
  return "responses-shard-" + std::to_string(index) + "-of-" + std::to_string(count) + ".sqlite";
}

std::string Shard::ToString() const { return std::to_string(index) + "/" + std::to_string(count); }

Result<std::vector<ShardFile>> ListShardFiles(const std::string& run_dir) {
  std::vector<ShardFile> out;
  std::error_code ec;
  std::filesystem::directory_iterator it(run_dir, ec);
  if (ec) return Status::IoError(run_dir + ": cannot list: " + ec.message());
  static const std::regex kName(R"(shard-(\d{1,6})-of-(\d{1,6})\.sqlite)");
  for (const auto& entry : it) {
    std::smatch m;
    const std::string name = entry.path().filename().string();
    if (!std::regex_match(name, m, kName)) continue;
    ASSIGN_OR_RETURN(Shard shard, Make(std::stoll(m[1]), std::stoll(m[2]), entry.path().string()));
    out.push_back({entry.path().string(), shard});
  }
  std::sort(out.begin(), out.end(), [](const ShardFile& a, const ShardFile& b) {
    return std::pair(a.shard.count, a.shard.index) < std::pair(b.shard.count, b.shard.index);
  });
  return out;
}

Result<Shard> ParseShard(const std::string& text) {
  const size_t slash = text.find('/');
  if (slash == std::string::npos) {
    return Status::InvalidArgument("--shard must be i/n (e.g. 0/4), not '" + text + "'");
  }
  const long long i = ParseIndex(text.substr(0, slash).c_str());
  const long long n = ParseIndex(text.substr(slash + 1).c_str());
  if (i < 0 || n < 0) {
    return Status::InvalidArgument("--shard must be i/n (e.g. 0/4), not '" + text + "'");
  }
  return Make(i, n, "--shard");
}

Result<Shard> ResolveShard(const std::string& flag, int config_shards, const GetEnv& env) {
  if (!flag.empty()) return ParseShard(flag);
  if (const char* id = env("SLURM_ARRAY_TASK_ID")) {
    const long long task = ParseIndex(id), count = ParseIndex(env("SLURM_ARRAY_TASK_COUNT"));
    const char* min_text = env("SLURM_ARRAY_TASK_MIN");
    const long long min = min_text ? ParseIndex(min_text) : 0;
    if (task < 0 || count < 0 || min < 0) {
      return Status::InvalidArgument(
          "SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT and SLURM_ARRAY_TASK_MIN must be "
          "non-negative integers (an array job: sbatch --array=0-<n-1>)");
    }
    return Make(task - min, count, "SLURM_ARRAY_TASK_ID");
  }
  if (const char* id = env("JOB_COMPLETION_INDEX")) {
    const long long index = ParseIndex(id);
    if (index < 0) return Status::InvalidArgument("JOB_COMPLETION_INDEX must be an integer");
    if (config_shards < 1) {
      return Status::InvalidArgument(
          "JOB_COMPLETION_INDEX is set: the config needs jobs.shards (the Job's completions)");
    }
    return Make(index, config_shards, "JOB_COMPLETION_INDEX");
  }
  if (const char* id = env("AWS_BATCH_JOB_ARRAY_INDEX")) {
    const long long index = ParseIndex(id), size = ParseIndex(env("AWS_BATCH_JOB_ARRAY_SIZE"));
    if (index < 0 || size < 0) {
      return Status::InvalidArgument(
          "AWS_BATCH_JOB_ARRAY_INDEX and AWS_BATCH_JOB_ARRAY_SIZE must be integers");
    }
    return Make(index, size, "AWS_BATCH_JOB_ARRAY_INDEX");
  }
  return Shard{};
}

std::vector<int> AssignShards(const std::vector<store::RunEpisode>& manifest, int count) {
  std::vector<int> out(manifest.size(), 0);
  if (count <= 1 || manifest.empty()) return out;
  // Episodes by scene, each list by id: independent of the manifest's order.
  std::map<std::string, std::vector<size_t>> by_scene;
  for (size_t i = 0; i < manifest.size(); ++i) by_scene[manifest[i].scene_id].push_back(i);
  const size_t share = (manifest.size() + count - 1) / count;
  struct Piece {
    std::string scene;
    std::vector<size_t> episodes;
  };
  std::vector<Piece> pieces;
  for (auto& [scene, list] : by_scene) {
    std::sort(list.begin(), list.end(),
              [&](size_t a, size_t b) { return manifest[a].episode_id < manifest[b].episode_id; });
    // A scene larger than a shard's share is cut into consecutive pieces.
    for (size_t at = 0; at < list.size(); at += share) {
      Piece p{scene, {}};
      p.episodes.assign(list.begin() + at, list.begin() + std::min(list.size(), at + share));
      pieces.push_back(std::move(p));
    }
  }
  // Largest first, each to the least loaded shard (lowest index on ties).
  std::stable_sort(pieces.begin(), pieces.end(), [](const Piece& a, const Piece& b) {
    return a.episodes.size() > b.episodes.size();
  });
  std::vector<size_t> load(count, 0);
  for (const Piece& p : pieces) {
    const int shard = static_cast<int>(std::min_element(load.begin(), load.end()) - load.begin());
    load[shard] += p.episodes.size();
    for (size_t i : p.episodes) out[i] = shard;
  }
  return out;
}

}  // namespace agnav::jobs
