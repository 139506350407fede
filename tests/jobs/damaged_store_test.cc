// Broken stores under a run: a damaged response cache or run store is
// refused and named, with no episode failed and nothing more written to it;
// `agnav cache salvage` recovers what can be read; a full disk (the
// fault-injecting VFS, store/fault_vfs.h) stops the run with "disk full",
// and a cache that cannot be written keeps its paid answers until it can.
#include <httplib.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <random>
#include <set>

#include "base/file.h"
#include "base/sha256.h"
#include "jobs/run.h"
#include "store/fault_vfs.h"
#include "store/response_cache.h"
#include "store/run_store.h"
#include "store/sqlite.h"
#include "tests/fake_openai.h"
#include "tests/provider_fixture.h"
#include "tests/test_util.h"

namespace agnav::jobs {
namespace {

namespace fs = std::filesystem;
using testing::FakeServer;
using testing::Walk;

// Overwrites page `page` (1-based) of an SQLite file with random bytes.
void DamagePage(const std::string& path, int64_t page, uint32_t seed) {
  std::string bytes = *ReadFile(path);
  const size_t size = 4096;
  ASSERT_LE(page * size, bytes.size()) << path;
  std::mt19937 rng(seed);
  for (size_t i = 0; i < size; ++i) bytes[(page - 1) * size + i] = static_cast<char>(rng());
  ASSERT_TRUE(WriteFileAtomic(path, bytes).ok());
}

int64_t RootPage(const std::string& path, const std::string& name) {
  store::Db::Options o;
  o.read_only = true;
  o.create = false;
  auto db = store::Db::Open(path, o);
  auto q = (*db)->Prepare("SELECT rootpage FROM sqlite_master WHERE name = '" + name + "'");
  auto row = q->Step();
  return row.ok() && *row ? q->ColumnInt(0) : 0;
}

class DamagedStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // The fault VFS serves every database opened from here on (disarmed).
    store::SetStoreFaults({});
    store::ClearStoreFaults();
    ASSERT_OK(testing::SynthDataset(dir_, 6));
    server_.Script({[this](const httplib::Request& q, httplib::Response& r) {
      ++answered_;
      if (quota_after_ > 0 && answered_ > quota_after_) {
        r.status = 429;
        r.set_content(R"({"error":{"message":"quota","code":"insufficient_quota"}})",
                      "application/json");
        return;
      }
      if (on_request_) on_request_(answered_);
      Walk(q, r);
    }});
  }
  void TearDown() override { store::ClearStoreFaults(); }
  RunConfig Config(const std::string& run, Json cache = Json::object()) {
    // A local server: no key.
    Json root = testing::FakeProviderRoot(dir_, run, server_.base_url(),
                                          {{"api_key_env", ""}, {"max_retries", 0}});
    root["cache"] = cache;
    auto c = RunConfig::FromJson(root, "test.yaml");
    EXPECT_TRUE(c.ok()) << c.status().ToString();
    return *c;
  }
  std::vector<store::RunEpisode> Episodes(const std::string& run) {
    return testing::StoredEpisodes(dir_ / run);
  }
  // Runs into `run` until the quota stops it after `answers` answers.
  void RunUntilQuota(const std::string& run, int answers) {
    quota_after_ = answers;
    auto s = jobs::Run(Config(run), false);
    ASSERT_FALSE(s.ok());
    ASSERT_EQ(s.status().code(), Status::Code::kResourceExhausted) << s.status().ToString();
    quota_after_ = 0;
  }

  testing::TempDir dir_;
  FakeServer server_;
  std::atomic<int> answered_{0};
  int quota_after_ = 0;
  std::function<void(int)> on_request_;
};

TEST_F(DamagedStoreTest, ADamagedCacheIsRefusedNamedAndSalvaged) {
  RunUntilQuota("run", 7);
  const std::string cache = dir_ / "run/responses.sqlite";
  for (const auto& [name, page] :
       {std::pair{"a data page", int64_t(0)}, std::pair{"an index page", int64_t(-1)}}) {
    SCOPED_TRACE(name);
    fs::copy_file(cache, dir_ / "good.sqlite", fs::copy_options::overwrite_existing);
    const int64_t target =
        page == -1 ? RootPage(cache, "sqlite_autoindex_responses_1") : RootPage(cache, "responses");
    ASSERT_GT(target, 1);
    DamagePage(cache, target, 7);
    const std::string before = Sha256Hex(*ReadFile(cache));
    const auto failures_before = Episodes("run");
    const int sent = answered_;
    auto s = jobs::Run(Config("run"), false);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.status().code(), Status::Code::kDataLoss);
    const std::string m = s.status().message();
    EXPECT_NE(m.find(cache + " is damaged"), std::string::npos) << m;
    EXPECT_NE(m.find("agnav cache salvage " + cache), std::string::npos) << m;
    EXPECT_EQ(answered_, sent);                      // nothing asked
    EXPECT_EQ(Sha256Hex(*ReadFile(cache)), before);  // nothing written
    const auto after = Episodes("run");
    for (size_t i = 0; i < after.size(); ++i) {
      EXPECT_EQ(after[i].failures, failures_before[i].failures);
      EXPECT_NE(after[i].status, store::kEpisodeFailed);
    }
    auto verify = store::ResponseCache::Verify(cache);
    ASSERT_OK_R(verify);
    EXPECT_FALSE(verify->ok());
    fs::copy_file(dir_ / "good.sqlite", cache, fs::copy_options::overwrite_existing);
  }
  // Salvage: one image whose bytes no longer match its hash, and a damaged
  // page at the end of the file; what can be read and checked is copied.
  {
    store::Db::Options o;
    auto db = store::Db::Open(cache, o);
    ASSERT_OK_R(db);
    ASSERT_OK((*db)->ExecScript(
        "UPDATE images SET bytes = X'00' WHERE rowid = (SELECT MIN(rowid) FROM images)"));
  }
  DamagePage(cache, int64_t(*FileSize(cache)) / 4096, 9);
  EXPECT_FALSE(store::ResponseCache::Verify(cache)->ok());
  auto salvaged = store::ResponseCache::Salvage(cache, dir_ / "salvaged.sqlite");
  ASSERT_OK_R(salvaged);
  std::fprintf(stderr, "salvaged %lld responses (%lld lost), %lld images (%lld lost)\n",
               (long long)salvaged->entries, (long long)salvaged->entries_lost,
               (long long)salvaged->images, (long long)salvaged->images_lost);
  EXPECT_GT(salvaged->entries, 0);
  EXPECT_GT(salvaged->images, 0);
  EXPECT_GE(salvaged->images_lost, 1);
  auto clean = store::ResponseCache::Verify(dir_ / "salvaged.sqlite");
  ASSERT_OK_R(clean);
  EXPECT_TRUE(clean->ok()) << clean->problems[0];
  auto resumed = jobs::Run(Config("run", {{"path", dir_ / "salvaged.sqlite"}}), false);
  ASSERT_OK_R(resumed);
  EXPECT_EQ(resumed->done, 6);
  // The same results as a run that was never interrupted.
  auto fresh = jobs::Run(Config("fresh"), false);
  ASSERT_OK_R(fresh);
  auto a = Episodes("run"), b = Episodes("fresh");
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].metrics, b[i].metrics);
}

TEST_F(DamagedStoreTest, ADamagedRunStoreIsRefusedWithWhatToDo) {
  RunUntilQuota("run", 7);
  const std::string path = dir_ / "run/run.sqlite";
  DamagePage(path, RootPage(path, "steps"), 3);
  const int sent = answered_;
  auto s = jobs::Run(Config("run"), false);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), Status::Code::kDataLoss);
  EXPECT_NE(s.status().message().find(path + " is damaged"), std::string::npos);
  EXPECT_NE(s.status().message().find("--force-new"), std::string::npos);
  EXPECT_EQ(answered_, sent);
}

// The disk fills while steps commit: the run stops with "disk full" (not
// the quota's exit code), and once space is back it resumes to the results
// of an uninterrupted run without asking anything twice.
TEST_F(DamagedStoreTest, ADiskThatFillsStopsTheRunAndItResumes) {
  std::set<std::string> bodies;
  store::StoreFaults f;
  f.writes_before_full = 25;
  f.path_part = "full/run.sqlite";
  store::SetStoreFaults(f);
  auto s = jobs::Run(Config("full"), false);
  store::ClearStoreFaults();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), Status::Code::kIoError) << s.status().ToString();
  EXPECT_NE(s.status().message().find("disk full: free space and rerun to resume"),
            std::string::npos)
      << s.status().message();
  for (const auto& q : server_.requests()) bodies.insert(q);
  const size_t before = server_.requests().size();
  auto resumed = jobs::Run(Config("full"), false);
  ASSERT_OK_R(resumed);
  EXPECT_EQ(resumed->done, 6);
  auto all = server_.requests();
  for (size_t i = before; i < all.size(); ++i) EXPECT_FALSE(bodies.count(all[i])) << i;
  auto fresh = jobs::Run(Config("fresh"), false);
  ASSERT_OK_R(fresh);
  auto a = Episodes("full"), b = Episodes("fresh");
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].metrics, b[i].metrics);
}

// The cache cannot be written for a while (its disk is full): the paid
// answers are kept in memory and written once it can be; nothing is lost.
TEST_F(DamagedStoreTest, PaidAnswersAreKeptUntilTheCacheCanBeWritten) {
  store::StoreFaults f;
  f.writes_before_full = 0;
  f.path_part = "kept/responses.sqlite";
  on_request_ = [f](int n) {
    if (n == 1) store::SetStoreFaults(f);  // the answers of requests 1-5 cannot be written
    if (n == 6) store::ClearStoreFaults();
  };
  auto s = jobs::Run(Config("kept"), false);
  ASSERT_OK_R(s);
  EXPECT_EQ(s->done, 6);
  const int64_t sent = s->requests;
  auto cache = store::ResponseCache::Open(dir_ / "kept/responses.sqlite", false);
  ASSERT_OK_R(cache);
  auto stats = (*cache)->Stats();
  EXPECT_EQ(stats->entries, sent);  // every paid answer is in the file
  cache->reset();
  // Replayed from it: nothing asked.
  auto replay = jobs::Run(
      Config("replay", {{"path", dir_ / "kept/responses.sqlite"}, {"mode", "replay"}}), false);
  ASSERT_OK_R(replay);
  EXPECT_EQ(replay->done, 6);
  EXPECT_EQ(replay->requests, 0);
}

}  // namespace
}  // namespace agnav::jobs
