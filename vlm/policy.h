// Who answers the harness (DESIGN.md section 5). Every policy speaks the
// same OpenAI Chat Completions messages: it receives the conversation and
// the tool schemas and returns one assistant message, with `tool_calls`
// ({id, type: "function", function: {name, arguments: JSON text}}) and/or
// `content`. So tool statistics, caching and replay are the same for all.
//
// The opening header of vlm/, the boundary to the vision-language model
// (vlm/CMakeLists.txt says what it owns): nothing in vlm/ includes agent/
// or any module above it.
//
// Thread safety: one Policy per episode in flight.
#pragma once

#include <cstdint>
#include <string>

#include "base/config.h"
#include "base/status.h"

namespace agnav::vlm {

struct ChatRequest {
  Json messages = Json::array();
  Json tools = Json::array();
};

struct PolicyReply {
  Json message;                 // {"role": "assistant", "content": ..., "tool_calls": [...]}
  Json usage = Json::object();  // prompt_tokens, completion_tokens (HTTP policies)
  double latency_s = 0;
  int attempts = 1;
  bool cached = false;
  std::string cache_key;
};

// Where in a run a policy is asked: what its messages name (an error, a
// replay miss) and what seeds a random choice. The harness passes a
// subclass that adds what its own policies may see (agent/policies.h
// EpisodeView: the navmesh, the pose, the views); a policy that wraps
// another (the cache) passes it on as it came.
struct AskedAt {
  virtual ~AskedAt() = default;
  int64_t episode_id = 0;
  int step = 0;  // the decision step
  int turn = 0;  // the policy turn within it
  // "episode 7 step 2 turn 0".
  std::string Describe() const {
    return "episode " + std::to_string(episode_id) + " step " + std::to_string(step) + " turn " +
           std::to_string(turn);
  }
};

class Policy {
 public:
  virtual ~Policy() = default;
  virtual std::string name() const = 0;
  virtual Result<PolicyReply> Respond(const ChatRequest& request, const AskedAt& at) = 0;
};

}  // namespace agnav::vlm
