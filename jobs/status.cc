#include "jobs/status.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>

#include "base/file.h"
#include "base/utf8.h"
#include "jobs/forecast.h"
#include "jobs/run_lock.h"
#include "jobs/shard.h"
#include "report/metrics.h"
#include "report/rescore.h"
#include "store/spend_ledger.h"

namespace agnav::jobs {

Json StoreStatus::ToJson() const {
  Json f = Json::array();
  for (const auto& e : failures) {
    f.push_back({{"episode_id", e.episode_id},
                 {"scene_id", e.scene_id},
                 {"error", e.error},
                 {"attempts", e.attempts}});
  }
  return Json{{"file", file},
              {"shard", shard},
              {"episodes", episodes},
              {"pending", pending},
              {"running", running},
              {"done", done},
              {"failed", failed},
              {"failed_final", failed_final},
              {"steps", usage.steps},
              {"requests", usage.requests},
              {"cache_hits", usage.cache_hits},
              {"prompt_tokens", usage.prompt_tokens},
              {"completion_tokens", usage.completion_tokens},
              {"cost_usd", usage.cost_usd},
              {"cached_cost_usd", usage.cached_cost_usd},
              {"nav_limit_hits", nav_limit_hits},
              {"nav_limit_episodes", nav_limit_episodes},
              {"failures", f},
              {"in_progress", in_progress},
              {"provider_wait", provider_wait},
              {"writer", writer},
              {"batch_rounds", batch_rounds},
              {"batch_requests", batch_requests},
              {"last_batch", last_batch}};
}

Json RunStatus::ToJson() const {
  Json s = Json::array();
  for (const auto& x : stores) s.push_back(x.ToJson());
  return Json{{"run_dir", run_dir},
              {"run_id", run_id},
              {"manifest_episodes", manifest_episodes},
              {"shard_count", shard_count},
              {"missing_shards", missing_shards},
              {"stores", s},
              {"total", total.ToJson()},
              {"merged", merged},
              {"merge_stale", merge_stale},
              {"spend", spend.ToJson()}};
}

namespace {

// "batch round 3 (part 0): batch_abc in_progress, 12 of 20 completed, 0
// failed, waited 41 s".
void DescribeBatches(const std::vector<store::BatchRecord>& batches, StoreStatus* s) {
  int last_round = 0;
  for (const store::BatchRecord& b : batches) {
    if (b.round != last_round) ++s->batch_rounds;
    last_round = b.round;
    s->batch_requests += static_cast<int64_t>(b.custom_ids.size());
  }
  if (batches.empty()) return;
  const store::BatchRecord& b = batches.back();
  s->last_batch = {{"round", b.round},
                   {"part", b.part},
                   {"batch_id", b.batch_id},
                   {"state", b.state},
                   {"request_counts", b.request_counts},
                   {"wait_s", b.wait_s},
                   {"created_at", b.created_at}};
  auto count = [&](const char* k) {
    const Json& v = b.request_counts.value(k, Json());
    return v.is_number_integer() ? std::to_string(v.get<int64_t>()) : std::string("?");
  };
  char waited[32];
  std::snprintf(waited, sizeof(waited), "%.0f", b.wait_s);
  s->batch_line = "batch round " + std::to_string(b.round) + " (part " + std::to_string(b.part) +
                  "): " + (b.batch_id.empty() ? "(not created yet)" : b.batch_id) + " " + b.state +
                  ", " + count("completed") + " of " + count("total") + " completed, " +
                  count("failed") + " failed, waited " + waited + " s since " + b.created_at;
}

// A string a store or lock file holds, fit for a terminal and for JSON:
// valid UTF-8, no control bytes, at most 200 bytes.
std::string Shown(const std::string& raw) {
  std::string out;
  for (char c : Utf8Prefix(ValidUtf8(raw), 200)) {
    out += (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) ? ' ' : c;
  }
  return out;
}

// What the process writing `path` waits for, from its info: an outage, or
// requests long without an answer. Only while a process holds the store's
// lock: one killed with -9, or that ended waiting (exit 5 or 7), left the
// words behind, and status says it stopped.
void DescribeWait(const std::string& path, const std::map<std::string, std::string>& info,
                  StoreStatus* s) {
  std::string since, probes;
  if (auto it = info.find("provider_outage"); it != info.end() && !it->second.empty()) {
    const Json o = Json::parse(it->second, nullptr, false);
    if (o.is_object() && o.value("since", Json()).is_string() &&
        o.value("probes", Json()).is_number_integer()) {
      since = Shown(o["since"].get<std::string>());
      probes = std::to_string(o["probes"].get<int64_t>());
    }
  }
  auto waiting = info.find("requests_waiting");
  const bool has_waiting = waiting != info.end() && !waiting->second.empty();
  if (since.empty() && !has_waiting) return;
  const std::filesystem::path p(path);
  s->writer = Shown(RunLock::Holder(path, p.parent_path().string()).value_or(""));
  if (s->writer.empty()) {
    if (!since.empty()) {
      s->provider_wait = "stopped while waiting for the provider (unavailable since " + since +
                         ", " + probes + " probes); no agnav runs it now: rerun to resume";
    }
    return;
  }
  if (!since.empty()) {
    s->provider_wait = "waiting for the provider since " + since + " (" + probes + " probes)";
  } else {
    s->provider_wait = Shown(waiting->second);
  }
}

Result<StoreStatus> InspectStore(const std::string& path, const std::string& shard,
                                 std::map<std::string, std::string>* info) {
  StoreStatus s;
  s.file = path;
  s.shard = shard;
  ASSIGN_OR_RETURN(auto store, store::RunStore::OpenReadOnly(path));
  ASSIGN_OR_RETURN(*info, store->RunInfo());
  int max_attempts = 0;
  if (info->count("max_attempts")) max_attempts = std::atoi(info->at("max_attempts").c_str());
  DescribeWait(path, *info, &s);
  ASSIGN_OR_RETURN(std::vector<store::RunEpisode> eps, store->Episodes());
  for (auto& e : eps) {
    ++s.episodes;
    if (e.status == store::kEpisodeDone) {
      ++s.done;
      const int64_t hits = report::NavLimitHits(e.metrics);
      if (hits > 0) {
        s.nav_limit_hits += hits;
        ++s.nav_limit_episodes;
      }
    } else if (e.status == store::kEpisodeFailed) {
      ++s.failed;
      if (max_attempts == 0 || e.failures >= max_attempts) ++s.failed_final;
      s.failures.push_back(std::move(e));
    } else if (e.status == store::kEpisodeRunning) {
      ++s.running;
      s.in_progress.push_back(e.episode_id);
    } else {
      ++s.pending;
    }
  }
  ASSIGN_OR_RETURN(s.usage, store->StepUsage());
  ASSIGN_OR_RETURN(auto costs, store->EpisodeCosts());
  for (const auto& e : eps) {
    if (e.status != store::kEpisodeDone) continue;
    auto it = costs.find(e.episode_id);
    s.episode_costs.push_back(it == costs.end() ? 0.0 : it->second);
  }
  if (auto it = info->find("location"); it != info->end()) {
    const Json loc = Json::parse(it->second, nullptr, false);
    const Json policy = loc.is_object() ? loc.value("policy", Json()) : Json();
    if (policy.is_object() && policy.value("max_cost_usd", Json()).is_number()) {
      s.max_cost_usd = policy["max_cost_usd"].get<double>();
      s.max_cost_scope = policy.value("max_cost_scope", Json("shard")).is_string()
                             ? policy.value("max_cost_scope", std::string("shard"))
                             : "shard";
    }
  }
  ASSIGN_OR_RETURN(std::vector<store::BatchRecord> batches, store->Batches());
  DescribeBatches(batches, &s);
  return s;
}

void AddTo(const StoreStatus& s, StoreStatus* total) {
  total->episodes += s.episodes;
  total->pending += s.pending;
  total->running += s.running;
  total->done += s.done;
  total->failed += s.failed;
  total->failed_final += s.failed_final;
  total->usage.steps += s.usage.steps;
  total->usage.requests += s.usage.requests;
  total->usage.cache_hits += s.usage.cache_hits;
  total->usage.prompt_tokens += s.usage.prompt_tokens;
  total->usage.completion_tokens += s.usage.completion_tokens;
  total->usage.cost_usd += s.usage.cost_usd;
  total->usage.cached_cost_usd += s.usage.cached_cost_usd;
  total->nav_limit_hits += s.nav_limit_hits;
  total->nav_limit_episodes += s.nav_limit_episodes;
  total->failures.insert(total->failures.end(), s.failures.begin(), s.failures.end());
  total->episode_costs.insert(total->episode_costs.end(), s.episode_costs.begin(),
                              s.episode_costs.end());
  total->max_cost_usd = std::max(total->max_cost_usd, s.max_cost_usd);
  if (total->max_cost_scope.empty()) total->max_cost_scope = s.max_cost_scope;
  total->in_progress.insert(total->in_progress.end(), s.in_progress.begin(), s.in_progress.end());
  if (total->provider_wait.empty()) total->provider_wait = s.provider_wait;
}

}  // namespace

namespace {

Result<RunStatus> InspectStores(const std::string& run_dir) {
  RunStatus r;
  r.run_dir = run_dir;
  r.total.shard = "total";
  ASSIGN_OR_RETURN(std::vector<ShardFile> files, ListShardFiles(run_dir));
  const std::string merged_path = run_dir + "/run.sqlite";
  std::map<std::string, std::string> info;
  if (FileExists(merged_path)) {
    std::map<std::string, std::string> merged_info;
    ASSIGN_OR_RETURN(StoreStatus s, InspectStore(merged_path, "all", &merged_info));
    r.merged = merged_info.count("merged_from") > 0;
    if (r.merged) {
      s.shard = "merged";
      r.merge_stale = report::ShardStateOf(run_dir).changed_since_merge;
    }
    if (files.empty()) {
      r.run_id = merged_info["run_id"];
      r.manifest_episodes = s.episodes;
      AddTo(s, &r.total);
      r.stores.push_back(std::move(s));
      return r;
    }
  }
  if (files.empty()) {
    return Status::NotFound(run_dir + ": no run.sqlite and no shard files: is it a run directory?");
  }
  r.shard_count = files.back().shard.count;
  std::vector<bool> present(r.shard_count, false);
  for (const auto& f : files) {
    ASSIGN_OR_RETURN(StoreStatus s, InspectStore(f.path, f.shard.ToString(), &info));
    if (f.shard.count == r.shard_count) present[f.shard.index] = true;
    if (r.run_id.empty()) {
      r.run_id = info["run_id"];
      const Json m = Json::parse(info["manifest"], nullptr, false);
      r.manifest_episodes = m.is_array() ? static_cast<int>(m.size()) : 0;
    }
    AddTo(s, &r.total);
    r.stores.push_back(std::move(s));
  }
  for (int i = 0; i < r.shard_count; ++i) {
    if (!present[i]) r.missing_shards.push_back(i);
  }
  return r;
}

}  // namespace

std::string DescribeSpend(double spent_usd, double limit_usd, bool projected, double total_usd,
                          double p10_usd, double p90_usd) {
  std::string out = "spent " + vlm::FormatUsd(spent_usd);
  if (limit_usd > 0) out += " of " + vlm::FormatUsd(limit_usd) + " (policy.max_cost_usd)";
  if (projected) {
    out += ", projected " + vlm::FormatUsd(total_usd) + " (" + vlm::FormatUsd(p10_usd) + "-" +
           vlm::FormatUsd(p90_usd) + ")";
  }
  return out;
}

Json SpendStatus::ToJson() const {
  return Json{{"spent_usd", spent_usd},
              {"limit_usd", limit_usd},
              {"scope", scope},
              {"projected", projected},
              {"projected_usd", projected_usd},
              {"p10_usd", p10_usd},
              {"p90_usd", p90_usd},
              {"line", line}};
}

Result<RunStatus> InspectRun(const std::string& run_dir) {
  ASSIGN_OR_RETURN(RunStatus r, InspectStores(run_dir));
  SpendStatus& s = r.spend;
  s.spent_usd = r.total.usage.cost_usd;
  s.limit_usd = r.total.max_cost_usd;
  s.scope = s.limit_usd > 0 ? r.total.max_cost_scope : "";
  // The ledger counts the answers of steps cut short too.
  const std::string ledger = run_dir + "/spend.sqlite";
  if (FileExists(ledger)) {
    const std::string shard = "0/" + std::to_string(std::max(1, r.shard_count));
    auto t = store::SpendLedger::Read(ledger, shard, /*all=*/true);
    if (t.ok()) s.spent_usd = std::max(s.spent_usd, t->paid_usd);
  }
  // Every episode not done nor failed for good, missing shards' included.
  const int left = std::max(0, r.manifest_episodes - r.total.done - r.total.failed_final);
  const CostProjection p = ProjectCost(r.total.episode_costs, left, s.spent_usd);
  s.projected = p.known;
  s.projected_usd = p.total;
  s.p10_usd = p.p10;
  s.p90_usd = p.p90;
  if (s.spent_usd > 0 || s.limit_usd > 0) {
    s.line =
        DescribeSpend(s.spent_usd, s.limit_usd, s.projected, s.projected_usd, s.p10_usd, s.p90_usd);
  }
  return r;
}

}  // namespace agnav::jobs
