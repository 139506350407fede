#include "agent/openai_policy.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <random>
#include <thread>

#include "base/log.h"

namespace agnav::agent {

double PriceTable::Cost(int64_t prompt, int64_t cached, int64_t completion) const {
  return (double(prompt - cached) * input_per_mtok + double(cached) * cached_input_per_mtok +
          double(completion) * output_per_mtok) /
         1e6;
}

Status OpenAiOptions::Validate() const {
  if (model.empty()) return Status::InvalidArgument("model is required");
  if (base_url.rfind("http://", 0) != 0 && base_url.rfind("https://", 0) != 0) {
    return Status::InvalidArgument("base_url must start with http:// or https://");
  }
  if (max_tokens < 1 || max_tokens > 1000000) {
    return Status::InvalidArgument("max_tokens must be in [1, 1000000]");
  }
  if (max_tokens_field != "max_completion_tokens" && max_tokens_field != "max_tokens") {
    return Status::InvalidArgument("max_tokens_field must be max_completion_tokens or max_tokens");
  }
  if (tool_choice != "auto" && tool_choice != "required" && tool_choice != "none") {
    return Status::InvalidArgument("tool_choice must be auto, required or none");
  }
  if (!(timeout_s > 0 && timeout_s <= 3600)) {
    return Status::InvalidArgument("timeout_s must be in (0, 3600]");
  }
  if (max_retries < 0 || max_retries > 100) {
    return Status::InvalidArgument("max_retries must be in [0, 100]");
  }
  if (!(backoff_initial_s >= 0 && backoff_max_s >= backoff_initial_s && max_retry_after_s >= 0)) {
    return Status::InvalidArgument("backoff_initial_s <= backoff_max_s, both >= 0");
  }
  if (requests_per_minute < 0 || tokens_per_minute < 0) {
    return Status::InvalidArgument("requests_per_minute and tokens_per_minute must be >= 0");
  }
  return Status::Ok();
}

Json OpenAiOptions::ToJson() const {
  return Json{{"base_url", base_url},
              {"model", model},
              {"api_key_env", api_key_env},
              {"temperature", temperature},
              {"max_tokens", max_tokens},
              {"max_tokens_field", max_tokens_field},
              {"seed", seed},
              {"tool_choice", tool_choice},
              {"parallel_tool_calls", parallel_tool_calls},
              {"timeout_s", timeout_s},
              {"max_retries", max_retries},
              {"backoff_initial_s", backoff_initial_s},
              {"backoff_max_s", backoff_max_s},
              {"max_retry_after_s", max_retry_after_s},
              {"requests_per_minute", requests_per_minute},
              {"tokens_per_minute", tokens_per_minute},
              {"price",
               {{"input_per_mtok", price.input_per_mtok},
                {"cached_input_per_mtok", price.cached_input_per_mtok},
                {"output_per_mtok", price.output_per_mtok}}}};
}

Result<OpenAiOptions> OpenAiOptions::FromConfig(ConfigReader* r) {
  OpenAiOptions o;
  RETURN_IF_ERROR(r->Get("base_url", &o.base_url));
  RETURN_IF_ERROR(r->Get("model", &o.model));
  RETURN_IF_ERROR(r->Get("api_key_env", &o.api_key_env));
  RETURN_IF_ERROR(r->Get("temperature", &o.temperature));
  RETURN_IF_ERROR(r->Get("max_tokens", &o.max_tokens));
  RETURN_IF_ERROR(r->Get("max_tokens_field", &o.max_tokens_field));
  RETURN_IF_ERROR(r->Get("seed", &o.seed));
  RETURN_IF_ERROR(r->Get("tool_choice", &o.tool_choice));
  RETURN_IF_ERROR(r->Get("parallel_tool_calls", &o.parallel_tool_calls));
  RETURN_IF_ERROR(r->Get("timeout_s", &o.timeout_s));
  RETURN_IF_ERROR(r->Get("max_retries", &o.max_retries));
  RETURN_IF_ERROR(r->Get("backoff_initial_s", &o.backoff_initial_s));
  RETURN_IF_ERROR(r->Get("backoff_max_s", &o.backoff_max_s));
  RETURN_IF_ERROR(r->Get("max_retry_after_s", &o.max_retry_after_s));
  RETURN_IF_ERROR(r->Get("requests_per_minute", &o.requests_per_minute));
  RETURN_IF_ERROR(r->Get("tokens_per_minute", &o.tokens_per_minute));
  ASSIGN_OR_RETURN(ConfigReader price, r->Child("price"));
  RETURN_IF_ERROR(price.Get("input_per_mtok", &o.price.input_per_mtok));
  RETURN_IF_ERROR(price.Get("cached_input_per_mtok", &o.price.cached_input_per_mtok));
  RETURN_IF_ERROR(price.Get("output_per_mtok", &o.price.output_per_mtok));
  RETURN_IF_ERROR(price.Finish());
  RETURN_IF_ERROR(r->InContext(o.Validate()));
  return o;
}

namespace {

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void RealSleep(double s) {
  if (s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(s));
}

}  // namespace

RateLimiter::RateLimiter(double rpm, double tpm, Sleep sleep)
    : rpm_(rpm), tpm_(tpm), sleep_(sleep ? std::move(sleep) : Sleep(RealSleep)) {}

void RateLimiter::Acquire(double tokens) {
  if (rpm_ <= 0 && tpm_ <= 0) return;
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    const double now = NowSeconds();
    std::erase_if(window_, [&](const auto& e) { return e.first <= now - 60; });
    double used = 0;
    for (const auto& e : window_) used += e.second;
    const bool requests_ok = rpm_ <= 0 || window_.size() + 1 <= rpm_;
    const bool tokens_ok = tpm_ <= 0 || window_.empty() || used + tokens <= tpm_;
    if (requests_ok && tokens_ok) {
      window_.emplace_back(now, tokens);
      return;
    }
    // Wait until the oldest entry leaves the minute.
    const double wait = std::max(0.01, window_.front().first + 60 - now);
    lock.unlock();
    sleep_(wait);
    lock.lock();
  }
}

Json ChatCompletionBody(const OpenAiOptions& o, const ChatRequest& request) {
  Json body = {{"model", o.model}, {"messages", request.messages}};
  if (!request.tools.empty()) {
    body["tools"] = request.tools;
    body["tool_choice"] = o.tool_choice;
    body["parallel_tool_calls"] = o.parallel_tool_calls;
  }
  body["temperature"] = o.temperature;
  body[o.max_tokens_field] = o.max_tokens;
  if (o.seed >= 0) body["seed"] = o.seed;
  return body;
}

namespace {

// The server-requested delay of a 408/409/429/5xx, if it gave one:
// retry-after-ms, x-ms-retry-after-ms, then retry-after in seconds.
std::optional<double> RetryAfter(const HttpResponse& r) {
  for (const char* ms : {"retry-after-ms", "x-ms-retry-after-ms"}) {
    auto it = r.headers.find(ms);
    if (it != r.headers.end()) {
      char* end = nullptr;
      double v = std::strtod(it->second.c_str(), &end);
      if (end != it->second.c_str() && v >= 0) return v / 1000;
    }
  }
  auto it = r.headers.find("retry-after");
  if (it != r.headers.end()) {
    char* end = nullptr;
    double v = std::strtod(it->second.c_str(), &end);
    if (end != it->second.c_str() && v >= 0) return v;  // (an HTTP date falls back to backoff)
  }
  return std::nullopt;
}

bool Retryable(int status) {
  return status == 408 || status == 409 || status == 429 || status >= 500;
}

// error.code / error.message of an OpenAI-style error body (or the raw text).
std::pair<std::string, std::string> ErrorOf(const std::string& body) {
  Json j = Json::parse(body, nullptr, false);
  if (j.is_object() && j.contains("error")) {
    const Json& e = j["error"].is_array() && !j["error"].empty() ? j["error"][0] : j["error"];
    if (e.is_object()) {
      std::string code = e.contains("code") && e["code"].is_string() ? e["code"].get<std::string>()
                         : e.contains("status") && e["status"].is_string()
                             ? e["status"].get<std::string>()
                             : "";
      std::string message = e.value("message", std::string());
      return {code, message};
    }
  }
  return {"", body.substr(0, 300)};
}

class OpenAiPolicy : public Policy {
 public:
  OpenAiPolicy(OpenAiOptions o, std::string key, OpenAiHooks h)
      : o_(std::move(o)), key_(std::move(key)), hooks_(std::move(h)) {
    std::string base = o_.base_url;
    while (!base.empty() && base.back() == '/') base.pop_back();
    url_ = base + "/chat/completions";
  }
  std::string name() const override { return "openai"; }

  Result<PolicyReply> Respond(const ChatRequest& request, const EpisodeView& view) override {
    const std::string body = ChatCompletionBody(o_, request).dump();
    HttpRequest http;
    http.url = url_;
    http.body = body;
    http.timeout_s = o_.timeout_s;
    http.abandon = hooks_.abandon;
    http.headers.emplace_back("Content-Type", "application/json");
    if (!key_.empty()) http.headers.emplace_back("Authorization", "Bearer " + key_);
    log::Debug("{}", DescribeRequest(http));
    const std::string where = "episode " + std::to_string(view.episode->episode_id) + " step " +
                              std::to_string(view.step) + " turn " + std::to_string(view.turn);
    // Prompt tokens are estimated at 4 bytes a token for the limiter.
    const double estimate = double(body.size()) / 4 + o_.max_tokens;
    PolicyReply reply;
    reply.latency_s = 0;
    Status last;
    for (int attempt = 0; attempt <= o_.max_retries; ++attempt) {
      reply.attempts = attempt + 1;
      if (hooks_.cancelled && hooks_.cancelled()) {
        return Status::Cancelled(where + ": stopping (signal); the request was not sent");
      }
      hooks_.limiter->Acquire(estimate);
      auto response = hooks_.transport->Post(http);
      double delay = Backoff(attempt);
      if (!response.ok()) {
        last = response.status().WithContext(where);
        if (!response.status().IsTransient()) return last;
        log::Warn("{} (attempt {}); retrying in {:.2f} s", last.message(), attempt + 1, delay);
      } else {
        reply.latency_s += response->latency_s;
        if (response->status == 200) return Parse(*response, where, std::move(reply));
        auto [code, message] = ErrorOf(response->body);
        std::string what = where + ": HTTP " + std::to_string(response->status) + " from " + url_ +
                           (code.empty() ? "" : " (" + code + ")") + ": " + message;
        if (response->status == 429 && code == "insufficient_quota") {
          return Status::ResourceExhausted(what +
                                           " -- the account is out of quota; add credit "
                                           "and rerun (finished steps are kept)");
        }
        auto should = response->headers.find("x-should-retry");
        bool retry = Retryable(response->status);
        if (should != response->headers.end()) retry = should->second == "true";
        if (!retry) return Status::InvalidArgument(what);
        last = response->status == 429 ? Status::RateLimited(what) : Status::Unavailable(what);
        if (auto after = RetryAfter(*response)) delay = std::min(*after, o_.max_retry_after_s);
        log::Warn("{} (attempt {}); retrying in {:.2f} s", what, attempt + 1, delay);
      }
      if (attempt < o_.max_retries) hooks_.sleep(delay);
    }
    return last.WithContext("gave up after " + std::to_string(o_.max_retries + 1) + " attempts");
  }

 private:
  // 0.5 s x 2^n capped, with up to 25% downward jitter (the OpenAI SDK's policy).
  double Backoff(int attempt) {
    double d = std::min(o_.backoff_max_s, o_.backoff_initial_s * std::pow(2.0, attempt));
    return d * (1 - 0.25 * hooks_.jitter());
  }

  Result<PolicyReply> Parse(const HttpResponse& r, const std::string& where, PolicyReply reply) {
    Json j = Json::parse(r.body, nullptr, false);
    if (!j.is_object() || !j.contains("choices") || !j["choices"].is_array() ||
        j["choices"].empty() || !j["choices"][0].contains("message") ||
        !j["choices"][0]["message"].is_object()) {
      return Status::Corruption(where + ": " + url_ + " answered 200 without choices[0].message");
    }
    // Verbatim: provider fields (e.g. Gemini's thought signatures) go back as received.
    reply.message = j["choices"][0]["message"];
    if (!reply.message.contains("role")) reply.message["role"] = "assistant";
    const std::string finish = j["choices"][0].value("finish_reason", std::string());
    if (finish == "length" && reply.message.contains("tool_calls")) {
      // Truncated: partial calls are not executed.
      reply.message.erase("tool_calls");
    }
    reply.usage = j.value("usage", Json::object());
    const int64_t prompt = reply.usage.value("prompt_tokens", 0);
    const int64_t completion = reply.usage.value("completion_tokens", 0);
    int64_t cached = 0;
    if (reply.usage.contains("prompt_tokens_details") &&
        reply.usage["prompt_tokens_details"].is_object()) {
      cached = reply.usage["prompt_tokens_details"].value("cached_tokens", 0);
    }
    reply.usage["cost_usd"] = o_.price.Cost(prompt, cached, completion);
    reply.usage["finish_reason"] = finish;
    return reply;
  }

  OpenAiOptions o_;
  std::string key_;
  OpenAiHooks hooks_;
  std::string url_;
};

}  // namespace

Result<std::unique_ptr<Policy>> NewOpenAiPolicy(const OpenAiOptions& options, OpenAiHooks hooks) {
  RETURN_IF_ERROR(options.Validate());
  std::string key;
  if (!options.api_key_env.empty()) {
    const char* v = std::getenv(options.api_key_env.c_str());
    if (v == nullptr || *v == '\0') {
      return Status::InvalidArgument("environment variable " + options.api_key_env +
                                     " (policy.api_key_env) is not set; export the API key "
                                     "there, or set policy.api_key_env: '' for a local server");
    }
    key = v;
  }
  if (!hooks.transport) hooks.transport = NewCurlTransport();
  if (!hooks.sleep) hooks.sleep = RealSleep;
  if (!hooks.limiter) {
    hooks.limiter = std::make_shared<RateLimiter>(options.requests_per_minute,
                                                  options.tokens_per_minute, hooks.sleep);
  }
  if (!hooks.jitter) {
    auto rng = std::make_shared<std::mt19937_64>(0x5eed);
    hooks.jitter = [rng] { return std::uniform_real_distribution<double>(0, 1)(*rng); };
  }
  return std::unique_ptr<Policy>(new OpenAiPolicy(options, std::move(key), std::move(hooks)));
}

}  // namespace agnav::agent
