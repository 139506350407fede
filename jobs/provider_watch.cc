#include "jobs/provider_watch.h"

#include <chrono>
#include <cstdio>

#include "base/clock.h"
#include "base/log.h"

namespace agnav::jobs {

ProviderWatch::ProviderWatch(std::shared_ptr<vlm::RequestGate> gate, store::RunStore* store,
                             Show show)
    : gate_(std::move(gate)), store_(store), show_(std::move(show)) {
  if (gate_) thread_ = std::thread([this] { Loop(); });
}

ProviderWatch::~ProviderWatch() { Stop(); }

void ProviderWatch::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    done_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) {
    thread_.join();
    Poll();  // the last word: an outage that stopped the run (exit 7) is kept
  }
}

void ProviderWatch::Poll() {
  const vlm::RequestGate::OutageState now = gate_->outage();
  // In whole seconds, so the store is written at most once a second.
  const std::string waiting = DescribeWaiting(gate_->InFlight(kShowWaitingAfterS));
  if (now.on == shown_.on && now.probes == shown_.probes && now.since_utc == shown_.since_utc &&
      waiting == shown_waiting_) {
    return;
  }
  ProviderView view;
  if (now.on) {
    view.paused = "paused: provider unavailable since " + now.since_utc + " (" +
                  std::to_string(now.probes) + " probes)";
  }
  view.waiting = waiting;
  Status s = store_->SetRunInfo(
      "provider_outage",
      now.on ? Json{{"since", now.since_utc}, {"probes", now.probes}}.dump() : "");
  if (s.ok()) s = store_->SetRunInfo("requests_waiting", waiting);
  if (!s.ok()) log::Warn("{}: {}", store_->path(), s.message());
  show_(view);
  shown_ = now;
  shown_waiting_ = waiting;
}

void ProviderWatch::Loop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!done_) {
    lock.unlock();
    Poll();
    lock.lock();
    cv_.wait_for(lock, std::chrono::milliseconds(250));
  }
}

std::string DescribeWaiting(const vlm::InFlightState& state) {
  if (state.waiting == 0) return "";
  const long s = long(state.oldest_wait_s);
  char wait[32];
  if (s >= 3600) {
    std::snprintf(wait, sizeof(wait), "%ld:%02ld:%02ld", s / 3600, s / 60 % 60, s % 60);
  } else {
    std::snprintf(wait, sizeof(wait), "%ld:%02ld", s / 60, s % 60);
  }
  const auto since = std::chrono::system_clock::now() - std::chrono::seconds(s);
  return std::to_string(state.waiting) + (state.waiting == 1 ? " request" : " requests") +
         " waiting " + wait + ", oldest since " + UtcIso8601(since);
}

}  // namespace agnav::jobs
