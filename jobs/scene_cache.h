// The scenes of a run's episodes in flight: each loaded once and shared
// read-only (sim/scene_session.h) by every episode that needs it, kept while
// they fit a memory budget and evicted least recently used when they do not.
// A scene in use is never evicted (the budget may be exceeded while it is);
// a scene that fails to load is remembered, so its episodes fail fast with
// the same error.
//
// Thread safety: Acquire may be called from any thread; a scene is loaded
// by one thread while others asking for it wait.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "base/status.h"
#include "sim/scene_session.h"
#include "store/dataset.h"

namespace agnav::jobs {

class SceneCache {
 public:
  // `dataset` must outlive the cache; only the cache reads from it while it lives.
  SceneCache(store::Dataset* dataset, size_t budget_bytes);

  Result<std::shared_ptr<const sim::SceneSession>> Acquire(const std::string& scene_id);

  struct Stats {
    int64_t loads = 0, hits = 0, evictions = 0, failures = 0;
    size_t resident_bytes = 0, peak_bytes = 0;
  };
  Stats stats() const;

 private:
  struct Entry {
    std::shared_ptr<const sim::SceneSession> session;
    bool loading = false;
    Status error;
    uint64_t last_use = 0;
  };
  void EvictLocked();

  store::Dataset* dataset_;
  size_t budget_;
  std::mutex load_mu_;  // held while loading: the dataset is one connection
  mutable std::mutex mu_;
  std::condition_variable loaded_;
  std::map<std::string, Entry> entries_;
  uint64_t clock_ = 0;
  Stats stats_;
};

}  // namespace agnav::jobs
