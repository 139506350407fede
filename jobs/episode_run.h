// One episode of `agnav run`, from its stored record to its end: the
// harness over it (agent/harness.h) with each decision step committed to
// the run store as it ends, then the finished record, scored
// (report/metrics.h) or failed with its reason, written back. What the
// run's episodes share comes in an EpisodeContext; which episodes run, and
// how many at once, is the run's (jobs/run.cc).
//
// Thread safety: RunEpisodeToEnd plays one episode on the calling thread;
// any number may run at once over one context.
#pragma once

#include <functional>
#include <memory>

#include "base/status.h"
#include "base/thread_pool.h"
#include "jobs/run.h"
#include "jobs/scene_cache.h"
#include "store/dataset.h"
#include "store/run_store.h"
#include "vlm/policy.h"

namespace agnav::jobs {

struct EpisodeContext {
  const RunConfig* config = nullptr;
  SceneCache* scenes = nullptr;       // shared by the run's episodes
  ThreadPool* render_pool = nullptr;  // shared by their renderers
  store::RunStore* store = nullptr;   // steps and records go here
  // A fresh policy for an episode.
  std::function<Result<std::unique_ptr<vlm::Policy>>()> make_policy;
  // After each step is committed (the run's counts and progress line).
  std::function<void(const store::StepRecord&)> on_step;
  // True once the run is stopping: the episode ends after its step in flight.
  std::function<bool()> should_stop;
};

// Plays `episode`, whose stored record is *record (updated), to its end:
// true when it ended, done or failed (out of this attempt: a bug caught as
// an internal error, a scene that will not load, the provider refusing
// this request), and *record went back to the store; false when a stop
// left it running (the next start restarts it, replayed from the cache).
// An error stops the run and charges the episode nothing: the run store
// failing, the quota, a refusal of every request, an outage past
// policy.outage_wait_s, a damaged file (the cache, the dataset).
Result<bool> RunEpisodeToEnd(const EpisodeContext& context, const store::Episode& episode,
                             store::RunEpisode* record);

}  // namespace agnav::jobs
