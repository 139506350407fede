// The harness's own policies (DESIGN.md section 5): the scripted ones that
// answer it without a model, random and the privileged oracle, and what
// the harness shows them (EpisodeView). A model's policies are vlm/'s.
//
// Thread safety: one Policy per episode in flight.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "agent/tools.h"
#include "base/geometry.h"
#include "base/status.h"
#include "nav/query.h"
#include "render/renderer.h"
#include "store/dataset.h"
#include "vlm/policy.h"

namespace agnav::agent {

// What the harness exposes to privileged policies (the oracle) and to
// policies that need the episode's identity (random's seed), beside where
// it asks (vlm::AskedAt: the episode id, step and turn).
struct EpisodeView : vlm::AskedAt {
  const store::Episode* episode = nullptr;
  const nav::NavQuery* query = nullptr;              // privileged: the navmesh
  const Pose* pose = nullptr;                        // privileged: the agent's pose now
  const render::Observation* observation = nullptr;  // what the views show now
  const render::Rig* rig = nullptr;
  const std::vector<Candidate>* candidates = nullptr;  // harness.action: candidates
};

// A policy that reads the harness's EpisodeView. Asked with anything else
// (a plain vlm::AskedAt: not from the harness), it answers InvalidArgument.
class HarnessPolicy : public vlm::Policy {
 public:
  Result<vlm::PolicyReply> Respond(const vlm::ChatRequest& request, const vlm::AskedAt& at) final;

 protected:
  virtual Result<vlm::PolicyReply> RespondTo(const vlm::ChatRequest& request,
                                             const EpisodeView& view) = 0;
};

// The paper's Random row: a random view and pixel in the lower half, stop with
// probability `stop_probability` per step. Seeded by (seed, episode id).
std::unique_ptr<vlm::Policy> NewRandomPolicy(uint64_t seed, double stop_probability);

// Privileged navmesh-path follower that still acts only through
// query_depth / move_to / stop on pixels (the simulator's end-to-end check).
struct OracleOptions {
  double stop_m = 1.5;           // call stop once the geodesic distance is below this
  double close_enough_m = 2.75;  // ... or below this when no move in view gets closer
  double lookahead_m = 3.5;      // candidate floor points up to this far away
  ToolConfig tools;              // the harness's: predicts where move_to leaves the agent
};
std::unique_ptr<vlm::Policy> NewOraclePolicy(const OracleOptions& options);

}  // namespace agnav::agent
