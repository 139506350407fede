#include "agent/policy_factory.h"

#include "agent/policies.h"
#include "vlm/batch.h"

namespace agnav::agent {

Json PolicyConfig::ToJson() const {
  const char* name = NameOf<PolicyType>(kPolicyTypes, type);
  if (type == PolicyType::kOpenAi) {
    Json j = openai.ToJson();
    j["type"] = name;
    return j;
  }
  if (type == PolicyType::kRandom)
    return Json{{"type", name}, {"seed", seed}, {"stop_probability", stop_probability}};
  return Json{{"type", name}, {"oracle_stop_m", oracle_stop_m}};
}

Result<PolicyConfig> PolicyConfig::FromConfig(ConfigReader* r) {
  PolicyConfig p;
  RETURN_IF_ERROR(r->GetEnum<PolicyType>("type", kPolicyTypes, &p.type));
  switch (p.type) {
    case PolicyType::kRandom: {
      int64_t seed = 0;
      RETURN_IF_ERROR(r->Get("seed", &seed));
      p.seed = static_cast<uint64_t>(seed);
      RETURN_IF_ERROR(r->Get("stop_probability", &p.stop_probability));
      break;
    }
    case PolicyType::kOracle:
      RETURN_IF_ERROR(r->Get("oracle_stop_m", &p.oracle_stop_m));
      break;
    case PolicyType::kOpenAi:
      ASSIGN_OR_RETURN(p.openai, vlm::OpenAiOptions::FromConfig(r));
      break;
  }
  return p;
}

Result<std::unique_ptr<vlm::Policy>> PolicyConfig::Make(const ToolConfig& tools,
                                                        const vlm::OpenAiHooks& hooks,
                                                        std::shared_ptr<store::ResponseCache> cache,
                                                        vlm::CacheMode mode) const {
  if (type == PolicyType::kRandom) return NewRandomPolicy(seed, stop_probability);
  if (type == PolicyType::kOpenAi) {
    std::unique_ptr<vlm::Policy> inner;
    if (mode != vlm::CacheMode::kReplay && openai.mode == vlm::PolicyMode::kBatch) {
      if (!hooks.batch) {
        return Status::InvalidArgument(
            "policy.mode: batch runs under `agnav run` (its rounds are the run's)");
      }
      inner = vlm::NewBatchPolicy(openai, hooks.batch);
    } else if (mode != vlm::CacheMode::kReplay) {
      ASSIGN_OR_RETURN(inner, vlm::NewOpenAiPolicy(openai, hooks));
    }
    if (mode == vlm::CacheMode::kOff) return inner;
    return vlm::NewCachedPolicy(std::move(inner), openai, std::move(cache), mode);
  }
  OracleOptions o;
  o.stop_m = oracle_stop_m;
  o.tools = tools;
  return NewOraclePolicy(o);
}

}  // namespace agnav::agent
