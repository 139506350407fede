#include "vlm/openai_policy.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <random>
#include <thread>
#include <vector>

#include "base/clock.h"
#include "base/json.h"
#include "base/log.h"
#include "base/redact.h"
#include "vlm/tokens.h"

namespace agnav::vlm {

double PriceTable::Cost(int64_t prompt, int64_t cached, int64_t completion) const {
  return (double(prompt - cached) * input_per_mtok + double(cached) * cached_input_per_mtok +
          double(completion) * output_per_mtok) /
         1e6;
}

namespace {

constexpr const char* kEfforts[] = {"none", "minimal", "low", "medium", "high", "xhigh"};

const char* LimitsPerName(LimitsPer l) { return l == LimitsPer::kRun ? "run" : "process"; }

}  // namespace

Status OpenAiOptions::Validate() const {
  if (model.empty()) return Status::InvalidArgument("model is required");
  if (base_url.rfind("http://", 0) != 0 && base_url.rfind("https://", 0) != 0) {
    return Status::InvalidArgument("base_url must start with http:// or https://");
  }
  if (temperature && !(*temperature >= 0 && *temperature <= 2)) {
    return Status::InvalidArgument("temperature must be in [0, 2] (or unset: not sent)");
  }
  if (top_p && !(*top_p > 0 && *top_p <= 1)) {
    return Status::InvalidArgument("top_p must be in (0, 1] (or unset: not sent)");
  }
  if (!reasoning_effort.empty() &&
      std::find(std::begin(kEfforts), std::end(kEfforts), reasoning_effort) == std::end(kEfforts)) {
    return Status::InvalidArgument(
        "reasoning_effort must be none, minimal, low, medium, high or xhigh (or unset), not '" +
        reasoning_effort + "'");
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
  if (!(connect_timeout_s > 0 && connect_timeout_s <= 600)) {
    return Status::InvalidArgument("connect_timeout_s must be in (0, 600]");
  }
  if (!(request_deadline_s >= 0 && request_deadline_s <= 86400)) {
    return Status::InvalidArgument("request_deadline_s must be in [0, 86400] (0: none)");
  }
  if (max_retries < 0 || max_retries > 100) {
    return Status::InvalidArgument("max_retries must be in [0, 100]");
  }
  if (!(backoff_initial_s >= 0 && backoff_max_s >= backoff_initial_s && max_retry_after_s >= 0)) {
    return Status::InvalidArgument("backoff_initial_s <= backoff_max_s, both >= 0");
  }
  if (!(outage_wait_s >= 0 && outage_wait_s <= 604800)) {
    return Status::InvalidArgument("outage_wait_s must be in [0, 604800] (a week)");
  }
  if (!(requests_per_minute >= 0) || !(tokens_per_minute >= 0)) {
    return Status::InvalidArgument("requests_per_minute and tokens_per_minute must be >= 0");
  }
  if (!(max_response_mb > 0 && max_response_mb <= 4096)) {
    return Status::InvalidArgument("max_response_mb must be in (0, 4096]");
  }
  if (!(price.batch_discount >= 0 && price.batch_discount <= 1)) {
    return Status::InvalidArgument("price.batch_discount must be in [0, 1]");
  }
  if (!(batch_poll_initial_s > 0 && batch_poll_max_s >= batch_poll_initial_s &&
        batch_poll_max_s <= 3600)) {
    return Status::InvalidArgument(
        "batch_poll_initial_s and batch_poll_max_s must be in (0, 3600], initial <= max");
  }
  return Status::Ok();
}

OutageOptions OpenAiOptions::Outage() const {
  OutageOptions out;
  out.wait_s = outage_wait_s;
  out.probe_initial_s = std::max(0.05, backoff_initial_s);
  out.probe_max_s = std::max(out.probe_initial_s, backoff_max_s);
  return out;
}

Json OpenAiOptions::ToJson() const {
  Json j = {
      {"model", model}, {"max_tokens", max_tokens},   {"max_tokens_field", max_tokens_field},
      {"seed", seed},   {"tool_choice", tool_choice}, {"parallel_tool_calls", parallel_tool_calls}};
  if (temperature) j["temperature"] = *temperature;
  if (top_p) j["top_p"] = *top_p;
  if (!reasoning_effort.empty()) j["reasoning_effort"] = reasoning_effort;
  return j;
}

Json OpenAiOptions::TransportJson() const {
  return Json{{"base_url", Redact(base_url)},  // user:password@ and ?key= are secrets
              {"api_key_env", api_key_env},
              {"timeout_s", timeout_s},
              {"connect_timeout_s", connect_timeout_s},
              {"request_deadline_s", request_deadline_s},
              {"max_retries", max_retries},
              {"backoff_initial_s", backoff_initial_s},
              {"backoff_max_s", backoff_max_s},
              {"max_retry_after_s", max_retry_after_s},
              {"outage_wait_s", outage_wait_s},
              {"requests_per_minute", requests_per_minute},
              {"tokens_per_minute", tokens_per_minute},
              {"limits_per", LimitsPerName(limits_per)},
              {"max_response_mb", max_response_mb},
              {"mode", NameOf<PolicyMode>(kPolicyModes, mode)},
              {"batch_poll_initial_s", batch_poll_initial_s},
              {"batch_poll_max_s", batch_poll_max_s},
              {"price",
               {{"input_per_mtok", price.input_per_mtok},
                {"cached_input_per_mtok", price.cached_input_per_mtok},
                {"output_per_mtok", price.output_per_mtok},
                {"batch_discount", price.batch_discount}}}};
}

Result<OpenAiOptions> OpenAiOptions::FromConfig(ConfigReader* r) {
  OpenAiOptions o;
  RETURN_IF_ERROR(r->Get("model", &o.model));
  RETURN_IF_ERROR(r->GetOptional("temperature", &o.temperature));
  RETURN_IF_ERROR(r->GetOptional("top_p", &o.top_p));
  RETURN_IF_ERROR(r->Get("reasoning_effort", &o.reasoning_effort));
  RETURN_IF_ERROR(r->Get("max_tokens", &o.max_tokens));
  RETURN_IF_ERROR(r->Get("max_tokens_field", &o.max_tokens_field));
  RETURN_IF_ERROR(r->Get("seed", &o.seed));
  RETURN_IF_ERROR(r->Get("tool_choice", &o.tool_choice));
  RETURN_IF_ERROR(r->Get("parallel_tool_calls", &o.parallel_tool_calls));
  RETURN_IF_ERROR(r->Get("base_url", &o.base_url));
  RETURN_IF_ERROR(r->Get("api_key_env", &o.api_key_env));
  RETURN_IF_ERROR(r->Get("timeout_s", &o.timeout_s));
  RETURN_IF_ERROR(r->Get("connect_timeout_s", &o.connect_timeout_s));
  RETURN_IF_ERROR(r->Get("request_deadline_s", &o.request_deadline_s));
  RETURN_IF_ERROR(r->Get("max_retries", &o.max_retries));
  RETURN_IF_ERROR(r->Get("backoff_initial_s", &o.backoff_initial_s));
  RETURN_IF_ERROR(r->Get("backoff_max_s", &o.backoff_max_s));
  RETURN_IF_ERROR(r->Get("max_retry_after_s", &o.max_retry_after_s));
  RETURN_IF_ERROR(r->Get("outage_wait_s", &o.outage_wait_s));
  RETURN_IF_ERROR(r->Get("requests_per_minute", &o.requests_per_minute));
  RETURN_IF_ERROR(r->Get("tokens_per_minute", &o.tokens_per_minute));
  std::string limits_per = LimitsPerName(o.limits_per);
  RETURN_IF_ERROR(r->Get("limits_per", &limits_per));
  if (limits_per != "run" && limits_per != "process") {
    return Status::InvalidArgument(r->origin() + ": " + r->KeyPath("limits_per") +
                                   " must be run or process, not '" + limits_per + "'");
  }
  o.limits_per = limits_per == "run" ? LimitsPer::kRun : LimitsPer::kProcess;
  RETURN_IF_ERROR(r->Get("max_response_mb", &o.max_response_mb));
  RETURN_IF_ERROR(r->GetEnum<PolicyMode>("mode", kPolicyModes, &o.mode));
  RETURN_IF_ERROR(r->Get("batch_poll_initial_s", &o.batch_poll_initial_s));
  RETURN_IF_ERROR(r->Get("batch_poll_max_s", &o.batch_poll_max_s));
  ASSIGN_OR_RETURN(ConfigReader price, r->Child("price"));
  RETURN_IF_ERROR(price.Get("input_per_mtok", &o.price.input_per_mtok));
  RETURN_IF_ERROR(price.Get("cached_input_per_mtok", &o.price.cached_input_per_mtok));
  RETURN_IF_ERROR(price.Get("output_per_mtok", &o.price.output_per_mtok));
  RETURN_IF_ERROR(price.Get("batch_discount", &o.price.batch_discount));
  RETURN_IF_ERROR(price.Finish());
  RETURN_IF_ERROR(r->InContext(o.Validate()));
  return o;
}

Json ChatCompletionBody(const OpenAiOptions& o, const ChatRequest& request) {
  Json body = {{"model", o.model}, {"messages", request.messages}};
  if (!request.tools.empty()) {
    body["tools"] = request.tools;
    body["tool_choice"] = o.tool_choice;
    body["parallel_tool_calls"] = o.parallel_tool_calls;
  }
  if (o.temperature) body["temperature"] = *o.temperature;
  if (o.top_p) body["top_p"] = *o.top_p;
  if (!o.reasoning_effort.empty()) body["reasoning_effort"] = o.reasoning_effort;
  body[o.max_tokens_field] = o.max_tokens;
  if (o.seed >= 0) body["seed"] = o.seed;
  return body;
}

namespace {

// The credentials a base URL may carry (https://user:password@host/...,
// ?key=...): registered, so they are redacted wherever they turn up.
void RegisterUrlSecrets(const std::string& url) {
  const size_t scheme = url.find("://");
  if (scheme != std::string::npos) {
    const size_t host = scheme + 3;
    const size_t end = url.find_first_of("/?#", host);
    const size_t at = url.rfind('@', end == std::string::npos ? std::string::npos : end);
    if (at != std::string::npos && at > host) {
      const std::string info = url.substr(host, at - host);
      const size_t colon = info.find(':');
      RegisterSecret(info);
      if (colon != std::string::npos) RegisterSecret(info.substr(colon + 1));
    }
  }
  const size_t q = url.find('?');
  if (q == std::string::npos) return;
  size_t i = q + 1;
  while (i < url.size()) {
    size_t amp = url.find('&', i);
    if (amp == std::string::npos) amp = url.size();
    const size_t eq = url.find('=', i);
    if (eq != std::string::npos && eq < amp) {
      // Only a credential's value: ?api-version=2024-02-01 is no secret.
      const std::string value = url.substr(eq + 1, amp - eq - 1);
      if (HoldsSecret("?" + url.substr(i, eq - i) + "=" + value)) RegisterSecret(value);
    }
    i = amp + 1;
  }
}

// What an error body says, in every shape providers send
// (docs/providers.md): OpenAI's {"error": {message, type, param, code}};
// Gemini's {"error": {code: 400, message, status, details}}, often as a
// one-element array, and sometimes nested again by a proxy as a JSON text
// in {"error": {"message": "<that JSON>"}}; vLLM's {"object": "error",
// message, type, code}; or raw text.
struct ErrorInfo {
  std::string code, type, param, message;
  std::string status;                   // Google's canonical code (INVALID_ARGUMENT)
  std::string reason;                   // google.rpc.ErrorInfo.reason (API_KEY_INVALID)
  std::vector<std::string> quota_ids;   // google.rpc.QuotaFailure violations' quotaId/quotaMetric
  std::optional<double> retry_delay_s;  // Gemini's RetryInfo.retryDelay ("37s")
};

std::string StringField(const Json& e, const char* key) {
  return e.contains(key) && e[key].is_string() ? e[key].get<std::string>() : "";
}

// The error object of a parsed error body, or null.
const Json* ErrorObject(const Json& j) {
  const Json* top = j.is_array() && !j.empty() ? &j[0] : &j;
  if (!top->is_object()) return nullptr;
  if (top->contains("error")) {
    const Json* e = &(*top)["error"];
    if (e->is_array() && !e->empty()) e = &(*e)[0];
    return e->is_object() ? e : nullptr;
  }
  if (StringField(*top, "object") == "error") return top;  // vLLM, SGLang
  return nullptr;
}

void ReadError(const Json& e, int depth, ErrorInfo* info) {
  const std::string message = StringField(e, "message");
  // A proxy's wrapper around the provider's own error body: the inner one says more.
  if (depth == 0 && !message.empty() && (message[0] == '{' || message[0] == '[')) {
    auto inner = ParseJsonBounded(message, "the nested error body");
    if (inner.ok()) {
      if (const Json* ie = ErrorObject(*inner)) return ReadError(*ie, depth + 1, info);
    }
  }
  info->code = StringField(e, "code");
  info->status = StringField(e, "status");
  if (info->code.empty()) info->code = info->status;
  info->type = StringField(e, "type");
  info->param = StringField(e, "param");
  info->message = Excerpt(message, 500);
  if (!e.contains("details") || !e["details"].is_array()) return;
  for (const Json& d : e["details"]) {
    if (!d.is_object()) continue;
    if (d.contains("retryDelay") && d["retryDelay"].is_string()) {
      info->retry_delay_s = ParseResetDuration(d["retryDelay"].get<std::string>());
    }
    if (info->reason.empty()) info->reason = Excerpt(StringField(d, "reason"), 64);
    if (d.contains("violations") && d["violations"].is_array()) {
      for (const Json& v : d["violations"]) {
        if (!v.is_object()) continue;
        for (const char* k : {"quotaId", "quotaMetric"}) {
          if (std::string q = StringField(v, k); !q.empty()) {
            info->quota_ids.push_back(Excerpt(q, 120));
          }
        }
      }
    }
  }
}

ErrorInfo ErrorOf(const std::string& body) {
  ErrorInfo info;
  auto parsed = ParseJsonBounded(body, "the error body");
  const Json* e = parsed.ok() ? ErrorObject(*parsed) : nullptr;
  if (e == nullptr) {
    info.message = Excerpt(body, 300);
    return info;
  }
  ReadError(*e, 0, &info);
  return info;
}

// Lower-case, without '_', '-' and spaces: "PerDay", "per_day" and "per
// day" read alike.
std::string Folded(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '_' || c == '-' || c == ' ') continue;
    out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return out;
}

bool Mentions(const std::string& text, const char* what) {
  return Folded(text).find(Folded(what)) != std::string::npos;
}

std::optional<double> NumberHeader(const HttpResponse& r, const char* name) {
  auto it = r.headers.find(name);
  if (it == r.headers.end()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(it->second.c_str(), &end);
  if (end == it->second.c_str() || !(v >= 0)) return std::nullopt;
  return v;
}

// The server-requested delay of a 408/409/429/5xx, if it gave one:
// retry-after-ms, x-ms-retry-after-ms, retry-after in seconds, Gemini's
// retryDelay, then (429s) the x-ratelimit-reset-* of the limit that ran out.
std::optional<double> RetryAfter(const HttpResponse& r, const ErrorInfo& e) {
  for (const char* ms : {"retry-after-ms", "x-ms-retry-after-ms"}) {
    if (auto v = NumberHeader(r, ms)) return *v / 1000;
  }
  if (auto v = NumberHeader(r, "retry-after")) return *v;  // (an HTTP date falls back)
  if (e.retry_delay_s) return e.retry_delay_s;
  std::optional<double> reset;
  for (const char* what : {"requests", "tokens"}) {
    auto it = r.headers.find(std::string("x-ratelimit-reset-") + what);
    if (it == r.headers.end()) continue;
    auto remaining = NumberHeader(r, (std::string("x-ratelimit-remaining-") + what).c_str());
    auto d = ParseResetDuration(it->second);
    if (d && (!remaining || *remaining < 1)) reset = std::max(reset.value_or(0), *d);
  }
  return reset;
}

// The config key that sets a request parameter the provider named, with
// the error's code: an unsupported field is fixed by sending the other
// field, a value the model refuses by changing the value.
std::string KeyForParam(const std::string& param, const std::string& code) {
  const bool field = code == "unsupported_parameter" || code == "unknown_parameter";
  if (param == "temperature") {
    return "policy.temperature (leave it unset: this model takes only its default)";
  }
  if (param == "top_p") return "policy.top_p (leave it unset)";
  if (param == "max_tokens" || param == "max_completion_tokens") {
    if (!field) return "policy.max_tokens (a completion budget this model allows)";
    return param == "max_tokens" ? "policy.max_tokens_field (max_completion_tokens)"
                                 : "policy.max_tokens_field (max_tokens)";
  }
  if (param == "reasoning_effort") {
    return "policy.reasoning_effort (a level this model supports, or unset)";
  }
  if (param.find("image_url.detail") != std::string::npos) {
    return "harness.image_detail (auto, low, high, or unset)";
  }
  if (param.rfind("tools", 0) == 0) return "harness.tools";
  if (param == "tool_choice") return "policy.tool_choice";
  if (param == "model") return "policy.model";
  if (param.empty()) return "the policy section";
  return "policy." + param;
}

}  // namespace

ClientError ClassifyClientError(int status, const std::string& body) {
  const ErrorInfo e = ErrorOf(body);
  ClientError out;
  std::string shown;
  for (const std::string& part : {e.code, e.reason, e.param.empty() ? "" : "param " + e.param}) {
    if (!part.empty()) shown += (shown.empty() ? "" : ", ") + part;
  }
  if (!shown.empty()) out.detail = "(" + shown + ")";
  const std::string lower = Folded(e.message);
  // Spent for good (credit, a daily quota): waiting minutes will not help.
  bool daily = false;
  for (const std::string& q : e.quota_ids) daily |= Mentions(q, "perday");
  if ((status == 429 && (e.code == "insufficient_quota" || daily)) || status == 402 ||
      e.code == "billing_hard_limit_reached") {
    out.quota = true;
    out.fix = daily ? "a daily quota is spent (" + e.quota_ids.front() +
                          "); rerun when it resets, or raise it (finished steps are kept)"
                    : "the account is out of quota or credit; add credit and rerun (finished "
                      "steps are kept)";
    return out;
  }
  if (status == 401 || e.reason.rfind("API_KEY_", 0) == 0 ||
      lower.find("apikeynotvalid") != std::string::npos) {
    // Gemini answers a wrong key with 400 INVALID_ARGUMENT, reason API_KEY_INVALID.
    out.dooms_run = true;
    out.config_key = "the API key (the variable policy.api_key_env names)";
  } else if (status == 403) {
    out.dooms_run = true;
    out.config_key = "the API key's access to policy.model (policy.api_key_env)";
  } else if (status == 404) {
    out.dooms_run = true;
    out.config_key = "policy.model or policy.base_url";
  } else if (status == 400 || status == 422) {
    // A message's own problem (too long, an unreadable image) is this request's.
    static const char* kPerRequest[] = {
        "context_length_exceeded", "string_above_max_length",  "invalid_image",
        "invalid_image_format",    "image_parse_error",        "invalid_image_url",
        "image_too_large",         "content_policy_violation", "content_filter"};
    bool per_request = false;
    for (const char* c : kPerRequest) per_request |= e.code == c;
    const bool names_message =
        e.param.rfind("messages", 0) == 0 && e.param.find("image_url.detail") == std::string::npos;
    const bool parameter_code = e.code == "unsupported_value" ||
                                e.code == "unsupported_parameter" ||
                                e.code == "unknown_parameter" || e.code == "invalid_parameter" ||
                                e.code == "model_not_found";
    if (!per_request && !names_message && (!e.param.empty() || parameter_code)) {
      out.dooms_run = true;
      out.config_key = KeyForParam(e.code == "model_not_found" ? "model" : e.param, e.code);
    } else if (e.param.empty() && !per_request) {
      // Refusals of the config that name no parameter, as their servers word them.
      if (lower.find("thinkingmode") != std::string::npos ||
          lower.find("thinkingbudget") != std::string::npos ||
          (lower.find("budget") != std::string::npos &&
           lower.find("isinvalid") != std::string::npos)) {
        out.dooms_run = true;  // Gemini 2.5 Pro: "Budget 0 is invalid ... thinking mode"
        out.config_key =
            "policy.reasoning_effort (this model always thinks: low or higher, or unset)";
      } else if (lower.find("enableautotoolchoice") != std::string::npos) {
        out.dooms_run = true;  // vLLM started without a tool parser
        out.config_key =
            "policy.tool_choice, or the server (vLLM: --enable-auto-tool-choice "
            "--tool-call-parser)";
      } else if (lower.find("limitmmperprompt") != std::string::npos ||
                 lower.find("image(s)maybeprovided") != std::string::npos) {
        out.dooms_run = true;  // vLLM's per-prompt image limit
        out.config_key =
            "the images per request (sim.views, harness.map_image, "
            "harness.depth_images) or the server (vLLM: --limit-mm-per-prompt)";
      }
    }
  }
  return out;
}

void RealSleep(double s) {
  if (s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(s));
}

bool SleepUnlessStopped(const std::function<void(double)>& sleep,
                        const std::function<bool()>& cancelled, double s) {
  if (!cancelled) {
    sleep(s);
    return true;
  }
  while (s > 0) {
    if (cancelled()) return false;
    const double slice = std::min(s, 0.25);
    sleep(slice);
    s -= slice;
  }
  return !cancelled();
}

bool RetryableStatus(int status) {
  return status == 408 || status == 409 || status == 429 || status >= 500;
}

PolicyReply ReplyOfAnswer(const OpenAiOptions& o, Answer answer, bool batch) {
  PolicyReply reply;
  reply.message = std::move(answer.message);
  if (answer.finish_reason == "length" && reply.message.contains("tool_calls")) {
    // Truncated: partial calls are not executed.
    reply.message.erase("tool_calls");
    if (!reply.message.contains("content") || reply.message["content"].is_null()) {
      reply.message["content"] = "";
    }
  }
  reply.usage = std::move(answer.usage);
  const int64_t prompt = reply.usage.value("prompt_tokens", int64_t{0});
  const int64_t completion = reply.usage.value("completion_tokens", int64_t{0});
  int64_t cached = 0;
  if (reply.usage.contains("prompt_tokens_details")) {
    cached = reply.usage["prompt_tokens_details"].value("cached_tokens", int64_t{0});
  }
  const double cost = o.price.Cost(prompt, std::min(cached, prompt), completion);
  reply.usage["cost_usd"] = batch ? cost * o.price.batch_discount : cost;
  if (batch) reply.usage["mode"] = "batch";
  reply.usage["finish_reason"] = answer.finish_reason;
  return reply;
}

namespace {

class OpenAiPolicy : public Policy {
 public:
  OpenAiPolicy(OpenAiOptions o, std::string key, OpenAiHooks h)
      : o_(std::move(o)), key_(std::move(key)), hooks_(std::move(h)) {
    url_ = ApiUrl(o_.base_url, "/chat/completions");
    shown_url_ = Redact(url_);  // credentials in the URL are secrets too
  }
  std::string name() const override { return "openai"; }

  Result<PolicyReply> Respond(const ChatRequest& request, const AskedAt& at) override {
    HttpRequest http;
    http.url = url_;
    const Json body = ChatCompletionBody(o_, request);
    http.body = body.dump();
    http.timeout_s = o_.timeout_s;
    http.connect_timeout_s = o_.connect_timeout_s;
    http.abandon = hooks_.abandon;
    http.max_response_bytes = static_cast<size_t>(o_.max_response_mb * (1 << 20));
    http.headers.emplace_back("Content-Type", "application/json");
    if (!key_.empty()) http.headers.emplace_back("Authorization", "Bearer " + key_);
    log::Debug("{}", DescribeRequest(http));
    const std::string where = at.Describe();
    // For the limiter, the prompt as the provider counts it: text at 4 bytes
    // a token, images by their tiles (not their base64 bytes). The answer's
    // usage settles it, its completion included (taken then, into debt if
    // need be, so the long-run rate holds), and a failed attempt gives it
    // back. Admitting on the completion budget too (16384 by default, mostly
    // unspent) would keep a run to about one request in flight.
    const double estimate = EstimateRequestTokens(body, http.body.size(), 0);
    PolicyReply reply;
    Status last;
    reply.attempts = 0;
    // `retries` counts what this request's own retries cover (a malformed
    // answer, availability failures before an outage begins); the probes
    // of an outage are the provider's, not charged to it.
    int retries = 0;
    static std::atomic<uint64_t> next_request{0};
    const uint64_t request_id = ++next_request;
    double own_s = 0;  // this request's own time: its attempts and retry waits
    const double deadline = o_.request_deadline_s;
    while (true) {
      if (hooks_.cancelled && hooks_.cancelled()) {
        return Status::Cancelled(where + ": stopping (signal); the request was not sent");
      }
      if (Status entered = hooks_.gate->Enter(hooks_.cancelled, request_id); !entered.ok()) {
        if (entered.code() == Status::Code::kUnreachable && !last.ok()) {
          return Status::Unreachable(entered.message() + "; the last answer, " + last.message());
        }
        return entered.code() == Status::Code::kCancelled ? entered.WithContext(where) : entered;
      }
      if (!hooks_.limiter->Acquire(estimate, hooks_.cancelled)) {
        hooks_.gate->Abandon(request_id);
        return Status::Cancelled(where + ": stopping (signal); the request was not sent");
      }
      ++reply.attempts;
      if (deadline > 0) http.timeout_s = std::max(0.1, std::min(o_.timeout_s, deadline - own_s));
      Stopwatch attempt_time;
      auto response = hooks_.transport->Post(http);
      own_s += attempt_time.Seconds();
      if (!response.ok() || response->status != 200) hooks_.limiter->Settle(estimate, 0);
      double delay = Backoff(retries);
      bool availability = false;  // the provider's state, not this request's
      if (!response.ok() && response.status().code() == Status::Code::kRefused) {
        // A URL or certificate that no request can get past: the run's, not this request's.
        Status s = Status::Refused(where + ": " + Redact(response.status().message()) +
                                   " -- every request of this config would fail the same way: "
                                   "fix policy.base_url and rerun (finished steps are kept)");
        hooks_.gate->Latch(s);
        return s;
      }
      if (!response.ok() && response.status().code() == Status::Code::kDeadlineExceeded &&
          http.timeout_s < o_.timeout_s) {
        // Cut short by the request's own deadline, not the provider's slowness:
        // no evidence either way (the next request goes as this one would have).
        hooks_.gate->Abandon(request_id);
        char s[32];
        std::snprintf(s, sizeof(s), "%g", deadline);
        return Status::DeadlineExceeded(where + ": " + Redact(response.status().message()) +
                                        "; gave up at policy.request_deadline_s (" + s + " s)");
      }
      if (!response.ok()) {
        // An answer too large to read is retried like a malformed one; it is
        // this request's failure (InvalidArgument), not a damaged file's.
        const bool malformed = response.status().code() == Status::Code::kCorruption;
        last =
            Status::FromCode(malformed ? Status::Code::kInvalidArgument : response.status().code(),
                             where + ": " + Redact(response.status().message()));
        availability = response.status().IsTransient();
        if (!availability) hooks_.gate->Open();
        if (!availability && !malformed) return last;
      } else {
        reply.latency_s += response->latency_s;
        response->body = Redact(response->body);
        if (response->status == 200) {
          hooks_.gate->Open();
          auto answer = ParseChatCompletion(response->body);
          if (answer.ok()) {
            // A key the raw bytes hid behind JSON escapes is plain once decoded.
            RedactStrings(&answer->message);
            return Finish(std::move(*answer), estimate, std::move(reply));
          }
          last = Status::InvalidArgument(
              where + ": " + shown_url_ +
              " answered 200 with a malformed answer: " + answer.status().message());
        } else {
          Result<bool> retry = Refused(*response, where, &last, &delay);
          if (!retry.ok()) return retry.status();
          if (!*retry) return last;
          availability = true;
        }
      }
      const bool out_of_time = deadline > 0 && own_s + delay > deadline;
      const bool exhausted = retries >= o_.max_retries || out_of_time;
      if (availability && hooks_.gate->Unavailable(request_id, exhausted)) {
        // An outage: Enter holds this request with everyone else's, and one
        // probe at a time tests the provider.
        log::Info("{}; waiting for the provider", last.message());
        continue;
      }
      if (exhausted) break;
      log::Warn("{} (attempt {} of {}); retrying in {:.2f} s", last.message(), retries + 1,
                o_.max_retries + 1, delay);
      if (!SleepUnlessStopped(delay)) {
        return Status::Cancelled(where + ": stopping (signal) while waiting to retry");
      }
      own_s += delay;
      ++retries;
    }
    if (retries < o_.max_retries) {
      char s[32];
      std::snprintf(s, sizeof(s), "%g", deadline);
      return last.WithContext(std::string("gave up at policy.request_deadline_s (") + s + " s)");
    }
    return last.WithContext("gave up after " + std::to_string(o_.max_retries + 1) + " attempts");
  }

 private:
  bool SleepUnlessStopped(double s) {
    return vlm::SleepUnlessStopped(hooks_.sleep, hooks_.cancelled, s);
  }

  // 0.5 s x 2^n capped, with up to 25% downward jitter (the OpenAI SDK's policy).
  double Backoff(int attempt) {
    double d = std::min(o_.backoff_max_s, o_.backoff_initial_s * std::pow(2.0, attempt));
    return d * (1 - 0.25 * hooks_.jitter());
  }

  // A non-200 answer: an error Status for a refusal of the whole run (and
  // latched), or *last set and true to retry it (with *delay: an
  // availability failure, which the caller reports to the gate), false to
  // give up on this request.
  Result<bool> Refused(const HttpResponse& r, const std::string& where, Status* last,
                       double* delay) {
    const ErrorInfo e = ErrorOf(r.body);
    const ClientError ce = ClassifyClientError(r.status, r.body);
    // Decoded from the body's JSON, so redacted again (an escaped key is now plain).
    const std::string what =
        Redact(where + ": HTTP " + std::to_string(r.status) + " from " + shown_url_ +
               (ce.detail.empty() ? "" : " " + ce.detail) + ": " + e.message);
    if (ce.quota) {
      Status s = Status::ResourceExhausted(what + " -- " + ce.fix);
      hooks_.gate->Latch(s);
      return s;
    }
    auto should = r.headers.find("x-should-retry");
    bool retry = RetryableStatus(r.status);
    if (should != r.headers.end()) retry = should->second == "true";
    if (!retry && ce.dooms_run) {
      Status s = Status::Refused(what + " -- every request of this config would be refused: fix " +
                                 ce.config_key + " and rerun (finished steps are kept)");
      hooks_.gate->Latch(s);
      return s;
    }
    if (!retry) {
      hooks_.gate->Open();  // the provider answered: this request's own failure
      *last = Status::InvalidArgument(what);
      return false;
    }
    *last = r.status == 429 ? Status::RateLimited(what) : Status::Unavailable(what);
    if (auto after = RetryAfter(r, e)) {
      // The server's delay, but never less than the exponential floor: a
      // retry-after of 0 (or a few ms) does not turn retries into a burst.
      *delay = std::max(*delay, std::min(*after, o_.max_retry_after_s));
      // Everyone waits, not just this request: the limit (or the overload)
      // is the process's.
      if (r.status == 429 || r.status == 503) hooks_.limiter->HoldOff(*delay);
    }
    return true;
  }

  PolicyReply Finish(Answer answer, double estimate, PolicyReply reply) {
    PolicyReply r = ReplyOfAnswer(o_, std::move(answer), /*batch=*/false);
    r.latency_s = reply.latency_s;
    r.attempts = reply.attempts;
    if (r.usage.value("malformed", false)) {
      log::Warn("{} answered with malformed usage counts; they are left out of the cost",
                shown_url_);
    }
    const double tokens =
        r.usage.value("prompt_tokens", 0.0) + r.usage.value("completion_tokens", 0.0);
    if (tokens > 0) hooks_.limiter->Settle(estimate, tokens);
    return r;
  }

  OpenAiOptions o_;
  std::string key_;
  OpenAiHooks hooks_;
  std::string url_;
  std::string shown_url_;  // url_ for messages: its credentials redacted
};

}  // namespace

std::string ApiUrl(const std::string& base_url, const std::string& path) {
  std::string base = base_url, query;
  if (size_t q = base.find('?'); q != std::string::npos) {
    query = base.substr(q);
    base.resize(q);
  }
  while (!base.empty() && base.back() == '/') base.pop_back();
  return base + path + query;
}

Result<std::string> ReadApiKey(const OpenAiOptions& options) {
  std::string key;
  if (!options.api_key_env.empty()) {
    const char* v = std::getenv(options.api_key_env.c_str());
    if (v == nullptr || *v == '\0') {
      return Status::InvalidArgument("environment variable " + options.api_key_env +
                                     " (policy.api_key_env) is not set; export the API key "
                                     "there, or set policy.api_key_env: '' for a local server");
    }
    key = v;
    RegisterSecret(key);
  }
  RegisterUrlSecrets(options.base_url);
  return key;
}

Result<std::unique_ptr<Policy>> NewOpenAiPolicy(const OpenAiOptions& options, OpenAiHooks hooks) {
  RETURN_IF_ERROR(options.Validate());
  ASSIGN_OR_RETURN(std::string key, ReadApiKey(options));
  if (!hooks.transport) hooks.transport = NewCurlTransport();
  if (!hooks.sleep) hooks.sleep = RealSleep;
  if (!hooks.limiter) {
    hooks.limiter = std::make_shared<RateLimiter>(
        options.requests_per_minute, options.tokens_per_minute, hooks.sleep, hooks.clock);
  }
  if (!hooks.gate) {
    hooks.gate = std::make_shared<RequestGate>(options.Outage(), hooks.sleep, hooks.clock);
  }
  if (!hooks.jitter) {
    // Per request and independent: concurrent episodes never retry in step.
    hooks.jitter = [] {
      thread_local std::mt19937_64 rng(std::random_device{}());
      return std::uniform_real_distribution<double>(0, 1)(rng);
    };
  }
  return std::unique_ptr<Policy>(new OpenAiPolicy(options, std::move(key), std::move(hooks)));
}

}  // namespace agnav::vlm
