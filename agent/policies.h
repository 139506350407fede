// The harness's own policies (DESIGN.md section 5): the scripted ones that
// answer it without a model, random and the privileged oracle, and what
// the harness shows every policy (EpisodeView). The interface they answer
// is agent/policy.h's.
//
// Thread safety: one Policy per episode in flight.
#pragma once

#include <memory>
#include <vector>

#include "agent/tools.h"
#include "base/geometry.h"
#include "nav/query.h"
#include "render/renderer.h"
#include "store/dataset.h"

namespace agnav::agent {

class Policy;  // agent/policy.h

// What the harness exposes to privileged policies (the oracle) and to
// policies that need the episode's identity (random's seed).
struct EpisodeView {
  const store::Episode* episode = nullptr;
  const nav::NavQuery* query = nullptr;              // privileged: the navmesh
  const Pose* pose = nullptr;                        // privileged: the agent's pose now
  const render::Observation* observation = nullptr;  // what the views show now
  const render::Rig* rig = nullptr;
  int step = 0, turn = 0;
  const std::vector<Candidate>* candidates = nullptr;  // harness.action: candidates
};

// The paper's Random row: a random view and pixel in the lower half, stop with
// probability `stop_probability` per step. Seeded by (seed, episode id).
std::unique_ptr<Policy> NewRandomPolicy(uint64_t seed, double stop_probability);

// Privileged navmesh-path follower that still acts only through
// query_depth / move_to / stop on pixels (the simulator's end-to-end check).
struct OracleOptions {
  double stop_m = 1.5;           // call stop once the geodesic distance is below this
  double close_enough_m = 2.75;  // ... or below this when no move in view gets closer
  double lookahead_m = 3.5;      // candidate floor points up to this far away
  ToolConfig tools;              // the harness's: predicts where move_to leaves the agent
};
std::unique_ptr<Policy> NewOraclePolicy(const OracleOptions& options);

}  // namespace agnav::agent
