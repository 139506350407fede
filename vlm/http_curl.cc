// The libcurl transport.
#include <curl/curl.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <mutex>

#include "base/redact.h"
#include "base/utf8.h"
#include "vlm/http.h"

namespace agnav::vlm {
namespace {

void GlobalInit() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

struct CurlDeleter {
  void operator()(CURL* c) const { curl_easy_cleanup(c); }
};
struct SlistDeleter {
  void operator()(curl_slist* l) const { curl_slist_free_all(l); }
};

struct Body {
  std::string* text;
  size_t limit;  // 0 = none
  bool over = false;
};

size_t OnBody(char* data, size_t size, size_t n, void* out) {
  Body* body = static_cast<Body*>(out);
  if (body->limit > 0 && body->text->size() + size * n > body->limit) {
    body->over = true;
    return 0;  // aborts the transfer: the rest is never held
  }
  body->text->append(data, size * n);
  return size * n;
}

size_t OnHeader(char* data, size_t size, size_t n, void* out) {
  std::string line(data, size * n);
  auto colon = line.find(':');
  if (colon != std::string::npos) {
    std::string name = line.substr(0, colon), value = line.substr(colon + 1);
    std::transform(name.begin(), name.end(), name.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    auto trim = [](std::string s) {
      size_t a = s.find_first_not_of(" \t\r\n"), b = s.find_last_not_of(" \t\r\n");
      return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
    };
    (*static_cast<std::map<std::string, std::string>*>(out))[name] = trim(value);
  }
  return size * n;
}

// Failures no retry can get past: the URL or the server's certificate is
// wrong. (DNS, refused connections, resets and handshakes that time out
// are the provider's passing state.)
bool Refusal(CURLcode rc) {
  switch (rc) {
    case CURLE_UNSUPPORTED_PROTOCOL:
    case CURLE_URL_MALFORMAT:
    case CURLE_PEER_FAILED_VERIFICATION:
    case CURLE_SSL_CERTPROBLEM:
    case CURLE_SSL_CACERT_BADFILE:
    case CURLE_SSL_ISSUER_ERROR:
    case CURLE_SSL_PINNEDPUBKEYNOTMATCH:
    case CURLE_SSL_CRL_BADFILE:
      return true;
    default:
      return false;
  }
}

int OnProgress(void* abandon, curl_off_t, curl_off_t, curl_off_t, curl_off_t) {
  const auto& f = *static_cast<const std::function<bool()>*>(abandon);
  return f && f() ? 1 : 0;  // non-zero aborts the transfer
}

using SlistPtr = std::unique_ptr<curl_slist, SlistDeleter>;

// The request's headers as libcurl takes them.
Result<SlistPtr> HeaderList(const HttpRequest& r) {
  curl_slist* list = nullptr;
  for (const auto& [k, v] : r.headers) {
    curl_slist* next = curl_slist_append(list, (k + ": " + v).c_str());
    if (next == nullptr) {
      curl_slist_free_all(list);
      return Status::ResourceExhausted("curl_slist_append failed");
    }
    list = next;
  }
  return SlistPtr(list);
}

// Everything `c` needs to send `r`: the answer's body goes to *body, its
// headers to out->headers. `r`, `headers`, `body` and `out` outlive the
// transfer.
void SetOptions(CURL* c, const HttpRequest& r, curl_slist* headers, Body* body, HttpResponse* out) {
  curl_easy_setopt(c, CURLOPT_URL, r.url.c_str());
  if (r.method == "GET") {
    curl_easy_setopt(c, CURLOPT_HTTPGET, 1L);
  } else {
    curl_easy_setopt(c, CURLOPT_POST, 1L);
    curl_easy_setopt(c, CURLOPT_POSTFIELDS, r.body.data());
    curl_easy_setopt(c, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(r.body.size()));
  }
  curl_easy_setopt(c, CURLOPT_HTTPHEADER, headers);
  curl_easy_setopt(c, CURLOPT_TIMEOUT_MS, static_cast<long>(r.timeout_s * 1000));
  // A server that accepts the connection and never finishes the handshake
  // is an outage to probe, not a request to wait 600 s for.
  if (r.connect_timeout_s > 0) {
    curl_easy_setopt(c, CURLOPT_CONNECTTIMEOUT_MS,
                     static_cast<long>(std::min(r.connect_timeout_s, r.timeout_s) * 1000));
  }
  curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, OnBody);
  curl_easy_setopt(c, CURLOPT_WRITEDATA, body);
  if (r.max_response_bytes > 0) {
    curl_easy_setopt(c, CURLOPT_MAXFILESIZE_LARGE, static_cast<curl_off_t>(r.max_response_bytes));
  }
  curl_easy_setopt(c, CURLOPT_HEADERFUNCTION, OnHeader);
  curl_easy_setopt(c, CURLOPT_HEADERDATA, &out->headers);
  curl_easy_setopt(c, CURLOPT_ACCEPT_ENCODING, "");  // gzip/deflate if the server offers
  if (r.abandon) {
    curl_easy_setopt(c, CURLOPT_NOPROGRESS, 0L);
    curl_easy_setopt(c, CURLOPT_XFERINFOFUNCTION, OnProgress);
    curl_easy_setopt(c, CURLOPT_XFERINFODATA, &r.abandon);
  }
}

// What a transfer that ended with `rc` after `latency_s` means (`shown`
// names the request; `over`: the body outgrew r.max_response_bytes): OK
// when an HTTP answer of any status came.
Status TransferStatus(CURLcode rc, const HttpRequest& r, const std::string& shown, bool over,
                      double latency_s) {
  if (rc == CURLE_OPERATION_TIMEDOUT) {
    char buf[160];
    std::snprintf(buf, sizeof(buf),
                  ": no complete answer within %.1f s (timeout_s %g, connect_timeout_s %g)",
                  latency_s, r.timeout_s, r.connect_timeout_s);
    return Status::DeadlineExceeded(shown + buf);
  }
  if (over || rc == CURLE_FILESIZE_EXCEEDED) {
    char mb[32];
    std::snprintf(mb, sizeof(mb), "%g", double(r.max_response_bytes) / (1 << 20));
    return Status::Corruption(shown + ": the answer is larger than " + mb +
                              " MB (policy.max_response_mb); it was not read further");
  }
  if (rc == CURLE_ABORTED_BY_CALLBACK) {
    return Status::Cancelled(shown + ": abandoned (stop signal)");
  }
  if (Refusal(rc)) {
    return Status::Refused(shown + ": " + curl_easy_strerror(rc) + " (" +
                           std::to_string(static_cast<int>(rc)) + ")");
  }
  if (rc != CURLE_OK) {
    return Status::Unavailable(shown + ": " + curl_easy_strerror(rc));
  }
  return Status::Ok();
}

class CurlTransport : public HttpTransport {
 public:
  CurlTransport() {
    GlobalInit();
    curl_.reset(curl_easy_init());
  }

  Result<HttpResponse> Post(const HttpRequest& r) override {
    if (!curl_) return Status::Internal("cannot create a libcurl handle");
    CURL* c = curl_.get();
    curl_easy_reset(c);
    ASSIGN_OR_RETURN(SlistPtr headers, HeaderList(r));
    HttpResponse out;
    Body body{&out.body, r.max_response_bytes};
    SetOptions(c, r, headers.get(), &body, &out);
    const std::string shown = r.method + " " + Redact(r.url);  // for messages
    auto start = std::chrono::steady_clock::now();
    CURLcode rc = curl_easy_perform(c);
    out.latency_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    RETURN_IF_ERROR(TransferStatus(rc, r, shown, body.over, out.latency_s));
    long status = 0;
    curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &status);
    out.status = static_cast<int>(status);
    return out;
  }

 private:
  std::unique_ptr<CURL, CurlDeleter> curl_;
};

}  // namespace

std::string DescribeRequest(const HttpRequest& r) {
  std::string out =
      r.method + " " + Redact(r.url) + " (" + std::to_string(r.body.size()) + " bytes";
  for (size_t i = 0; i < r.headers.size(); ++i) {
    std::string name = r.headers[i].first;
    const std::string lower = AsciiLower(name);
    const bool secret = lower == "authorization" || lower == "api-key" || lower == "x-api-key" ||
                        lower == "x-goog-api-key";
    out += (i == 0 ? "; " : ", ") + name + ": " + (secret ? "[redacted]" : r.headers[i].second);
  }
  return out + ")";
}

std::unique_ptr<HttpTransport> NewCurlTransport() { return std::make_unique<CurlTransport>(); }

}  // namespace agnav::vlm
