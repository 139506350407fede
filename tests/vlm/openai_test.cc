// The openai policy against an OpenAI-compatible fake server on loopback
// (cpp-httplib, started by the test), over real HTTP through libcurl.
#include "vlm/openai_policy.h"

#include <arpa/inet.h>
#include <httplib.h>
#include <netinet/in.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <functional>
#include <mutex>
#include <sstream>
#include <thread>

#include "base/base64.h"
#include "base/clock.h"
#include "base/file.h"
#include "jobs/run.h"
#include "tests/fake_openai.h"
#include "tests/provider_fixture.h"
#include "tests/test_util.h"

namespace agnav::vlm {
namespace {

using testing::Call;
using testing::Completion;
using testing::FakeServer;
using testing::Respond;

constexpr const char* kKey = "sk-test-SECRET-4242";

class OpenAiTest : public testing::ProviderTest {
 protected:
  OpenAiTest() : ProviderTest(kKey) {}
  OpenAiOptions Options() {
    OpenAiOptions o = testing::FakeProviderOptions(server_.base_url());
    o.timeout_s = 5;
    o.max_retries = 3;
    o.price = {2.0, 0.5, 8.0};
    return o;
  }
  // A run config over the synthetic dataset of `dir` against the fake server.
  Json Root(const testing::TempDir& dir, const std::string& run_dir) {
    return testing::FakeProviderRoot(dir, run_dir, server_.base_url());
  }
  Result<PolicyReply> Ask(Policy* p) { return testing::AskOnce(p, 7); }
};

TEST_F(OpenAiTest, RetriesA429WithRetryAfterAndA500ThenAnswers) {
  Json ok = Completion({{"content", nullptr}, {"tool_calls", {Call("c1", "stop", "{}")}}});
  server_.Script(
      {Respond(429, {{"error", {{"message", "slow down"}, {"code", "rate_limit_exceeded"}}}},
               {{"retry-after", "2"}}),
       Respond(500, {{"error", {{"message", "boom"}}}}),
       Respond(429, {{"error", {{"message", "again"}}}}, {{"retry-after-ms", "250"}}),
       Respond(200, ok)});
  auto p = NewOpenAiPolicy(Options(), Hooks());
  ASSERT_OK_R(p);
  auto r = Ask(p->get());
  ASSERT_OK_R(r);
  EXPECT_EQ(r->attempts, 4);
  EXPECT_EQ(r->message["tool_calls"][0]["id"], "c1");
  // retry-after (s), then the backoff 0.5 s x 2^1, then retry-after-ms of
  // 250, below the exponential floor 0.5 s x 2^2: the floor.
  ASSERT_EQ(sleeps_.size(), 3u);
  EXPECT_DOUBLE_EQ(sleeps_[0], 2.0);
  EXPECT_DOUBLE_EQ(sleeps_[1], 1.0);
  EXPECT_DOUBLE_EQ(sleeps_[2], 2.0);
  // (1000 - 400) x 2 + 400 x 0.5 + 50 x 8 per million.
  EXPECT_NEAR(r->usage["cost_usd"].get<double>(), (600 * 2.0 + 400 * 0.5 + 50 * 8.0) / 1e6, 1e-15);
  auto requests = server_.requests();
  ASSERT_EQ(requests.size(), 4u);
  for (const auto& q : requests) EXPECT_EQ(q, requests[0]);  // the same bytes each attempt
  for (const auto& a : server_.auth()) EXPECT_EQ(a, std::string("Bearer ") + kKey);
  Json body = Json::parse(requests[0]);
  EXPECT_EQ(body["model"], "fake-vlm");
  EXPECT_EQ(body["max_completion_tokens"], 16384);
  EXPECT_FALSE(body.contains("temperature"));  // unset: not sent
}

TEST_F(OpenAiTest, InsufficientQuotaStopsAtOnce) {
  server_.Script({Respond(
      429, {{"error",
             {{"message", "You exceeded your current quota"}, {"code", "insufficient_quota"}}}})});
  auto p = NewOpenAiPolicy(Options(), Hooks());
  ASSERT_OK_R(p);
  auto r = Ask(p->get());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kResourceExhausted);
  EXPECT_NE(r.status().message().find("episode 7 step 0 turn 0"), std::string::npos);
  EXPECT_NE(r.status().message().find("quota"), std::string::npos);
  EXPECT_EQ(r.status().message().find(kKey), std::string::npos);
  EXPECT_EQ(server_.requests().size(), 1u);
  EXPECT_TRUE(sleeps_.empty());
}

TEST_F(OpenAiTest, ClientErrorsAreNotRetried) {
  server_.Script({Respond(400, {{"error", {{"message", "Invalid 'messages[3]'"}}}})});
  auto p = NewOpenAiPolicy(Options(), Hooks());
  auto r = Ask(p->get());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kInvalidArgument);
  EXPECT_NE(r.status().message().find("HTTP 400"), std::string::npos);
  EXPECT_NE(r.status().message().find("Invalid 'messages[3]'"), std::string::npos);
  EXPECT_EQ(server_.requests().size(), 1u);
}

TEST_F(OpenAiTest, AStalledResponseHitsTheTimeoutAndIsRetried) {
  server_.Script({[](const httplib::Request&, httplib::Response& r) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    r.set_content("{}", "application/json");
  }});
  OpenAiOptions o = Options();
  o.timeout_s = 0.3;
  o.max_retries = 1;
  o.outage_wait_s = 0;  // out of its retries, the provider is out: the run stops at once
  auto p = NewOpenAiPolicy(o, Hooks());
  auto start = std::chrono::steady_clock::now();
  auto r = Ask(p->get());
  double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kUnreachable) << r.status().ToString();
  EXPECT_NE(r.status().message().find("no complete answer within"), std::string::npos)
      << r.status().message();
  EXPECT_EQ(server_.requests().size(), 2u);
  EXPECT_LT(took, 1.4);  // each attempt was cut at 0.3 s, not left to the 1.5 s stall
}

// Regression: the last attempt logged "retrying in 1.89 s" and then gave up.
TEST_F(OpenAiTest, TheLastAttemptDoesNotPromiseARetry) {
  server_.Script({Respond(500, {{"error", {{"message", "boom"}}}})});
  OpenAiOptions o = Options();
  o.max_retries = 2;
  o.outage_wait_s = 0;
  std::ostringstream log_text;
  auto previous = spdlog::default_logger();
  auto capture = std::make_shared<spdlog::logger>(
      "capture", std::make_shared<spdlog::sinks::ostream_sink_mt>(log_text));
  spdlog::set_default_logger(capture);
  auto p = NewOpenAiPolicy(o, Hooks());
  auto r = Ask(p->get());
  spdlog::set_default_logger(previous);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kUnreachable) << r.status().ToString();
  EXPECT_NE(r.status().message().find("HTTP 500"), std::string::npos) << r.status().message();
  const std::string text = log_text.str();
  EXPECT_NE(text.find("(attempt 2 of 3); retrying in"), std::string::npos) << text;
  EXPECT_EQ(text.find("(attempt 3 of 3); retrying"), std::string::npos) << text;
  EXPECT_EQ(sleeps_.size(), 2u);
}

TEST_F(OpenAiTest, AMissingKeyIsAClearErrorNamingTheVariable) {
  ::unsetenv("AGNAV_TEST_KEY");
  auto p = NewOpenAiPolicy(Options(), Hooks());
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.status().message().find("AGNAV_TEST_KEY"), std::string::npos);
}

// A whole episode over HTTP through `jobs::Run`: text without a tool call,
// parallel calls with an unknown tool and malformed arguments, then stop.
TEST_F(OpenAiTest, EpisodeOverHttpAnswersEveryCallAndKeepsTheKeyOut) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 2));
  // The model: answers by how far the conversation is.
  server_.Script({[](const httplib::Request& q, httplib::Response& r) {
    Json body = Json::parse(q.body);
    int assistant_turns = 0;
    for (const auto& m : body["messages"]) assistant_turns += m["role"] == "assistant";
    Json message;
    if (assistant_turns == 0) {
      message = {{"content", "I will look around first."}};  // text only: reminded
    } else if (assistant_turns == 1) {
      message = {{"content", "Checking."},
                 {"tool_calls",
                  {Call("a", "query_depth", R"({"points":[{"view":0,"u":0.5,"v":0.8}]})"),
                   Call("b", "fly", "{}"), Call("c", "move_to", "{\"view\": 0, \"u\": ")}},
                 {"extra_content", {{"google", {{"thought_signature", "sig-123"}}}}}};
    } else {
      message = {{"content", nullptr}, {"tool_calls", {Call("d", "stop", "{}")}}};
    }
    r.set_content(Completion(message).dump(), "application/json");
  }});
  auto run = [&](const std::string& name, Json cache = Json::object()) {
    Json root = Root(dir, name);
    root["cache"] = cache;
    root["episodes"] = {1};
    auto c = jobs::RunConfig::FromJson(root, "test.yaml");
    EXPECT_TRUE(c.ok()) << c.status().ToString();
    return jobs::Run(*c, false, Hooks());
  };
  // Everything logged at debug level, the requests' headers included, is captured.
  std::ostringstream log_text;
  auto previous = spdlog::default_logger();
  auto capture = std::make_shared<spdlog::logger>(
      "capture", std::make_shared<spdlog::sinks::ostream_sink_mt>(log_text));
  capture->set_level(spdlog::level::debug);
  spdlog::set_default_logger(capture);
  auto first = run("a");
  spdlog::set_default_logger(previous);
  ASSERT_OK_R(first);
  EXPECT_EQ(first->done, 1);
  EXPECT_NE(log_text.str().find("Authorization: [redacted]"), std::string::npos) << log_text.str();
  EXPECT_EQ(log_text.str().find(kKey), std::string::npos);
  auto requests = server_.requests();
  ASSERT_EQ(requests.size(), 3u);
  for (const auto& q : requests) {
    Json body = Json::parse(q);
    ASSERT_EQ(body["tools"].size(), 4u);  // the schemas go with every request
    EXPECT_EQ(body["tools"][2]["function"]["name"], "move_to");
    EXPECT_EQ(body["tool_choice"], "required");
  }
  // The third request answers a, b and c (in order, after the assistant turn
  // that made them, which is echoed verbatim with its thought signature).
  Json third = Json::parse(requests[2])["messages"];
  std::vector<std::string> answered;
  bool signature = false;
  for (const auto& m : third) {
    if (m["role"] == "tool") answered.push_back(m["tool_call_id"]);
    if (m.contains("extra_content"))
      signature = m["extra_content"]["google"]["thought_signature"] == "sig-123";
  }
  EXPECT_EQ(answered, (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_TRUE(signature);
  // The views and the map image arrive as decodable JPEG / PNG data URLs.
  int images = 0;
  const Json first_request = Json::parse(requests[0]);
  for (const Json& part : first_request["messages"][1]["content"]) {
    if (part["type"] != "image_url") continue;
    std::string url = part["image_url"]["url"];
    auto bytes = Base64Decode(url.substr(url.find(',') + 1));
    ASSERT_TRUE(bytes.has_value());
    if (url.rfind("data:image/jpeg", 0) == 0) {
      EXPECT_EQ(bytes->substr(0, 2), "\xFF\xD8");
    } else {
      EXPECT_EQ(bytes->substr(1, 3), "PNG");
    }
    ++images;
  }
  EXPECT_EQ(images, 4 + 1);
  // The reminder after the text-only answer is a user message.
  Json second = Json::parse(requests[1])["messages"];
  EXPECT_EQ(second.back()["role"], "user");
  // Counters and end reason in the run store.
  auto store = store::RunStore::Open(dir / "a/run.sqlite", false);
  auto eps = (*store)->Episodes();
  ASSERT_OK_R(eps);
  const store::RunEpisode& e = (*eps)[0];
  EXPECT_EQ(e.end_reason, "stop");
  EXPECT_EQ(e.metrics["counters"]["reminders"], 1);
  EXPECT_EQ(e.metrics["counters"]["invalid_calls"], 2);  // fly and the malformed move_to
  EXPECT_EQ(e.metrics["counters"]["calls_query_depth"], 1);
  auto steps = (*store)->LoadSteps(e.episode_id);
  ASSERT_EQ(steps->size(), 1u);
  EXPECT_EQ((*steps)[0].vlm_calls.size(), 3u);
  EXPECT_NEAR((*steps)[0].vlm_calls[0]["usage"]["cost_usd"].get<double>(), 0, 1);
  // The key is in no file of the run (run store, cache, their WAL files).
  int files = 0;
  for (const auto& f : std::filesystem::recursive_directory_iterator(dir / "a")) {
    if (!f.is_regular_file()) continue;
    ++files;
    EXPECT_EQ(ReadFile(f.path().string())->find(kKey), std::string::npos) << f.path();
  }
  EXPECT_GE(files, 2);
  // The same state gives the same request bytes: a second run sends exactly these.
  auto second_run = run("b");
  ASSERT_OK_R(second_run);
  auto all = server_.requests();
  ASSERT_EQ(all.size(), 6u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(all[3 + i], all[i]) << "request " << i;
  EXPECT_EQ(second_run->requests, 3);
  EXPECT_EQ(second_run->cache_hits, 0);
  EXPECT_EQ(second_run->prompt_tokens, 3000);

  // Replay from run a's cache: no HTTP at all, the same steps and metrics.
  auto replay = run("c", {{"path", dir / "a/responses.sqlite"}, {"mode", "replay"}});
  ASSERT_OK_R(replay);
  EXPECT_EQ(server_.requests().size(), 6u);
  EXPECT_EQ(replay->requests, 0);
  EXPECT_EQ(replay->cache_hits, 3);
  auto replayed = store::RunStore::Open(dir / "c/run.sqlite", false);
  auto replay_eps = (*replayed)->Episodes();
  EXPECT_EQ((*replay_eps)[0].metrics, e.metrics);
  auto replay_steps = (*replayed)->LoadSteps(e.episode_id);
  ASSERT_EQ(replay_steps->size(), steps->size());
  for (size_t i = 0; i < steps->size(); ++i) {
    EXPECT_EQ((*replay_steps)[i].tool_calls.dump(), (*steps)[i].tool_calls.dump());
    EXPECT_EQ((*replay_steps)[i].path.dump(), (*steps)[i].path.dump());
    EXPECT_EQ((*replay_steps)[i].pose_after.dump(), (*steps)[i].pose_after.dump());
    for (size_t k = 0; k < (*steps)[i].vlm_calls.size(); ++k) {
      EXPECT_EQ((*replay_steps)[i].vlm_calls[k]["cache_key"],
                (*steps)[i].vlm_calls[k]["cache_key"]);
      EXPECT_TRUE((*replay_steps)[i].vlm_calls[k]["cached"].get<bool>());
    }
  }
  // A cache without the answer: replay names where it missed.
  auto cold = run("d", {{"path", dir / "b/responses.sqlite"}, {"mode", "replay"}});
  ASSERT_OK_R(cold);  // b's cache holds the same requests: hits
  EXPECT_EQ(cold->cache_hits, 3);
  ASSERT_OK_R(store::ResponseCache::Open(dir / "empty.sqlite", true));
  auto miss = run("e", {{"path", dir / "empty.sqlite"}, {"mode", "replay"}});
  ASSERT_OK_R(miss);
  EXPECT_EQ(miss->failed, 1);
  auto missed = store::RunStore::Open(dir / "e/run.sqlite", false);
  const std::string error = (*(*missed)->Episodes())[0].error;
  EXPECT_NE(error.find("no cached response for episode 1 step 0 turn 0"), std::string::npos)
      << error;
  EXPECT_EQ(server_.requests().size(), 6u);
}

TEST_F(OpenAiTest, QuotaStopsTheRunAndTheEpisodeResumesLater) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 2));
  Json root = Root(dir, "run");
  auto c = jobs::RunConfig::FromJson(root, "test.yaml");
  ASSERT_OK_R(c);
  server_.Script(
      {Respond(429, {{"error", {{"message", "quota"}, {"code", "insufficient_quota"}}}})});
  auto stopped = jobs::Run(*c, false, Hooks());
  ASSERT_FALSE(stopped.ok());
  EXPECT_EQ(stopped.status().code(), Status::Code::kResourceExhausted);
  EXPECT_EQ(server_.requests().size(), 1u);  // at once: no retry, no second episode
  auto store = store::RunStore::Open(dir / "run/run.sqlite", false);
  EXPECT_EQ((*(*store)->Episodes())[0].status, store::kEpisodeRunning);  // not failed
  server_.Script({Respond(
      200, Completion({{"content", nullptr}, {"tool_calls", {Call("s", "stop", "{}")}}}))});
  auto resumed = jobs::Run(*c, false, Hooks());
  ASSERT_OK_R(resumed);
  EXPECT_EQ(resumed->done, 2);
  EXPECT_EQ(resumed->failed, 0);
}

}  // namespace
}  // namespace agnav::vlm

namespace agnav::vlm {
namespace {

// policy.request_deadline_s ends a request's own retries (here, of a
// malformed answer) however many max_retries would allow.
TEST_F(OpenAiTest, ADeadlineEndsARequestsOwnRetries) {
  server_.Script({[](const httplib::Request&, httplib::Response& r) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    r.set_content("<html>not JSON</html>", "application/json");
  }});
  OpenAiOptions o = Options();
  o.max_retries = 50;
  o.request_deadline_s = 1;
  o.backoff_initial_s = 0.1;
  o.backoff_max_s = 0.1;
  OpenAiHooks h;  // real sleeps: the deadline is the request's own time
  h.cancelled = [] { return false; };
  auto p = NewOpenAiPolicy(o, h);
  ASSERT_OK_R(p);
  Stopwatch took;
  auto r = Ask(p->get());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("policy.request_deadline_s (1 s)"), std::string::npos)
      << r.status().message();
  EXPECT_LT(took.Seconds(), 2.0);
  EXPECT_LE(server_.requests().size(), 5u);
}

// A server that takes the connection and never finishes the TLS handshake
// is cut at connect_timeout_s, not left to timeout_s.
TEST_F(OpenAiTest, AHandshakeThatNeverFinishesIsCutAtTheConnectTimeout) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  ASSERT_EQ(::listen(fd, 8), 0);  // the kernel completes TCP; nobody ever speaks TLS
  socklen_t len = sizeof(addr);
  ASSERT_EQ(::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len), 0);
  OpenAiOptions o = Options();
  o.base_url = "https://127.0.0.1:" + std::to_string(ntohs(addr.sin_port)) + "/v1";
  o.timeout_s = 60;
  o.connect_timeout_s = 0.5;
  o.max_retries = 0;
  o.outage_wait_s = 0;
  auto p = NewOpenAiPolicy(o, Hooks());
  ASSERT_OK_R(p);
  Stopwatch took;
  auto r = Ask(p->get());
  ::close(fd);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kUnreachable) << r.status().ToString();
  EXPECT_NE(r.status().message().find("connect_timeout_s 0.5"), std::string::npos)
      << r.status().message();
  EXPECT_LT(took.Seconds(), 3.0);
}

}  // namespace
}  // namespace agnav::vlm

namespace agnav::vlm {
namespace {

// A server whose certificate fails verification (self-signed here) is a
// refusal of the config naming policy.base_url: no retry can get past it.
TEST_F(OpenAiTest, ACertificateThatFailsVerificationIsARefusal) {
  testing::TempDir dir;
  const std::string key = dir / "key.pem", cert = dir / "cert.pem";
  const std::string make = "openssl req -x509 -newkey rsa:2048 -nodes -keyout '" + key +
                           "' -out '" + cert + "' -days 1 -subj /CN=agnav-test >/dev/null 2>&1";
  if (std::system(make.c_str()) != 0) GTEST_SKIP() << "no openssl command to make a certificate";
  httplib::SSLServer tls(cert.c_str(), key.c_str());
  ASSERT_TRUE(tls.is_valid());
  std::atomic<int> answered{0};
  tls.Post("/v1/chat/completions", [&](const httplib::Request&, httplib::Response& r) {
    ++answered;
    r.set_content(Completion({{"content", "hi"}}).dump(), "application/json");
  });
  const int port = tls.bind_to_any_port("127.0.0.1");
  std::thread serving([&] { tls.listen_after_bind(); });
  while (!tls.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  OpenAiOptions o = Options();
  o.base_url = "https://127.0.0.1:" + std::to_string(port) + "/v1";
  auto p = NewOpenAiPolicy(o, Hooks());
  ASSERT_OK_R(p);
  auto r = Ask(p->get());
  tls.stop();
  serving.join();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kRefused) << r.status().ToString();
  EXPECT_NE(r.status().message().find("fix policy.base_url"), std::string::npos)
      << r.status().message();
  EXPECT_EQ(answered.load(), 0);
  EXPECT_TRUE(sleeps_.empty());  // not retried
}

}  // namespace
}  // namespace agnav::vlm
