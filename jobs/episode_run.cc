#include "jobs/episode_run.h"

#include <exception>
#include <string>
#include <vector>

#include "agent/harness.h"
#include "base/log.h"
#include "base/redact.h"
#include "base/utf8.h"
#include "nav/query.h"
#include "report/metrics.h"
#include "report/rescore.h"
#include "sim/episode_facts.h"

namespace agnav::jobs {
namespace {

// The harness over one episode, each step committed as it ends.
// *nav_limit_hits: the geodesic queries whose search ran past its budget
// (nav/query.h).
Result<agent::EpisodeResult> PlayEpisode(const EpisodeContext& x, const store::Episode& ep,
                                         store::RunEpisode* rec,
                                         std::vector<store::StepRecord>* steps, Status* store_error,
                                         int64_t* nav_limit_hits) {
  const RunConfig& c = *x.config;
  auto stored = [store_error](Status s) {
    if (!s.ok()) *store_error = s;
    return s;
  };
  ASSIGN_OR_RETURN(std::shared_ptr<const sim::SceneSession> session,
                   x.scenes->Acquire(ep.scene_id));
  ASSIGN_OR_RETURN(std::unique_ptr<nav::NavQuery> query, session->NewQuery(c.nav));
  render::Renderer renderer(session->render_scene(), c.render, x.render_pool);
  // What re-scoring needs: the snapped start, d0 and the reference path.
  nav::Snap start = query->SnapPoint(ep.start_position);
  rec->info.update(sim::EpisodeFacts(ep, *query, start.found ? start.point : ep.start_position));
  RETURN_IF_ERROR(stored(x.store->BeginEpisode(ep.episode_id, rec->info)));
  ASSIGN_OR_RETURN(std::unique_ptr<vlm::Policy> policy, x.make_policy());
  Result<agent::EpisodeResult> result = agent::RunEpisode(
      *session, *query, ep, c.harness, policy.get(), &renderer,
      [&](const store::StepRecord& s) -> Status {
        RETURN_IF_ERROR(stored(x.store->CommitStep(s)));
        steps->push_back(s);
        x.on_step(s);
        if (x.should_stop())
          return Status::Cancelled("stopped after step " + std::to_string(s.step));
        return Status::Ok();
      });
  *nav_limit_hits = query->limit_hits();
  return result;
}

// The record of an episode that ran to its end, scored.
void Score(const RunConfig& c, const agent::EpisodeResult& result,
           const std::vector<store::StepRecord>& steps, int64_t nav_limit_hits,
           store::RunEpisode* rec) {
  report::Trajectory t = report::TrajectoryOf(rec->info, steps, result.called_stop, result.actions);
  rec->status = store::kEpisodeDone;
  rec->end_reason = result.end_reason;
  rec->metrics = report::Score(t, c.score).ToJson();
  // The trajectory's own facts, so re-scoring under another protocol needs nothing else.
  rec->metrics["actions"] = result.actions;
  rec->metrics["called_stop"] = result.called_stop;
  rec->metrics["decision_steps"] = result.decision_steps;
  rec->metrics["counters"] = result.counters;
  // Queries habitat-sim would have answered "no path" for its search
  // budget (agnav status and the report's notes count them).
  if (nav_limit_hits > 0) rec->metrics["nav_limit_hits"] = nav_limit_hits;
}

}  // namespace

Result<bool> RunEpisodeToEnd(const EpisodeContext& x, const store::Episode& ep,
                             store::RunEpisode* rec) {
  std::vector<store::StepRecord> steps;
  Status store_error;  // the run store failing stops the run (the disk is full, say)
  // A bug must not take the process down (the episode would then fail the
  // same way on every resume, never reaching max_attempts).
  Result<agent::EpisodeResult> result = Status::Internal("not run");
  int64_t nav_limit_hits = 0;
  try {
    result = PlayEpisode(x, ep, rec, &steps, &store_error, &nav_limit_hits);
  } catch (const std::exception& e) {
    result = Status::Internal(std::string("internal error: ") + e.what());
  } catch (...) {
    result = Status::Internal("internal error: an unknown exception");
  }
  if (!result.ok()) {
    const Status& st = result.status();
    if (st.code() == Status::Code::kCancelled && x.should_stop()) {
      return false;  // left running: it restarts, replayed from the cache
    }
    if (!store_error.ok() || st.code() == Status::Code::kResourceExhausted ||
        st.code() == Status::Code::kRefused || st.code() == Status::Code::kDataLoss ||
        st.code() == Status::Code::kUnreachable || st.code() == Status::Code::kOverBudget) {
      // The store, the quota, a refusal of every request, an outage past
      // policy.outage_wait_s, the spending limit or a damaged file (the
      // cache, the dataset): stop now; the episode is not charged and
      // restarts on the next start.
      return st;
    }
    rec->status = store::kEpisodeFailed;
    rec->end_reason = "error";
    rec->error = ValidUtf8(Redact(st.message()));
    rec->metrics = nullptr;
    ++rec->failures;  // as FinishEpisode counts it
    log::Error("episode {}: {}", ep.episode_id, rec->error);
  } else {
    Score(*x.config, *result, steps, nav_limit_hits, rec);
  }
  rec->episode_id = ep.episode_id;
  RETURN_IF_ERROR(x.store->FinishEpisode(*rec));
  return true;
}

}  // namespace agnav::jobs
