// The `openai` policy: any OpenAI-compatible Chat Completions endpoint
// (OpenAI, Gemini's OpenAI endpoint, vLLM, SGLang, llama.cpp, Ollama), with
// native tools / tool_calls, retries, rate limits and cost accounting
// (DESIGN.md section 5, shared/reference/vlm_api_and_cluster.md section 3).
//
// The API key is read from the environment variable `api_key_env` when the
// policy is made; it goes into the Authorization header only. It is
// registered with base/redact.h, and every byte a server sends passes
// through Redact before anything else sees it, so a proxy that echoes the
// header cannot put the key into a log, a store or a report.
//
// What a server answers becomes one of: an answer (validated before it is
// cached or used, vlm/answer.h); a per-request failure (retried when
// transient or malformed, then an error naming the episode, step and turn);
// Refused, when the provider refuses every request of this config (401,
// 403, 404, a 400 naming a request parameter), with the config key to fix;
// or ResourceExhausted (429 insufficient_quota). The last two are latched in
// the shared RequestGate, so the run pays for them once.
//
// The client in four parts: its options (openai_options.cc), what it sends
// and the reply it makes of an answer (openai_request.cc), how an error
// answer is read (vlm/openai_errors.h), and the request loop with its
// retries, the outage gate and the limiter (openai_policy.cc).
//
// Thread safety: an OpenAiPolicy serves one episode at a time; the hooks'
// RateLimiter and RequestGate are shared by all policies of a process.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "base/config.h"
#include "vlm/answer.h"
#include "vlm/budget.h"
#include "vlm/endpoint.h"
#include "vlm/http.h"
#include "vlm/policy.h"

namespace agnav::vlm {

struct PriceTable {
  double input_per_mtok = 0;         // USD per million uncached prompt tokens
  double cached_input_per_mtok = 0;  // USD per million cached prompt tokens
  double output_per_mtok = 0;        // USD per million completion tokens
  // policy.mode: batch: batch tokens cost this fraction of the prices above
  // (OpenAI's and Gemini's Batch APIs: half), [0, 1].
  double batch_discount = 0.5;
  double Cost(int64_t prompt, int64_t cached, int64_t completion) const;
};

// "$3.41", and "$0.0054" below a dollar: how agnav writes money.
std::string FormatUsd(double usd);

// `policy.mode`: online sends each request as it comes (Chat Completions);
// batch sends the requests of every episode in flight together, in rounds
// over the Batch API (vlm/batch.h), at price.batch_discount. The same
// request bodies and cache keys either way: a run may switch and resume.
enum class PolicyMode { kOnline, kBatch };
inline constexpr EnumName<PolicyMode> kPolicyModes[] = {{PolicyMode::kOnline, "online"},
                                                        {PolicyMode::kBatch, "batch"}};

class BatchRounds;  // vlm/batch.h

// `policy.limits_per`: whose limits requests_per_minute / tokens_per_minute
// are. kRun: the whole run's, so each of n shard processes takes 1/n of
// them (what a provider tier allows the account). kProcess: each process's.
enum class LimitsPer { kRun, kProcess };

struct OpenAiOptions {
  // --- What changes the answers: part of the run's identity (ToJson). ---
  std::string model;  // required
  // Sampling parameters are sent only when set: OpenAI's reasoning models
  // (GPT-5 family, o-series) refuse a temperature other than 1 and top_p.
  std::optional<double> temperature;  // [0, 2]
  std::optional<double> top_p;        // (0, 1]
  std::string reasoning_effort;       // "" = not sent; none|minimal|low|medium|high|xhigh
  // Reasoning tokens count against the completion budget: a reasoning model
  // can spend 2048 before it calls a tool.
  int max_tokens = 16384;                                  // [1, 1000000]
  std::string max_tokens_field = "max_completion_tokens";  // or "max_tokens" (older servers)
  int64_t seed = -1;                                       // -1: not sent
  std::string tool_choice = "required";                    // auto | required | none
  bool parallel_tool_calls = true;

  // --- Transport: how fast, where from, at what price. Not the identity:
  // changing these resumes the run (TransportJson). ---
  std::string base_url = "https://api.openai.com/v1";  // ".../chat/completions" is appended
  std::string api_key_env = "OPENAI_API_KEY";          // empty: no Authorization header (local)
  double timeout_s = 600;         // per attempt, (0, 3600]: reasoning models think for minutes
  double connect_timeout_s = 10;  // per attempt's TCP and TLS handshakes, (0, 600]
  // A request's own tries (its attempts and retry waits, not an outage's
  // hold) end after this long; 0 = only max_retries bounds them.
  double request_deadline_s = 0;   // [0, 86400]
  int max_retries = 6;             // [0, 100]
  double backoff_initial_s = 0.5;  // then doubled, capped at backoff_max_s
  double backoff_max_s = 8;
  double max_retry_after_s = 120;  // server-requested delays beyond are capped
  // An outage (vlm/endpoint.h RequestGate) is waited out this long, every
  // request held and one probe at a time; then the run stops with exit 7
  // and resumes when rerun. Nothing is charged to an episode meanwhile.
  double outage_wait_s = 1800;  // [0, 604800]
  // A provider that answers none of the requests in flight for this long
  // (or twice its longest answer, if longer) stalls: an outage, probed as
  // one (vlm/endpoint.h); 0 = never. Well above a normal answer.
  double stall_s = 120;            // [0, 86400]
  double requests_per_minute = 0;  // 0 = no limit
  double tokens_per_minute = 0;    // 0 = no limit (the prompt estimate, settled on usage)
  LimitsPer limits_per = LimitsPer::kRun;
  double max_response_mb = 16;  // (0, 4096]: a larger answer is refused as it streams in
  PriceTable price;             // applies to calls made under it (the store keeps tokens)
  // A spending limit (vlm/budget.h): 0 = none. Shards split it (scope
  // shard), or share it through the run's ledger (scope run).
  double max_cost_usd = 0;  // [0, 1e9]
  CostScope max_cost_scope = CostScope::kShard;
  PolicyMode mode = PolicyMode::kOnline;
  // Batch mode polls a batch after batch_poll_initial_s, then 1.5 times
  // longer each time up to batch_poll_max_s, (0, 3600] both.
  double batch_poll_initial_s = 1;
  double batch_poll_max_s = 60;

  Status Validate() const;
  OutageOptions Outage() const;  // outage_wait_s, probes on the backoff schedule
  Json ToJson() const;           // the identity keys
  Json TransportJson() const;    // the transport keys; no secret: api_key_env is a name
  static Result<OpenAiOptions> FromConfig(ConfigReader* reader);  // the caller finishes it
};

struct OpenAiHooks {
  std::shared_ptr<HttpTransport> transport;  // default: libcurl
  std::shared_ptr<RateLimiter> limiter;      // default: one from the options
  std::shared_ptr<RequestGate> gate;         // default: one of its own
  std::function<void(double)> sleep;         // default: std::this_thread::sleep_for
  std::function<double()> clock;             // the limiter's (seconds); default: steady_clock
                                             // (a test's fake sleep goes with a fake clock)
  std::function<double()> jitter;            // in [0, 1); default: a fixed-seed generator
  // Asked before each attempt: true stops the policy with Cancelled (a stop
  // signal), so no new request is paid for once the run is stopping; a
  // request already sent is waited for (and cached by the cached policy).
  std::function<bool()> cancelled;
  // Polled while a request is under way: true abandons it (a second stop
  // signal: the provider may still bill it; a resumed run sends it again).
  std::function<bool()> abandon;
  // policy.mode: batch: the rounds every episode's requests join (jobs/run.cc
  // makes one per run process).
  std::shared_ptr<BatchRounds> batch;
  // policy.max_cost_usd: the run's budget (jobs/run.cc makes one per run
  // process); null: no limit.
  std::shared_ptr<Budget> budget;
};

// base_url + `path` ("/chat/completions"), a query (Google's ?key=) kept
// after the path.
std::string ApiUrl(const std::string& base_url, const std::string& path);

// The key of options.api_key_env ("" when that is empty), registered as a
// secret with the base URL's credentials; InvalidArgument when unset.
Result<std::string> ReadApiKey(const OpenAiOptions& options);

// InvalidArgument when the options are bad or the key variable is unset.
Result<std::unique_ptr<Policy>> NewOpenAiPolicy(const OpenAiOptions& options,
                                                OpenAiHooks hooks = {});

// The request body the policy sends for `request` (exposed for the cache key
// and for tests): model, messages, tools, tool_choice, parallel_tool_calls,
// the sampling parameters that are set, reasoning_effort, the max-tokens
// field and seed.
Json ChatCompletionBody(const OpenAiOptions& options, const ChatRequest& request);

// The reply to a validated answer, as online and batch mode make it: the
// calls of an answer cut at max_tokens (finish_reason "length") dropped;
// usage with cost_usd at options.price (times price.batch_discount, and
// usage.mode "batch", when `batch`) and finish_reason.
PolicyReply ReplyOfAnswer(const OpenAiOptions& options, Answer answer, bool batch);

// Sleeps `s` through `sleep`, in slices of at most a quarter second when a
// stop can come (`cancelled` set), so a stop signal is obeyed within one: a
// 120 s retry-after is the whole grace period of a Kubernetes pod. False
// when stopped.
bool SleepUnlessStopped(const std::function<void(double)>& sleep,
                        const std::function<bool()>& cancelled, double s);

}  // namespace agnav::vlm
