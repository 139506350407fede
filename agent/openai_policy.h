// The `openai` policy: any OpenAI-compatible Chat Completions endpoint
// (OpenAI, Gemini's OpenAI endpoint, vLLM, SGLang, llama.cpp, Ollama), with
// native tools / tool_calls, retries, rate limits and cost accounting
// (DESIGN.md section 5, shared/reference/vlm_api_and_cluster.md section 3).
//
// The API key is read from the environment variable `api_key_env` when the
// policy is made; it goes into the Authorization header only and is never
// stored, logged or put into an error message.
//
// Thread safety: an OpenAiPolicy serves one episode at a time; a RateLimiter
// is internally locked and shared by all policies of a worker.
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "agent/http.h"
#include "agent/policy.h"
#include "base/config.h"

namespace agnav::agent {

struct PriceTable {
  double input_per_mtok = 0;         // USD per million uncached prompt tokens
  double cached_input_per_mtok = 0;  // USD per million cached prompt tokens
  double output_per_mtok = 0;        // USD per million completion tokens
  double Cost(int64_t prompt, int64_t cached, int64_t completion) const;
};

struct OpenAiOptions {
  std::string base_url = "https://api.openai.com/v1";  // ".../chat/completions" is appended
  std::string model;                                   // required
  std::string api_key_env = "OPENAI_API_KEY";          // empty: no Authorization header (local)
  double temperature = 0;
  int max_tokens = 2048;                                   // [1, 1000000]
  std::string max_tokens_field = "max_completion_tokens";  // or "max_tokens" (older servers)
  int64_t seed = -1;                                       // -1: not sent
  std::string tool_choice = "required";                    // auto | required | none
  bool parallel_tool_calls = true;
  double timeout_s = 120;          // per request, (0, 3600]
  int max_retries = 6;             // [0, 100]
  double backoff_initial_s = 0.5;  // then doubled, capped at backoff_max_s
  double backoff_max_s = 8;
  double max_retry_after_s = 120;  // server-requested delays beyond are capped
  double requests_per_minute = 0;  // 0 = no limit
  double tokens_per_minute = 0;    // 0 = no limit (prompt estimate + max_tokens)
  PriceTable price;

  Status Validate() const;
  Json ToJson() const;  // no secret in it: api_key_env is a variable name
  static Result<OpenAiOptions> FromConfig(ConfigReader* reader);  // the caller finishes it
};

// Requests- and tokens-per-minute limits over a sliding minute, shared by
// every policy of a worker.
class RateLimiter {
 public:
  using Sleep = std::function<void(double seconds)>;
  RateLimiter(double requests_per_minute, double tokens_per_minute, Sleep sleep = nullptr);
  // Blocks (through `sleep`) until a request of `tokens` fits both limits.
  void Acquire(double tokens);

 private:
  double rpm_, tpm_;
  Sleep sleep_;
  std::mutex mu_;
  std::vector<std::pair<double, double>> window_;  // (time s, tokens) of the last minute
};

struct OpenAiHooks {
  std::shared_ptr<HttpTransport> transport;  // default: libcurl
  std::shared_ptr<RateLimiter> limiter;      // default: one from the options
  std::function<void(double)> sleep;         // default: std::this_thread::sleep_for
  std::function<double()> jitter;            // in [0, 1); default: a fixed-seed generator
  // Asked before each attempt: true stops the policy with Cancelled (a stop
  // signal), so no new request is paid for once the run is stopping; a
  // request already sent is waited for (and cached by the cached policy).
  std::function<bool()> cancelled;
  // Polled while a request is under way: true abandons it (a second stop
  // signal: the provider may still bill it; a resumed run sends it again).
  std::function<bool()> abandon;
};

// InvalidArgument when the options are bad or the key variable is unset.
Result<std::unique_ptr<Policy>> NewOpenAiPolicy(const OpenAiOptions& options,
                                                OpenAiHooks hooks = {});

// The request body the policy sends for `request` (exposed for the cache key
// and for tests): model, messages, tools, tool_choice, parallel_tool_calls,
// temperature, the max-tokens field and seed.
Json ChatCompletionBody(const OpenAiOptions& options, const ChatRequest& request);

}  // namespace agnav::agent
