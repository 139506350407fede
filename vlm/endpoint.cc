#include "vlm/endpoint.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "base/clock.h"
#include "base/log.h"

namespace agnav::vlm {
namespace {

double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

void RealSleep(double s) {
  if (s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(s));
}

RateLimiter::RateLimiter(double rpm, double tpm, Sleep sleep, Clock clock)
    : rpm_(rpm),
      tpm_(tpm),
      sleep_(sleep ? std::move(sleep) : Sleep(RealSleep)),
      clock_(clock ? std::move(clock) : Clock(SteadySeconds)) {}

void RateLimiter::Refill(double now) {
  const double request_cap = std::max(1.0, rpm_ / 60);
  const double token_cap = std::max(1.0, tpm_ / 60);
  if (last_ < 0) {  // start full: one second's worth
    requests_ = request_cap;
    tokens_ = token_cap;
  } else {
    const double dt = std::max(0.0, now - last_);
    requests_ = std::min(request_cap, requests_ + dt * rpm_ / 60);
    tokens_ = std::min(token_cap, tokens_ + dt * tpm_ / 60);
  }
  last_ = now;
}

bool RateLimiter::Acquire(double tokens, const std::function<bool()>& cancelled) {
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    const double now = clock_();
    Refill(now);
    double wait = std::max(0.0, hold_until_ - now);
    if (rpm_ > 0 && requests_ < 1) wait = std::max(wait, (1 - requests_) * 60 / rpm_);
    if (tpm_ > 0) {
      const double need = std::min(tokens, std::max(1.0, tpm_ / 60));
      if (tokens_ < need) wait = std::max(wait, (need - tokens_) * 60 / tpm_);
    }
    if (wait <= 0) {
      if (rpm_ > 0) requests_ -= 1;
      if (tpm_ > 0) tokens_ -= tokens;
      return true;
    }
    if (cancelled && cancelled()) return false;
    lock.unlock();
    sleep_(std::min(wait, 0.5));
    lock.lock();
  }
}

void RateLimiter::Settle(double estimated, double used) {
  if (tpm_ <= 0) return;
  std::lock_guard<std::mutex> lock(mu_);
  tokens_ = std::min(std::max(1.0, tpm_ / 60), tokens_ + (estimated - used));
}

void RateLimiter::HoldOff(double seconds) {
  if (!(seconds > 0)) return;
  std::lock_guard<std::mutex> lock(mu_);
  hold_until_ = std::max(hold_until_, clock_() + seconds);
}

RequestGate::RequestGate(OutageOptions outage, Sleep sleep, Clock clock)
    : outage_options_(outage),
      sleep_(sleep ? std::move(sleep) : Sleep(RealSleep)),
      clock_(clock ? std::move(clock) : Clock(SteadySeconds)) {}

Status RequestGate::UnreachableLocked() const {
  char wait[32];
  std::snprintf(wait, sizeof(wait), "%g", outage_options_.wait_s);
  return Status::Unreachable("the provider has been unavailable since " + outage_since_utc_ + " (" +
                             std::to_string(probes_) +
                             " probes), longer than policy.outage_wait_s (" + wait +
                             " s): rerun to resume (nothing was marked failed)");
}

Status RequestGate::Enter(const std::function<bool()>& cancelled, uint64_t request) {
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    if (state_ == State::kLatched) return refusal_;
    if (outage_) {
      if (clock_() - outage_since_ >= outage_options_.wait_s) return UnreachableLocked();
      if (cancelled && cancelled()) {
        return Status::Cancelled("stopping (signal); the request was not sent");
      }
      if (probe_out_) {
        cv_.wait_for(lock, std::chrono::milliseconds(50));
        continue;
      }
      // This caller is the probe: it waits the probe's delay, then sends.
      probe_out_ = true;
      probe_request_ = request;
      thread_local std::mt19937_64 rng(std::random_device{}());
      const double jitter = std::uniform_real_distribution<double>(0.75, 1.0)(rng);
      double delay =
          std::min(outage_options_.probe_max_s,
                   outage_options_.probe_initial_s * std::pow(2.0, std::min(probes_, 30))) *
          jitter;
      lock.unlock();
      bool stop = false;
      while (delay > 0 && !stop) {
        const double slice = std::min(delay, 0.5);
        sleep_(slice);
        delay -= slice;
        stop = cancelled && cancelled();
      }
      lock.lock();
      if (stop) {
        probe_out_ = false;
        cv_.notify_all();
        return Status::Cancelled("stopping (signal); the request was not sent");
      }
      if (state_ == State::kLatched) return refusal_;
      if (!outage_) {
        probe_out_ = false;
        continue;  // another request's answer ended it meanwhile
      }
      if (clock_() - outage_since_ >= outage_options_.wait_s) {
        probe_out_ = false;
        cv_.notify_all();
        return UnreachableLocked();
      }
      ++probes_;
      return Status::Ok();
    }
    switch (state_) {
      case State::kOpen:
        return Status::Ok();
      case State::kFirst:
        state_ = State::kProbing;  // this caller sends the first request
        return Status::Ok();
      default:  // kProbing
        if (cancelled && cancelled()) {
          return Status::Cancelled("stopping (signal); the request was not sent");
        }
        cv_.wait_for(lock, std::chrono::milliseconds(200));
    }
  }
}

double RequestGate::Sending(uint64_t request) {
  std::lock_guard<std::mutex> lock(mu_);
  const double now = clock_();
  in_flight_[request] = now;
  return now;
}

void RequestGate::Returned(uint64_t request, bool answered) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = in_flight_.find(request);
  if (it == in_flight_.end()) return;
  if (answered) {
    answered_ = true;
    last_answer_ = clock_();
    longest_answer_s_ = std::max(longest_answer_s_, last_answer_ - it->second);
  }
  in_flight_.erase(it);
}

double RequestGate::StallLimitLocked() const {
  if (!answered_) return std::max(outage_options_.stall_s, outage_options_.attempt_timeout_s);
  return std::max(outage_options_.stall_s, 2 * longest_answer_s_);
}

bool RequestGate::AnsweredSince(double since) const {
  std::lock_guard<std::mutex> lock(mu_);
  return answered_ && last_answer_ >= since;
}

bool RequestGate::Stalled(uint64_t request) {
  std::lock_guard<std::mutex> lock(mu_);
  if (outage_options_.stall_s <= 0 || state_ == State::kLatched) return false;
  auto it = in_flight_.find(request);
  if (it == in_flight_.end()) return false;
  const double now = clock_(), limit = StallLimitLocked();
  if (!outage_) {
    double youngest = it->second;
    for (const auto& [id, sent] : in_flight_) youngest = std::max(youngest, sent);
    if (now - youngest < limit || now - last_answer_ < limit) return false;
    char why[160];
    std::snprintf(why, sizeof(why),
                  "no answer to any of the %zu requests in flight for %.0f s (policy.stall_s)",
                  in_flight_.size(), now - youngest);
    BeginOutageLocked(why);
    cv_.notify_all();
  }
  if (probe_out_ && probe_request_ == request) {
    const double probe_limit = std::min(std::max(limit, outage_options_.attempt_timeout_s),
                                        limit * std::pow(2.0, std::min(stalled_probes_, 20)));
    if (now - it->second < probe_limit) return false;
    ++stalled_probes_;
    return true;
  }
  return now - it->second >= limit;
}

void RequestGate::Open(double sent_at) {
  std::lock_guard<std::mutex> lock(mu_);
  failures_in_a_row_ = 0;
  failing_.clear();
  if (outage_ && sent_at >= outage_since_) {
    log::Warn("the provider answered again ({} probes since {}); the run goes on", probes_,
              outage_since_utc_);
    outage_ = false;
    probe_out_ = false;
  }
  if (state_ != State::kLatched) state_ = State::kOpen;
  cv_.notify_all();
}

bool RequestGate::Unavailable(uint64_t request, bool exhausted) {
  std::lock_guard<std::mutex> lock(mu_);
  if (state_ == State::kProbing) state_ = State::kOpen;  // not a refusal: others may send
  cv_.notify_all();
  if (outage_) {
    // The probe failed: the next one may go. (A request sent before the
    // outage began, failing now, is not the probe: one probe at a time.)
    if (probe_out_ && probe_request_ == request) probe_out_ = false;
    return true;
  }
  ++failures_in_a_row_;
  failing_.insert(request);
  const bool streak = failures_in_a_row_ >= kOutageFailures && failing_.size() > 1;
  if (!streak && !exhausted) return false;
  BeginOutageLocked(std::to_string(failures_in_a_row_) + " failures in a row");
  return true;
}

void RequestGate::BeginOutageLocked(const std::string& why) {
  outage_ = true;
  probe_out_ = false;
  failing_.clear();
  outage_since_ = clock_();
  outage_since_utc_ = UtcNowIso8601();
  probes_ = 0;
  stalled_probes_ = 0;
  log::Warn(
      "the provider is unavailable ({}): every request waits, one probe at a time, for up to "
      "{:g} s (policy.outage_wait_s); nothing is charged to an episode",
      why, outage_options_.wait_s);
}

void RequestGate::Latch(const Status& refusal) {
  std::lock_guard<std::mutex> lock(mu_);
  if (state_ != State::kLatched) {
    state_ = State::kLatched;
    refusal_ = refusal;
  }
  cv_.notify_all();
}

void RequestGate::Abandon(uint64_t request) {
  std::lock_guard<std::mutex> lock(mu_);
  if (state_ == State::kProbing) state_ = State::kFirst;
  if (outage_ && probe_request_ == request) probe_out_ = false;
  cv_.notify_all();
}

Status RequestGate::HoldWhileOutage(const std::function<bool()>& cancelled) {
  std::unique_lock<std::mutex> lock(mu_);
  while (outage_ && state_ != State::kLatched) {
    if (clock_() - outage_since_ >= outage_options_.wait_s) return UnreachableLocked();
    if (cancelled && cancelled()) return Status::Cancelled("stopping (signal)");
    cv_.wait_for(lock, std::chrono::milliseconds(100));
  }
  return Status::Ok();
}

RequestGate::OutageState RequestGate::outage() const {
  std::lock_guard<std::mutex> lock(mu_);
  return OutageState{outage_, outage_since_utc_, probes_};
}

InFlightState RequestGate::InFlight(double threshold_s) const {
  std::lock_guard<std::mutex> lock(mu_);
  InFlightState s;
  const double now = clock_();
  for (const auto& [id, sent] : in_flight_) {
    ++s.requests;
    s.waiting += now - sent >= threshold_s;
    s.oldest_wait_s = std::max(s.oldest_wait_s, now - sent);
  }
  return s;
}

std::optional<double> ParseResetDuration(const std::string& text) {
  if (text.empty()) return std::nullopt;
  double total = 0;
  const char* p = text.c_str();
  bool any = false;
  while (*p != '\0') {
    char* end = nullptr;
    const double v = std::strtod(p, &end);
    if (end == p || !(v >= 0)) return std::nullopt;
    p = end;
    double unit = 1;
    if (p[0] == 'm' && p[1] == 's') {
      unit = 1e-3;
      p += 2;
    } else if (*p == 'h') {
      unit = 3600;
      ++p;
    } else if (*p == 'm') {
      unit = 60;
      ++p;
    } else if (*p == 's') {
      ++p;
    } else if (*p != '\0') {
      return std::nullopt;
    }
    total += v * unit;
    any = true;
  }
  if (!any) return std::nullopt;
  return total;
}

}  // namespace agnav::vlm
