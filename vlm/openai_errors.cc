// How an error answer is read and taken (vlm/openai_errors.h).
#include "vlm/openai_errors.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>

#include "base/json.h"
#include "vlm/endpoint.h"

namespace agnav::vlm {
namespace {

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

// A 400 or 422 that dooms the run: one naming a request parameter (not a
// message: a message's own problem, too long or an unreadable image, is
// this request's), or one that names none but refuses the config as its
// server words it. `lower` is the message Folded.
void ClassifyBadRequest(const ErrorInfo& e, const std::string& lower, ClientError* out) {
  static const char* kPerRequest[] = {
      "context_length_exceeded", "string_above_max_length",  "invalid_image",
      "invalid_image_format",    "image_parse_error",        "invalid_image_url",
      "image_too_large",         "content_policy_violation", "content_filter"};
  bool per_request = false;
  for (const char* c : kPerRequest) per_request |= e.code == c;
  const bool names_message =
      e.param.rfind("messages", 0) == 0 && e.param.find("image_url.detail") == std::string::npos;
  const bool parameter_code = e.code == "unsupported_value" || e.code == "unsupported_parameter" ||
                              e.code == "unknown_parameter" || e.code == "invalid_parameter" ||
                              e.code == "model_not_found";
  if (!per_request && !names_message && (!e.param.empty() || parameter_code)) {
    out->dooms_run = true;
    out->config_key = KeyForParam(e.code == "model_not_found" ? "model" : e.param, e.code);
    return;
  }
  if (!e.param.empty() || per_request) return;
  // Refusals of the config that name no parameter, as their servers word them.
  if (lower.find("thinkingmode") != std::string::npos ||
      lower.find("thinkingbudget") != std::string::npos ||
      (lower.find("budget") != std::string::npos && lower.find("isinvalid") != std::string::npos)) {
    out->dooms_run = true;  // Gemini 2.5 Pro: "Budget 0 is invalid ... thinking mode"
    out->config_key = "policy.reasoning_effort (this model always thinks: low or higher, or unset)";
  } else if (lower.find("enableautotoolchoice") != std::string::npos) {
    out->dooms_run = true;  // vLLM started without a tool parser
    out->config_key =
        "policy.tool_choice, or the server (vLLM: --enable-auto-tool-choice "
        "--tool-call-parser)";
  } else if (lower.find("limitmmperprompt") != std::string::npos ||
             lower.find("image(s)maybeprovided") != std::string::npos) {
    out->dooms_run = true;  // vLLM's per-prompt image limit
    out->config_key =
        "the images per request (sim.views, harness.map_image, "
        "harness.depth_images) or the server (vLLM: --limit-mm-per-prompt)";
  }
}

}  // namespace

bool RetryableStatus(int status) {
  return status == 408 || status == 409 || status == 429 || status >= 500;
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
    ClassifyBadRequest(e, lower, &out);
  }
  return out;
}

}  // namespace agnav::vlm
