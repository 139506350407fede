// An OpenAI-compatible fake server on loopback (cpp-httplib), for the
// tests of the openai policy and of runs against it: each request is
// recorded and answered by the next handler of a script (the last repeats).
//
// It keeps the real API's rules before any script runs (ProviderRules), as
// OpenAI answers them: a request that the provider would refuse is refused
// here with the provider's 400, so a config or a harness bug that would
// fail against the real API fails a test.
#pragma once

#include <httplib.h>

#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "base/config.h"

namespace agnav::testing {

class FakeServer {
 public:
  using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;
  FakeServer();
  ~FakeServer();
  void Script(std::deque<Handler> s);
  std::string base_url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1"; }
  std::vector<std::string> requests();
  std::vector<std::string> auth();
  // Requests refused by ProviderRules (their error bodies).
  std::vector<std::string> refusals();
  // Arrival times of the requests, seconds since the server started.
  std::vector<double> arrivals();
  void set_enforce_rules(bool on) { enforce_rules_ = on; }

 private:
  httplib::Server server_;
  int port_ = 0;
  std::thread thread_;
  std::mutex mu_;
  std::deque<Handler> script_;
  std::vector<std::string> requests_, auth_, refusals_;
  std::vector<double> arrivals_;
  bool enforce_rules_ = true;
};

// The provider's refusal of a request body, or null when it would accept it:
// - every model: a tool_call_id of an assistant turn is answered by a tool
//   message before the next other message; its ids are unique and not
//   empty; an assistant message without calls has a content that is not
//   null, and tool_calls is never an empty list; tool messages carry text only;
//   images appear only in user messages; image_url.detail is auto|low|high;
// - OpenAI's reasoning models (gpt-5*, o1*, o3*, o4*): temperature and
//   top_p other than 1 are 400 unsupported_value; max_tokens is 400
//   unsupported_parameter ("Use 'max_completion_tokens' instead");
//   reasoning_effort must be a level they know;
//   max_completion_tokens above 128000 is 400 invalid_value;
// - gemini-2.5-pro: reasoning_effort none/minimal is refused (it always
//   thinks), with a 400 that names no param.
Json ProviderRules(const Json& body);

// A handler that echoes the request's Authorization header in a `code`
// error body and in a header (what some proxies do).
FakeServer::Handler EchoAuthorization(int code);

// As EchoAuthorization, but the header is echoed JSON-escaped, every
// character as \u00XX (what a proxy that escapes non-alphanumerics
// sends): `code` 200 answers with a content that quotes it and a depth
// query (a step's first turn) or a stop; any other code is an error body
// quoting it.
FakeServer::Handler EchoAuthorizationEscaped(int code);

// `then` for the first `answers` requests, then OpenAI's 429
// insufficient_quota for every one after.
FakeServer::Handler QuotaAfter(int answers, FakeServer::Handler then);

// A 200 whose body streams `bytes` of a JSON string in chunks: nothing that
// large is ever held by the server.
FakeServer::Handler HugeAnswer(size_t bytes);

// Providers' refusals in the shapes they send (shared/reference
// vlm_api_and_cluster.md section 3.6, docs/providers.md):
// Gemini's wrong key: 400 INVALID_ARGUMENT, reason API_KEY_INVALID, as a
// one-element array; `nested`: as a proxy wraps it, the same body as a JSON
// text in {"error": {"message": ..., "code": 400}}.
FakeServer::Handler GeminiBadKey(bool nested = false);
// Gemini's spent quota: 429 RESOURCE_EXHAUSTED with a QuotaFailure naming
// the window (`per_day`: GenerateRequestsPerDayPerProjectPerModel-FreeTier;
// otherwise the per-minute one) and a RetryInfo of 2 s.
FakeServer::Handler GeminiQuota(bool per_day);
// vLLM started without --enable-auto-tool-choice: its 400 {"object": "error"}.
FakeServer::Handler VllmNoToolParser();
// OpenRouter out of credits: 402.
FakeServer::Handler OpenRouterNoCredits();

// A handler answering `code` with `body` (and headers).
FakeServer::Handler Respond(int code, Json body, std::map<std::string, std::string> headers = {});

// A chat completion whose one choice is `message` (role added).
Json Completion(Json message, Json usage = {{"prompt_tokens", 1000},
                                            {"completion_tokens", 50},
                                            {"prompt_tokens_details", {{"cached_tokens", 400}}}});

// A tool call of an assistant message.
Json Call(const std::string& id, const std::string& name, const std::string& arguments);

}  // namespace agnav::testing
