#include "vlm/batch_api.h"

#include <algorithm>
#include <chrono>
#include <random>
#include <thread>

#include "base/clock.h"
#include "base/json.h"
#include "base/log.h"
#include "base/redact.h"
#include "vlm/openai_errors.h"

namespace agnav::vlm {

Result<std::vector<std::vector<BatchLine>>> SplitBatchInput(
    const std::vector<std::pair<std::string, Json>>& requests, const BatchLimits& limits) {
  std::vector<std::vector<BatchLine>> files;
  size_t bytes = 0;
  for (const auto& [id, body] : requests) {
    BatchLine line{
        id, Json{{"custom_id", id}, {"method", "POST"}, {"url", kBatchEndpoint}, {"body", body}}
                .dump()};
    const size_t n = line.text.size() + 1;
    if (n > limits.max_bytes) {
      return Status::InvalidArgument("request " + id + " is " + std::to_string(n) +
                                     " bytes, more than a batch input file may hold (" +
                                     std::to_string(limits.max_bytes) + ")");
    }
    if (files.empty() || files.back().size() >= limits.max_lines || bytes + n > limits.max_bytes) {
      files.emplace_back();
      bytes = 0;
    }
    files.back().push_back(std::move(line));
    bytes += n;
  }
  return files;
}

namespace {

std::string StringOf(const Json& j, const char* key) {
  return j.is_object() && j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : "";
}

}  // namespace

void ParseBatchResults(std::string_view jsonl, std::map<std::string, BatchLineResult>* out,
                       int* skipped) {
  size_t start = 0;
  while (start < jsonl.size()) {
    size_t end = jsonl.find('\n', start);
    if (end == std::string_view::npos) end = jsonl.size();
    const std::string_view text = jsonl.substr(start, end - start);
    start = end + 1;
    if (text.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    auto line = ParseJsonBounded(text, "a batch result line");
    const std::string id = line.ok() ? StringOf(*line, "custom_id") : "";
    if (id.empty()) {
      ++*skipped;
      continue;
    }
    if (out->count(id)) continue;
    BatchLineResult r;
    const Json& response = line->value("response", Json());
    if (response.is_object()) {
      const Json& code = response.value("status_code", Json());
      if (code.is_number_integer()) r.status_code = code.get<int>();
      const Json& body = response.value("body", Json());
      if (!body.is_null()) r.body = body.is_string() ? body.get<std::string>() : body.dump();
    }
    const Json& error = line->value("error", Json());
    if (error.is_object()) {
      r.error_code = Excerpt(StringOf(error, "code"), 64);
      r.error_message = Excerpt(StringOf(error, "message"), 300);
    }
    (*out)[id] = std::move(r);
  }
}

bool BatchInfo::Terminal() const {
  return status == "completed" || status == "failed" || status == "expired" ||
         status == "cancelled";
}

Result<BatchInfo> ParseBatchInfo(const std::string& body, const std::string& what) {
  auto j = ParseJsonBounded(body, what);
  if (!j.ok()) return Status::Corruption(what + ": not JSON: " + j.status().message());
  BatchInfo b;
  b.id = StringOf(*j, "id");
  b.status = StringOf(*j, "status");
  if (b.id.empty() || b.status.empty()) {
    return Status::Corruption(what + ": not a batch object (no id or status): " + Excerpt(body));
  }
  b.output_file_id = StringOf(*j, "output_file_id");
  b.error_file_id = StringOf(*j, "error_file_id");
  const Json& counts = j->value("request_counts", Json());
  for (const char* k : {"total", "completed", "failed"}) {
    if (counts.is_object() && counts.value(k, Json()).is_number_integer()) {
      b.request_counts[k] = counts[k];
    }
  }
  const Json& errors = j->value("errors", Json());
  if (errors.is_object() && errors.value("data", Json()).is_array()) {
    for (const Json& e : errors["data"]) {
      if (b.errors.size() > 400) break;
      b.errors += (b.errors.empty() ? "" : "; ") + Excerpt(StringOf(e, "code"), 64) + ": " +
                  Excerpt(StringOf(e, "message"), 200);
    }
  }
  b.intent = StringOf(j->value("metadata", Json()), "agnav_intent");
  return b;
}

BatchApi::BatchApi(const OpenAiOptions& o, std::string key, BatchHooks hooks)
    : o_(o), key_(std::move(key)), hooks_(std::move(hooks)) {
  if (!hooks_.transport) hooks_.transport = NewCurlTransport();
  if (!hooks_.sleep) hooks_.sleep = RealSleep;
}

bool BatchApi::Sleep(double s) const {
  return SleepUnlessStopped(hooks_.sleep, hooks_.cancelled, s);
}

HttpRequest BatchApi::Request(const std::string& method, const std::string& path) const {
  HttpRequest r;
  r.method = method;
  r.url = ApiUrl(o_.base_url, path);
  r.timeout_s = o_.timeout_s;
  r.connect_timeout_s = o_.connect_timeout_s;
  r.max_response_bytes = static_cast<size_t>(o_.max_response_mb * (1 << 20));
  if (!key_.empty()) r.headers.emplace_back("Authorization", "Bearer " + key_);
  r.abandon = hooks_.cancelled;
  return r;
}

Result<HttpResponse> BatchApi::Call(HttpRequest r, const std::string& what) {
  Stopwatch since;
  double delay = std::max(0.05, o_.backoff_initial_s);
  Status last;
  while (true) {
    if (Cancelled()) return Status::Cancelled(what + ": stopping (signal)");
    log::Debug("{}", DescribeRequest(r));
    auto response = hooks_.transport->Post(r);
    if (response.ok()) response->body = Redact(response->body);
    if (response.ok() && response->status >= 200 && response->status < 300) return response;
    if (!response.ok()) {
      const Status& s = response.status();
      if (s.code() == Status::Code::kCancelled) return s;
      if (!s.IsTransient()) {
        return Status::Refused(what + ": " + Redact(s.message()));
      }
      last = Status::Unavailable(what + ": " + Redact(s.message()));
    } else {
      const std::string text =
          what + ": HTTP " + std::to_string(response->status) + ": " + Excerpt(response->body, 300);
      if (!RetryableStatus(response->status)) {
        const ClientError ce = ClassifyClientError(response->status, response->body);
        if (ce.quota) return Status::ResourceExhausted(text + " -- " + ce.fix);
        return Status::Refused(text);
      }
      last = Status::Unavailable(text);
    }
    if (since.Seconds() + delay > std::max(o_.outage_wait_s, 1.0)) {
      char s[32];
      std::snprintf(s, sizeof(s), "%g", o_.outage_wait_s);
      return Status::Unreachable(last.message() + "; the Batch API did not answer for " + s +
                                 " s (policy.outage_wait_s): rerun to resume, the batches "
                                 "in flight are recorded");
    }
    log::Warn("{}; retrying in {:.2f} s", last.message(), delay);
    if (!Sleep(delay)) return Status::Cancelled(what + ": stopping (signal)");
    delay = std::min(std::max(o_.backoff_max_s, 0.05), delay * 2);
  }
}

Result<std::string> BatchApi::Upload(const std::string& jsonl, const std::string& filename) {
  // A boundary the content does not hold.
  std::mt19937_64 rng(std::random_device{}());
  std::string boundary;
  do {
    char buf[40];
    std::snprintf(buf, sizeof(buf), "agnav-%016llx", static_cast<unsigned long long>(rng()));
    boundary = buf;
  } while (jsonl.find(boundary) != std::string::npos);
  HttpRequest r = Request("POST", "/files");
  r.headers.emplace_back("Content-Type", "multipart/form-data; boundary=" + boundary);
  r.body = "--" + boundary +
           "\r\nContent-Disposition: form-data; name=\"purpose\"\r\n\r\nbatch\r\n--" + boundary +
           "\r\nContent-Disposition: form-data; name=\"file\"; filename=\"" + filename +
           "\"\r\nContent-Type: application/jsonl\r\n\r\n" + jsonl + "\r\n--" + boundary + "--\r\n";
  const std::string what = "uploading batch input " + filename;
  ASSIGN_OR_RETURN(HttpResponse response, Call(std::move(r), what));
  auto j = ParseJsonBounded(response.body, what);
  const std::string id = j.ok() ? StringOf(*j, "id") : "";
  if (id.empty())
    return Status::Refused(what + ": the answer names no file id: " + Excerpt(response.body));
  return id;
}

Result<BatchInfo> BatchApi::Create(const std::string& file_id, const std::string& intent) {
  HttpRequest r = Request("POST", "/batches");
  r.headers.emplace_back("Content-Type", "application/json");
  r.body = Json{{"input_file_id", file_id},
                {"endpoint", kBatchEndpoint},
                {"completion_window", "24h"},
                {"metadata", {{"agnav_intent", intent}}}}
               .dump();
  const std::string what = "creating the batch of file " + file_id;
  ASSIGN_OR_RETURN(HttpResponse response, Call(std::move(r), what));
  return ParseBatchInfo(response.body, what);
}

Result<BatchInfo> BatchApi::Get(const std::string& batch_id) {
  const std::string what = "polling batch " + batch_id;
  ASSIGN_OR_RETURN(HttpResponse response, Call(Request("GET", "/batches/" + batch_id), what));
  ASSIGN_OR_RETURN(BatchInfo b, ParseBatchInfo(response.body, what));
  if (b.id != batch_id) {
    return Status::Refused(what + ": the answer is batch " + Excerpt(b.id, 80));
  }
  return b;
}

Result<std::optional<BatchInfo>> BatchApi::FindByIntent(const std::string& intent) {
  const std::string what = "listing batches (looking for " + intent + ")";
  ASSIGN_OR_RETURN(HttpResponse response, Call(Request("GET", "/batches?limit=100"), what));
  auto j = ParseJsonBounded(response.body, what);
  if (!j.ok() || !j->value("data", Json()).is_array()) {
    return Status::Refused(what + ": not a list of batches: " + Excerpt(response.body));
  }
  for (const Json& item : (*j)["data"]) {
    auto b = ParseBatchInfo(item.dump(), what);
    if (b.ok() && b->intent == intent) return std::optional<BatchInfo>(std::move(*b));
  }
  return std::optional<BatchInfo>();
}

Result<std::string> BatchApi::Download(const std::string& file_id, size_t max_bytes) {
  HttpRequest r = Request("GET", "/files/" + file_id + "/content");
  r.max_response_bytes = max_bytes;
  const std::string what = "downloading batch file " + file_id;
  auto response = Call(std::move(r), what);
  if (!response.ok()) return response.status();
  return std::move(response->body);
}

}  // namespace agnav::vlm
