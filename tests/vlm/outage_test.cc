// Outages are the provider's state, not the episodes' (issue 25, item 1):
// a run against a server that answers 503 for a while pauses, one probe at
// a time, and goes on where it was; past policy.outage_wait_s it stops with
// Status::Unreachable (exit 7) and a rerun resumes. On a virtual clock, so
// a 45 s outage takes a fraction of a second.
#include <httplib.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <deque>
#include <mutex>
#include <set>
#include <thread>

#include "base/json.h"
#include "jobs/run.h"
#include "jobs/status.h"
#include "store/run_store.h"
#include "tests/fake_openai.h"
#include "tests/provider_fixture.h"
#include "tests/test_util.h"
#include "vlm/openai_policy.h"

namespace agnav::vlm {
namespace {

using testing::Completion;
using testing::FakeServer;
using testing::Respond;

class OutageTest : public testing::ProviderTest {
 protected:
  // The jitter is the policy's own.
  OutageTest() : ProviderTest("sk-test-OUTAGE-0123456789abcdef") { random_jitter_ = true; }
  void SetUp() override {
    ProviderTest::SetUp();
    ASSERT_OK(testing::SynthDataset(dir_, 8));
  }

  Json Root(const std::string& run_dir, const FakeServer& server) {
    Json root = testing::FakeProviderRoot(dir_, run_dir, server.base_url(), {{"max_retries", 1}});
    root["jobs"] = {{"parallel", 4}};
    return root;
  }
  std::vector<store::RunEpisode> Episodes(const std::string& run_dir) {
    return testing::StoredEpisodes(dir_ / run_dir);
  }
  // The metrics of an undisturbed run of the same episodes.
  std::vector<store::RunEpisode> Undisturbed() {
    FakeServer clean;
    clean.Script({testing::Walk});
    EXPECT_TRUE(RunRoot(Root("clean", clean)).ok());
    return Episodes("clean");
  }
  // `run_dir`'s episodes have an undisturbed run's metrics, and (when
  // `none_charged`) not one was charged an attempt.
  void ExpectUndisturbed(const std::string& run_dir, bool none_charged) {
    const auto run = Episodes(run_dir);
    const auto clean = Undisturbed();
    ASSERT_EQ(run.size(), clean.size());
    for (size_t i = 0; i < run.size(); ++i) {
      if (none_charged) EXPECT_EQ(run[i].failures, 0) << run[i].episode_id << ": " << run[i].error;
      EXPECT_EQ(run[i].metrics, clean[i].metrics) << run[i].episode_id;
    }
  }

  testing::TempDir dir_;
};

// 45 s of 503s (virtual), 8 episodes, 4 in flight: no episode fails or is
// charged, only one probe at a time goes out, no new episode starts, and
// the results are an undisturbed run's.
TEST_F(OutageTest, AnOutagePausesTheRunAndItGoesOnWhereItWas) {
  FakeServer server;
  std::atomic<int> unavailable{0};
  std::atomic<int> in_flight{0}, most_in_flight{0};
  std::mutex mu;
  std::set<std::string> episodes_seen;  // instructions of the requests answered 503
  server.Script({[&](const httplib::Request& q, httplib::Response& r) {
    if (virtual_s_.load() < 45) {
      const int now = ++in_flight;
      int most = most_in_flight.load();
      while (now > most && !most_in_flight.compare_exchange_weak(most, now)) {
      }
      {
        std::lock_guard<std::mutex> lock(mu);
        const Json body = Json::parse(q.body);
        episodes_seen.insert(
            body["messages"][1]["content"][0]["text"].get<std::string>().substr(0, 200));
      }
      ++unavailable;
      r.status = 503;
      r.set_content(R"({"error":{"message":"The model is overloaded. Please try again later.",)"
                    R"("type":"server_error","code":null}})",
                    "application/json");
      --in_flight;
      return;
    }
    testing::Walk(q, r);
  }});
  auto s = RunRoot(Root("run", server));
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->done, 8);
  EXPECT_EQ(s->failed, 0);
  std::fprintf(stderr,
               "45 s outage, 4 in flight: %d requests answered 503, %zu episodes met it, at most "
               "%d at once; %lld requests in all\n",
               unavailable.load(), episodes_seen.size(), most_in_flight.load(),
               (long long)server.requests().size());
  EXPECT_LE(unavailable.load(), 20);    // 4 before the outage began, then one probe at a time
  EXPECT_LE(episodes_seen.size(), 4u);  // no new episode started during it
  ExpectUndisturbed("run", /*none_charged=*/true);
}

// The same at full length on the real clock (45 s: run by hand with
// --gtest_also_run_disabled_tests; too slow for every build).
TEST_F(OutageTest, DISABLED_ARealFortyFiveSecondOutage) {
  FakeServer server;
  const auto start = std::chrono::steady_clock::now();
  std::atomic<int> unavailable{0};
  server.Script({[&](const httplib::Request& q, httplib::Response& r) {
    if (std::chrono::steady_clock::now() - start < std::chrono::seconds(45)) {
      ++unavailable;
      r.status = 503;
      r.set_content(R"({"error":{"message":"The model is overloaded."}})", "application/json");
      return;
    }
    testing::Walk(q, r);
  }});
  auto c = jobs::RunConfig::FromJson(Root("run", server), "test.yaml");
  ASSERT_TRUE(c.ok());
  auto s = jobs::Run(*c, false, OpenAiHooks{});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  const double took =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::fprintf(stderr,
               "real 45 s outage, 8 episodes, 4 in flight: %d answered 503, %zu requests in all, "
               "%d done, %d failed, %.1f s\n",
               unavailable.load(), server.requests().size(), s->done, s->failed, took);
  EXPECT_EQ(s->done, 8);
  EXPECT_EQ(s->failed, 0);
  ExpectUndisturbed("run", /*none_charged=*/true);
}

// Past policy.outage_wait_s (10 s, virtual) the run stops with
// Unreachable, naming since when; nothing is marked failed, and the rerun
// with the provider back resumes to an undisturbed run's results.
TEST_F(OutageTest, PastOutageWaitTheRunStopsAndTheRerunResumes) {
  FakeServer server;
  server.Script({Respond(503, {{"error", {{"message", "Service Unavailable"}}}})});
  Json root = Root("run", server);
  root["policy"]["outage_wait_s"] = 10;
  auto stopped = RunRoot(root);
  ASSERT_FALSE(stopped.ok());
  EXPECT_EQ(stopped.status().code(), Status::Code::kUnreachable) << stopped.status().ToString();
  EXPECT_NE(stopped.status().message().find("unavailable since"), std::string::npos);
  EXPECT_NE(stopped.status().message().find("policy.outage_wait_s"), std::string::npos);
  EXPECT_LE(server.requests().size(), 12u);
  // No agnav runs the store now: status says it stopped, not that it waits
  // (issue 33, defect 5).
  auto status = jobs::InspectRun(dir_ / "run");
  ASSERT_TRUE(status.ok());
  EXPECT_EQ(status->total.provider_wait.rfind("stopped while waiting for the provider", 0), 0u)
      << status->total.provider_wait;
  testing::ExpectNoneFailed(dir_ / "run", /*none_charged=*/true);
  server.Script({testing::Walk});
  auto resumed = RunRoot(root);
  ASSERT_TRUE(resumed.ok()) << resumed.status().ToString();
  EXPECT_EQ(resumed->done, 8);
  EXPECT_EQ(resumed->failed, 0);
  ExpectUndisturbed("run", /*none_charged=*/false);
}

// A provider that accepts requests and answers none until `until()`, then
// walks; a stalled request is held by the server meanwhile (the client
// may give up on it first).
FakeServer::Handler StallUntil(std::function<bool()> until) {
  return [until](const httplib::Request& q, httplib::Response& r) {
    while (!until()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    testing::Walk(q, r);
  };
}

// A stall with policy.request_deadline_s (issue 33, defect 1): every
// request gets no answer for 3 s, each attempt gives up at the 1 s
// deadline. That is the provider's trouble, an outage: nothing fails,
// nothing is charged, and the results are an undisturbed run's (before, 31
// of 32 episodes failed, each charged an attempt, "gave up at
// policy.request_deadline_s").
TEST_F(OutageTest, ADeadlineThatRunsOutInAStallFailsAndChargesNothing) {
  FakeServer server;
  const auto start = std::chrono::steady_clock::now();
  server.Script({StallUntil(
      [start] { return std::chrono::steady_clock::now() - start > std::chrono::seconds(3); })});
  Json root = Root("run", server);
  root["policy"]["request_deadline_s"] = 1;
  auto c = jobs::RunConfig::FromJson(root, "test.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  auto s = jobs::Run(*c, false, OpenAiHooks{});  // the real clock: curl's timeouts are real
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->done, 8);
  EXPECT_EQ(s->failed, 0);
  ExpectUndisturbed("run", /*none_charged=*/true);
}

// A 3-minute stall (issue 33, defect 3), on a clock 60 times the real one:
// after 6 answers the provider accepts requests and answers nothing. `agnav status` shows the
// requests waiting, then, once every request in flight has waited
// policy.stall_s (120 s), the outage; the stalled requests are abandoned
// and probed for. The run goes on when the provider answers: the stall
// costs about its own length (before, it cost timeout_s: 10 minutes), and
// nothing fails.
TEST_F(OutageTest, AThreeMinuteStallIsShownAndTreatedAsAnOutage) {
  constexpr double kScale = 60;
  const auto start = std::chrono::steady_clock::now();
  auto now = [start] {
    return kScale * std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  FakeServer server;
  std::atomic<int> requests{0};
  std::atomic<double> stall_began{-1};
  server.Script({[&](const httplib::Request& q, httplib::Response& r) {
    if (++requests > 6) {
      double none = -1;
      stall_began.compare_exchange_strong(none, now());
      while (now() < stall_began.load() + 180) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
    testing::Walk(q, r);
  }});
  OpenAiHooks h;
  h.clock = now;
  h.sleep = [](double s) { RealSleep(s / kScale); };
  Json root = Root("run", server);
  auto c = jobs::RunConfig::FromJson(root, "test.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  Result<jobs::RunSummary> s = Status::Internal("not run");
  std::thread run([&] { s = jobs::Run(*c, false, h); });
  std::set<std::string> shown;
  while (now() < 400 && !s.ok() && s.status().message() == "not run") {
    auto status = jobs::InspectRun(dir_ / "run");
    if (status.ok() && !status->total.provider_wait.empty()) {
      const std::string& w = status->total.provider_wait;
      if (w.find("requests waiting") != std::string::npos) {
        shown.insert("requests waiting");
      } else if (w.rfind("waiting for the provider since", 0) == 0) {
        shown.insert("outage");
      } else {
        shown.insert(w);
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  run.join();
  const double took = now() - stall_began.load();
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->done, 8);
  EXPECT_EQ(s->failed, 0);
  std::string seen;
  for (const auto& w : shown) seen += "[" + w + "] ";
  std::fprintf(stderr,
               "3-minute stall: the run ended %.0f s (virtual) after it began; status showed %s\n",
               took, seen.c_str());
  EXPECT_TRUE(shown.count("requests waiting")) << seen;
  EXPECT_TRUE(shown.count("outage")) << seen;
  EXPECT_LT(took, 240) << "the stall cost more than its own length and a minute";
  ExpectUndisturbed("run", /*none_charged=*/true);
  // The run ended: nothing waits any more.
  auto after = jobs::InspectRun(dir_ / "run");
  ASSERT_TRUE(after.ok());
  EXPECT_EQ(after->total.provider_wait, "");
}

// One policy against the fake server, on the virtual clock, with its own
// limiter and gate (unless given).
Result<std::unique_ptr<Policy>> NewPolicy(const FakeServer& server, OpenAiHooks h) {
  return NewOpenAiPolicy(testing::FakeProviderOptions(server.base_url()), h);
}

Status Ask(Policy* p) { return testing::AskOnce(p).status(); }

// A 503's retry-after is waited for; a retry-after of 0 still leaves the
// exponential floor between attempts.
TEST_F(OutageTest, A503RetryAfterIsWaitedForAndZeroKeepsTheFloor) {
  FakeServer server;
  server.Script({Respond(503, {{"error", {{"message", "overloaded"}}}}, {{"retry-after", "7"}}),
                 Respond(200, Completion({{"content", "ok"}})),
                 Respond(503, {{"error", {{"message", "overloaded"}}}}, {{"retry-after", "0"}}),
                 Respond(200, Completion({{"content", "ok"}}))});
  OpenAiHooks h = Hooks();
  h.jitter = [] { return 0.0; };
  auto p = NewPolicy(server, h);
  ASSERT_TRUE(p.ok());
  ASSERT_TRUE(Ask(p->get()).ok());
  EXPECT_DOUBLE_EQ(virtual_s_.load(), 7.0);
  const double t = virtual_s_.load();
  ASSERT_TRUE(Ask(p->get()).ok());
  EXPECT_DOUBLE_EQ(virtual_s_.load() - t, 0.5);  // backoff_initial_s, not 0
}

// ... and it holds every request of the process, as a 429's does: in a run
// with 4 episodes in flight (real clock), nothing is sent for the 1 s it
// asks, but the requests already on their way.
TEST_F(OutageTest, A503RetryAfterHoldsEveryRequestOfTheProcess) {
  FakeServer server;
  std::atomic<int> n{0};
  server.Script({[&](const httplib::Request& q, httplib::Response& r) {
    if (++n == 6) {
      r.status = 503;
      r.set_header("retry-after", "1");
      r.set_content(R"({"error":{"message":"overloaded"}})", "application/json");
      return;
    }
    testing::Walk(q, r);
  }});
  auto c = jobs::RunConfig::FromJson(Root("run", server), "test.yaml");
  ASSERT_TRUE(c.ok());
  auto s = jobs::Run(*c, false, OpenAiHooks{});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->done, 8);
  const std::vector<double> at = server.arrivals();
  ASSERT_GT(at.size(), 10u);
  const double t0 = at[5];
  int held_back = 0, early = 0;
  for (size_t i = 6; i < at.size(); ++i) {
    if (at[i] >= t0 + 0.2 && at[i] < t0 + 0.95) ++early;
    held_back += at[i] >= t0 + 0.95;
  }
  EXPECT_EQ(early, 0) << "requests sent within the 503's retry-after";
  EXPECT_GT(held_back, 0);
}

// One probe at a time: a request sent before the outage began, failing
// after, does not let a second probe out (regression: in a real 45 s outage
// two probes went out about 0.6 s apart every 7 s).
TEST(RequestGateTest, OneProbeAtATime) {
  double now = 0;
  RequestGate gate(
      OutageOptions{}, [&](double s) { now += s; }, [&] { return now; });
  EXPECT_FALSE(gate.Unavailable(1, false));
  EXPECT_FALSE(gate.Unavailable(2, false));
  EXPECT_TRUE(gate.Unavailable(3, false));  // 3 in a row from 3 requests: an outage
  EXPECT_TRUE(gate.outage().on);
  ASSERT_TRUE(gate.Enter(nullptr, 1).ok());  // request 1 is the probe (after its delay)
  EXPECT_GT(now, 0.0);
  EXPECT_EQ(gate.outage().probes, 1);
  EXPECT_TRUE(gate.Unavailable(4, false));  // sent before the outage, failing now
  int asked = 0;
  auto stop_soon = [&] { return ++asked > 3; };
  EXPECT_EQ(gate.Enter(stop_soon, 2).code(), Status::Code::kCancelled);  // still held
  EXPECT_TRUE(gate.Unavailable(1, false));  // the probe failed: the next may go
  ASSERT_TRUE(gate.Enter(nullptr, 2).ok());
  EXPECT_EQ(gate.outage().probes, 2);
  const double sent = gate.Sending(2);
  gate.Returned(2, true);
  gate.Open(sent);  // it was answered
  EXPECT_FALSE(gate.outage().on);
  ASSERT_TRUE(gate.Enter(nullptr, 5).ok());
}

// The outage opens once (issue 33, defect 4): answers to requests sent
// before it began say nothing of the provider now, so they do not end it
// (before, each trial logged "the provider answered again (0 probes)" 2-3
// times in its first second); only an answer to one sent after does.
TEST(RequestGateTest, OnlyAnAnswerToARequestSentSinceEndsTheOutage) {
  double now = 0;
  RequestGate gate(
      OutageOptions{}, [&](double s) { now += s; }, [&] { return now; });
  ASSERT_TRUE(gate.Enter(nullptr, 1).ok());
  gate.Open(gate.Sending(1));  // the first answer opens the gate
  gate.Returned(1, true);
  std::vector<double> sent;
  for (uint64_t r = 2; r <= 9; ++r) sent.push_back(gate.Sending(r));
  now += 1;
  for (uint64_t r = 2; r <= 4; ++r) gate.Returned(r, true), gate.Unavailable(r, false);
  ASSERT_TRUE(gate.outage().on);
  for (uint64_t r = 5; r <= 9; ++r) {  // late answers to requests sent before it began
    gate.Returned(r, true);
    gate.Open(sent[r - 2]);
    EXPECT_TRUE(gate.outage().on) << "request " << r;
  }
  ASSERT_TRUE(gate.Enter(nullptr, 2).ok());  // the probe
  const double probe_sent = gate.Sending(2);
  gate.Returned(2, true);
  gate.Open(probe_sent);
  EXPECT_FALSE(gate.outage().on);
}

// A stall is an outage (issue 33, defect 3): three requests in flight with
// no answer for policy.stall_s begin one, the stalled requests are
// abandoned, and a probe that gets nothing for as long is abandoned too.
// A request that waits alone while others are answered is no stall; the
// limit grows to twice the longest answer seen.
TEST(RequestGateTest, AStallIsAnOutageAndItsRequestsAreAbandoned) {
  double now = 0;
  OutageOptions o;
  o.stall_s = 120;
  RequestGate gate(
      o, [&](double s) { now += s; }, [&] { return now; });
  ASSERT_TRUE(gate.Enter(nullptr, 1).ok());
  gate.Open(gate.Sending(1));
  gate.Returned(1, true);
  gate.Sending(2);
  now = 100;
  gate.Sending(3);
  gate.Sending(4);
  now = 200;  // request 2 waited 200 s, but 3 and 4 only 100
  EXPECT_FALSE(gate.Stalled(2));
  EXPECT_FALSE(gate.outage().on);
  const InFlightState waiting = gate.InFlight(150);
  EXPECT_EQ(waiting.requests, 3);
  EXPECT_EQ(waiting.waiting, 1);
  EXPECT_DOUBLE_EQ(waiting.oldest_wait_s, 200);
  now = 221;  // every request in flight has waited 120 s or more
  EXPECT_TRUE(gate.Stalled(3));
  EXPECT_TRUE(gate.outage().on);
  EXPECT_TRUE(gate.Stalled(2));
  for (uint64_t r = 2; r <= 4; ++r) gate.Returned(r, false), gate.Unavailable(r, false);
  ASSERT_TRUE(gate.Enter(nullptr, 3).ok());  // the probe
  gate.Sending(3);
  now += 119;
  EXPECT_FALSE(gate.Stalled(3));
  now += 2;
  EXPECT_TRUE(gate.Stalled(3));  // the probe got nothing: the next one goes
  gate.Returned(3, false);
  gate.Unavailable(3, false);
  ASSERT_TRUE(gate.Enter(nullptr, 4).ok());
  EXPECT_EQ(gate.outage().probes, 2);
  const double sent = gate.Sending(4);
  gate.Returned(4, true);
  gate.Open(sent);
  EXPECT_FALSE(gate.outage().on);
  // An answer that took 300 s makes the limit 600 s.
  gate.Sending(5);
  now += 300;
  gate.Returned(5, true);
  gate.Sending(6);
  now += 500;
  EXPECT_FALSE(gate.Stalled(6));
  now += 101;
  EXPECT_TRUE(gate.Stalled(6));
}

// Until a first answer has shown how long the model takes, a stall needs
// policy.timeout_s: a reasoning model's first answers may take minutes.
// A probe abandoned as stalled doubles the next one's limit.
TEST(RequestGateTest, BeforeAnyAnswerAStallTakesTheTimeoutAndProbesGetLonger) {
  double now = 0;
  OutageOptions o;
  o.stall_s = 120;
  o.attempt_timeout_s = 600;
  RequestGate gate(
      o, [&](double s) { now += s; }, [&] { return now; });
  for (uint64_t r = 1; r <= 3; ++r) gate.Sending(r);
  now = 500;
  EXPECT_FALSE(gate.Stalled(1));
  EXPECT_FALSE(gate.outage().on);
  now = 601;
  EXPECT_TRUE(gate.Stalled(1));
  EXPECT_TRUE(gate.outage().on);
  for (uint64_t r = 1; r <= 3; ++r) gate.Returned(r, false), gate.Unavailable(r, false);
  // An answer of 100 s makes the limit 200 s; the probes get 200, 400, 600 s.
  gate.Sending(9);
  now += 100;
  gate.Returned(9, true);
  double limit = 200;
  for (uint64_t probe = 10; probe < 13; ++probe, limit = std::min(600.0, 2 * limit)) {
    ASSERT_TRUE(gate.Enter(nullptr, probe).ok());
    gate.Sending(probe);
    now += limit - 1;
    EXPECT_FALSE(gate.Stalled(probe)) << probe;
    now += 2;
    EXPECT_TRUE(gate.Stalled(probe)) << probe;
    gate.Returned(probe, false);
    gate.Unavailable(probe, false);
  }
}

// One request's own retries alone do not make an outage (parallel 1 keeps
// max_retries), unless it is out of them.
TEST(RequestGateTest, OneRequestsOwnRetriesAreNotAnOutage) {
  double now = 0;
  RequestGate gate(
      OutageOptions{}, [&](double s) { now += s; }, [&] { return now; });
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(gate.Unavailable(7, false));
  EXPECT_FALSE(gate.outage().on);
  EXPECT_TRUE(gate.Unavailable(7, true));
  EXPECT_TRUE(gate.outage().on);
}

// Each request draws its own jitter: 8 policies retrying a 503 wait 8
// different delays (each used to seed the same generator: 8 equal ones).
TEST_F(OutageTest, JitterIsPerRequestAndIndependent) {
  FakeServer server;
  std::deque<FakeServer::Handler> script;
  for (int i = 0; i < 8; ++i) {
    script.push_back(Respond(503, {{"error", {{"message", "overloaded"}}}}));
    script.push_back(Respond(200, Completion({{"content", "ok"}})));
  }
  server.Script(script);
  std::set<double> delays;
  for (int i = 0; i < 8; ++i) {
    OpenAiHooks h;
    h.sleep = [&](double s) { delays.insert(s); };
    auto p = NewPolicy(server, h);
    ASSERT_TRUE(p.ok());
    ASSERT_TRUE(Ask(p->get()).ok());
  }
  EXPECT_EQ(delays.size(), 8u);
  for (double d : delays) {
    EXPECT_GE(d, 0.375);
    EXPECT_LE(d, 0.5);
  }
}

}  // namespace
}  // namespace agnav::vlm
