#include "bench/step_bench.h"

#include <filesystem>

#include "agent/harness.h"
#include "agent/policies.h"
#include "base/clock.h"
#include "ingest/ingest.h"
#include "store/response_cache.h"
#include "store/run_store.h"
#include "vlm/cached_policy.h"

namespace agnav::bench {
namespace {

// Times the policy it wraps (the oracle), so the cached policy around it
// is measured without it: the cache's own time is the outer time less this.
class TimedPolicy : public vlm::Policy {
 public:
  TimedPolicy(std::unique_ptr<vlm::Policy> inner, double* seconds)
      : inner_(std::move(inner)), seconds_(seconds) {}
  std::string name() const override { return inner_->name(); }
  Result<vlm::PolicyReply> Respond(const vlm::ChatRequest& request,
                                   const vlm::AskedAt& at) override {
    Stopwatch w;
    auto reply = inner_->Respond(request, at);
    *seconds_ += w.Seconds();
    return reply;
  }

 private:
  std::unique_ptr<vlm::Policy> inner_;
  double* seconds_;
};

}  // namespace

Result<Json> BenchStep(const BenchStepOptions& o) {
  RETURN_IF_ERROR(o.rig.Validate());
  std::error_code ec;
  std::filesystem::remove_all(o.work + "/step", ec);
  ingest::SynthOptions so;
  so.out_dir = o.work + "/step/synth";
  so.scenes = 1;
  so.seed = 7;
  so.episodes = o.episodes;
  so.apartment.target_tris = o.synth_tris;
  ASSIGN_OR_RETURN(auto synth, ingest::SynthAndIngest(so, o.work + "/step/dataset"));
  ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(o.work + "/step/dataset", false));
  ASSIGN_OR_RETURN(auto episodes, dataset->LoadEpisodes(so.split));
  ASSIGN_OR_RETURN(auto session,
                   sim::SceneSession::Open(dataset.get(), synth.written.scenes[0].scene_id));
  ASSIGN_OR_RETURN(auto query, session->NewQuery());
  render::RenderOptions ro;
  ro.threads = o.threads;
  render::Renderer renderer(session->render_scene(), ro);
  ASSIGN_OR_RETURN(auto runs, store::RunStore::Open(o.work + "/step/run.sqlite", true));
  std::vector<store::RunEpisode> manifest;
  for (const auto& e : episodes) manifest.push_back({e.episode_id, e.scene_id});
  RETURN_IF_ERROR(runs->Initialise(Json::object(), "bench", manifest));
  ASSIGN_OR_RETURN(std::shared_ptr<store::ResponseCache> cache,
                   store::ResponseCache::Open(o.work + "/step/cache.sqlite", true));
  agent::HarnessConfig hc;
  hc.sim.rig = o.rig;
  ASSIGN_OR_RETURN(hc.prompts, agent::PromptTemplates::Load(""));
  agent::StepTimings total;
  double cache_s = 0, oracle_total_s = 0;
  int steps = 0;
  for (const auto& ep : episodes) {
    RETURN_IF_ERROR(runs->BeginEpisode(ep.episode_id, Json::object()));
    agent::OracleOptions oo;
    oo.tools = hc.tools;
    // The read-write cache an openai run has (every call a miss: the
    // envelope, the lookup and the write of the entry with its images).
    vlm::OpenAiOptions bench_model;
    bench_model.model = "bench";
    double oracle_s = 0;
    auto policy =
        vlm::NewCachedPolicy(std::make_unique<TimedPolicy>(agent::NewOraclePolicy(oo), &oracle_s),
                             bench_model, cache, vlm::CacheMode::kReadWrite);
    ASSIGN_OR_RETURN(
        agent::EpisodeResult r,
        agent::RunEpisode(*session, *query, ep, hc, policy.get(), &renderer,
                          [&](const store::StepRecord& s) { return runs->CommitStep(s); }));
    steps += r.decision_steps;
    total.render_s += r.timings.render_s;
    total.views_s += r.timings.views_s;
    total.map_s += r.timings.map_s;
    total.tools_s += r.timings.tools_s;
    total.policy_s += r.timings.policy_s;
    total.sink_s += r.timings.sink_s;
    cache_s += r.timings.policy_s - oracle_s;
    oracle_total_s += oracle_s;
  }
  if (steps == 0) return Status::Internal("bench step: no decision step ran");
  auto ms = [&](double s) { return 1000 * s / steps; };
  const double harness = total.views_s + total.map_s + total.tools_s + cache_s + total.sink_s;
  return Json{{"benchmark", "step"},
              {"scene", synth.written.scenes[0].scene_id},
              {"triangles", session->render_scene().triangle_count()},
              {"views", o.rig.views},
              {"width", o.rig.camera.width},
              {"render_threads", renderer.threads()},
              {"episodes", episodes.size()},
              {"steps", steps},
              {"per_step_ms",
               {{"render", ms(total.render_s)},
                {"views", ms(total.views_s)},
                {"map", ms(total.map_s)},
                {"tools", ms(total.tools_s)},
                {"cache_lookup", ms(cache_s)},
                {"commit", ms(total.sink_s)},
                {"oracle_policy", ms(oracle_total_s)}}},
              {"harness_ms_per_step", ms(harness)},
              {"harness_over_render", harness / total.render_s}};
}

}  // namespace agnav::bench
