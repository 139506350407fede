// The spending limit (issue 33: policy.max_cost_usd): a run limited to
// about half its cost stops before a request that could take it past the
// limit, with exit 8, having spent no more than the limit (the requests in
// flight counted at their estimates); a rerun with a higher limit finishes
// with the unlimited run's metrics and sends no request twice; two shards
// under one limit (policy.max_cost_scope: run) spend no more than it in
// all, and under the default scope each spends its half. Against the fake
// provider on a virtual clock; priced so that each request costs $0.85.
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "base/file.h"
#include "jobs/run.h"
#include "jobs/status.h"
#include "store/spend_ledger.h"
#include "tests/fake_openai.h"
#include "tests/provider_fixture.h"
#include "tests/test_util.h"

namespace agnav::jobs {
namespace {

class BudgetTest : public testing::ProviderTest {
 protected:
  BudgetTest() : ProviderTest("sk-test-BUDGET-0123456789abcdef") {}
  void SetUp() override {
    ProviderTest::SetUp();
    ASSERT_OK(testing::SynthDataset(dir_, 8, /*scenes=*/2, /*seed=*/7));
    server_.Script({testing::Walk});
  }
  // 600 uncached + 400 cached prompt tokens and 50 completion tokens a
  // request (the fake's usage): $0.60 + $0.20 + $0.05.
  Json Priced(const std::string& run, double limit, const std::string& scope = "shard") {
    Json policy = {
        {"max_tokens", 200},
        {"price",
         {{"input_per_mtok", 1000}, {"cached_input_per_mtok", 500}, {"output_per_mtok", 1000}}}};
    if (limit > 0) policy["max_cost_usd"] = limit;
    policy["max_cost_scope"] = scope;
    Json root = Root(dir_, run, policy);
    root["jobs"] = {{"parallel", 4}};
    return root;
  }
  Result<RunSummary> RunShard(const Json& root, const std::string& shard) {
    auto c = RunConfig::FromJson(root, "test.yaml");
    if (!c.ok()) return c.status();
    c->shard = shard;
    return jobs::Run(*c, false, Hooks());
  }
  double Paid(const std::string& run, const std::string& shard, bool all) {
    auto t = store::SpendLedger::Read(dir_ / (run + "/spend.sqlite"), shard, all);
    EXPECT_TRUE(t.ok()) << t.status().ToString();
    return t.ok() ? t->paid_usd : -1;
  }
  testing::TempDir dir_;
};

TEST_F(BudgetTest, AHalfBudgetStopsTheRunAndAHigherOneFinishesIt) {
  auto unlimited = testing::RunTree(Priced("unlimited", 0), Hooks());
  ASSERT_TRUE(unlimited.ok()) << unlimited.status().ToString();
  ASSERT_EQ(unlimited->done, 8);
  const double full = unlimited->cost_usd;
  const size_t full_requests = server_.requests().size();
  ASSERT_NEAR(full, 0.85 * full_requests, 1e-9);
  const size_t before = server_.requests().size();

  const double limit = std::round(full / 2);
  auto stopped = testing::RunTree(Priced("run", limit), Hooks());
  ASSERT_FALSE(stopped.ok());
  EXPECT_EQ(stopped.status().code(), Status::Code::kOverBudget) << stopped.status().ToString();
  const std::string said = stopped.status().message();
  EXPECT_NE(said.find("budget reached: $"), std::string::npos) << said;
  EXPECT_NE(said.find(" spent; raise policy.max_cost_usd and rerun"), std::string::npos) << said;
  const double spent = Paid("run", "0/1", false);
  auto store_cost = InspectRun(dir_ / "run");
  ASSERT_TRUE(store_cost.ok());
  std::fprintf(stderr,
               "limit $%.2f of an unlimited run's $%.2f: stopped having spent $%.2f (the store's "
               "steps $%.2f), %d of 8 episodes done; %s\n",
               limit, full, spent, store_cost->total.usage.cost_usd, store_cost->total.done,
               said.c_str());
  EXPECT_LE(spent, limit + 1e-9);
  // Short of it by at most the 4 requests in flight and the one refused.
  EXPECT_GE(spent, limit - 5 * 1.2) << "stopped far short of the limit";
  EXPECT_LE(store_cost->total.usage.cost_usd, spent + 1e-9);
  EXPECT_LT(store_cost->total.done, 8);
  EXPECT_EQ(store_cost->total.failed, 0);
  testing::ExpectNoneFailed(dir_ / "run");
  // agnav status shows the spend against the limit.
  EXPECT_NE(store_cost->spend.line.find("of $" + std::to_string(int(limit)) +
                                        ".00 (policy.max_cost_usd)"),
            std::string::npos)
      << store_cost->spend.line;

  auto resumed = testing::RunTree(Priced("run", 2 * full), Hooks());
  ASSERT_TRUE(resumed.ok()) << resumed.status().ToString();
  EXPECT_EQ(resumed->done, 8);
  EXPECT_EQ(resumed->failed, 0);
  EXPECT_EQ(testing::StoredResults(dir_ / "run"), testing::StoredResults(dir_ / "unlimited"));
  // Not one request sent twice: the limited run and its resume sent, in
  // all, what the unlimited run sent.
  const std::vector<std::string> all = server_.requests();
  const std::vector<std::string> sent(all.begin() + before, all.end());
  EXPECT_EQ(std::set<std::string>(sent.begin(), sent.end()).size(), sent.size());
  EXPECT_EQ(sent.size(), full_requests);
  EXPECT_NEAR(Paid("run", "0/1", false), full, 1e-6);
}

// Two shards at once under one $8 limit (policy.max_cost_scope: run): they
// spend no more than $8 in all; under the default scope each has $4.
TEST_F(BudgetTest, TwoShardsUnderOneLimitSpendNoMoreThanIt) {
  for (const std::string scope : {"run", "shard"}) {
    const std::string run = "shards-" + scope;
    const Json root = Priced(run, 8, scope);
    Result<RunSummary> a = Status::Internal("not run"), b = Status::Internal("not run");
    std::thread other([&] { b = RunShard(root, "1/2"); });
    a = RunShard(root, "0/2");
    other.join();
    for (const auto* s : {&a, &b}) {
      EXPECT_FALSE(s->ok()) << scope;
      if (!s->ok()) {
        EXPECT_EQ(s->status().code(), Status::Code::kOverBudget)
            << scope << ": " << s->status().ToString();
      }
    }
    const double total = Paid(run, "", true);
    const double zero = Paid(run, "0/2", false), one = Paid(run, "1/2", false);
    std::fprintf(stderr, "2 shards, $8 (scope %s): $%.2f + $%.2f = $%.2f\n", scope.c_str(), zero,
                 one, total);
    EXPECT_LE(total, 8 + 1e-9) << scope;
    EXPECT_GE(total, 8 - 2 * 5 * 1.2) << scope;
    if (scope == "shard") {
      EXPECT_LE(zero, 4 + 1e-9);
      EXPECT_LE(one, 4 + 1e-9);
    }
  }
}

// A limit without prices would never be kept (every request costs $0): the
// config is refused, naming the keys.
TEST_F(BudgetTest, ALimitWithoutPricesIsRefused) {
  Json root = Root(dir_, "unpriced", {{"max_cost_usd", 10}});
  auto c = RunConfig::FromJson(root, "test.yaml");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("max_cost_usd needs price.input_per_mtok"), std::string::npos)
      << c.status().message();
}

// The CLI's exit code for a reached limit is 8, and the limit is no part of
// the run's identity: the same run resumes under another limit.
TEST_F(BudgetTest, TheCliExitsEightAndTheLimitIsNotTheIdentity) {
  const std::string config = testing::WriteConfigFile(dir_, "cli", Priced("cli", 3));
  ::setenv(testing::kFakeKeyEnv, key_.c_str(), 1);
  const int pid = testing::SpawnAgnav({"run", config});
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 8);
  Json higher = Priced("cli", 1000);
  auto a = RunConfig::FromJson(Priced("cli", 3), "a.yaml");
  auto b = RunConfig::FromJson(higher, "b.yaml");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->ToJson(), b->ToJson());
  const int again = testing::SpawnAgnav({"run", testing::WriteConfigFile(dir_, "cli2", higher)});
  ::waitpid(again, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

}  // namespace
}  // namespace agnav::jobs
