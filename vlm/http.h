// HTTP POST behind a small interface, so tests can inject a 429, a timeout or
// a dropped connection (STYLE.md practice 8). The real transport is libcurl;
// nothing else in agnav includes it.
//
// Thread safety: a transport is used by one thread at a time.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "base/status.h"

namespace agnav::vlm {

struct HttpRequest {
  std::string method = "POST";  // POST (with body) or GET (body ignored)
  std::string url;
  std::vector<std::pair<std::string, std::string>> headers;  // logged only redacted
  std::string body;
  double timeout_s = 600;         // whole request, connect included
  double connect_timeout_s = 10;  // the TCP and TLS handshakes alone (0: libcurl's own, 300 s)
  // The body may not grow past this while it streams in (0 = no bound):
  // a larger answer is refused as Corruption without being held in full.
  size_t max_response_bytes = 0;
  // Polled while the request is under way (about once a second at least):
  // true abandons it, and Post returns Cancelled.
  std::function<bool()> abandon;
};

// "POST URL (N bytes; Content-Type: application/json, Authorization:
// [redacted])": for debug logs. Credentials (Authorization, api-key,
// x-api-key, x-goog-api-key) are never shown.
std::string DescribeRequest(const HttpRequest& request);

struct HttpResponse {
  int status = 0;
  std::map<std::string, std::string> headers;  // names lower-cased
  std::string body;
  double latency_s = 0;
};

class HttpTransport {
 public:
  virtual ~HttpTransport() = default;
  // Sends request.method (POST, or GET: the Batch API's polls and file
  // downloads). An HTTP response of any status is OK; a timeout is DeadlineExceeded, a
  // connection that fails or drops is Unavailable, a body past
  // max_response_bytes is Corruption, a malformed URL or a certificate that
  // fails verification is Refused. Messages name the URL (its credentials
  // redacted), never a header.
  virtual Result<HttpResponse> Post(const HttpRequest& request) = 0;
};

std::unique_ptr<HttpTransport> NewCurlTransport();

}  // namespace agnav::vlm
