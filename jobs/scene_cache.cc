#include "jobs/scene_cache.h"

#include "base/log.h"

namespace agnav::jobs {

SceneCache::SceneCache(store::Dataset* dataset, size_t budget_bytes)
    : dataset_(dataset), budget_(budget_bytes) {}

SceneCache::Stats SceneCache::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stats_;
}

Result<std::shared_ptr<const sim::SceneSession>> SceneCache::Acquire(const std::string& id) {
  std::unique_lock<std::mutex> lock(mu_);
  // Looked up again after every wait: another thread's load may evict entries.
  while (entries_[id].loading) loaded_.wait(lock);
  {
    Entry& e = entries_[id];
    e.last_use = ++clock_;
    if (!e.error.ok()) return e.error;
    if (e.session) {
      ++stats_.hits;
      return e.session;
    }
    e.loading = true;  // this thread loads it; one load at a time (one dataset connection)
  }
  lock.unlock();
  Result<std::unique_ptr<sim::SceneSession>> opened = Status::Internal("unreachable");
  {
    std::lock_guard<std::mutex> one_load(load_mu_);
    opened = sim::SceneSession::Open(dataset_, id);
  }
  lock.lock();
  Entry& e = entries_[id];  // a loading entry is never evicted
  e.loading = false;
  loaded_.notify_all();
  if (!opened.ok()) {
    ++stats_.failures;
    e.error = opened.status();
    return e.error;
  }
  e.session = std::shared_ptr<const sim::SceneSession>(std::move(*opened));
  ++stats_.loads;
  stats_.resident_bytes += e.session->memory_bytes();
  stats_.peak_bytes = std::max(stats_.peak_bytes, stats_.resident_bytes);
  std::shared_ptr<const sim::SceneSession> out = e.session;
  EvictLocked();
  return out;
}

void SceneCache::EvictLocked() {
  while (stats_.resident_bytes > budget_) {
    // The least recently used scene no episode holds.
    auto victim = entries_.end();
    for (auto it = entries_.begin(); it != entries_.end(); ++it) {
      if (!it->second.session || it->second.session.use_count() > 1) continue;
      if (victim == entries_.end() || it->second.last_use < victim->second.last_use) victim = it;
    }
    if (victim == entries_.end()) return;  // all in use: over budget until one is released
    log::Debug("scene cache: evicting {} ({} MB)", victim->first,
               victim->second.session->memory_bytes() >> 20);
    stats_.resident_bytes -= victim->second.session->memory_bytes();
    ++stats_.evictions;
    entries_.erase(victim);
  }
}

}  // namespace agnav::jobs
