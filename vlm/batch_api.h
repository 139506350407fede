// The provider's Batch API (OpenAI's, and Gemini's OpenAI-compatible one;
// shared/reference/vlm_api_and_cluster.md section 3.7) as policy.mode:
// batch uses it: an input file of JSONL request lines is uploaded (POST
// /files, purpose batch), a batch is created over it (POST /batches,
// endpoint /v1/chat/completions, completion_window 24h), polled (GET
// /batches/{id}) and its output and error files downloaded (GET
// /files/{id}/content). The output is not in input order: lines are
// matched by custom_id.
//
// Everything a server sends is hostile: files are read up to a cap, lines
// are parsed with the depth bound, and a line that is not the shape of one
// is skipped (its request counts as unanswered). The API key goes into the
// Authorization header only; every body passes through Redact.
//
// Thread safety: a BatchApi is used by one thread at a time (the rounds'
// thread, vlm/batch.h).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "vlm/http.h"
#include "vlm/openai_policy.h"

namespace agnav::vlm {

// The endpoint every request line names (the batch's `endpoint`).
inline constexpr const char* kBatchEndpoint = "/v1/chat/completions";

// The provider's limits on one input file: a round over them is split.
struct BatchLimits {
  size_t max_lines = 50000;
  size_t max_bytes = size_t{200} << 20;  // the file's bytes, newlines included
};

// One line of an input file: {"custom_id", "method": "POST", "url":
// kBatchEndpoint, "body"} as JSON text (no newline).
struct BatchLine {
  std::string custom_id;
  std::string text;
};
// The requests (custom_id, body) as input files within `limits`, in order.
// InvalidArgument naming the custom_id when one line alone is over max_bytes.
Result<std::vector<std::vector<BatchLine>>> SplitBatchInput(
    const std::vector<std::pair<std::string, Json>>& requests, const BatchLimits& limits);

// One line of an output or error file.
struct BatchLineResult {
  int status_code = 0;                    // response.status_code; 0 when the line has no response
  std::string body;                       // response.body as JSON text ("" when none)
  std::string error_code, error_message;  // the line's `error`, when it has one
};
// Adds the lines of an output or error file to *out by custom_id (a
// custom_id's first line wins). Lines that are not JSON objects with a
// string custom_id are counted in *skipped, not trusted.
void ParseBatchResults(std::string_view jsonl, std::map<std::string, BatchLineResult>* out,
                       int* skipped);

// A batch object as GET /batches/{id} returns it.
struct BatchInfo {
  std::string id, status;  // validating | failed | in_progress | finalizing | completed |
                           // expired | cancelling | cancelled
  std::string output_file_id, error_file_id;
  Json request_counts = Json::object();  // {total, completed, failed}
  std::string errors;                    // a failed batch's errors, for messages
  std::string intent;                    // metadata.agnav_intent
  bool Terminal() const;                 // completed, failed, expired or cancelled
};

struct BatchHooks {
  std::shared_ptr<HttpTransport> transport;  // default: libcurl
  std::function<void(double)> sleep;         // default: std::this_thread::sleep_for
  // True stops a wait (a poll's, a retry's) with Cancelled: a stop signal.
  std::function<bool()> cancelled;
  BatchLimits limits;  // tests lower them (the fake server's own are set to match)
};

class BatchApi {
 public:
  // `key`: the API key ("" for none). Calls are retried on the provider's
  // passing trouble (a dropped connection, 408/409/429/5xx) with the
  // options' backoff, for at most outage_wait_s; then Unreachable (the
  // batch stays recorded: a rerun resumes it). A 4xx is Refused naming the
  // call, or ResourceExhausted for a spent quota.
  BatchApi(const OpenAiOptions& options, std::string key, BatchHooks hooks);

  // Uploads an input file; its file id.
  Result<std::string> Upload(const std::string& jsonl, const std::string& filename);
  // Creates a batch over `file_id` with metadata {agnav_intent: intent}.
  Result<BatchInfo> Create(const std::string& file_id, const std::string& intent);
  Result<BatchInfo> Get(const std::string& batch_id);
  // The batch among the account's latest 100 whose agnav_intent is
  // `intent`, if any (a run killed between creating a batch and recording
  // its id).
  Result<std::optional<BatchInfo>> FindByIntent(const std::string& intent);
  // A file's content, refused past `max_bytes` as it streams in.
  Result<std::string> Download(const std::string& file_id, size_t max_bytes);

  bool Cancelled() const { return hooks_.cancelled && hooks_.cancelled(); }
  // Sleeps `s` in slices, false when stopped meanwhile.
  bool Sleep(double s) const;

 private:
  Result<HttpResponse> Call(HttpRequest request, const std::string& what);
  HttpRequest Request(const std::string& method, const std::string& path) const;

  OpenAiOptions o_;
  std::string key_;
  BatchHooks hooks_;
};

// Reads a batch object; Corruption naming `what` when it is not one.
Result<BatchInfo> ParseBatchInfo(const std::string& body, const std::string& what);

}  // namespace agnav::vlm
