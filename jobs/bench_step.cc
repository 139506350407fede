#include "jobs/bench_step.h"

#include <filesystem>

#include "agent/cached_policy.h"
#include "agent/harness.h"
#include "base/clock.h"
#include "ingest/ingest.h"
#include "store/response_cache.h"
#include "store/run_store.h"

namespace agnav::jobs {
namespace {

// Times the cache lookup a cached openai policy does per call (envelope with
// image hashes, read, and the write of a miss), then lets the oracle answer.
class CacheProbe : public agent::Policy {
 public:
  CacheProbe(std::unique_ptr<agent::Policy> inner, store::ResponseCache* cache)
      : inner_(std::move(inner)), cache_(cache) {
    options_.model = "bench";
  }
  std::string name() const override { return "oracle"; }
  Result<agent::PolicyReply> Respond(const agent::ChatRequest& request,
                                     const agent::EpisodeView& view) override {
    Stopwatch w;
    ASSIGN_OR_RETURN(agent::CacheEnvelope env,
                     agent::MakeCacheEnvelope(options_, request, 0, cache_));
    ASSIGN_OR_RETURN(auto hit, cache_->Get(env.key));
    cache_s += w.Seconds();
    ASSIGN_OR_RETURN(agent::PolicyReply reply, inner_->Respond(request, view));
    if (!hit) {
      Stopwatch put;
      store::CachedResponse e;
      e.key = env.key;
      e.envelope = env.json;
      e.response = reply.message.dump();
      RETURN_IF_ERROR(cache_->Put(e));
      cache_s += put.Seconds();
    }
    return reply;
  }
  double cache_s = 0;

 private:
  std::unique_ptr<agent::Policy> inner_;
  store::ResponseCache* cache_;
  agent::OpenAiOptions options_;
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
  ASSIGN_OR_RETURN(auto cache, store::ResponseCache::Open(o.work + "/step/cache.sqlite", true));
  agent::HarnessConfig hc;
  hc.rig = o.rig;
  ASSIGN_OR_RETURN(hc.prompts, agent::PromptTemplates::Load(""));
  agent::StepTimings total;
  double cache_s = 0;
  int steps = 0;
  for (const auto& ep : episodes) {
    RETURN_IF_ERROR(runs->BeginEpisode(ep.episode_id, Json::object()));
    agent::OracleOptions oo;
    oo.tools = hc.tools;
    CacheProbe policy(agent::NewOraclePolicy(oo), cache.get());
    ASSIGN_OR_RETURN(
        agent::EpisodeResult r,
        agent::RunEpisode(*session, *query, ep, hc, &policy, &renderer,
                          [&](const store::StepRecord& s) { return runs->CommitStep(s); }));
    steps += r.decision_steps;
    total.render_s += r.timings.render_s;
    total.safety_points_s += r.timings.safety_points_s;
    total.images_s += r.timings.images_s;
    total.map_s += r.timings.map_s;
    total.tools_s += r.timings.tools_s;
    total.policy_s += r.timings.policy_s;
    total.sink_s += r.timings.sink_s;
    cache_s += policy.cache_s;
  }
  if (steps == 0) return Status::Internal("bench step: no decision step ran");
  auto ms = [&](double s) { return 1000 * s / steps; };
  const double harness =
      total.safety_points_s + total.images_s + total.map_s + total.tools_s + cache_s + total.sink_s;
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
                {"safety_points", ms(total.safety_points_s)},
                {"images", ms(total.images_s)},
                {"map", ms(total.map_s)},
                {"tools", ms(total.tools_s)},
                {"cache_lookup", ms(cache_s)},
                {"commit", ms(total.sink_s)},
                {"oracle_policy", ms(total.policy_s - cache_s)}}},
              {"harness_ms_per_step", ms(harness)},
              {"harness_over_render", harness / total.render_s}};
}

}  // namespace agnav::jobs
