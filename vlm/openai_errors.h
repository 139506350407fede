// What an OpenAI-compatible provider's error answer says and how it is to
// be taken, in every shape providers send (docs/providers.md): the online
// client (vlm/openai_policy.h) and batch mode (vlm/batch.h) read 4xx and
// 5xx answers through these alone.
//
// Thread safety: free functions over values.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "vlm/http.h"

namespace agnav::vlm {

// 408, 409, 429 and 5xx: a provider's passing state, asked again.
bool RetryableStatus(int status);

// How a 4xx answer is to be taken.
struct ClientError {
  bool dooms_run = false;  // every request of this config would get it
  bool quota = false;      // the account's credit or a daily quota is spent: stop (exit 4)
  std::string config_key;  // what to fix ("policy.temperature"), when dooms_run
  std::string fix;         // what to do, when quota
  std::string detail;      // "(unsupported_value, param temperature)"
};
// Classifies an error answer in the shapes of docs/providers.md with its
// code, status, reason, param and quota details:
// - quota: 429 insufficient_quota (OpenAI), 429 RESOURCE_EXHAUSTED whose
//   QuotaFailure names a per-day quota (Gemini), 402 (OpenRouter credits);
// - dooms the run: 401, 403, 404; a wrong key however sent (Gemini's 400
//   API_KEY_INVALID); a 400/422 that names a request parameter (not a
//   message: context length, an unreadable image stay this request's); a
//   400 that names none but refuses the config as its server words it
//   (Gemini's thinking budget, vLLM's tool parser and image limit).
ClientError ClassifyClientError(int status, const std::string& body);

// What an error body says: OpenAI's {"error": {message, type, param,
// code}}; Gemini's {"error": {code: 400, message, status, details}}, often
// as a one-element array, and sometimes nested again by a proxy as a JSON
// text in {"error": {"message": "<that JSON>"}}; vLLM's {"object":
// "error", message, type, code}; or raw text (its first 300 bytes become
// the message).
struct ErrorInfo {
  std::string code, type, param, message;
  std::string status;                   // Google's canonical code (INVALID_ARGUMENT)
  std::string reason;                   // google.rpc.ErrorInfo.reason (API_KEY_INVALID)
  std::vector<std::string> quota_ids;   // google.rpc.QuotaFailure violations' quotaId/quotaMetric
  std::optional<double> retry_delay_s;  // Gemini's RetryInfo.retryDelay ("37s")
};
ErrorInfo ErrorOf(const std::string& body);

// The server-requested delay of a 408/409/429/5xx in seconds, if it gave
// one: retry-after-ms, x-ms-retry-after-ms, retry-after in seconds,
// Gemini's retryDelay, then (429s) the x-ratelimit-reset-* of the limit
// that ran out.
std::optional<double> RetryAfter(const HttpResponse& response, const ErrorInfo& error);

}  // namespace agnav::vlm
