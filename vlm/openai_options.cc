// The openai policy's options: their checks, their two halves (the
// identity and the transport, vlm/openai_policy.h) and the `policy:` keys.
#include "vlm/openai_policy.h"

#include <algorithm>
#include <cstdio>
#include <iterator>

#include "base/redact.h"

namespace agnav::vlm {

std::string FormatUsd(double usd) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), usd > 0 && usd < 0.995 ? "$%.4f" : "$%.2f", usd);
  return buf;
}

double PriceTable::Cost(int64_t prompt, int64_t cached, int64_t completion) const {
  return (double(prompt - cached) * input_per_mtok + double(cached) * cached_input_per_mtok +
          double(completion) * output_per_mtok) /
         1e6;
}

namespace {

constexpr const char* kEfforts[] = {"none", "minimal", "low", "medium", "high", "xhigh"};

const char* LimitsPerName(LimitsPer l) { return l == LimitsPer::kRun ? "run" : "process"; }

}  // namespace

Status OpenAiOptions::Validate() const {
  if (model.empty()) return Status::InvalidArgument("model is required");
  if (base_url.rfind("http://", 0) != 0 && base_url.rfind("https://", 0) != 0) {
    return Status::InvalidArgument("base_url must start with http:// or https://");
  }
  if (temperature && !(*temperature >= 0 && *temperature <= 2)) {
    return Status::InvalidArgument("temperature must be in [0, 2] (or unset: not sent)");
  }
  if (top_p && !(*top_p > 0 && *top_p <= 1)) {
    return Status::InvalidArgument("top_p must be in (0, 1] (or unset: not sent)");
  }
  if (!reasoning_effort.empty() &&
      std::find(std::begin(kEfforts), std::end(kEfforts), reasoning_effort) == std::end(kEfforts)) {
    return Status::InvalidArgument(
        "reasoning_effort must be none, minimal, low, medium, high or xhigh (or unset), not '" +
        reasoning_effort + "'");
  }
  if (max_tokens < 1 || max_tokens > 1000000) {
    return Status::InvalidArgument("max_tokens must be in [1, 1000000]");
  }
  if (max_tokens_field != "max_completion_tokens" && max_tokens_field != "max_tokens") {
    return Status::InvalidArgument("max_tokens_field must be max_completion_tokens or max_tokens");
  }
  if (tool_choice != "auto" && tool_choice != "required" && tool_choice != "none") {
    return Status::InvalidArgument("tool_choice must be auto, required or none");
  }
  if (!(timeout_s > 0 && timeout_s <= 3600)) {
    return Status::InvalidArgument("timeout_s must be in (0, 3600]");
  }
  if (!(connect_timeout_s > 0 && connect_timeout_s <= 600)) {
    return Status::InvalidArgument("connect_timeout_s must be in (0, 600]");
  }
  if (!(request_deadline_s >= 0 && request_deadline_s <= 86400)) {
    return Status::InvalidArgument("request_deadline_s must be in [0, 86400] (0: none)");
  }
  if (max_retries < 0 || max_retries > 100) {
    return Status::InvalidArgument("max_retries must be in [0, 100]");
  }
  if (!(backoff_initial_s >= 0 && backoff_max_s >= backoff_initial_s && max_retry_after_s >= 0)) {
    return Status::InvalidArgument("backoff_initial_s <= backoff_max_s, both >= 0");
  }
  if (!(outage_wait_s >= 0 && outage_wait_s <= 604800)) {
    return Status::InvalidArgument("outage_wait_s must be in [0, 604800] (a week)");
  }
  if (!(stall_s >= 0 && stall_s <= 86400)) {
    return Status::InvalidArgument("stall_s must be in [0, 86400] (0: never a stall)");
  }
  if (!(requests_per_minute >= 0) || !(tokens_per_minute >= 0)) {
    return Status::InvalidArgument("requests_per_minute and tokens_per_minute must be >= 0");
  }
  if (!(max_response_mb > 0 && max_response_mb <= 4096)) {
    return Status::InvalidArgument("max_response_mb must be in (0, 4096]");
  }
  if (!(max_cost_usd >= 0 && max_cost_usd <= 1e9)) {
    return Status::InvalidArgument("max_cost_usd must be in [0, 1e9] (0: no limit)");
  }
  if (!(price.input_per_mtok >= 0 && price.cached_input_per_mtok >= 0 &&
        price.output_per_mtok >= 0 && price.input_per_mtok <= 1e6 &&
        price.cached_input_per_mtok <= 1e6 && price.output_per_mtok <= 1e6)) {
    return Status::InvalidArgument("price.*_per_mtok must be in [0, 1e6] USD");
  }
  if (max_cost_usd > 0 && !(price.input_per_mtok > 0 && price.output_per_mtok > 0)) {
    return Status::InvalidArgument(
        "max_cost_usd needs price.input_per_mtok and price.output_per_mtok (> 0): without "
        "prices every request costs $0 and the limit would never be kept");
  }
  if (!(price.batch_discount >= 0 && price.batch_discount <= 1)) {
    return Status::InvalidArgument("price.batch_discount must be in [0, 1]");
  }
  if (!(batch_poll_initial_s > 0 && batch_poll_max_s >= batch_poll_initial_s &&
        batch_poll_max_s <= 3600)) {
    return Status::InvalidArgument(
        "batch_poll_initial_s and batch_poll_max_s must be in (0, 3600], initial <= max");
  }
  return Status::Ok();
}

OutageOptions OpenAiOptions::Outage() const {
  OutageOptions out;
  out.wait_s = outage_wait_s;
  out.stall_s = stall_s;
  out.attempt_timeout_s = timeout_s;
  out.probe_initial_s = std::max(0.05, backoff_initial_s);
  out.probe_max_s = std::max(out.probe_initial_s, backoff_max_s);
  return out;
}

Json OpenAiOptions::ToJson() const {
  Json j = {
      {"model", model}, {"max_tokens", max_tokens},   {"max_tokens_field", max_tokens_field},
      {"seed", seed},   {"tool_choice", tool_choice}, {"parallel_tool_calls", parallel_tool_calls}};
  if (temperature) j["temperature"] = *temperature;
  if (top_p) j["top_p"] = *top_p;
  if (!reasoning_effort.empty()) j["reasoning_effort"] = reasoning_effort;
  return j;
}

Json OpenAiOptions::TransportJson() const {
  return Json{{"base_url", Redact(base_url)},  // user:password@ and ?key= are secrets
              {"api_key_env", api_key_env},
              {"timeout_s", timeout_s},
              {"connect_timeout_s", connect_timeout_s},
              {"request_deadline_s", request_deadline_s},
              {"max_retries", max_retries},
              {"backoff_initial_s", backoff_initial_s},
              {"backoff_max_s", backoff_max_s},
              {"max_retry_after_s", max_retry_after_s},
              {"outage_wait_s", outage_wait_s},
              {"stall_s", stall_s},
              {"requests_per_minute", requests_per_minute},
              {"tokens_per_minute", tokens_per_minute},
              {"limits_per", LimitsPerName(limits_per)},
              {"max_response_mb", max_response_mb},
              {"max_cost_usd", max_cost_usd},
              {"max_cost_scope", max_cost_scope == CostScope::kRun ? "run" : "shard"},
              {"mode", NameOf<PolicyMode>(kPolicyModes, mode)},
              {"batch_poll_initial_s", batch_poll_initial_s},
              {"batch_poll_max_s", batch_poll_max_s},
              {"price",
               {{"input_per_mtok", price.input_per_mtok},
                {"cached_input_per_mtok", price.cached_input_per_mtok},
                {"output_per_mtok", price.output_per_mtok},
                {"batch_discount", price.batch_discount}}}};
}

Result<OpenAiOptions> OpenAiOptions::FromConfig(ConfigReader* r) {
  OpenAiOptions o;
  RETURN_IF_ERROR(r->Get("model", &o.model));
  RETURN_IF_ERROR(r->GetOptional("temperature", &o.temperature));
  RETURN_IF_ERROR(r->GetOptional("top_p", &o.top_p));
  RETURN_IF_ERROR(r->Get("reasoning_effort", &o.reasoning_effort));
  RETURN_IF_ERROR(r->Get("max_tokens", &o.max_tokens));
  RETURN_IF_ERROR(r->Get("max_tokens_field", &o.max_tokens_field));
  RETURN_IF_ERROR(r->Get("seed", &o.seed));
  RETURN_IF_ERROR(r->Get("tool_choice", &o.tool_choice));
  RETURN_IF_ERROR(r->Get("parallel_tool_calls", &o.parallel_tool_calls));
  RETURN_IF_ERROR(r->Get("base_url", &o.base_url));
  RETURN_IF_ERROR(r->Get("api_key_env", &o.api_key_env));
  RETURN_IF_ERROR(r->Get("timeout_s", &o.timeout_s));
  RETURN_IF_ERROR(r->Get("connect_timeout_s", &o.connect_timeout_s));
  RETURN_IF_ERROR(r->Get("request_deadline_s", &o.request_deadline_s));
  RETURN_IF_ERROR(r->Get("max_retries", &o.max_retries));
  RETURN_IF_ERROR(r->Get("backoff_initial_s", &o.backoff_initial_s));
  RETURN_IF_ERROR(r->Get("backoff_max_s", &o.backoff_max_s));
  RETURN_IF_ERROR(r->Get("max_retry_after_s", &o.max_retry_after_s));
  RETURN_IF_ERROR(r->Get("outage_wait_s", &o.outage_wait_s));
  RETURN_IF_ERROR(r->Get("stall_s", &o.stall_s));
  RETURN_IF_ERROR(r->Get("requests_per_minute", &o.requests_per_minute));
  RETURN_IF_ERROR(r->Get("tokens_per_minute", &o.tokens_per_minute));
  std::string limits_per = LimitsPerName(o.limits_per);
  RETURN_IF_ERROR(r->Get("limits_per", &limits_per));
  if (limits_per != "run" && limits_per != "process") {
    return Status::InvalidArgument(r->origin() + ": " + r->KeyPath("limits_per") +
                                   " must be run or process, not '" + limits_per + "'");
  }
  o.limits_per = limits_per == "run" ? LimitsPer::kRun : LimitsPer::kProcess;
  RETURN_IF_ERROR(r->Get("max_response_mb", &o.max_response_mb));
  RETURN_IF_ERROR(r->Get("max_cost_usd", &o.max_cost_usd));
  std::string scope = o.max_cost_scope == CostScope::kRun ? "run" : "shard";
  RETURN_IF_ERROR(r->Get("max_cost_scope", &scope));
  if (scope != "run" && scope != "shard") {
    return Status::InvalidArgument(r->origin() + ": " + r->KeyPath("max_cost_scope") +
                                   " must be shard or run, not '" + scope + "'");
  }
  o.max_cost_scope = scope == "run" ? CostScope::kRun : CostScope::kShard;
  RETURN_IF_ERROR(r->GetEnum<PolicyMode>("mode", kPolicyModes, &o.mode));
  RETURN_IF_ERROR(r->Get("batch_poll_initial_s", &o.batch_poll_initial_s));
  RETURN_IF_ERROR(r->Get("batch_poll_max_s", &o.batch_poll_max_s));
  ASSIGN_OR_RETURN(ConfigReader price, r->Child("price"));
  RETURN_IF_ERROR(price.Get("input_per_mtok", &o.price.input_per_mtok));
  RETURN_IF_ERROR(price.Get("cached_input_per_mtok", &o.price.cached_input_per_mtok));
  RETURN_IF_ERROR(price.Get("output_per_mtok", &o.price.output_per_mtok));
  RETURN_IF_ERROR(price.Get("batch_discount", &o.price.batch_discount));
  RETURN_IF_ERROR(price.Finish());
  RETURN_IF_ERROR(r->InContext(o.Validate()));
  return o;
}

}  // namespace agnav::vlm
