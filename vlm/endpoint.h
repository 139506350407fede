// What every policy of one process shares about a provider endpoint: its
// rate limits, paced as providers enforce them, and a gate that lets the
// run's first request go alone, so a refusal that dooms every request
// (a bad key, a refused parameter) is paid for once.
//
// Thread safety: both classes are internally locked and shared by every
// policy of a process (jobs::Run makes one of each).
#pragma once

#include <condition_variable>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <set>
#include <string>

#include "base/status.h"

namespace agnav::vlm {

// std::this_thread::sleep_for(s): the default sleep of the limiter, the gate
// and the hooks (OpenAiHooks::sleep).
void RealSleep(double s);

// Requests- and tokens-per-minute limits as two token buckets, each
// refilled continuously at its rate and holding at most about one second's
// worth (at least one request, at least one request's tokens), so the
// minute's quota never leaves as one burst: providers quantise their
// limits ("60,000 requests/minute may be enforced as 1,000
// requests/second") and a burst draws the 429s the limit was set to avoid.
// A request larger than the token bucket waits for a full bucket and takes
// it into debt, so the long-run rate still holds.
class RateLimiter {
 public:
  using Sleep = std::function<void(double seconds)>;
  using Clock = std::function<double()>;  // seconds, monotonic
  // 0 = no limit. `sleep` and `clock` default to the real ones.
  RateLimiter(double requests_per_minute, double tokens_per_minute, Sleep sleep = nullptr,
              Clock clock = nullptr);

  // Blocks until a request of `tokens` fits both buckets and no hold-off is
  // in force, then takes it. False when `cancelled` said so while waiting
  // (it is asked at least every half second): nothing was taken.
  bool Acquire(double tokens, const std::function<bool()>& cancelled = nullptr);
  // A request estimated at `estimated` tokens used `used`: the difference
  // goes back into (or comes out of) the token bucket.
  void Settle(double estimated, double used);
  // The server asked to wait (a 429's retry-after or x-ratelimit-reset-*):
  // no request of this process is sent before `seconds` from now.
  void HoldOff(double seconds);

  double requests_per_minute() const { return rpm_; }
  double tokens_per_minute() const { return tpm_; }

 private:
  void Refill(double now);

  const double rpm_, tpm_;
  Sleep sleep_;
  Clock clock_;
  std::mutex mu_;
  double last_ = -1;     // clock of the last refill (-1: not yet)
  double requests_ = 0;  // bucket levels
  double tokens_ = 0;
  double hold_until_ = 0;  // clock before which nothing is sent
};

// How long a run waits out a provider's outage, and how it probes.
struct OutageOptions {
  double wait_s = 1800;          // policy.outage_wait_s: then the run stops (Unreachable)
  double probe_initial_s = 0.5;  // the first probe's delay, doubled per failed probe ...
  double probe_max_s = 8;        // ... up to this
  // policy.stall_s: when every request in flight has waited this long (or
  // twice the longest answer seen, if longer) and no answer came meanwhile,
  // the provider stalls: that is an outage too. 0 = never.
  double stall_s = 120;
  // policy.timeout_s: the stall limit until a first answer has shown how
  // long this model takes (a reasoning model may think for minutes).
  double attempt_timeout_s = 600;
};

// Requests in flight: how many, and how long the oldest has waited
// (RequestGate::InFlight).
struct InFlightState {
  int requests = 0;
  int waiting = 0;           // of them, those waiting at least the threshold asked
  double oldest_wait_s = 0;  // the oldest one's wait (0: none in flight)
};

// Availability failures in a row, across requests, that begin an outage.
inline constexpr int kOutageFailures = 3;

// Until one answer has come back, a process sends one request at a time;
// once an answer that is not a refusal arrives, every policy may send. A
// refusal that dooms every request (Status::Refused, or quota) is latched:
// from then on no request is sent, and every caller gets that status.
//
// An outage is the provider's state, not the episodes': after
// kOutageFailures availability failures in a row from more than one
// request (connection refused or reset, DNS, TLS, timeouts, 5xx, a 429
// without a quota code), or one request out of its retries, the gate holds
// every request. One probe at a
// time goes out, after a delay doubling from probe_initial_s to
// probe_max_s (with jitter); the first answer of any kind to a request
// sent after the outage began ends it (an answer to one sent before says
// nothing of the provider now), and everyone goes on where they were.
// Requests held past wait_s since the outage began get Status::Unreachable,
// and nothing is charged.
//
// A stall is an outage too: a provider that accepts requests and never
// answers. When every request in flight has waited the stall limit
// (OutageOptions::stall_s, or twice the longest answer seen; timeout_s
// until an answer has come) and no answer came meanwhile, the outage
// begins; during one, a request in flight past the limit (the stalled
// ones, a probe that gets nothing) is abandoned (Stalled), so the probes
// go on. Each probe abandoned so doubles the next one's limit (up to
// timeout_s), so a model slower than the limit still gets its answer in.
class RequestGate {
 public:
  using Sleep = std::function<void(double seconds)>;
  using Clock = std::function<double()>;  // seconds, monotonic
  // `sleep` and `clock` default to the real ones.
  explicit RequestGate(OutageOptions outage = {}, Sleep sleep = nullptr, Clock clock = nullptr);

  // OK: send. Otherwise the latched refusal, Unreachable (an outage past
  // wait_s), or Cancelled when `cancelled` said so while waiting (it is
  // asked at least every half second).
  // `request` tells the requests apart (the outage's probe is one of them).
  Status Enter(const std::function<bool()>& cancelled = nullptr, uint64_t request = 0);
  // The request of an Enter is sent now: it is in flight until Returned.
  // Returns the gate's clock, the request's sending time for Open.
  double Sending(uint64_t request);
  // It came back: `answered` when with an HTTP answer of any status (the
  // provider is there), not when it failed to connect, timed out or was
  // abandoned.
  void Returned(uint64_t request, bool answered);
  // Polled while `request` is in flight: true when it should be abandoned
  // as stalled (see above). May begin an outage.
  bool Stalled(uint64_t request);
  // Whether any request got an HTTP answer at or after `since` (the gate's
  // clock): the provider is there.
  bool AnsweredSince(double since) const;
  // The request of an Enter, sent at `sent_at` (Sending), came back with
  // something other than a refusal or an availability failure (an answer,
  // a per-request error): open the gate, and end an outage that began
  // before it was sent.
  void Open(double sent_at);
  // It failed for the provider's availability. True when an outage is on
  // (the caller goes back to Enter, which holds it, and charges nothing to
  // its own retries); false: the caller retries on its own backoff.
  // `request` tells the requests apart (one request's own retries alone do
  // not make an outage); `exhausted`: it is out of its retries, so the
  // outage begins now.
  bool Unavailable(uint64_t request, bool exhausted);
  // It was refused for good: latch `refusal`.
  void Latch(const Status& refusal);
  // A request was entered but not sent (cancelled before sending), or came
  // back with no evidence either way.
  void Abandon(uint64_t request = 0);
  // Blocks while an outage is on (no new episode starts), without probing:
  // OK when it ends (or none is on), Unreachable past wait_s, Cancelled.
  Status HoldWhileOutage(const std::function<bool()>& cancelled = nullptr);

  struct OutageState {
    bool on = false;
    std::string since_utc;  // when it began ("2026-12-18T18:40:00Z")
    int probes = 0;         // probes sent since
  };
  OutageState outage() const;
  // The requests in flight, counting as `waiting` those in flight for at
  // least `threshold_s`.
  InFlightState InFlight(double threshold_s) const;

 private:
  Status UnreachableLocked() const;  // REQUIRES: mu_ held, an outage on
  // REQUIRES: mu_ held, no outage on. `why` is logged.
  void BeginOutageLocked(const std::string& why);
  double StallLimitLocked() const;  // REQUIRES: mu_ held

  enum class State { kFirst, kProbing, kOpen, kLatched };
  const OutageOptions outage_options_;
  Sleep sleep_;
  Clock clock_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  State state_ = State::kFirst;
  Status refusal_;
  int failures_in_a_row_ = 0;
  std::set<uint64_t> failing_;  // the requests of the streak
  bool outage_ = false, probe_out_ = false;
  uint64_t probe_request_ = 0;  // the probe's request, when probe_out_
  double outage_since_ = 0;     // clock_
  std::string outage_since_utc_;
  int probes_ = 0;
  std::map<uint64_t, double> in_flight_;  // request -> its sending time (clock_)
  double last_answer_ = -1e300;           // clock_ of the last HTTP answer
  bool answered_ = false;                 // any HTTP answer yet
  double longest_answer_s_ = 0;           // the longest wait for one
  int stalled_probes_ = 0;                // probes of this outage abandoned as stalled
};

// Parses a rate-limit reset duration as OpenAI sends it ("1s", "6m0s",
// "20ms", "1h2m3.5s", or plain seconds "2.5"); nullopt when unreadable.
std::optional<double> ParseResetDuration(const std::string& text);

}  // namespace agnav::vlm
