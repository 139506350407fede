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
#include <mutex>
#include <optional>
#include <string>

#include "base/status.h"

namespace agnav::agent {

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
  double last_ = -1;          // clock of the last refill (-1: not yet)
  double requests_ = 0;       // bucket levels
  double tokens_ = 0;
  double hold_until_ = 0;     // clock before which nothing is sent
};

// Until one answer has come back, a process sends one request at a time;
// once an answer that is not a refusal arrives, every policy may send. A
// refusal that dooms every request (Status::Refused, or quota) is latched:
// from then on no request is sent, and every caller gets that status.
class RequestGate {
 public:
  // OK: send. Otherwise the latched refusal, or Cancelled when `cancelled`
  // said so while waiting for the first answer.
  Status Enter(const std::function<bool()>& cancelled = nullptr);
  // The request of an Enter came back with something other than a
  // refusal (an answer, a per-request error, a timeout): open the gate.
  void Open();
  // It was refused for good: latch `refusal`.
  void Latch(const Status& refusal);
  // A request was entered but not sent (cancelled before sending).
  void Abandon();

 private:
  enum class State { kFirst, kProbing, kOpen, kLatched };
  std::mutex mu_;
  std::condition_variable cv_;
  State state_ = State::kFirst;
  Status refusal_;
};

// Parses a rate-limit reset duration as OpenAI sends it ("1s", "6m0s",
// "20ms", "1h2m3.5s", or plain seconds "2.5"); nullopt when unreadable.
std::optional<double> ParseResetDuration(const std::string& text);

}  // namespace agnav::agent
