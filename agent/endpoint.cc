#include "agent/endpoint.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <thread>

namespace agnav::agent {
namespace {

double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void RealSleep(double s) {
  if (s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(s));
}

}  // namespace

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

Status RequestGate::Enter(const std::function<bool()>& cancelled) {
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    switch (state_) {
      case State::kLatched:
        return refusal_;
      case State::kOpen:
        return Status::Ok();
      case State::kFirst:
        state_ = State::kProbing;  // this caller sends the first request
        return Status::Ok();
      case State::kProbing:
        if (cancelled && cancelled()) {
          return Status::Cancelled("stopping (signal); the request was not sent");
        }
        cv_.wait_for(lock, std::chrono::milliseconds(200));
    }
  }
}

void RequestGate::Open() {
  std::lock_guard<std::mutex> lock(mu_);
  if (state_ != State::kLatched) state_ = State::kOpen;
  cv_.notify_all();
}

void RequestGate::Latch(const Status& refusal) {
  std::lock_guard<std::mutex> lock(mu_);
  if (state_ != State::kLatched) {
    state_ = State::kLatched;
    refusal_ = refusal;
  }
  cv_.notify_all();
}

void RequestGate::Abandon() {
  std::lock_guard<std::mutex> lock(mu_);
  if (state_ == State::kProbing) state_ = State::kFirst;
  cv_.notify_all();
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

}  // namespace agnav::agent
