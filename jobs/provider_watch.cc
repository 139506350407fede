#include "jobs/provider_watch.h"

#include <chrono>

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
  if (thread_.joinable()) thread_.join();
}

void ProviderWatch::Loop() {
  vlm::RequestGate::OutageState shown;
  std::unique_lock<std::mutex> lock(mu_);
  while (!done_) {
    lock.unlock();
    const vlm::RequestGate::OutageState now = gate_->outage();
    if (now.on != shown.on || now.probes != shown.probes) {
      const std::string text = now.on ? "waiting for the provider since " + now.since_utc + " (" +
                                            std::to_string(now.probes) + " probes)"
                                      : "";
      Status s = store_->SetRunInfo(
          "provider_outage",
          now.on ? Json{{"since", now.since_utc}, {"probes", now.probes}}.dump() : "");
      if (!s.ok()) log::Warn("{}: {}", store_->path(), s.message());
      show_(text);
      shown = now;
    }
    lock.lock();
    cv_.wait_for(lock, std::chrono::milliseconds(250));
  }
}

}  // namespace agnav::jobs
