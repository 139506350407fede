// policy.mode: batch against the fake Batch API on loopback (real HTTP
// through libcurl, a real run store and cache): the same results, keys and
// request bodies as online mode; a kill -9 while a batch is in flight pays
// for nothing twice; an expired batch sends only what it did not complete;
// a round over the provider's limits is split; batch cost is half.
#include <signal.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include "base/clock.h"
#include "base/sha256.h"
#include "jobs/run.h"
#include "report/tables.h"
#include "store/response_cache.h"
#include "store/run_store.h"
#include "store/spend_ledger.h"
#include "store/sqlite.h"
#include "tests/fake_batch.h"
#include "tests/fake_openai.h"
#include "tests/jobs/run_fixture.h"
#include "tests/provider_fixture.h"
#include "tests/test_util.h"
#include "vlm/batch.h"
#include "vlm/cached_policy.h"

namespace agnav {
namespace {

using testing::Call;
using testing::Completion;
using testing::FakeBatchServer;

// The scripted model: a function of the request body alone (so online and
// batch answer alike, in any order): a depth query on a step's first turn,
// then a move straight ahead; its text names the request.
FakeBatchServer::Reply Scripted(const Json& body) {
  int turns = 0;
  for (const auto& m : body["messages"]) turns += m["role"] == "assistant";
  const std::string id = Sha256Hex(std::string_view(body.dump())).substr(0, 12);
  Json call = turns == 0 ? Call("q", "query_depth", R"({"points":[{"view":0,"u":0.5,"v":0.8}]})")
                         : Call("m", "move_to", R"({"view":0,"u":0.5,"v":0.8})");
  return {200, Completion({{"content", "r:" + id}, {"tool_calls", {call}}})};
}

FakeBatchServer::Reply StopAtOnce(const Json&) {
  return {200, Completion({{"content", "done"}, {"tool_calls", {Call("s", "stop", "{}")}}})};
}

// The jobs tests' two synthetic apartments with 20 episodes.
class BatchTest : public jobs::RunTest {
 protected:
  void SetUp() override { ::setenv("AGNAV_BATCH_KEY", "sk-batch-SECRET-77", 1); }

  Json Root(const FakeBatchServer& server, const std::string& run, const std::string& mode) {
    Json root = testing::FakeProviderRoot(
        *dir_, run, server.base_url(),
        {{"api_key_env", "AGNAV_BATCH_KEY"},
         {"timeout_s", 10},
         {"mode", mode},
         {"batch_poll_initial_s", 0.2},
         {"batch_poll_max_s", 0.5},
         {"price",
          {{"input_per_mtok", 2.0}, {"cached_input_per_mtok", 0.5}, {"output_per_mtok", 8.0}}}});
    root["sim"]["max_decisions"] = 3;
    root["jobs"] = {{"parallel", "all"}};
    return root;
  }
  static Result<jobs::RunSummary> RunRoot(const Json& root, const vlm::OpenAiHooks& hooks = {}) {
    return testing::RunTree(root, hooks);
  }
  // Hooks on a virtual clock that `server` keeps too: the run's sleeps (the
  // waits between polls) advance it at once, so a round's latency and the
  // polls' backoff cost no real time, and the rounds are what they would be.
  static vlm::OpenAiHooks VirtualClock(FakeBatchServer& server) {
    auto now = std::make_shared<std::atomic<double>>(0.0);
    server.set_clock([now] { return now->load(); });
    vlm::OpenAiHooks h;
    h.sleep = [now](double s) {
      if (s > 0) now->fetch_add(s);
    };
    h.clock = [now] { return now->load(); };
    return h;
  }
  // Every episode's status, metrics and steps (what a report reads).
  static Json Results(const std::string& run) { return testing::StoredResults(*dir_ / run); }
  static std::set<std::string> CacheKeys(const std::string& path) {
    store::Db::Options o;
    o.create = false;
    o.read_only = true;
    auto db = store::Db::Open(path, o);
    EXPECT_TRUE(db.ok()) << db.status().ToString();
    std::set<std::string> out;
    if (!db.ok()) return out;
    auto q = (*db)->Prepare("SELECT key FROM responses");
    while (true) {
      auto row = q->Step();
      if (!row.ok() || !*row) break;
      out.insert(q->ColumnText(0));
    }
    return out;
  }
  static int Wait(int pid) {
    int status = 0;
    ::waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
};

TEST_F(BatchTest, TwentyEpisodesInBatchModeMatchTheOnlineRunAtHalfTheCost) {
  FakeBatchServer server(Scripted);
  server.set_latency_s(2.0);
  const vlm::OpenAiHooks hooks = VirtualClock(server);
  // Each mode into its own run directory and cache file, timed.
  auto run = [&](const std::string& mode, double* seconds) {
    Json root = Root(server, mode, mode);
    root["cache"] = {{"path", *dir_ / (mode + ".sqlite")}};
    Stopwatch time;
    auto r = RunRoot(root, hooks);
    *seconds = time.Seconds();
    return r;
  };
  double online_s = 0, batch_s = 0;
  auto a = run("online", &online_s);
  ASSERT_OK_R(a);
  auto b = run("batch", &batch_s);
  ASSERT_OK_R(b);
  EXPECT_EQ(a->done, 20);
  EXPECT_EQ(b->done, 20);

  // The same episodes, step for step.
  EXPECT_EQ(Results("batch"), Results("online"));
  // The same requests: cache keys, and bodies as sent (the fake saw them).
  const std::set<std::string> keys = CacheKeys(*dir_ / "online.sqlite");
  EXPECT_EQ(CacheKeys(*dir_ / "batch.sqlite"), keys);
  EXPECT_EQ(keys.size(), static_cast<size_t>(a->requests));
  std::multiset<std::string> batched;
  size_t first_round = 0;
  for (const auto& x : server.batches()) {
    batched.insert(x.bodies.begin(), x.bodies.end());
    if (first_round == 0) first_round = x.custom_ids.size();
    for (const std::string& id : x.custom_ids) EXPECT_TRUE(keys.count(id)) << id;
  }
  const auto sent_online = server.online_bodies();
  EXPECT_EQ(batched, std::multiset<std::string>(sent_online.begin(), sent_online.end()));
  // ... and as `agnav cache show` prints them from either cache, byte for byte.
  int shown = 0;
  for (const std::string& key : keys) {
    if (shown++ == 6) break;
    auto x = testing::RunAgnavArgs({"cache", "show", *dir_ / "online.sqlite", key, "--json"});
    auto y = testing::RunAgnavArgs({"cache", "show", *dir_ / "batch.sqlite", key, "--json"});
    ASSERT_EQ(x.exit_code, 0) << x.err;
    ASSERT_EQ(y.exit_code, 0) << y.err;
    const Json jx = Json::parse(x.out), jy = Json::parse(y.out);
    EXPECT_EQ(jx["request"].dump(), jy["request"].dump()) << key;
  }

  // Rounds: one request per unfinished episode (20), one round per turn.
  EXPECT_EQ(first_round, 20u);
  EXPECT_EQ(b->batch_requests, a->requests);
  EXPECT_EQ(b->batch_rounds, static_cast<int>(server.batches().size()));
  EXPECT_EQ(b->requests, a->requests);
  EXPECT_EQ(server.resubmitted(), 0);

  // Cost as billed: the same tokens at half the price.
  EXPECT_EQ(b->prompt_tokens, a->prompt_tokens);
  EXPECT_EQ(b->completion_tokens, a->completion_tokens);
  EXPECT_GT(a->cost_usd, 0);
  EXPECT_NEAR(b->cost_usd, 0.5 * a->cost_usd, 1e-12);
  auto ra = report::LoadRunReport(*dir_ / "online", std::nullopt);
  auto rb = report::LoadRunReport(*dir_ / "batch", std::nullopt);
  ASSERT_OK_R(ra);
  ASSERT_OK_R(rb);
  EXPECT_NEAR(rb->tools["cost_usd_by_mode"]["batch"].get<double>(), 0.5 * a->cost_usd, 1e-12);
  EXPECT_FALSE(rb->tools["cost_usd_by_mode"].contains("online"));
  EXPECT_NEAR(ra->tools["cost_usd_by_mode"]["online"].get<double>(), a->cost_usd, 1e-12);
  EXPECT_EQ(rb->tools["batch"]["rounds"], b->batch_rounds);
  EXPECT_EQ(ra->tools["batch"]["rounds"], 0);
  std::string sizes;
  for (const auto& x : server.batches()) sizes += " " + std::to_string(x.custom_ids.size());
  std::fprintf(stderr, "requests per round:%s\n", sizes.c_str());
  std::fprintf(
      stderr,
      "20 episodes, fake batch latency 2 s (virtual): online %.2f s (%lld requests); batch %.2f s, "
      "%d rounds, %.1f requests/round, %.2f s wait/round; cost online $%.6f, batch "
      "$%.6f\n",
      online_s, static_cast<long long>(a->requests), batch_s, b->batch_rounds,
      rb->tools["batch"]["requests_per_round"].get<double>(),
      rb->tools["batch"]["wait_s_per_round"].get<double>(), a->cost_usd, b->cost_usd);
}

// Two rounds: the first (of all 20 episodes) ended `status` part way, the
// second holds exactly the requests the first did not answer.
// The run finished every episode and paid for nothing twice.
void ExpectTheNextRoundHoldsTheRest(FakeBatchServer& server, const jobs::RunSummary& run,
                                    const std::string& status) {
  EXPECT_EQ(run.done, 20);
  EXPECT_EQ(server.resubmitted(), 0);
  const auto batches = server.batches();
  ASSERT_EQ(batches.size(), 2u);
  EXPECT_EQ(batches[0].status, status);
  ASSERT_EQ(batches[0].custom_ids.size(), 20u);
  std::set<std::string> rest(batches[0].custom_ids.begin(), batches[0].custom_ids.end());
  for (const std::string& id : batches[0].answered) rest.erase(id);
  EXPECT_EQ(std::set<std::string>(batches[1].custom_ids.begin(), batches[1].custom_ids.end()),
            rest);
  EXPECT_EQ(batches[1].custom_ids.size(), rest.size());  // each once
}

TEST_F(BatchTest, AnExpiredBatchSendsOnlyWhatItDidNotCompleteIntoTheNextRound) {
  FakeBatchServer server(StopAtOnce);
  server.ExpireNext(0.6);
  auto r = RunRoot(Root(server, "expired", "batch"));
  ASSERT_OK_R(r);
  ExpectTheNextRoundHoldsTheRest(server, *r, "expired");
  const auto batches = server.batches();
  ASSERT_EQ(batches.size(), 2u);
  EXPECT_EQ(batches[0].answered.size(), 12u);   // 60%
  EXPECT_EQ(batches[1].custom_ids.size(), 8u);  // exactly the other 40%
  // The store keeps both rounds.
  auto store = store::RunStore::OpenReadOnly(*dir_ / "expired/run.sqlite");
  ASSERT_OK_R(store);
  auto rows = (*store)->Batches();
  ASSERT_OK_R(rows);
  ASSERT_EQ(rows->size(), 2u);
  EXPECT_EQ((*rows)[0].state, "expired");
  EXPECT_EQ((*rows)[1].state, "completed");
  EXPECT_EQ((*rows)[1].round, 2);
  for (const auto& row : *rows) EXPECT_TRUE(row.consumed);
}

// policy.max_cost_usd in batch mode (issue 33): a round is sent only when
// the whole of it could be paid. At $0.0009 a request (half of $0.0018)
// and 20 requests a round, $0.07 pays for three rounds and refuses the
// fourth before it is created; nothing fails, and the rerun under a higher
// limit finishes.
TEST_F(BatchTest, EachRoundIsCheckedAgainstTheSpendingLimitBeforeItIsSent) {
  FakeBatchServer server(Scripted);
  const vlm::OpenAiHooks hooks = VirtualClock(server);
  Json root = Root(server, "limited", "batch");
  root["policy"]["max_tokens"] = 200;
  root["policy"]["max_cost_usd"] = 0.07;
  auto stopped = RunRoot(root, hooks);
  ASSERT_FALSE(stopped.ok());
  EXPECT_EQ(stopped.status().code(), Status::Code::kOverBudget) << stopped.status().ToString();
  auto ledger = store::SpendLedger::Read(*dir_ / "limited/spend.sqlite", "0/1", false);
  ASSERT_OK_R(ledger);
  std::fprintf(stderr, "batch mode under $0.07: %zu rounds sent, $%.4f spent; %s\n",
               server.batches().size(), ledger->paid_usd, stopped.status().message().c_str());
  EXPECT_LE(ledger->paid_usd, 0.07 + 1e-12);
  EXPECT_NEAR(ledger->paid_usd, 0.0009 * 20 * server.batches().size(), 1e-9);
  EXPECT_EQ(server.batches().size(), 3u);
  testing::ExpectNoneFailed(*dir_ / "limited");
  root["policy"]["max_cost_usd"] = 10;
  auto resumed = RunRoot(root, hooks);
  ASSERT_OK_R(resumed);
  EXPECT_EQ(resumed->done, 20);
  EXPECT_EQ(resumed->failed, 0);
}

// A batch cancelled from outside (the provider's dashboard) gives what it
// completed; only the rest is sent again, in the next round.
TEST_F(BatchTest, ACancelledBatchKeepsWhatItCompletedAndSendsTheRest) {
  FakeBatchServer server(StopAtOnce);
  server.set_latency_s(1.0);
  std::thread canceller([&] {
    for (int i = 0; i < 4000 && server.batches().empty(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    httplib::Client client("127.0.0.1", std::stoi(server.base_url().substr(17)));
    auto r = client.Post("/v1/batches/batch_1/cancel", "", "application/json");
    EXPECT_TRUE(r && r->status == 200);
  });
  auto r = RunRoot(Root(server, "cancelled", "batch"));
  canceller.join();
  ASSERT_OK_R(r);
  ExpectTheNextRoundHoldsTheRest(server, *r, "cancelled");
  const auto batches = server.batches();
  ASSERT_EQ(batches.size(), 2u);
  EXPECT_GT(batches[0].answered.size(), 0u);
  EXPECT_LT(batches[0].answered.size(), 20u);
}

// Per-line errors are taken as online answers are: a 500 and a malformed
// 200 go into the next round (no episode fails); a refusal of the config
// stops the run, charging no episode.
TEST_F(BatchTest, LineErrorsAreTakenAsOnlineAnswersAre) {
  std::mutex mu;
  std::set<std::string> seen;
  int first = 0;
  FakeBatchServer flaky([&](const Json& body) -> FakeBatchServer::Reply {
    std::lock_guard<std::mutex> lock(mu);
    if (!seen.insert(body.dump()).second) return StopAtOnce(body);
    switch (first++ % 3) {
      case 0:
        return {500,
                {{"error", {{"message", "The server had an error"}, {"type", "server_error"}}}}};
      case 1:
        return {200, {{"choices", "not a list"}}};
      default:
        return StopAtOnce(body);
    }
  });
  auto r = RunRoot(Root(flaky, "line-errors", "batch"));
  ASSERT_OK_R(r);
  EXPECT_EQ(r->done, 20);
  EXPECT_EQ(r->failed, 0);
  const auto batches = flaky.batches();
  ASSERT_EQ(batches.size(), 2u);
  EXPECT_EQ(batches[0].custom_ids.size(), 20u);
  EXPECT_EQ(batches[1].custom_ids.size(), 14u);  // the 7 500s and the 7 malformed of 20

  FakeBatchServer refusing([](const Json&) -> FakeBatchServer::Reply {
    return {
        400,
        {{"error",
          {{"message", "Unsupported value: 'temperature' does not support 0.2 with this model."},
           {"type", "invalid_request_error"},
           {"param", "temperature"},
           {"code", "unsupported_value"}}}}};
  });
  auto refused = RunRoot(Root(refusing, "line-refused", "batch"));
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), Status::Code::kRefused) << refused.status().ToString();
  EXPECT_NE(refused.status().message().find("policy.temperature"), std::string::npos)
      << refused.status().ToString();
  EXPECT_EQ(refusing.batches().size(), 1u);
  auto store = store::RunStore::OpenReadOnly(*dir_ / "line-refused/run.sqlite");
  ASSERT_OK_R(store);
  const auto episodes = (*store)->Episodes();
  ASSERT_OK_R(episodes);
  for (const auto& e : *episodes) EXPECT_NE(e.status, "failed") << e.episode_id;
}

TEST_F(BatchTest, ARoundOverTheLimitsIsSplitAndFailedPollsAreRetried) {
  FakeBatchServer server(StopAtOnce);
  server.set_limits(7, 1 << 20);
  server.FailPolls(3);
  Json root = Root(server, "split", "batch");
  root["policy"]["backoff_initial_s"] = 0.05;
  root["policy"]["backoff_max_s"] = 0.2;
  vlm::BatchHooks bh;
  bh.limits.max_lines = 7;
  auto c = jobs::RunConfig::FromJson(root, "test.yaml");
  ASSERT_OK_R(c);
  auto rounds = vlm::BatchRounds::Open(c->policy.openai, bh);
  ASSERT_OK_R(rounds);
  vlm::OpenAiHooks hooks;
  hooks.batch = *rounds;
  auto r = RunRoot(root, hooks);
  ASSERT_OK_R(r);
  EXPECT_EQ(r->done, 20);
  const auto batches = server.batches();
  ASSERT_EQ(batches.size(), 3u);  // 7 + 7 + 6: one round in three parts
  EXPECT_EQ(batches[0].custom_ids.size(), 7u);
  EXPECT_EQ(batches[2].custom_ids.size(), 6u);
  EXPECT_EQ(r->batch_rounds, 1);
  EXPECT_TRUE(server.refusals().empty());

  // The fake keeps the real rules: an input file over the limits is
  // refused, and a line for another endpoint fails its batch.
  vlm::BatchApi api(c->policy.openai, "", {});
  auto line = [](const std::string& id, const char* url) {
    return Json{{"custom_id", id},
                {"method", "POST"},
                {"url", url},
                {"body", {{"model", "fake-vlm"}, {"messages", Json::array()}}}}
               .dump() +
           "\n";
  };
  std::string eight;
  for (int i = 0; i < 8; ++i) eight += line("c" + std::to_string(i), "/v1/chat/completions");
  auto refused = api.Upload(eight, "eight.jsonl");
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), Status::Code::kRefused);
  EXPECT_NE(refused.status().message().find("at most 7 lines"), std::string::npos)
      << refused.status().ToString();
  const std::string wrong = line("w", "/v1/embeddings");
  auto file = api.Upload(wrong, "wrong.jsonl");
  ASSERT_OK_R(file);
  auto created = api.Create(*file, "test-intent");
  ASSERT_OK_R(created);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  auto failed = api.Get(created->id);
  ASSERT_OK_R(failed);
  EXPECT_EQ(failed->status, "failed");
  EXPECT_NE(failed->errors.find("invalid_url"), std::string::npos) << failed->errors;
  auto found = api.FindByIntent("test-intent");
  ASSERT_OK_R(found);
  ASSERT_TRUE(found->has_value());
  EXPECT_EQ((*found)->id, created->id);
}

// Output files are hostile: a truncated line, one without a custom_id, one
// nested past the depth bound, a repeated custom_id, a body as a string.
TEST(BatchLinesTest, MalformedResultLinesAreSkippedNotTrusted) {
  std::string deep(100000, '[');
  const std::string jsonl =
      R"({"id":"r1","custom_id":"a","response":{"status_code":200,"body":{"x":1}},"error":null})"
      "\n"
      R"({"id":"r2","custom_id":"a","response":{"status_code":500,"body":{}},"error":null})"
      "\n"
      R"({"id":"r3","response":{"status_code":200,"body":{}}})"
      "\n" +
      deep + "\n" +
      R"({"id":"r4","custom_id":"b","response":{"status_code":"200","body":"{\"y\":2}"}})"
      "\n"
      R"({"id":"r5","custom_id":"c","response":null,"error":{"code":"batch_expired","message":"late"}})"
      "\n"
      R"({"id":"r6","custom_id":"d","respo)";
  std::map<std::string, vlm::BatchLineResult> out;
  int skipped = 0;
  vlm::ParseBatchResults(jsonl, &out, &skipped);
  EXPECT_EQ(skipped, 3);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out["a"].status_code, 200);  // the first line of a custom_id wins
  EXPECT_EQ(out["a"].body, R"({"x":1})");
  EXPECT_EQ(out["b"].status_code, 0);  // a status code that is not a number
  EXPECT_EQ(out["b"].body, R"({"y":2})");
  EXPECT_EQ(out["c"].error_code, "batch_expired");
  // Splitting keeps every request in order within the limits.
  std::vector<std::pair<std::string, Json>> requests;
  for (int i = 0; i < 5; ++i) requests.emplace_back("k" + std::to_string(i), Json{{"n", i}});
  vlm::BatchLimits limits;
  limits.max_lines = 2;
  auto files = vlm::SplitBatchInput(requests, limits);
  ASSERT_OK_R(files);
  ASSERT_EQ(files->size(), 3u);
  EXPECT_EQ((*files)[2][0].custom_id, "k4");
  limits.max_bytes = 10;
  EXPECT_FALSE(vlm::SplitBatchInput(requests, limits).ok());
}

TEST_F(BatchTest, AKilledRunPollsItsBatchInFlightAndPaysForNothingTwice) {
  FakeBatchServer server(Scripted);
  Json reference_root = Root(server, "reference", "online");
  ASSERT_OK_R(RunRoot(reference_root));
  const Json expected = Results("reference");

  server.set_latency_s(1.5);
  const std::string config = *dir_ / "killed.yaml";
  {
    Json root = Root(server, "killed", "batch");
    std::ofstream f(config);
    f << root.dump();  // JSON is YAML
  }
  const int pid = testing::SpawnAgnav({"run", config});
  // Round 2's batch is created: in flight for 1.5 s.
  for (int i = 0; i < 3000 && server.batches().size() < 2; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(server.batches().size(), 2u);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ::kill(pid, SIGKILL);
  EXPECT_EQ(Wait(pid), 128 + SIGKILL);
  const std::string in_flight = server.batches()[1].id;
  ASSERT_EQ(server.batches().size(), 2u);

  // agnav status names it: round, batch id, state, counts, wait.
  auto status = testing::RunAgnavArgs({"status", *dir_ / "killed", "--json"});
  ASSERT_EQ(status.exit_code, 0) << status.err;
  const Json last = Json::parse(status.out)["stores"][0]["last_batch"];
  EXPECT_EQ(last["batch_id"], in_flight);
  EXPECT_EQ(last["round"], 2);
  EXPECT_TRUE(last["state"] == "validating" || last["state"] == "in_progress") << last;
  EXPECT_EQ(last["request_counts"]["total"], 20);
  EXPECT_NE(status.err.find(in_flight), std::string::npos) << status.err;

  // As if the kill had landed between creating the batch and recording its
  // id: only the intent is in the store. The rerun finds the batch by its tag.
  {
    store::Db::Options o;
    o.create = false;
    auto db = store::Db::Open(*dir_ / "killed/run.sqlite", o);
    ASSERT_OK_R(db);
    ASSERT_OK(
        (*db)->ExecScript("UPDATE batches SET batch_id = '', state = 'intent' WHERE round = 2"));
  }
  // The rerun's rounds need not take long (the batch in flight ends at once).
  server.set_latency_s(0.05);
  const size_t polls_before = server.polls().size();
  const int rerun = testing::SpawnAgnav({"run", config});
  EXPECT_EQ(Wait(rerun), 0);
  const auto polls = server.polls();
  ASSERT_GT(polls.size(), polls_before);
  EXPECT_EQ(polls[polls_before], in_flight);  // polled first, not sent again
  EXPECT_EQ(server.resubmitted(), 0);
  EXPECT_EQ(Results("killed"), expected);
}

}  // namespace
}  // namespace agnav
