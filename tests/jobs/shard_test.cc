#include "jobs/shard.h"

#include <algorithm>
#include <map>
#include <random>
#include <set>

#include "tests/test_util.h"

namespace agnav::jobs {
namespace {

// 100 episodes over 5 scenes of 40, 25, 20, 10 and 5 episodes.
std::vector<store::RunEpisode> Manifest() {
  std::vector<store::RunEpisode> m;
  const int sizes[] = {40, 25, 20, 10, 5};
  int64_t id = 1;
  for (int s = 0; s < 5; ++s) {
    for (int k = 0; k < sizes[s]; ++k) m.push_back({id++, "scene" + std::to_string(s)});
  }
  return m;
}

TEST(ShardTest, ShardsAreDisjointCoverBalanceAndKeepScenesTogether) {
  const auto manifest = Manifest();
  auto shuffled = manifest;
  std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937(3));
  for (int n = 1; n <= 8; ++n) {
    const std::vector<int> a = AssignShards(manifest, n);
    ASSERT_EQ(a.size(), manifest.size());
    std::vector<int> load(n, 0);
    std::set<std::pair<int, std::string>> shard_scenes;
    std::map<int64_t, int> by_id;
    for (size_t i = 0; i < a.size(); ++i) {
      ASSERT_GE(a[i], 0);
      ASSERT_LT(a[i], n);  // every episode in exactly one shard of 0..n-1
      ++load[a[i]];
      shard_scenes.insert({a[i], manifest[i].scene_id});
      by_id[manifest[i].episode_id] = a[i];
    }
    const int share = (100 + n - 1) / n;
    EXPECT_LE(*std::max_element(load.begin(), load.end()), share + share / 2) << "n " << n;
    EXPECT_GE(*std::min_element(load.begin(), load.end()), 1) << "n " << n;
    // Scenes stay together except where one is larger than a share.
    EXPECT_LE(shard_scenes.size(), 5u + n) << "n " << n;
    // A pure function of the manifest, not of its order.
    const std::vector<int> b = AssignShards(shuffled, n);
    for (size_t i = 0; i < b.size(); ++i) {
      EXPECT_EQ(b[i], by_id[shuffled[i].episode_id]) << "n " << n;
    }
  }
  EXPECT_EQ(AssignShards(manifest, 1), std::vector<int>(100, 0));
}

TEST(ShardTest, TheShardComesFromTheFlagOrTheArrayJobsEnvironment) {
  std::map<std::string, std::string> env;
  GetEnv get = [&](const char* k) -> const char* {
    auto it = env.find(k);
    return it == env.end() ? nullptr : it->second.c_str();
  };
  auto none = ResolveShard("", 0, get);
  ASSERT_OK_R(none);
  EXPECT_EQ(none->count, 1);
  EXPECT_EQ(none->StoreFileName(), "run.sqlite");
  env = {
      {"SLURM_ARRAY_TASK_ID", "7"}, {"SLURM_ARRAY_TASK_COUNT", "4"}, {"SLURM_ARRAY_TASK_MIN", "5"}};
  auto slurm = ResolveShard("", 0, get);
  ASSERT_OK_R(slurm);
  EXPECT_EQ(slurm->index, 2);
  EXPECT_EQ(slurm->count, 4);
  EXPECT_EQ(slurm->StoreFileName(), "shard-2-of-4.sqlite");
  auto flag = ResolveShard("1/3", 0, get);  // the flag wins
  ASSERT_OK_R(flag);
  EXPECT_EQ(flag->index, 1);
  EXPECT_EQ(flag->source, "--shard");
  env["SLURM_ARRAY_TASK_COUNT"] = "two";
  EXPECT_NE(ResolveShard("", 0, get).status().message().find("SLURM_ARRAY_TASK_COUNT"),
            std::string::npos);
  env = {{"JOB_COMPLETION_INDEX", "3"}};
  EXPECT_NE(ResolveShard("", 0, get).status().message().find("jobs.shards"), std::string::npos);
  auto k8s = ResolveShard("", 8, get);
  ASSERT_OK_R(k8s);
  EXPECT_EQ(k8s->index, 3);
  EXPECT_EQ(k8s->count, 8);
  env = {{"AWS_BATCH_JOB_ARRAY_INDEX", "9"}, {"AWS_BATCH_JOB_ARRAY_SIZE", "9"}};
  EXPECT_FALSE(ResolveShard("", 0, get).ok());  // index out of range
  env["AWS_BATCH_JOB_ARRAY_SIZE"] = "10";
  auto aws = ResolveShard("", 0, get);
  ASSERT_OK_R(aws);
  EXPECT_EQ(aws->index, 9);
  for (const char* bad : {"3", "3/3", "-1/2", "a/b", "1/0", ""}) {
    EXPECT_FALSE(ParseShard(bad).ok()) << bad;
  }
}

}  // namespace
}  // namespace agnav::jobs
