// The `policy:` section and the factory that makes an episode's policy
// from it: the oracle, the random baseline, or an OpenAI-compatible model
// behind the response cache.
//
// Thread safety: values; Make may be called from any thread.
#pragma once

#include <memory>

#include "agent/tools.h"
#include "base/config.h"
#include "base/status.h"
#include "vlm/cached_policy.h"
#include "vlm/openai_policy.h"
#include "vlm/policy.h"

namespace agnav::agent {

enum class PolicyType { kOracle, kRandom, kOpenAi };
inline constexpr EnumName<PolicyType> kPolicyTypes[] = {{PolicyType::kOracle, "oracle"},
                                                        {PolicyType::kRandom, "random"},
                                                        {PolicyType::kOpenAi, "openai"}};

// The `policy:` section. Its identity (ToJson) is the type's keys; an openai
// policy's transport is not in it (OpenAiOptions).
struct PolicyConfig {
  PolicyType type = PolicyType::kOracle;
  uint64_t seed = 0;              // random
  double stop_probability = 0.1;  // random: per decision step
  double oracle_stop_m = 1.5;     // oracle
  vlm::OpenAiOptions openai;      // openai: the other keys of `policy`

  Json ToJson() const;  // the keys of `type` only
  static Result<PolicyConfig> FromConfig(ConfigReader* reader);
  // A fresh policy for one episode. openai policies share hooks.limiter and,
  // unless `mode` is off, go through `cache` (replay needs no API key); in
  // policy.mode batch they ask hooks.batch (vlm/batch.h).
  Result<std::unique_ptr<vlm::Policy>> Make(const ToolConfig& tools, const vlm::OpenAiHooks& hooks,
                                            std::shared_ptr<store::ResponseCache> cache,
                                            vlm::CacheMode mode) const;
};

}  // namespace agnav::agent
