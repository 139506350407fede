#include "store/run_store.h"

#include <atomic>
#include <thread>

#include "base/sha256.h"
#include "store/sqlite.h"
#include "tests/test_util.h"

namespace agnav::store {
namespace {

std::vector<RunEpisode> Episodes(std::vector<int64_t> ids) {
  std::vector<RunEpisode> out;
  for (int64_t id : ids) out.push_back({id, "scene"});
  return out;
}

// Reopening a run with another config or episode set is refused, naming
// what differs; readers open it read-only and see what the writer committed.
TEST(RunStoreTest, IdentityIsCheckedAndTheRefusalNamesTheDifference) {
  testing::TempDir dir;
  const std::string path = dir / "run.sqlite";
  Json config = {{"sim", {{"views", 4}, {"width", 512}}}, {"policy", {{"model", "a"}}}};
  {
    auto s = RunStore::Open(path, true);
    ASSERT_OK_R(s);
    ASSERT_OK((*s)->Initialise(config, "sha-1", Episodes({1, 2, 3})));
    ASSERT_OK((*s)->Initialise(config, "sha-1", Episodes({3, 2, 1})));  // same set: fine
  }
  auto s = RunStore::Open(path, false);
  ASSERT_OK_R(s);
  Json other = config;
  other["sim"]["width"] = 256;
  other["policy"].erase("model");
  Status st = (*s)->Initialise(other, "sha-2", Episodes({1, 2, 3}));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("policy.model: \"a\" -> (none); sim.width: 512 -> 256"),
            std::string::npos)
      << st.message();
  st = (*s)->Initialise(config, "sha-1", Episodes({2, 3, 4, 5}));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("another episode set (2 new: 4, 5; 1 gone: 1)"), std::string::npos)
      << st.message();
  auto reader = RunStore::OpenReadOnly(path);
  ASSERT_OK_R(reader);
  auto eps = (*reader)->Episodes();
  ASSERT_OK_R(eps);
  EXPECT_EQ(eps->size(), 3u);
  EXPECT_FALSE(RunStore::OpenReadOnly(dir / "missing.sqlite").ok());
}

// Concurrent writers: threads that share one store and processes' worth of
// separate connections commit to one shard file at once, with a reader
// polling it; no step is lost or torn (row counts and checksums match).
// Regression: two version numbers, one never updated by migration 2.
TEST(RunStoreTest, TheStoredVersionIsTheSchemas) {
  testing::TempDir dir;
  auto s = RunStore::Open(dir / "run.sqlite", true);
  ASSERT_OK_R(s);
  ASSERT_OK((*s)->Initialise(Json::object(), "sha", {}));
  EXPECT_EQ((*(*s)->RunInfo())["version"], std::to_string(RunStoreVersion()));
  auto db = Db::Open(dir / "run.sqlite", {});
  EXPECT_EQ(*(*db)->SchemaVersion("run_store"), RunStoreVersion());
  EXPECT_EQ(RunStoreVersion(), 3);
}

// A run made before batch mode (schema 2: no batches table) is still read
// as it is by status, report and rescore, its batches none; a schema before
// 2 or after this build's is refused by name.
TEST(RunStoreTest, ReadersTakeAStoreMadeBeforeBatchModeAsItIs) {
  testing::TempDir dir;
  const std::string path = dir / "run.sqlite";
  {
    auto s = RunStore::Open(path, true);
    ASSERT_OK_R(s);
    ASSERT_OK((*s)->Initialise(Json::object(), "sha", Episodes({1, 2})));
  }
  auto set_version = [&](int version, const char* also) {
    auto db = Db::Open(path, {});
    ASSERT_OK_R(db);
    ASSERT_OK((*db)->ExecScript(std::string(also) + "UPDATE schema_version SET version = " +
                                std::to_string(version) + " WHERE name = 'run_store';"));
  };
  set_version(2, "DROP TABLE batches;");
  auto reader = RunStore::OpenReadOnly(path);
  ASSERT_OK_R(reader);
  auto eps = (*reader)->Episodes();
  ASSERT_OK_R(eps);
  EXPECT_EQ(eps->size(), 2u);
  auto batches = (*reader)->Batches();
  ASSERT_OK_R(batches);
  EXPECT_TRUE(batches->empty());
  reader->reset();
  for (int version : {1, RunStoreVersion() + 1}) {
    set_version(version, "");
    auto refused = RunStore::OpenReadOnly(path);
    ASSERT_FALSE(refused.ok()) << version;
    EXPECT_NE(refused.status().message().find(path + ": run store schema version " +
                                              std::to_string(version)),
              std::string::npos)
        << refused.status().message();
  }
}

TEST(RunStoreTest, ConcurrentWritersLoseNothing) {
  testing::TempDir dir;
  const std::string path = dir / "shard-0-of-1.sqlite";
  constexpr int kWriters = 6, kEpisodesEach = 4, kSteps = 40;
  std::vector<RunEpisode> all;
  for (int w = 0; w < kWriters; ++w) {
    for (int e = 0; e < kEpisodesEach; ++e) all.push_back({w * 100 + e, "scene"});
  }
  {
    auto s = RunStore::Open(path, true);
    ASSERT_OK_R(s);
    ASSERT_OK((*s)->Initialise(Json::object(), "sha", all));
  }
  auto step_of = [](int64_t episode, int step) {
    StepRecord r;
    r.episode_id = episode;
    r.step = step;
    r.pose_before = {{"position", {episode, step, 0}}, {"yaw", 0.5}};
    r.pose_after = r.pose_before;
    r.vlm_calls = Json::array({{{"usage", {{"prompt_tokens", 100}, {"cost_usd", 0.01}}}}});
    r.path = Json::array();
    for (int i = 0; i < 50; ++i) r.path.push_back({episode * 0.1, step * 0.01, i, 1.5, false});
    r.actions = step % 7;
    return r;
  };
  auto shared = RunStore::Open(path, false);  // writers 0-2 share it, 3-5 have their own
  ASSERT_OK_R(shared);
  std::atomic<bool> writing{true};
  std::atomic<int> errors{0}, reads{0};
  std::vector<std::thread> threads;
  for (int w = 0; w < kWriters; ++w) {
    threads.emplace_back([&, w] {
      std::unique_ptr<RunStore> own;
      RunStore* store = shared->get();
      if (w >= 3) {
        auto s = RunStore::Open(path, false);
        if (!s.ok()) {
          ++errors;
          return;
        }
        own = std::move(*s);
        store = own.get();
      }
      for (int e = 0; e < kEpisodesEach; ++e) {
        const int64_t id = w * 100 + e;
        if (!store->BeginEpisode(id, {{"n", id}}).ok()) ++errors;
        for (int k = 0; k < kSteps; ++k) {
          if (!store->CommitStep(step_of(id, k)).ok()) ++errors;
        }
        RunEpisode done{id, "scene", kEpisodeDone};
        done.metrics = {{"success", 1.0}};
        if (!store->FinishEpisode(done).ok()) ++errors;
      }
    });
  }
  std::thread reader([&] {
    while (writing) {
      auto r = RunStore::OpenReadOnly(path);
      if (r.ok() && (*r)->StepUsage().ok()) ++reads;
    }
  });
  for (auto& t : threads) t.join();
  writing = false;
  reader.join();
  EXPECT_EQ(errors, 0);
  EXPECT_GT(reads, 0);
  auto check = RunStore::OpenReadOnly(path);
  ASSERT_OK_R(check);
  auto usage = (*check)->StepUsage();
  ASSERT_OK_R(usage);
  EXPECT_EQ(usage->steps, kWriters * kEpisodesEach * kSteps);
  EXPECT_EQ(usage->requests, kWriters * kEpisodesEach * kSteps);
  EXPECT_EQ(usage->prompt_tokens, 100 * kWriters * kEpisodesEach * kSteps);
  auto eps = (*check)->Episodes();
  ASSERT_OK_R(eps);
  std::string want, got;
  for (const auto& e : *eps) {
    EXPECT_EQ(e.status, kEpisodeDone) << e.episode_id;
    auto steps = (*check)->LoadSteps(e.episode_id);
    ASSERT_OK_R(steps);
    ASSERT_EQ(steps->size(), static_cast<size_t>(kSteps));
    for (int k = 0; k < kSteps; ++k) {
      const StepRecord x = step_of(e.episode_id, k);
      want += x.pose_before.dump() + x.path.dump() + std::to_string(x.actions);
      const StepRecord& y = (*steps)[k];
      got += y.pose_before.dump() + y.path.dump() + std::to_string(y.actions);
    }
  }
  EXPECT_EQ(Sha256Hex(std::string_view(got)), Sha256Hex(std::string_view(want)));
}

}  // namespace
}  // namespace agnav::store
