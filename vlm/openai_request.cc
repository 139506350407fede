// What the openai policy sends and makes of an answer: the request body,
// the URL and the key (registered as secrets), and the reply to a
// validated answer with its cost. Online and batch mode share all of it.
#include "vlm/openai_policy.h"

#include <algorithm>
#include <cstdlib>

#include "base/redact.h"

namespace agnav::vlm {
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

}  // namespace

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

}  // namespace agnav::vlm
