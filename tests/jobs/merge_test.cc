// Runs at scale: episodes in flight, merge, status, retries and stop signals.
#include "jobs/merge.h"
#include "jobs/status.h"

#include <csignal>
#include <filesystem>
#include <map>
#include <thread>

#include "base/file.h"
#include "base/stop_signal.h"
#include "jobs/scene_cache.h"
#include "report/rescore.h"
#include "store/run_store.h"
#include "tests/jobs/run_fixture.h"

namespace agnav::jobs {
namespace {

namespace fs = std::filesystem;

// Everything a run store holds of its episodes, as one comparable value.
Json Contents(const std::string& path) {
  auto store = store::RunStore::OpenReadOnly(path);
  EXPECT_TRUE(store.ok()) << store.status().ToString();
  if (!store.ok()) return nullptr;
  auto eps = (*store)->Episodes();
  EXPECT_TRUE(eps.ok());
  Json out = Json::object();
  for (const auto& e : *eps) {
    auto steps = (*store)->LoadSteps(e.episode_id);
    EXPECT_TRUE(steps.ok());
    Json s = Json::array();
    for (const auto& st : *steps) {
      s.push_back({st.step, st.pose_before, st.pose_after, st.tool_calls, st.path, st.actions});
    }
    out[std::to_string(e.episode_id)] = {
        {"status", e.status}, {"metrics", e.metrics}, {"info", e.info}, {"steps", s}};
  }
  return out;
}

// Episode contents without what differs between a run's attempts.
Json Results(const Json& contents) {
  Json out = Json::object();
  for (const auto& [id, e] : contents.items()) {
    out[id] = {{"status", e["status"]}, {"metrics", e["metrics"]}, {"steps", e["steps"]}};
  }
  return out;
}

TEST_F(RunTest, EpisodesInFlightGiveTheSequentialResults) {
  auto one = Config("random", "seq");
  ASSERT_OK_R(one);
  auto a = jobs::Run(*one, false);
  ASSERT_OK_R(a);
  auto four = Config("random", "par");
  ASSERT_OK_R(four);
  four->parallel = 4;
  four->scene_cache_mb = 0;  // every scene evicted once no episode holds it
  auto b = jobs::Run(*four, false);
  ASSERT_OK_R(b);
  EXPECT_EQ(b->done, 20);
  EXPECT_EQ(b->decision_steps, a->decision_steps);
  EXPECT_EQ(b->aggregate, a->aggregate);
  EXPECT_EQ(Results(Contents(*dir_ / "par/run.sqlite")),
            Results(Contents(*dir_ / "seq/run.sqlite")));
}

TEST_F(RunTest, SceneCacheLoadsEachSceneOnceForAllAcquirers) {
  auto dataset = store::Dataset::Open(*dir_ / "ds", false);
  ASSERT_OK_R(dataset);
  SceneCache cache(dataset->get(), size_t(1) << 40);
  std::vector<std::shared_ptr<const sim::SceneSession>> got(8);
  std::vector<std::thread> threads;
  for (int i = 0; i < 8; ++i) {
    threads.emplace_back([&, i] {
      auto s = cache.Acquire(i % 2 ? "synth_000" : "synth_001");
      if (s.ok()) got[i] = *s;
    });
  }
  for (auto& t : threads) t.join();
  for (int i = 0; i < 8; ++i) {
    ASSERT_NE(got[i], nullptr);
    EXPECT_EQ(got[i], got[i % 2]);
  }
  EXPECT_EQ(cache.stats().loads, 2);
  EXPECT_EQ(cache.stats().hits, 6);
  // A budget of nothing keeps no scene that is not held.
  SceneCache tiny(dataset->get(), 0);
  { ASSERT_OK_R(tiny.Acquire("synth_000")); }  // released at once
  auto held = tiny.Acquire("synth_001");       // its load evicts synth_000
  ASSERT_OK_R(held);
  EXPECT_EQ(tiny.stats().evictions, 1);
  ASSERT_OK_R(tiny.Acquire("synth_000"));  // loaded again
  EXPECT_EQ(tiny.stats().loads, 3);
  EXPECT_EQ(held->get(), tiny.Acquire("synth_001")->get());  // in use: never evicted
  auto missing = tiny.Acquire("no_such_scene");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("no_such_scene"), std::string::npos);
}

// Three shards merged = the unsharded run; merging again changes nothing.
TEST_F(RunTest, MergeOfAllShardsIsTheWholeRunAndIdempotent) {
  auto whole = Config("random", "m-whole");
  ASSERT_OK_R(whole);
  ASSERT_OK_R(jobs::Run(*whole, false));
  auto sharded = Config("random", "m-sharded");
  ASSERT_OK_R(sharded);
  const std::string dir = *dir_ / "m-sharded";
  for (const char* shard : {"0/3", "2/3"}) {
    sharded->shard = shard;
    sharded->parallel = 2;
    ASSERT_OK_R(jobs::Run(*sharded, false));
  }
  // A partial merge names what is missing; report and rescore read it.
  auto partial = Merge(dir);
  ASSERT_OK_R(partial);
  EXPECT_EQ(partial->missing_shards, std::vector<int>{1});
  EXPECT_EQ(partial->episodes, 20);
  EXPECT_EQ(partial->done + partial->unfinished, 20);
  EXPECT_EQ(static_cast<int>(partial->missing.size()), partial->unfinished);
  auto status = InspectRun(dir);
  ASSERT_OK_R(status);
  EXPECT_EQ(status->shard_count, 3);
  EXPECT_EQ(status->missing_shards, std::vector<int>{1});
  EXPECT_EQ(status->total.done, partial->done);
  EXPECT_TRUE(status->merged);

  sharded->shard = "1/3";
  ASSERT_OK_R(jobs::Run(*sharded, false));
  auto status2 = InspectRun(dir);
  ASSERT_OK_R(status2);
  EXPECT_TRUE(status2->merge_stale || status2->total.done == 20);
  auto merged = Merge(dir);
  ASSERT_OK_R(merged);
  EXPECT_TRUE(merged->missing_shards.empty());
  EXPECT_EQ(merged->done, 20);
  const Json once = Contents(dir + "/run.sqlite");
  EXPECT_EQ(Results(once), Results(Contents(*dir_ / "m-whole/run.sqlite")));
  ASSERT_OK_R(Merge(dir));
  EXPECT_EQ(Contents(dir + "/run.sqlite"), once);  // merge twice = merge once
  auto store = report::OpenRun(dir);
  ASSERT_OK_R(store);
  auto info = (*store)->RunInfo();
  ASSERT_OK_R(info);
  EXPECT_TRUE(info->count("merged_from"));
  EXPECT_EQ(info->at("run_id").size(), 64u);
  EXPECT_FALSE(fs::exists(dir + "/run.sqlite.merging"));
  // The merge is not a store to run into (a later merge would overwrite it).
  sharded->shard = "";
  auto into_merge = jobs::Run(*sharded, false);
  ASSERT_FALSE(into_merge.ok());
  EXPECT_NE(into_merge.status().message().find("a merge of the run's shards"), std::string::npos)
      << into_merge.status().message();
}

TEST_F(RunTest, MergeRefusesAShardOfAnotherRun) {
  auto a = Config("random", "x-a");
  ASSERT_OK_R(a);
  auto b = Config("random", "x-b");
  ASSERT_OK_R(b);
  b->harness.sim.max_decisions = 5;
  for (const char* shard : {"0/2", "1/2"}) {
    a->shard = shard;
    b->shard = shard;
    ASSERT_OK_R(jobs::Run(*a, false));
    ASSERT_OK_R(jobs::Run(*b, false));
  }
  // Before any merge, readers say the run needs one.
  auto unmerged = report::OpenRun(*dir_ / "x-a");
  ASSERT_FALSE(unmerged.ok());
  EXPECT_NE(unmerged.status().message().find("agnav merge"), std::string::npos);
  fs::copy_file(*dir_ / "x-b/shard-1-of-2.sqlite", *dir_ / "x-a/shard-1-of-2.sqlite",
                fs::copy_options::overwrite_existing);
  auto refused = Merge(*dir_ / "x-a");
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("shard-1-of-2.sqlite: a shard of another run"),
            std::string::npos)
      << refused.status().message();
  EXPECT_NE(refused.status().message().find("sim.max_decisions: 25 -> 5"), std::string::npos)
      << refused.status().message();
  EXPECT_FALSE(FileExists(*dir_ / "x-a/run.sqlite"));  // nothing half-written
  // Shard files of two splits are refused too.
  fs::copy_file(*dir_ / "x-b/shard-0-of-2.sqlite", *dir_ / "x-b/shard-0-of-4.sqlite");
  auto splits = Merge(*dir_ / "x-b");
  ASSERT_FALSE(splits.ok());
  EXPECT_NE(splits.status().message().find("shard files of 2, 4 shards"), std::string::npos)
      << splits.status().message();
}

// A scene that will not load fails its episodes; they are retried on later
// starts up to jobs.max_attempts, then reported, never dropped.
TEST_F(RunTest, FailedEpisodesAreRetriedUpToTheLimitThenReported) {
  testing::TempDir work;
  fs::copy(*dir_ / "ds", work / "ds", fs::copy_options::recursive);
  const std::string pack = work / "ds/scenes/synth_001.agscene";
  const std::string saved = work / "saved.agscene";
  fs::copy_file(pack, saved);
  fs::resize_file(pack, fs::file_size(pack) / 2);  // torn
  auto c = Config("random", "retry");
  ASSERT_OK_R(c);
  c->dataset = work / "ds";
  c->run_dir = work / "retry";
  c->max_attempts = 2;
  auto first = jobs::Run(*c, false);
  ASSERT_OK_R(first);
  ASSERT_GT(first->failed, 0);
  EXPECT_EQ(first->done + first->failed, 20);
  EXPECT_EQ(first->failed_final, 0);
  ASSERT_FALSE(first->failures.empty());
  EXPECT_NE(first->failures[0].second.find("synth_001"), std::string::npos)
      << first->failures[0].second;
  auto second = jobs::Run(*c, false);  // retried once more: now out of attempts
  ASSERT_OK_R(second);
  EXPECT_EQ(second->failed, first->failed);
  EXPECT_EQ(second->failed_final, first->failed);
  auto status = InspectRun(c->run_dir);
  ASSERT_OK_R(status);
  EXPECT_EQ(status->total.failed_final, first->failed);
  ASSERT_EQ(status->total.failures.size(), static_cast<size_t>(first->failed));
  EXPECT_EQ(status->total.failures[0].failures, 2);
  auto third = jobs::Run(*c, false);  // not tried again, still reported
  ASSERT_OK_R(third);
  EXPECT_EQ(third->failed_final, first->failed);
  EXPECT_EQ(third->decision_steps, 0);
  // Repaired and allowed one more attempt, they finish.
  fs::copy_file(saved, pack, fs::copy_options::overwrite_existing);
  c->max_attempts = 3;
  auto fourth = jobs::Run(*c, false);
  ASSERT_OK_R(fourth);
  EXPECT_EQ(fourth->done, 20);
  EXPECT_EQ(fourth->failed, 0);
}

// A stop signal mid-run: the steps in flight are committed, the run says it
// was stopped, and the next start finishes with the uninterrupted results.
TEST_F(RunTest, StopSignalCommitsTheStepsInFlightAndTheRunResumes) {
  auto whole = Config("random", "s-whole");
  ASSERT_OK_R(whole);
  ASSERT_OK_R(jobs::Run(*whole, false));
  auto c = Config("random", "s-stopped");
  ASSERT_OK_R(c);
  c->parallel = 2;
  const std::string path = *dir_ / "s-stopped/run.sqlite";
  std::atomic<bool> done{false};
  std::thread signaller([&] {
    while (!done) {
      auto store = store::RunStore::OpenReadOnly(path);
      if (store.ok()) {
        auto usage = (*store)->StepUsage();
        if (usage.ok() && usage->steps >= 5) {
          RequestStop(SIGUSR1);
          return;
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  auto stopped = jobs::Run(*c, false);
  done = true;
  signaller.join();
  ClearStopSignal();
  ASSERT_OK_R(stopped);
  EXPECT_EQ(stopped->stopped_by, "SIGUSR1");
  EXPECT_GT(stopped->unfinished, 0);
  EXPECT_LT(stopped->done, 20);
  auto resumed = jobs::Run(*c, false);
  ASSERT_OK_R(resumed);
  EXPECT_EQ(resumed->stopped_by, "");
  EXPECT_EQ(resumed->done, 20);
  EXPECT_EQ(Results(Contents(path)), Results(Contents(*dir_ / "s-whole/run.sqlite")));
}

}  // namespace
}  // namespace agnav::jobs
