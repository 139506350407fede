// The model boundary: what crosses the HTTP exchange with a provider, tried
// as a new user would meet it, against the loopback fake server that keeps
// the real API's rules (tests/fake_openai.h):
// - the shipped configs pass their providers' parameter rules and run;
// - refusals that doom every request stop the run at the first answer;
// - answers of any shape never crash a run, now or on resume;
// - a transport-only change resumes without sending anything answered.
#include <httplib.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "agent/harness.h"
#include "base/file.h"
#include "base/json.h"
#include "base/utf8.h"
#include "jobs/run.h"
#include "report/export.h"
#include "store/response_cache.h"
#include "store/run_store.h"
#include "store/sqlite.h"
#include "tests/fake_openai.h"
#include "tests/provider_fixture.h"
#include "tests/test_util.h"
#include "vlm/answer.h"
#include "vlm/openai_errors.h"
#include "vlm/openai_policy.h"
#include "vlm/tokens.h"

namespace agnav::vlm {
namespace {

namespace fs = std::filesystem;
using testing::AssistantTurns;
using testing::Call;
using testing::Completion;
using testing::FakeServer;
using testing::Respond;

constexpr const char* kKey = "sk-test-BOUNDARY-0123456789abcdef";

// A model that queries depth once per step, then stops.
FakeServer::Handler QueryThenStop() {
  return [](const httplib::Request& q, httplib::Response& r) {
    Json body = Json::parse(q.body);
    bool candidates = false;
    for (const auto& t : body["tools"]) {
      candidates |= t["function"]["name"] == "move_to_candidate";
    }
    Json call = AssistantTurns(q) == 0
                    ? Call("q", "query_depth", R"({"points":[{"view":0,"u":0.5,"v":0.7}]})")
                    : Call("s", "stop", "{}");
    (void)candidates;
    r.set_content(Completion({{"content", nullptr}, {"tool_calls", {call}}}).dump(),
                  "application/json");
  };
}

class BoundaryTest : public testing::ProviderTest {
 protected:
  BoundaryTest() : ProviderTest(kKey) {}

  // A run config over dir/ds against the fake server.
  Json Root(const testing::TempDir& dir, const std::string& run_dir,
            const std::string& model = "fake-vlm") {
    return testing::FakeProviderRoot(dir, run_dir, server_.base_url(),
                                     {{"model", model}, {"max_retries", 1}});
  }
};

// Every openai config that ships, with what it would send, passes its
// provider's rules; the same config with a temperature does not (so the
// check can fail).
TEST_F(BoundaryTest, ShippedConfigsSendWhatTheirProvidersAccept) {
  int checked = 0;
  for (const auto& f : fs::directory_iterator(testing::SourcePath("configs"))) {
    if (f.path().extension() != ".yaml") continue;
    auto c = jobs::LoadRunConfig(f.path().string(), {});
    ASSERT_OK_R(c);
    if (c->policy.type != agent::PolicyType::kOpenAi) continue;
    ChatRequest req;
    req.tools = agent::ToolSchemas(c->harness);
    req.messages = Json::array(
        {{{"role", "system"}, {"content", "s"}},
         {{"role", "user"},
          {"content",
           {{{"type", "text"}, {"text", "go"}},
            {{"type", "image_url"}, {"image_url", {{"url", "data:image/jpeg;base64,AA=="}}}}}}}});
    const Json body = ChatCompletionBody(c->policy.openai, req);
    EXPECT_TRUE(testing::ProviderRules(body).is_null())
        << f.path() << ": " << testing::ProviderRules(body).dump();
    EXPECT_FALSE(body.contains("temperature")) << f.path();
    ++checked;
    if (c->policy.openai.model.rfind("gpt-5", 0) == 0) {
      auto refused = jobs::LoadRunConfig(f.path().string(), {"policy.temperature=0"});
      ASSERT_OK_R(refused);
      Json bad = ChatCompletionBody(refused->policy.openai, req);
      EXPECT_EQ(testing::ProviderRules(bad)["error"]["param"], "temperature") << f.path();
      EXPECT_GE(c->policy.openai.max_tokens, 8192) << f.path() << ": no room for reasoning";
    }
  }
  EXPECT_GE(checked, 12);
}

// The GPT-5.5 configs, unmodified but for where they point, run an episode
// against OpenAI's reasoning-model rules: no request is refused.
TEST_F(BoundaryTest, ShippedGpt55ConfigsRunUnmodified) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 1));
  server_.Script({QueryThenStop()});
  int runs = 0;
  for (const auto& f : fs::directory_iterator(testing::SourcePath("configs"))) {
    if (f.path().extension() != ".yaml") continue;
    auto probe = jobs::LoadRunConfig(f.path().string(), {});
    ASSERT_OK_R(probe);
    if (probe->policy.type != agent::PolicyType::kOpenAi ||
        probe->policy.openai.model.rfind("gpt-5", 0) != 0) {
      continue;
    }
    const std::string name = f.path().stem().string();
    auto c = jobs::LoadRunConfig(
        f.path().string(),
        {"dataset=" + dir / "ds", "split=val", "episodes=all", "run_dir=" + dir / name,
         "policy.base_url=" + server_.base_url(), "policy.api_key_env=AGNAV_TEST_KEY"});
    ASSERT_OK_R(c);
    const size_t first = server_.requests().size();
    auto s = jobs::Run(*c, false, Hooks());
    ASSERT_OK_R(s);
    EXPECT_EQ(s->done, 1) << name;
    EXPECT_EQ(s->failed, 0) << name << ": " << (s->failures.empty() ? "" : s->failures[0].second);
    ++runs;
    // The first request describes exactly this run's tools and images.
    const Json body = Json::parse(server_.requests()[first]);
    const std::string system = body["messages"][0]["content"];
    const agent::HarnessConfig& h = c->harness;
    const bool candidates = h.with_candidates();
    std::set<std::string> sent;
    for (const Json& t : body["tools"]) sent.insert(t["function"]["name"]);
    for (const char* tool : {"query_depth", "recall", "move_to", "stop"}) {
      const std::string shown =
          std::string(tool) == "move_to" && candidates ? "move_to_candidate" : tool;
      EXPECT_EQ(sent.count(shown), h.HasTool(tool) ? 1u : 0u) << name << ": " << shown;
      EXPECT_EQ(system.find("- " + shown + "(") != std::string::npos, h.HasTool(tool))
          << name << ": " << shown << " in\n"
          << system;
    }
    if (!h.HasTool("query_depth")) {
      EXPECT_EQ(system.find("query_depth"), std::string::npos) << name;
    }
    if (!h.HasTool("recall")) {
      EXPECT_EQ(system.find("recall"), std::string::npos) << name;
    }
    EXPECT_EQ(system.find("map image") != std::string::npos, h.map_image) << name;
    EXPECT_EQ(system.find("depth image") != std::string::npos, h.depth_images) << name;
    int maps = 0, depth_images = 0;
    for (const Json& part : body["messages"][1]["content"]) {
      if (part["type"] != "text") continue;
      const std::string t = part["text"];
      maps += t.rfind("Map image", 0) == 0;
      depth_images += t.rfind("Depth of view", 0) == 0;
    }
    EXPECT_EQ(maps, h.map_image ? 1 : 0) << name;
    EXPECT_EQ(depth_images, h.depth_images ? h.sim.rig.views : 0) << name;
    const std::string reminder = *h.Reminder();
    for (const char* tool : {"query_depth", "recall"}) {
      EXPECT_EQ(reminder.find(tool) != std::string::npos, h.HasTool(tool)) << name << reminder;
    }
  }
  EXPECT_GE(runs, 8);
  EXPECT_TRUE(server_.refusals().empty()) << server_.refusals()[0];
  EXPECT_GE(server_.requests().size(), size_t(2 * runs));
}

// temperature: 0 on a reasoning model: one request in the whole run (4
// episodes in flight), a message naming the parameter and the key to fix,
// no episode failed; the fixed config then runs in the same directory.
TEST_F(BoundaryTest, ARefusedParameterStopsTheRunOnceAndTheFixedConfigRuns) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 6));
  server_.Script({QueryThenStop()});
  Json root = Root(dir, "run", "gpt-5.5");
  root["policy"]["temperature"] = 0;
  root["jobs"] = {{"parallel", 4}};
  auto refused = RunRoot(root);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), Status::Code::kRefused);
  const std::string m = refused.status().message();
  EXPECT_NE(m.find("HTTP 400"), std::string::npos) << m;
  EXPECT_NE(m.find("param temperature"), std::string::npos) << m;
  EXPECT_NE(m.find("fix policy.temperature"), std::string::npos) << m;
  EXPECT_EQ(server_.requests().size(), 1u);
  testing::ExpectNoneFailed(dir / "run", /*none_charged=*/true);
  root["policy"].erase("temperature");
  auto fixed = RunRoot(root);
  ASSERT_OK_R(fixed);
  EXPECT_EQ(fixed->done, 6);
  EXPECT_EQ(server_.refusals().size(), 1u);
}

TEST_F(BoundaryTest, A401StopsTheRunOnceAndTheRerunResumes) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 4));
  server_.Script({Respond(401, {{"error",
                                 {{"message", "Incorrect API key provided: sk-test-***cdef."},
                                  {"type", "invalid_request_error"},
                                  {"code", "invalid_api_key"}}}})});
  Json root = Root(dir, "run");
  root["jobs"] = {{"parallel", 3}};
  auto refused = RunRoot(root);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), Status::Code::kRefused);
  EXPECT_NE(refused.status().message().find("HTTP 401"), std::string::npos);
  EXPECT_NE(refused.status().message().find("policy.api_key_env"), std::string::npos);
  EXPECT_EQ(server_.requests().size(), 1u);
  for (const auto& e : testing::StoredEpisodes(dir / "run")) EXPECT_EQ(e.failures, 0);
  server_.Script({QueryThenStop()});
  auto resumed = RunRoot(root);
  ASSERT_OK_R(resumed);
  EXPECT_EQ(resumed->done, 4);
}

// A 404 (model not found) stops the run too; a context-length 400 is that
// request's own: its episode fails with the reason, the others run.
TEST_F(BoundaryTest, PerRequestRefusalsStayEpisodeFailures) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 3));
  server_.Script({Respond(400, {{"error",
                                 {{"message", "This model's maximum context length is 128000"},
                                  {"type", "invalid_request_error"},
                                  {"param", "messages"},
                                  {"code", "context_length_exceeded"}}}})});
  auto s = RunRoot(Root(dir, "run"));
  ASSERT_OK_R(s);
  EXPECT_EQ(s->failed, 3);
  EXPECT_EQ(server_.requests().size(), 3u);  // not retried, not latched
  for (const auto& e : testing::StoredEpisodes(dir / "run")) {
    EXPECT_NE(e.error.find("context_length_exceeded"), std::string::npos) << e.error;
  }
  server_.Script({Respond(404, {{"error",
                                 {{"message", "The model `gpt-9` does not exist"},
                                  {"type", "invalid_request_error"},
                                  {"code", "model_not_found"}}}})});
  auto missing = RunRoot(Root(dir, "run404"));
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), Status::Code::kRefused);
  EXPECT_NE(missing.status().message().find("policy.model"), std::string::npos);
  EXPECT_EQ(server_.requests().size(), 4u);
}

// Every provider's refusal of the whole run, in the shape it really sends
// (tests/fake_openai.h, docs/providers.md): 8 episodes, 4 in flight; one
// request in the whole run, the config key or the fix named, no episode
// failed or charged. Figures (status, requests) are printed for the notes.
TEST_F(BoundaryTest, EveryProvidersRefusalStopsTheRunOnce) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 8));
  struct Shape {
    std::string name;
    FakeServer::Handler handler;  // null: ProviderRules refuse the config
    Json policy;                  // merged into the policy section
    Status::Code code;
    std::string names;  // in the message
  };
  const std::vector<Shape> shapes = {
      {"gemini wrong key (400 array)",
       testing::GeminiBadKey(),
       {},
       Status::Code::kRefused,
       "policy.api_key_env"},
      {"gemini wrong key nested by a proxy",
       testing::GeminiBadKey(true),
       {},
       Status::Code::kRefused,
       "policy.api_key_env"},
      {"gemini daily quota (429 per day)",
       testing::GeminiQuota(true),
       {},
       Status::Code::kResourceExhausted,
       "GenerateRequestsPerDayPerProjectPerModel"},
      {"gemini-2.5-pro thinking budget (400, no param)",
       nullptr,
       {{"model", "gemini-2.5-pro"}, {"reasoning_effort", "minimal"}},
       Status::Code::kRefused,
       "policy.reasoning_effort"},
      {"openai max_completion_tokens too large",
       nullptr,
       {{"model", "gpt-5.5"}, {"max_tokens", 200000}},
       Status::Code::kRefused,
       "fix policy.max_tokens (a completion budget"},
      {"openai 401 invalid_api_key",
       Respond(401, {{"error",
                      {{"message", "Incorrect API key provided: sk-test-***cdef."},
                       {"type", "invalid_request_error"},
                       {"code", "invalid_api_key"}}}}),
       {},
       Status::Code::kRefused,
       "policy.api_key_env"},
      {"openai 429 insufficient_quota",
       Respond(429, {{"error",
                      {{"message",
                        "You exceeded your current quota, please check your plan "
                        "and billing details."},
                       {"type", "insufficient_quota"},
                       {"code", "insufficient_quota"}}}}),
       {},
       Status::Code::kResourceExhausted,
       "add credit"},
      {"vllm without a tool parser",
       testing::VllmNoToolParser(),
       {},
       Status::Code::kRefused,
       "--enable-auto-tool-choice"},
      {"openrouter 402 credits",
       testing::OpenRouterNoCredits(),
       {},
       Status::Code::kResourceExhausted,
       "add credit"},
      {"malformed base_url",
       nullptr,
       {{"base_url", "http://[::1/v1"}},
       Status::Code::kRefused,
       "fix policy.base_url"},
  };
  for (const Shape& k : shapes) {
    SCOPED_TRACE(k.name);
    const std::string run = "run-" + std::to_string(&k - &shapes[0]);
    server_.Script({k.handler ? k.handler : QueryThenStop()});
    const size_t before = server_.requests().size();
    Json root = Root(dir, run);
    if (k.policy.is_object()) root["policy"].update(k.policy);
    root["jobs"] = {{"parallel", 4}};
    auto s = RunRoot(root);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.status().code(), k.code) << s.status().ToString();
    EXPECT_NE(s.status().message().find(k.names), std::string::npos) << s.status().message();
    const size_t sent = server_.requests().size() - before;
    EXPECT_LE(sent, 1u);
    testing::ExpectNoneFailed(dir / run, /*none_charged=*/true);
    std::fprintf(stderr, "%-48s -> %s, %zu requests\n", k.name.c_str(),
                 Status::CodeName(s.status().code()), sent);
  }
}

// Gemini's per-minute quota is a rate limit: waited for (its RetryInfo
// delay, for every policy of the process) and the run goes on.
TEST_F(BoundaryTest, GeminisPerMinuteQuotaIsWaitedFor) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 1));
  auto then = QueryThenStop();
  std::atomic<int> n{0};
  server_.Script({[&](const httplib::Request& q, httplib::Response& r) {
    if (n++ == 0) return testing::GeminiQuota(false)(q, r);
    then(q, r);
  }});
  auto s = RunRoot(Root(dir, "run"));
  ASSERT_OK_R(s);
  EXPECT_EQ(s->done, 1);
  EXPECT_GE(virtual_s_.load(), 2.0);  // the RetryInfo delay, not the 0.5 s backoff
}

TEST(ClassifyClientErrorTest, NamesTheConfigKeyOfEachParameter) {
  auto body = [](const char* code, const char* param) {
    return Json{{"error", {{"code", code}, {"param", param}, {"message", "m"}}}}.dump();
  };
  EXPECT_TRUE(ClassifyClientError(400, body("unsupported_parameter", "max_tokens")).dooms_run);
  EXPECT_NE(ClassifyClientError(400, body("unsupported_parameter", "max_tokens"))
                .config_key.find("max_tokens_field"),
            std::string::npos);
  EXPECT_TRUE(ClassifyClientError(400, body("invalid_value", "reasoning_effort")).dooms_run);
  EXPECT_FALSE(ClassifyClientError(400, body("invalid_value", "messages[3].content")).dooms_run);
  EXPECT_FALSE(ClassifyClientError(400, body("invalid_image_format", "")).dooms_run);
  EXPECT_TRUE(
      ClassifyClientError(400, body("invalid_value", "messages[1].content[2].image_url.detail"))
          .dooms_run);
  EXPECT_FALSE(
      ClassifyClientError(400, R"({"error":{"message":"Invalid 'messages[3]'"}})").dooms_run);
  EXPECT_TRUE(ClassifyClientError(403, "forbidden").dooms_run);
  EXPECT_FALSE(ClassifyClientError(429, body("rate_limit_exceeded", "")).dooms_run);
  EXPECT_NE(ClassifyClientError(400, body("invalid_value", "max_completion_tokens"))
                .config_key.find("policy.max_tokens ("),
            std::string::npos);
  // Azure's content filter and vLLM's context overflow are the request's own.
  EXPECT_FALSE(ClassifyClientError(400, body("content_filter", "prompt")).dooms_run);
  EXPECT_FALSE(ClassifyClientError(400, R"({"object":"error","message":"This model's maximum )"
                                        R"(context length is 32768 tokens.","type":)"
                                        R"("BadRequestError","param":null,"code":400})")
                   .dooms_run);
}

// Every shape a 200 answer can take ends as a usable answer, an invalid
// tool call answered to the model, or a clean failure with the reason:
// never a crash and never an episode left running, now or on resume.
TEST_F(BoundaryTest, MalformedAnswersNeverCrashARunNowOrOnResume) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 1));
  auto choice = [](Json message) {
    return Json{
        {"choices", {{{"index", 0}, {"finish_reason", "tool_calls"}, {"message", message}}}}}
        .dump();
  };
  auto calls = [&](Json tool_calls) {
    return choice({{"role", "assistant"}, {"content", nullptr}, {"tool_calls", tool_calls}});
  };
  std::string deep_args(100000, '[');
  std::string deep_body = std::string(100000, '[') + std::string(100000, ']');
  const std::vector<std::pair<std::string, std::string>> shapes = {
      {"null item", calls(Json::array({nullptr}))},
      {"number item", calls(Json::array({5}))},
      {"function null", calls(Json::array({{{"id", "a"}, {"function", nullptr}}}))},
      {"numeric name",
       calls(Json::array({{{"id", "a"}, {"function", {{"name", 5}, {"arguments", "{}"}}}}}))},
      {"arguments object",
       calls(Json::array(
           {{{"id", "a"}, {"function", {{"name", "move_to"}, {"arguments", {{"view", 0}}}}}}}))},
      {"no id", calls(Json::array({{{"function", {{"name", "stop"}, {"arguments", "{}"}}}}}))},
      {"numeric id",
       calls(Json::array({{{"id", 7}, {"function", {{"name", "stop"}, {"arguments", "{}"}}}}}))},
      {"tool_calls object", calls({{"id", "a"}})},
      {"arguments 100k deep",
       calls(Json::array(
           {{{"id", "a"}, {"function", {{"name", "move_to"}, {"arguments", deep_args}}}}}))},
      {"choices empty", Json{{"choices", Json::array()}}.dump()},
      {"choices null", Json{{"choices", nullptr}}.dump()},
      {"message a string", choice("hello")},
      {"content a number", choice({{"content", 5}})},
      {"usage strings", Json{{"choices", {{{"message", {{"content", "hi"}}}}}},
                             {"usage", {{"prompt_tokens", "12"}, {"completion_tokens", -3}}}}
                            .dump()},
      {"usage huge", Json{{"choices", {{{"message", {{"content", "hi"}}}}}},
                          {"usage", {{"prompt_tokens", 1e30}, {"prompt_tokens_details", 4}}}}
                         .dump()},
      {"usage null",
       Json{{"choices", {{{"message", {{"content", "hi"}}}}}}, {"usage", nullptr}}.dump()},
      {"truncated JSON", R"({"choices":[{"message":{"content":"hi")"},
      {"invalid UTF-8",
       std::string(R"({"choices":[{"message":{"content":")") + "\xff\xfe" + R"("}}]})"},
      {"not JSON", "<html><body>Bad gateway</body></html>"},
      {"body 100k deep", deep_body},
  };
  for (const auto& [name, body] : shapes) {
    SCOPED_TRACE(name);
    const std::string run = "run-" + std::to_string(&name - &shapes[0].first);
    Json root = Root(dir, run);
    root["sim"]["max_decisions"] = 2;
    root["harness"] = {{"max_turns_per_step", 2}};
    root["jobs"] = {{"max_attempts", 1}};
    server_.Script({[body = body](const httplib::Request&, httplib::Response& r) {
      r.set_content(body, "application/json");
    }});
    auto first = RunRoot(root);
    ASSERT_OK_R(first);
    const size_t sent = server_.requests().size();
    auto second = RunRoot(root);  // resume: the cache and the store as the first left them
    ASSERT_OK_R(second);
    for (const auto& e : testing::StoredEpisodes(dir / run)) {
      EXPECT_TRUE(e.status == store::kEpisodeDone || e.status == store::kEpisodeFailed) << e.status;
      if (e.status == store::kEpisodeFailed) {
        EXPECT_NE(e.error.find("malformed answer"), std::string::npos) << e.error;
      } else {
        EXPECT_EQ(second->requests, 0);  // done: nothing asked again
      }
    }
    EXPECT_GE(server_.requests().size(), sent);
  }
}

// What Qwen-style models send that is not JSON and not ASCII (a full-width
// colon, a trailing full stop, a tool name cut at 128 bytes mid-character):
// each is answered as an invalid call and the episode goes on to its stop;
// the resume sends nothing, and the export of the run (with a stored error
// an older build wrote with bytes that are not UTF-8) works.
TEST_F(BoundaryTest, NonAsciiToolCallsAreInvalidCallsAndTheRunGoesOn) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 1));
  std::string long_name;
  for (int i = 0; i < 50; ++i) long_name += "\xE7\xA7\xBB";  // 150 bytes of U+79FB
  const std::vector<std::pair<std::string, Json>> shapes = {
      {"full-width colon", Call("a", "move_to",
                                "{\"view\"\xEF\xBC\x9A"
                                "0,\"u\":0.5,\"v\":0.8}")},
      {"trailing full stop", Call("a", "move_to", "{\"view\":0,\"u\":0.5,\"v\":0.8}\xE3\x80\x82")},
      {"name cut mid-character", Call("a", long_name, "{}")},
  };
  for (const auto& [name, bad] : shapes) {
    SCOPED_TRACE(name);
    const std::string run = "run-" + std::to_string(&name - &shapes[0].first);
    server_.Script({[bad = bad](const httplib::Request& q, httplib::Response& r) {
      Json call = AssistantTurns(q) == 0 ? bad : Call("s", "stop", "{}");
      r.set_content(Completion({{"content", nullptr}, {"tool_calls", {call}}}).dump(),
                    "application/json");
    }});
    auto first = RunRoot(Root(dir, run));
    ASSERT_OK_R(first);
    EXPECT_EQ(first->done, 1);
    EXPECT_EQ(first->failed, 0) << (first->failures.empty() ? "" : first->failures[0].second);
    const store::RunEpisode e = testing::StoredEpisodes(dir / run)[0];
    EXPECT_EQ(e.end_reason, "stop");
    EXPECT_EQ(e.metrics["counters"]["invalid_calls"], 1);
    // The model was told, in valid UTF-8, what was wrong.
    const Json second = Json::parse(server_.requests().back());
    const Json& told = second["messages"][3];
    ASSERT_EQ(told["role"], "tool");
    EXPECT_NE(told["content"].get<std::string>().find("error"), std::string::npos) << told;
    auto again = RunRoot(Root(dir, run));
    ASSERT_OK_R(again);
    EXPECT_EQ(again->requests, 0);
    EXPECT_EQ(again->skipped, 1);
  }
  {
    store::Db::Options o;
    auto db = store::Db::Open(dir / "run-0/run.sqlite", o);
    ASSERT_OK_R(db);
    ASSERT_OK(
        (*db)->ExecScript("UPDATE episodes SET status = 'failed', error = 'bad ' || "
                          "CAST(X'FFFE' AS TEXT)"));
  }
  auto exported = report::ExportRun(dir / "run-0/run.sqlite", report::ExportFormat::kJsonl);
  ASSERT_OK_R(exported);
  EXPECT_TRUE(IsValidUtf8(*exported));
  EXPECT_NE(exported->find("bad \xEF\xBF\xBD"), std::string::npos) << *exported;
}

// Answers that would be refused if echoed as they came: a refusal (content
// null, no calls), an empty list of calls, empty and repeated call ids, and
// 1000 calls in one answer. Each goes back in a shape the provider takes,
// is counted, and the episode goes on to its stop; 1000 calls are not asked
// for again.
TEST_F(BoundaryTest, AnswersGoBackInAShapeTheProviderTakes) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 1));
  const Json q = Call("", "query_depth", R"({"points":[{"view":0,"u":0.5,"v":0.7}]})");
  auto query = [&](const std::string& id) {
    Json c = q;
    c["id"] = id;
    return c;
  };
  Json many = Json::array();
  for (int i = 0; i < 1000; ++i) many.push_back(query("c" + std::to_string(i)));
  struct Shape {
    std::string name;
    Json first;  // the first turn's message
    std::string counter;
    int count;
  };
  const std::vector<Shape> shapes = {
      {"refusal",
       {{"content", nullptr}, {"refusal", "I cannot help with that."}},
       "empty_answers",
       1},
      {"content null", {{"content", nullptr}}, "empty_answers", 1},
      {"empty calls", {{"content", nullptr}, {"tool_calls", Json::array()}}, "empty_answers", 1},
      {"ids empty and repeated",
       {{"content", nullptr},
        {"tool_calls", {query("dup"), query("dup"), query(""), query("dup_1")}}},
       "calls_query_depth",
       4},
      {"1000 calls", {{"content", nullptr}, {"tool_calls", many}}, "refused_calls", 936},
  };
  for (const Shape& k : shapes) {
    SCOPED_TRACE(k.name);
    const std::string run = "run-" + std::to_string(&k - &shapes[0]);
    server_.Script({[first = k.first](const httplib::Request& q, httplib::Response& r) {
      Json m = AssistantTurns(q) == 0
                   ? first
                   : Json{{"content", nullptr}, {"tool_calls", {Call("s", "stop", "{}")}}};
      r.set_content(Completion(m).dump(), "application/json");
    }});
    const size_t before = server_.requests().size();
    auto s = RunRoot(Root(dir, run));
    ASSERT_OK_R(s);
    EXPECT_EQ(s->done, 1) << (s->failures.empty() ? "" : s->failures[0].second);
    EXPECT_TRUE(server_.refusals().empty()) << server_.refusals()[0];
    EXPECT_EQ(server_.requests().size() - before, 2u);  // nothing asked twice
    const store::RunEpisode e = testing::StoredEpisodes(dir / run)[0];
    EXPECT_EQ(e.end_reason, "stop");
    EXPECT_EQ(e.metrics["counters"][k.counter], k.count) << e.metrics["counters"];
    const Json echoed = Json::parse(server_.requests().back())["messages"][2];
    EXPECT_EQ(echoed["role"], "assistant");
    if (k.counter == "empty_answers") {
      EXPECT_TRUE(echoed["content"].is_string()) << echoed;
      EXPECT_FALSE(echoed.contains("tool_calls")) << echoed;
    }
    if (k.name == "refusal") {
      EXPECT_EQ(echoed["content"], "I cannot help with that.");
    }
    if (k.name == "1000 calls") {
      EXPECT_EQ(echoed["tool_calls"].size(), size_t(kMaxToolCallsPerAnswer));
      EXPECT_EQ(e.metrics["counters"]["calls_query_depth"], kMaxToolCallsPerAnswer);
      const std::string sent = server_.requests().back();
      EXPECT_NE(sent.find("936 more tool calls of your last answer were not run"),
                std::string::npos);
    }
  }
}

// A reasoning model that spends its whole budget thinking answers nothing,
// cut ("length"). Gemini refuses an assistant turn with no parts on the
// next request (400 INVALID_ARGUMENT), so echoing it empty failed every such
// episode: it goes back as a short text, is counted, and the model is
// reminded; nothing fails and nothing is asked twice.
TEST_F(BoundaryTest, AnAnswerCutEmptyFailsNothingWhereGeminiRefusesEmptyTurns) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 1));
  for (const Json& cut : {Json{{"content", nullptr}}, Json{{"content", ""}},
                          Json{{"content", "  \n"}, {"tool_calls", Json::array()}}}) {
    SCOPED_TRACE(cut.dump());
    const std::string run = "run-" + std::to_string(server_.requests().size());
    server_.Script({[cut](const httplib::Request& q, httplib::Response& r) {
      Json answer =
          Completion(Json{{"content", nullptr}, {"tool_calls", {Call("s", "stop", "{}")}}});
      if (AssistantTurns(q) == 0) {
        answer = Completion(cut, {{"prompt_tokens", 1000}, {"completion_tokens", 4096}});
        answer["choices"][0]["finish_reason"] = "length";
      }
      r.set_content(answer.dump(), "application/json");
    }});
    const size_t before = server_.requests().size();
    auto s = RunRoot(Root(dir, run, "gemini-2.5-flash"));
    ASSERT_OK_R(s);
    EXPECT_EQ(s->done, 1) << (s->failures.empty() ? "" : s->failures[0].second);
    EXPECT_EQ(s->failed, 0);
    EXPECT_TRUE(server_.refusals().empty()) << server_.refusals()[0];
    EXPECT_EQ(server_.requests().size() - before, 2u);
    const store::RunEpisode e = testing::StoredEpisodes(dir / run)[0];
    EXPECT_EQ(e.end_reason, "stop");
    EXPECT_EQ(e.metrics["counters"]["truncated_answers"], 1) << e.metrics["counters"];
    EXPECT_EQ(e.metrics["counters"]["empty_answers"], 1) << e.metrics["counters"];
    EXPECT_EQ(e.metrics["counters"]["reminders"], 1) << e.metrics["counters"];
    const Json sent = Json::parse(server_.requests().back())["messages"];
    EXPECT_EQ(sent[2]["role"], "assistant");
    EXPECT_EQ(sent[2]["content"], kEmptyAnswerText);
    EXPECT_FALSE(sent[2].contains("tool_calls")) << sent[2];
    EXPECT_EQ(sent[3]["role"], "user");  // the reminder
  }
}

// A cache entry that cannot be read (its usage column damaged) is asked
// again, as a malformed one is: the episode does not fail.
TEST_F(BoundaryTest, AnUnreadableCacheEntryIsAskedAgain) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 1));
  server_.Script({QueryThenStop()});
  ASSERT_OK_R(RunRoot(Root(dir, "a")));
  const size_t sent = server_.requests().size();
  {
    store::Db::Options o;
    auto db = store::Db::Open(dir / "a/responses.sqlite", o);
    ASSERT_OK_R(db);
    ASSERT_OK((*db)->ExecScript("UPDATE responses SET usage = 'not JSON {'"));
  }
  Json again = Root(dir, "b");
  again["cache"] = {{"path", dir / "a/responses.sqlite"}};
  auto asked = RunRoot(again);
  ASSERT_OK_R(asked);
  EXPECT_EQ(asked->done, 1);
  EXPECT_EQ(asked->failed, 0);
  EXPECT_EQ(server_.requests().size(), 2 * sent);
  // The answers asked again replaced the damaged entries: a third run is all hits.
  Json third = Root(dir, "c");
  third["cache"] = {{"path", dir / "a/responses.sqlite"}};
  auto hits = RunRoot(third);
  ASSERT_OK_R(hits);
  EXPECT_EQ(hits->requests, 0);
  EXPECT_EQ(server_.requests().size(), 2 * sent);
}

// An entry that is damaged in the cache replays through the same checks:
// replay fails the episode with the reason, read-write asks again.
TEST_F(BoundaryTest, ACachedAnswerInABadShapeIsNeverTrusted) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 1));
  server_.Script({QueryThenStop()});
  ASSERT_OK_R(RunRoot(Root(dir, "a")));
  const size_t sent = server_.requests().size();
  {
    store::Db::Options o;
    auto db = store::Db::Open(dir / "a/responses.sqlite", o);
    ASSERT_OK_R(db);
    ASSERT_OK(
        (*db)->ExecScript("UPDATE responses SET response = '{\"tool_calls\": {\"x\": ["
                          "1]}}', usage = '{\"prompt_tokens\": \"many\"}'"));
  }
  Json replay = Root(dir, "b");
  replay["cache"] = {{"path", dir / "a/responses.sqlite"}, {"mode", "replay"}};
  auto r = RunRoot(replay);
  ASSERT_OK_R(r);
  EXPECT_EQ(r->failed, 1);
  EXPECT_NE(testing::StoredEpisodes(dir / "b")[0].error.find("the cached answer"),
            std::string::npos);
  Json again = Root(dir, "c");
  again["cache"] = {{"path", dir / "a/responses.sqlite"}};
  auto asked = RunRoot(again);
  ASSERT_OK_R(asked);
  EXPECT_EQ(asked->done, 1);
  EXPECT_EQ(server_.requests().size(), 2 * sent);
}

TEST_F(BoundaryTest, AnAnswerPastTheCapIsRefusedAsItStreams) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 1));
  server_.Script({testing::HugeAnswer(8 << 20)});
  Json root = Root(dir, "run");
  root["policy"]["max_response_mb"] = 1;
  auto s = RunRoot(root);
  ASSERT_OK_R(s);
  ASSERT_EQ(s->failed, 1);
  EXPECT_NE(s->failures[0].second.find("larger than 1 MB (policy.max_response_mb)"),
            std::string::npos)
      << s->failures[0].second;
  EXPECT_EQ(server_.requests().size(), 2u);  // retried once (max_retries 1), then recorded
}

// Gemini's endpoint may say finish_reason "stop" with tool calls: they are
// executed. A "length" answer without a call is counted, not hidden.
TEST_F(BoundaryTest, FinishReasonsAsProvidersSendThem) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 1));
  server_.Script({[](const httplib::Request& q, httplib::Response& r) {
    Json c;
    if (AssistantTurns(q) == 0) {
      c = Completion({{"content", ""}});
      c["choices"][0]["finish_reason"] = "length";
    } else {
      c = Completion({{"content", nullptr}, {"tool_calls", {Call("s", "stop", "{}")}}});
      c["choices"][0]["finish_reason"] = "stop";
    }
    r.set_content(c.dump(), "application/json");
  }});
  auto s = RunRoot(Root(dir, "run"));
  ASSERT_OK_R(s);
  ASSERT_EQ(s->done, 1);
  const store::RunEpisode e = testing::StoredEpisodes(dir / "run")[0];
  EXPECT_EQ(e.end_reason, "stop");
  EXPECT_EQ(e.metrics["counters"]["truncated_answers"], 1);
}

// reasoning_effort and image_url.detail are sent as configured.
TEST_F(BoundaryTest, ReasoningEffortAndImageDetailAreSent) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 1));
  server_.Script({QueryThenStop()});
  Json root = Root(dir, "run", "gpt-5.5");
  root["policy"]["reasoning_effort"] = "low";
  root["harness"] = {{"image_detail", "low"}};
  ASSERT_OK_R(RunRoot(root));
  Json body = Json::parse(server_.requests()[0]);
  EXPECT_EQ(body["reasoning_effort"], "low");
  int images = 0;
  for (const Json& part : body["messages"][1]["content"]) {
    if (part["type"] != "image_url") continue;
    EXPECT_EQ(part["image_url"]["detail"], "low");
    ++images;
  }
  EXPECT_EQ(images, 5);
  root["harness"]["image_detail"] = "medium";
  EXPECT_FALSE(RunRoot(root).ok());
}

// Stopped by the quota mid-run, resumed with every transport key changed
// (another server, timeout, retries, limits, prices, key variable, response
// cap, limits_per): nothing already answered is sent again, the results
// are an uninterrupted run's, and a further change sends nothing at all.
TEST_F(BoundaryTest, ATransportOnlyChangeResumesAndSendsNothingAnswered) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 3));
  server_.Script({testing::QuotaAfter(4, testing::Walk)});
  Json root = Root(dir, "run");
  auto stopped = RunRoot(root);
  ASSERT_FALSE(stopped.ok());
  EXPECT_EQ(stopped.status().code(), Status::Code::kResourceExhausted);
  // The first four were answered; the fifth met the quota and is asked again.
  std::vector<std::string> paid = server_.requests();
  ASSERT_EQ(paid.size(), 5u);
  paid.pop_back();

  FakeServer other;
  other.Script({testing::Walk});
  ::setenv("AGNAV_OTHER_KEY", kKey, 1);
  root["policy"]["base_url"] = other.base_url();
  root["policy"]["api_key_env"] = "AGNAV_OTHER_KEY";
  root["policy"]["timeout_s"] = 300;
  root["policy"]["max_retries"] = 9;
  root["policy"]["requests_per_minute"] = 6000;
  root["policy"]["limits_per"] = "process";
  root["policy"]["max_response_mb"] = 32;
  root["policy"]["price"] = {{"input_per_mtok", 3.0}, {"output_per_mtok", 15.0}};
  auto resumed = RunRoot(root);
  ASSERT_OK_R(resumed);
  EXPECT_EQ(resumed->done, 3);
  std::set<std::string> before(paid.begin(), paid.end());
  for (const std::string& q : other.requests()) {
    EXPECT_FALSE(before.count(q)) << "a request answered before was sent again";
  }
  // Prices apply to the calls made after the change.
  auto store = store::RunStore::OpenReadOnly(dir / "run/run.sqlite");
  auto info = (*store)->RunInfo();
  EXPECT_EQ(Json::parse((*info)["location"])["policy"]["price"]["input_per_mtok"], 3.0);

  // The same episodes uninterrupted give the same metrics.
  FakeServer fresh;
  fresh.Script({testing::Walk});
  Json clean = Root(dir, "clean");
  clean["policy"]["base_url"] = fresh.base_url();
  ASSERT_OK_R(RunRoot(clean));
  auto a = testing::StoredEpisodes(dir / "run"), b = testing::StoredEpisodes(dir / "clean");
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].metrics, b[i].metrics) << a[i].episode_id;

  // Done, moved: another change of transport and a copy of the run
  // directory elsewhere resume with 0 requests.
  fs::copy(dir / "run", dir / "moved", fs::copy_options::recursive);
  root["run_dir"] = dir / "moved";
  root["policy"]["timeout_s"] = 30;
  auto again = RunRoot(root);
  ASSERT_OK_R(again);
  EXPECT_EQ(again->requests, 0);
  EXPECT_EQ(again->skipped, 3);
}

// The token buckets on a virtual clock: 120 requests a minute never leave
// as a burst, hold the rate, and a hold-off stops everyone.
TEST(RateLimiterTest, PacesRequestsAsATokenBucket) {
  double now = 0;
  RateLimiter limiter(
      120, 0, [&](double s) { now += s; }, [&] { return now; });
  std::vector<double> at;
  for (int i = 0; i < 600; ++i) {
    ASSERT_TRUE(limiter.Acquire(100));
    at.push_back(now);
  }
  // Any 60 s holds at most the rate plus one second's burst (2).
  size_t lo = 0;
  for (size_t hi = 0; hi < at.size(); ++hi) {
    while (at[hi] - at[lo] >= 60) ++lo;
    EXPECT_LE(hi - lo + 1, 122u) << "at " << at[hi];
  }
  EXPECT_NEAR(at.back(), 599.0 / 2 - 1, 1.0);  // 2 a second after the first burst
  // Any one second never more than 2 + 1.
  for (size_t i = 3; i < at.size(); ++i) EXPECT_GE(at[i] - at[i - 3], 1.0 - 1e-9);

  const double before = now;
  limiter.HoldOff(10);
  ASSERT_TRUE(limiter.Acquire(1));
  EXPECT_GE(now - before, 10 - 1e-9);
}

TEST(RateLimiterTest, TokensPerMinuteTakeRequestsLargerThanTheBucketIntoDebt) {
  double now = 0;
  RateLimiter limiter(
      0, 6000, [&](double s) { now += s; }, [&] { return now; });   // 100 tok/s
  for (int i = 0; i < 50; ++i) ASSERT_TRUE(limiter.Acquire(1000));  // 10x the bucket each
  EXPECT_NEAR(now, 49 * 10.0, 11.0);  // the long-run rate holds: 1000 tokens per 10 s
  bool stop = true;
  EXPECT_FALSE(limiter.Acquire(1000, [&] { return stop; }));  // cancelled while waiting
}

TEST(RateLimiterTest, ResetDurationsAsOpenAiSendsThem) {
  EXPECT_DOUBLE_EQ(*ParseResetDuration("1s"), 1);
  EXPECT_DOUBLE_EQ(*ParseResetDuration("6m0s"), 360);
  EXPECT_DOUBLE_EQ(*ParseResetDuration("20ms"), 0.02);
  EXPECT_DOUBLE_EQ(*ParseResetDuration("1h2m3.5s"), 3723.5);
  EXPECT_DOUBLE_EQ(*ParseResetDuration("2.5"), 2.5);
  EXPECT_FALSE(ParseResetDuration("soon").has_value());
  EXPECT_FALSE(ParseResetDuration("").has_value());
}

// A 429 with x-ratelimit-reset-requests slows the shared bucket: a second
// policy on the same limiter waits too.
TEST_F(BoundaryTest, A429ResetHeaderHoldsOffEveryPolicyOfTheProcess) {
  server_.Script(
      {Respond(429, {{"error", {{"message", "slow down"}}}},
               {{"x-ratelimit-remaining-requests", "0"}, {"x-ratelimit-reset-requests", "7s"}}),
       Respond(200, Completion({{"content", "ok"}}))});
  OpenAiHooks h = Hooks();
  h.limiter = std::make_shared<RateLimiter>(0, 0, h.sleep, h.clock);
  auto p = NewOpenAiPolicy(testing::FakeProviderOptions(server_.base_url()), h);
  ASSERT_OK_R(p);
  ASSERT_OK_R(testing::AskOnce(p->get()));
  EXPECT_DOUBLE_EQ(virtual_s_.load(), 7.0);  // the server's reset, not the 0.5 s backoff
  const double t = virtual_s_.load();
  h.limiter->HoldOff(3);
  ASSERT_TRUE(h.limiter->Acquire(1));  // another policy's request waits as well
  EXPECT_GE(virtual_s_.load() - t, 3 - 1e-9);
}

// A cache write that fails for a passing reason (another writer holds the
// file) keeps the paid answer in memory, answers from it, and writes it later.
TEST(PendingCacheWriteTest, APaidAnswerIsKeptUntilItCanBeWritten) {
  testing::TempDir dir;
  const std::string path = dir / "cache.sqlite";
  auto cache = store::ResponseCache::Open(path, true);
  ASSERT_OK_R(cache);
  store::Db::Options o;
  auto locker = store::Db::Open(path, o);
  ASSERT_OK_R(locker);
  // Hold the write lock (no busy wait here: the holder is this test).
  ASSERT_OK((*locker)->ExecScript("PRAGMA busy_timeout = 10; BEGIN IMMEDIATE;"));
  (*cache)->set_busy_timeout_ms(50);
  store::CachedResponse e;
  e.key = "k1";
  e.envelope = "{}";
  e.response = R"({"role":"assistant","content":"hi"})";
  ASSERT_OK((*cache)->Put(e));
  EXPECT_EQ((*cache)->pending(), 1u);
  auto hit = (*cache)->Get("k1");
  ASSERT_OK_R(hit);
  ASSERT_TRUE(hit->has_value());
  EXPECT_EQ((*hit)->response, e.response);
  EXPECT_FALSE((*cache)->Flush().ok());
  ASSERT_OK((*locker)->ExecScript("ROLLBACK;"));
  ASSERT_OK((*cache)->Flush());
  EXPECT_EQ((*cache)->pending(), 0u);
  cache->reset();
  auto reopened = store::ResponseCache::Open(path, false);
  ASSERT_OK_R(reopened);
  auto stored = (*reopened)->Get("k1", true);
  ASSERT_TRUE(stored.ok() && stored->has_value());
}

}  // namespace
}  // namespace agnav::vlm

namespace agnav::vlm {
namespace {

// Requests a second over [from, to] of the server's arrival times.
double Rate(const std::vector<double>& at, double from, double to) {
  int n = 0;
  for (double t : at) n += t >= from && t < to;
  return n / (to - from);
}

// A real run, 8 episodes in flight, at 1,200 requests a minute (20 a second)
// for 4 s: the rate never passes the limit by more than 10%, and the limiter
// does not hold it far below (75%: the episodes' own work between requests,
// on a loaded 2-core machine, has been seen to keep the run at 90% of 20/s);
// shard 0 of 2 takes half of the run's limit (at most 11/s, where the whole
// limit would be at least 15), unless policy.limits_per is process.
TEST_F(BoundaryTest, RateLimitsHoldWithEightEpisodesInFlightAndShardsSplitThem) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 16));
  struct Case {
    std::string shard, limits_per;
    double rate;
  };
  for (const Case& k :
       {Case{"0/1", "run", 20}, Case{"0/2", "run", 10}, Case{"0/2", "process", 20}}) {
    SCOPED_TRACE(k.shard + " " + k.limits_per);
    FakeServer server;
    const auto start = std::chrono::steady_clock::now();
    // Depth queries forever; the quota runs out after 4 s, which ends the run.
    server.Script({[start](const httplib::Request&, httplib::Response& r) {
      if (std::chrono::steady_clock::now() - start > std::chrono::seconds(4)) {
        r.status = 429;
        r.set_content(R"({"error":{"message":"quota","code":"insufficient_quota"}})",
                      "application/json");
        return;
      }
      r.set_content(
          Completion({{"content", nullptr},
                      {"tool_calls",
                       {Call("q", "query_depth", R"({"points":[{"view":0,"u":0.5,"v":0.7}]})")}}})
              .dump(),
          "application/json");
    }});
    Json root = Root(dir, "run-" + k.shard.substr(2) + k.limits_per);
    root["policy"]["base_url"] = server.base_url();
    root["policy"]["requests_per_minute"] = 1200;
    root["policy"]["limits_per"] = k.limits_per;
    root["jobs"] = {{"parallel", 8}};
    auto c = jobs::RunConfig::FromJson(root, "test.yaml");
    ASSERT_OK_R(c);
    c->shard = k.shard;
    OpenAiHooks real;  // real sleeps and clock: the limiter paces real requests
    auto s = jobs::Run(*c, false, real);
    ASSERT_FALSE(s.ok());
    ASSERT_EQ(s.status().code(), Status::Code::kResourceExhausted) << s.status().ToString();
    const std::vector<double> at = server.arrivals();
    ASSERT_GE(at.size(), 10u);
    // After the first second's burst, over the next 3 s.
    const double t0 = at.front();
    const double rate = Rate(at, t0 + 1, t0 + 3.9);
    std::fprintf(stderr, "shard %s limits_per %s: %.1f requests/s (limit %.0f)\n", k.shard.c_str(),
                 k.limits_per.c_str(), rate, k.rate);
    EXPECT_LE(rate, 1.1 * k.rate);
    EXPECT_GE(rate, 0.75 * k.rate);
    EXPECT_LE(Rate(at, t0, t0 + 1), 2.1 * k.rate);  // the burst is one second's worth
  }
}

// jobs.parallel: auto at 2 s a request under 120 requests a minute (real
// clock, 14 s): it keeps enough episodes in flight to send 100-132 a
// minute (one at a time would send 30).
TEST_F(BoundaryTest, ParallelAutoUsesTheRequestLimit) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 16));
  FakeServer server;
  const auto start = std::chrono::steady_clock::now();
  server.Script({[start](const httplib::Request&, httplib::Response& r) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2000));
    if (std::chrono::steady_clock::now() - start > std::chrono::seconds(14)) {
      r.status = 429;
      r.set_content(R"({"error":{"message":"quota","code":"insufficient_quota"}})",
                    "application/json");
      return;
    }
    // A move every turn: every request is a step (and a commit).
    r.set_content(
        Completion({{"content", nullptr},
                    {"tool_calls", {Call("m", "move_to", R"({"view":0,"u":0.5,"v":0.85})")}}})
            .dump(),
        "application/json");
  }});
  Json root = Root(dir, "run");
  root["policy"]["base_url"] = server.base_url();
  root["policy"]["requests_per_minute"] = 120;
  root["jobs"] = {{"parallel", "auto"}};
  auto c = jobs::RunConfig::FromJson(root, "test.yaml");
  ASSERT_OK_R(c);
  EXPECT_EQ(c->parallel, jobs::kAutoParallel);
  auto s = jobs::Run(*c, false, OpenAiHooks{});
  ASSERT_FALSE(s.ok());
  ASSERT_EQ(s.status().code(), Status::Code::kResourceExhausted) << s.status().ToString();
  const std::vector<double> at = server.arrivals();
  ASSERT_GE(at.size(), 10u);
  const double t0 = at.front();
  // After the first answers set the latency: [4 s, 14 s).
  const double per_minute = Rate(at, t0 + 4, t0 + 13.5) * 60;
  std::fprintf(stderr, "jobs.parallel auto, 2 s a request, limit 120/min: %.0f requests/min\n",
               per_minute);
  EXPECT_GE(per_minute, 100);
  EXPECT_LE(per_minute, 132);
  // Not a config anyone can misspell.
  root["jobs"] = {{"parallel", "fast"}};
  auto bad = jobs::RunConfig::FromJson(root, "test.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("jobs.parallel"), std::string::npos);
}

// tokens_per_minute with images, 8 episodes in flight (real clock, 5 s, 1 s
// a request): the tokens the answers report reach at least 90% of the
// limit, and not more than 110%. The fake bills each prompt as OpenAI
// counts it (its text at 4 bytes a token, each 64 x 64 image 255 tokens),
// plus 200 completion tokens; agnav's estimate admits requests on that
// prompt, not on the images' base64 bytes nor on the completion budget, and
// settles on the answer's usage.
TEST_F(BoundaryTest, TokensPerMinuteWithImagesUseTheLimit) {
  testing::TempDir dir;
  ASSERT_OK(testing::SynthDataset(dir, 16));
  FakeServer server;
  const auto start = std::chrono::steady_clock::now();
  std::mutex mu;
  std::vector<std::pair<double, double>> billed;  // (arrival, tokens)
  server.Script({[&](const httplib::Request& q, httplib::Response& r) {
    const double arrival =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // The model's latency: one request at a time could not use the limit.
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    if (arrival > 5) {
      r.status = 429;
      r.set_content(R"({"error":{"message":"quota","code":"insufficient_quota"}})",
                    "application/json");
      return;
    }
    const int64_t prompt =
        std::llround(EstimateRequestTokens(Json::parse(q.body), q.body.size(), 0));
    {
      std::lock_guard<std::mutex> lock(mu);
      billed.emplace_back(arrival, double(prompt + 200));
    }
    r.set_content(
        Completion({{"content", nullptr},
                    {"tool_calls",
                     {Call("q", "query_depth", R"({"points":[{"view":0,"u":0.5,"v":0.7}]})")}}},
                   {{"prompt_tokens", prompt}, {"completion_tokens", 200}})
            .dump(),
        "application/json");
  }});
  Json root = Root(dir, "run");
  root["policy"]["base_url"] = server.base_url();
  root["policy"]["tokens_per_minute"] = 600000;  // 10,000 a second
  root["jobs"] = {{"parallel", 8}};
  auto c = jobs::RunConfig::FromJson(root, "test.yaml");
  ASSERT_OK_R(c);
  auto s = jobs::Run(*c, false, OpenAiHooks{});
  ASSERT_FALSE(s.ok());
  ASSERT_EQ(s.status().code(), Status::Code::kResourceExhausted) << s.status().ToString();
  std::lock_guard<std::mutex> lock(mu);
  ASSERT_GE(billed.size(), 8u);
  const double t0 = billed.front().first;
  double tokens = 0, bytes_estimate = 0;
  // After the first answer (the first request goes alone) and the bucket's
  // one second's burst: [1.5 s, 4.5 s).
  for (const auto& [t, n] : billed) tokens += (t >= t0 + 1.5 && t < t0 + 4.5) ? n : 0;
  bytes_estimate = double(server.requests().front().size()) / 4;
  const double used_per_s = tokens / 3;
  std::fprintf(stderr,
               "tokens_per_minute 600000, images, 8 in flight: %.0f tokens/s billed (%.0f%% of "
               "the limit); a request bills %.0f, its bytes / 4 would be %.0f\n",
               used_per_s, 100 * used_per_s / 10000, billed.front().second, bytes_estimate);
  EXPECT_GE(used_per_s, 0.9 * 10000);
  EXPECT_LE(used_per_s, 1.1 * 10000);
}

}  // namespace
}  // namespace agnav::vlm
