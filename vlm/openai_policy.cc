// The openai policy's request loop: the attempts of one request, its
// retries and backoff, and the outage gate and rate limiter it passes
// before each attempt. What a request holds is built in openai_request.cc,
// what an error answer means is read in openai_errors.cc, and the options
// are checked in openai_options.cc.
#include "vlm/openai_policy.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <random>
#include <thread>

#include "base/clock.h"
#include "base/json.h"
#include "base/log.h"
#include "base/redact.h"
#include "vlm/openai_errors.h"
#include "vlm/tokens.h"

namespace agnav::vlm {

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

namespace {

std::string Seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", s);
  return text;
}

class OpenAiPolicy : public Policy {
 public:
  OpenAiPolicy(OpenAiOptions o, std::string key, OpenAiHooks h)
      : o_(std::move(o)), key_(std::move(key)), hooks_(std::move(h)) {
    url_ = ApiUrl(o_.base_url, "/chat/completions");
    shown_url_ = Redact(url_);  // credentials in the URL are secrets too
  }
  std::string name() const override { return "openai"; }

  Result<PolicyReply> Respond(const ChatRequest& request, const AskedAt& at) override {
    Tries t = Prepare(request, at);
    while (true) {
      RETURN_IF_ERROR(Admit(&t));
      Result<HttpResponse> response = Send(&t);
      double delay = Backoff(t.retries);
      bool availability = false;  // the provider's state, not this request's
      auto done = Judge(&t, std::move(response), &delay, &availability);
      SettleBudget(&t, done ? &*done : nullptr);
      if (done) return std::move(*done);
      const bool out_of_time = o_.request_deadline_s > 0 && t.own_s + delay > o_.request_deadline_s;
      const bool exhausted = t.retries >= o_.max_retries || out_of_time;
      if (availability && hooks_.gate->Unavailable(t.id, exhausted)) {
        // An outage: Admit holds this request with everyone else's, and one
        // probe at a time tests the provider. Its own deadline starts again
        // when the provider is back: the outage's time is the provider's.
        log::Info("{}; waiting for the provider", t.last.message());
        t.own_s = 0;
        continue;
      }
      if (exhausted) break;
      log::Warn("{} (attempt {} of {}); retrying in {:.2f} s", t.last.message(), t.retries + 1,
                o_.max_retries + 1, delay);
      if (!SleepUnlessStopped(hooks_.sleep, hooks_.cancelled, delay)) {
        return Status::Cancelled(t.where + ": stopping (signal) while waiting to retry");
      }
      t.own_s += delay;
      ++t.retries;
    }
    if (t.retries < o_.max_retries) {
      return t.last.WithContext("gave up at policy.request_deadline_s (" +
                                Seconds(o_.request_deadline_s) + " s)");
    }
    return t.last.WithContext("gave up after " + std::to_string(o_.max_retries + 1) + " attempts");
  }

 private:
  // One request's tries: what its attempts carry from one to the next.
  struct Tries {
    std::string where;  // "episode 7 step 2 turn 0", for messages
    HttpRequest http;
    // For the limiter, the prompt as the provider counts it (Prepare).
    double estimate = 0;
    uint64_t id = 0;    // the gate's name for this request
    PolicyReply reply;  // its attempts and latency so far
    Status last;        // the last attempt's failure
    // What this request's own retries cover (a malformed answer,
    // availability failures before an outage begins); the probes of an
    // outage are the provider's, not charged to it.
    int retries = 0;
    double own_s = 0;         // this request's own time: its attempts and retry waits
    double sent_at = 0;       // the gate's clock when the last attempt was sent
    bool stalled = false;     // the last attempt was abandoned as stalled (RequestGate::Stalled)
    double reserved_usd = 0;  // the budget's reservation for the attempt in flight
    // The attempt in flight reached the server and may be billed without a
    // usable answer (one malformed, cut by a timeout, abandoned).
    bool billable = false;
    // An earlier attempt failed for this request's own reason (a malformed
    // answer): the provider is there, so a deadline that runs out is this
    // request's to give up at, not an outage.
    bool own_failure = false;
  };

  Tries Prepare(const ChatRequest& request, const AskedAt& at) {
    Tries t;
    t.where = at.Describe();
    t.http.url = url_;
    const Json body = ChatCompletionBody(o_, request);
    t.http.body = body.dump();
    t.http.timeout_s = o_.timeout_s;
    t.http.connect_timeout_s = o_.connect_timeout_s;
    t.http.max_response_bytes = static_cast<size_t>(o_.max_response_mb * (1 << 20));
    t.http.headers.emplace_back("Content-Type", "application/json");
    if (!key_.empty()) t.http.headers.emplace_back("Authorization", "Bearer " + key_);
    log::Debug("{}", DescribeRequest(t.http));
    // Text at 4 bytes a token, images by their tiles (not their base64
    // bytes). The answer's usage settles it, its completion included (taken
    // then, into debt if need be, so the long-run rate holds), and a failed
    // attempt gives it back. Admitting on the completion budget too (16384
    // by default, mostly unspent) would keep a run to about one request in
    // flight.
    t.estimate = EstimateRequestTokens(body, t.http.body.size(), 0);
    t.reply.attempts = 0;
    static std::atomic<uint64_t> next_request{0};
    t.id = ++next_request;
    return t;
  }

  // Before each attempt: not stopping, through the outage gate (held while
  // the provider is out), within the rate limits.
  Status Admit(Tries* t) {
    if (hooks_.cancelled && hooks_.cancelled()) {
      return Status::Cancelled(t->where + ": stopping (signal); the request was not sent");
    }
    if (Status entered = hooks_.gate->Enter(hooks_.cancelled, t->id); !entered.ok()) {
      if (entered.code() == Status::Code::kUnreachable && !t->last.ok()) {
        return Status::Unreachable(entered.message() + "; the last answer, " + t->last.message());
      }
      return entered.code() == Status::Code::kCancelled ? entered.WithContext(t->where) : entered;
    }
    if (!hooks_.limiter->Acquire(t->estimate, hooks_.cancelled)) {
      hooks_.gate->Abandon(t->id);
      return Status::Cancelled(t->where + ": stopping (signal); the request was not sent");
    }
    if (hooks_.budget) {
      // What this attempt could cost, counted as spent while it is in flight.
      const double estimate = hooks_.budget->Estimate(o_.price, t->estimate, o_.max_tokens);
      if (Status b = hooks_.budget->Reserve(estimate, hooks_.cancelled); !b.ok()) {
        hooks_.gate->Abandon(t->id);
        hooks_.limiter->Settle(t->estimate, 0);
        return b.WithContext(t->where);
      }
      t->reserved_usd = estimate;
    }
    return Status::Ok();
  }

  // An attempt came back (`done`: the reply or error that ends its
  // request, null when it is tried again): its reservation becomes what
  // its answer cost. An answer without usage counts, or an attempt that
  // may be billed without one, is paid at its estimate: the limit never
  // counts it as free.
  void SettleBudget(Tries* t, const Result<PolicyReply>* done) {
    if (!hooks_.budget) return;
    double cost = t->billable ? t->reserved_usd : 0;
    if (done != nullptr && done->ok()) {
      const Json& usage = (*done)->usage;
      const bool counted =
          usage.value("prompt_tokens", Json()).is_number() && !usage.value("malformed", false);
      cost = counted ? usage.value("cost_usd", 0.0) : t->reserved_usd;
      if (counted) {
        hooks_.budget->SeeAnswer(t->estimate, usage.value("prompt_tokens", 0.0),
                                 usage.value("completion_tokens", 0.0));
      }
    }
    hooks_.budget->Settle(t->reserved_usd, cost);
    t->reserved_usd = 0;
    t->billable = false;
  }

  // One attempt; a failed one gives its tokens back to the limiter.
  Result<HttpResponse> Send(Tries* t) {
    ++t->reply.attempts;
    const double deadline = o_.request_deadline_s;
    if (deadline > 0) {
      t->http.timeout_s = std::max(0.1, std::min(o_.timeout_s, deadline - t->own_s));
    }
    // Abandoned on a second stop signal (or past jobs.stop_grace_s), or as
    // stalled: the gate's to say.
    t->stalled = false;
    t->http.abandon = [stop = hooks_.abandon, gate = hooks_.gate.get(), id = t->id,
                       stalled = &t->stalled] {
      if (stop && stop()) return true;
      return *stalled = gate->Stalled(id);
    };
    Stopwatch attempt_time;
    t->sent_at = hooks_.gate->Sending(t->id);
    auto response = hooks_.transport->Post(t->http);
    hooks_.gate->Returned(t->id, response.ok());
    t->own_s += attempt_time.Seconds();
    if (!response.ok() || response->status != 200) hooks_.limiter->Settle(t->estimate, 0);
    return response;
  }

  // What an attempt's outcome means: the reply or the error that ends the
  // request, or nullopt to try again (t->last set; *availability when the
  // provider's state failed it, not this request; *delay the wait).
  std::optional<Result<PolicyReply>> Judge(Tries* t, Result<HttpResponse> response, double* delay,
                                           bool* availability) {
    if (!response.ok()) return JudgeFailure(t, response.status(), availability);
    t->reply.latency_s += response->latency_s;
    response->body = Redact(response->body);
    if (response->status != 200) {
      Result<bool> retry = Refused(*response, *t, &t->last, delay);
      if (!retry.ok()) return retry.status();
      if (!*retry) return t->last;
      *availability = true;
      return std::nullopt;
    }
    hooks_.gate->Open(t->sent_at);
    auto answer = ParseChatCompletion(response->body);
    if (answer.ok()) {
      // A key the raw bytes hid behind JSON escapes is plain once decoded.
      RedactStrings(&answer->message);
      return Finish(std::move(*answer), t->estimate, std::move(t->reply));
    }
    t->last = Status::InvalidArgument(
        t->where + ": " + shown_url_ +
        " answered 200 with a malformed answer: " + answer.status().message());
    t->own_failure = true;
    t->billable = true;
    return std::nullopt;
  }

  // An attempt that got no HTTP answer.
  std::optional<Result<PolicyReply>> JudgeFailure(Tries* t, const Status& failed,
                                                  bool* availability) {
    if (failed.code() == Status::Code::kRefused) {
      // A URL or certificate that no request can get past: the run's, not this request's.
      Status s = Status::Refused(t->where + ": " + Redact(failed.message()) +
                                 " -- every request of this config would fail the same way: "
                                 "fix policy.base_url and rerun (finished steps are kept)");
      hooks_.gate->Latch(s);
      return s;
    }
    if (t->stalled) {
      t->billable = true;
      // No answer while every other request got none either: the provider
      // stalls, an outage (RequestGate::Stalled), never this request's fault.
      t->last =
          Status::Unavailable(t->where + ": " + shown_url_ +
                              " answered none of the requests in flight for policy.stall_s (" +
                              Seconds(o_.stall_s) + " s): the provider stalls");
      *availability = true;
      return std::nullopt;
    }
    const bool cut = t->http.timeout_s < o_.timeout_s;
    if (failed.code() == Status::Code::kDeadlineExceeded ||
        failed.code() == Status::Code::kCancelled) {
      t->billable = true;  // it reached the server, which may bill it
    }
    if (failed.code() == Status::Code::kDeadlineExceeded && cut &&
        (t->own_failure || hooks_.gate->AnsweredSince(t->sent_at))) {
      // The request's own time ran out: its retries of malformed answers,
      // or a wait while the provider answered others. Not an outage.
      hooks_.gate->Abandon(t->id);
      return t->last.WithContext("gave up at policy.request_deadline_s (" +
                                 Seconds(o_.request_deadline_s) + " s)");
    }
    if (failed.code() == Status::Code::kDeadlineExceeded) {
      // The provider did not answer in time: its state, never this
      // request's (a deadline that runs out while the provider is silent
      // pauses the run like any outage and charges nothing).
      t->last = Status::DeadlineExceeded(
          t->where + ": " + Redact(failed.message()) + " -- the limit was " +
          (cut ? "what policy.request_deadline_s (" + Seconds(o_.request_deadline_s) +
                     " s) left of this request"
               : "policy.timeout_s (" + Seconds(o_.timeout_s) + " s)") +
          ", the handshakes' policy.connect_timeout_s (" + Seconds(o_.connect_timeout_s) + " s)");
      *availability = true;
      return std::nullopt;
    }
    if (failed.code() == Status::Code::kCancelled) {  // abandoned: a stop signal
      hooks_.gate->Abandon(t->id);
      return Status::Cancelled(t->where + ": " + Redact(failed.message()));
    }
    // An answer too large to read is retried like a malformed one; it is
    // this request's failure (InvalidArgument), not a damaged file's.
    const bool malformed = failed.code() == Status::Code::kCorruption;
    t->own_failure = t->own_failure || malformed;
    t->last = Status::FromCode(malformed ? Status::Code::kInvalidArgument : failed.code(),
                               t->where + ": " + Redact(failed.message()));
    *availability = failed.IsTransient();
    if (!*availability) hooks_.gate->Open(t->sent_at);
    if (!*availability && !malformed) return t->last;
    return std::nullopt;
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
  Result<bool> Refused(const HttpResponse& r, const Tries& t, Status* last, double* delay) {
    const std::string& where = t.where;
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
      hooks_.gate->Open(t.sent_at);  // the provider answered: this request's own failure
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
