// Who answers the harness (DESIGN.md section 5). Every policy speaks the
// same OpenAI Chat Completions messages: it receives the conversation and
// the tool schemas and returns one assistant message, with `tool_calls`
// ({id, type: "function", function: {name, arguments: JSON text}}) and/or
// `content`. So tool statistics, caching and replay are the same for all.
//
// Thread safety: one Policy per episode in flight.
#pragma once

#include <memory>
#include <string>

#include "agent/policies.h"  // EpisodeView: what the harness shows a policy
#include "base/config.h"
#include "base/status.h"

namespace agnav::agent {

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

class Policy {
 public:
  virtual ~Policy() = default;
  virtual std::string name() const = 0;
  virtual Result<PolicyReply> Respond(const ChatRequest& request, const EpisodeView& view) = 0;
};

}  // namespace agnav::agent
