// The forecast of `agnav run --plan` (jobs/forecast.h): the selection and
// its prior, what the config's own run store has done, the wall time, the
// power lines, and the forecast in words. The priors and the bootstrap are
// in forecast_prior.cc.
#include "jobs/forecast.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "base/file.h"
#include "base/sha256.h"
#include "jobs/run_plan.h"
#include "report/power.h"
#include "store/run_store.h"

namespace agnav::jobs {
namespace {

double EpisodeCost(const EpisodeUse& e, const vlm::PriceTable& price) {
  return price.Cost(e.prompt_tokens, e.cached_tokens, e.completion_tokens);
}

// One per-episode figure of the prior, as doubles.
template <typename F>
std::vector<double> Each(const std::vector<EpisodeUse>& episodes, F f) {
  std::vector<double> v;
  for (const EpisodeUse& e : episodes) v.push_back(double(f(e)));
  return v;
}

// Mean, 10th and 90th percentiles of one episode's value in the prior.
Total PerEpisode(std::vector<double> v) {
  Total t;
  if (v.empty()) return t;
  std::sort(v.begin(), v.end());
  for (double x : v) t.mid += x / double(v.size());
  auto at = [&](double q) {
    const double i = q * double(v.size() - 1);
    const size_t lo = size_t(i);
    const size_t hi = std::min(v.size() - 1, lo + 1);
    return v[lo] + (i - double(lo)) * (v[hi] - v[lo]);
  };
  t.p10 = at(0.10);
  t.p90 = at(0.90);
  return t;
}

Total Scaled(const Total& t, double k) { return {t.mid * k, t.p10 * k, t.p90 * k}; }

// What the config's own run store has done for this shard's episodes: the
// episodes a start skips (done, or failed out of their attempts) cost nothing.
void ReadOwnStore(const RunConfig& c, const Selection& s, Forecast* f,
                  std::set<int64_t>* finished) {
  std::string path = s.plan.store;
  if (!FileExists(path) && !c.store_dir.empty()) path = c.run_dir + "/" + s.shard.StoreFileName();
  if (c.force_new) {
    f->resume_note = "--force-new discards " + path +
                     ": every episode to go (answers its cache "
                     "holds are replayed free, not counted here)";
    return;
  }
  if (!FileExists(path)) {
    f->resume_note = path + ": not started yet: every episode to go";
    return;
  }
  auto fail = [&](const Status& st) {
    f->resume_note = "cannot read " + path + " (" + st.message() + "): every episode counted to go";
  };
  auto store = store::RunStore::OpenReadOnly(path);
  if (!store.ok()) return fail(store.status());
  auto info = (*store)->RunInfo();
  auto results = (*store)->HasResults();
  auto episodes = (*store)->Episodes();
  if (!info.ok() || !results.ok() || !episodes.ok()) {
    return fail(!info.ok() ? info.status() : !results.ok() ? results.status() : episodes.status());
  }
  const std::string sha = Sha256Hex(std::string_view(c.ToJson().dump()));
  auto it = info->find("config_sha256");
  if (it != info->end() && it->second != sha && *results && !info->count("merged_from")) {
    f->resume_note = path +
                     " holds a run of another config (agnav run refuses it; --force-new "
                     "starts over): every episode counted to go";
    return;
  }
  std::map<int64_t, const store::RunEpisode*> by_id;
  for (const auto& e : *episodes) by_id[e.episode_id] = &e;
  int started = 0;
  for (const store::Episode& e : s.mine) {
    auto rec = by_id.find(e.episode_id);
    if (rec == by_id.end()) continue;
    const store::RunEpisode& r = *rec->second;
    if (r.status == store::kEpisodeDone) {
      ++f->done;
      finished->insert(e.episode_id);
    } else if (r.status == store::kEpisodeFailed && r.failures >= c.max_attempts) {
      ++f->failed_final;
      finished->insert(e.episode_id);
    } else if (r.status == store::kEpisodeRunning) {
      ++started;
    }
  }
  f->resume_note = path + ": " + std::to_string(f->done) + " done, " +
                   std::to_string(f->failed_final) + " failed out of their attempts";
  if (started > 0) {
    f->resume_note += "; " + std::to_string(started) +
                      " started and unfinished, counted at full cost (a restart replays their "
                      "committed steps from the cache, which is not counted)";
  }
}

// The episodes to go at the config's rate limits (this process's share of
// them under policy.limits_per: run) with jobs.parallel's episodes in
// flight: requests / rpm, tokens / tpm and latency x requests / in flight;
// the largest governs.
void WallTime(const RunConfig& c, const Selection& s, const std::vector<EpisodeUse>& prior,
              Forecast* f) {
  const vlm::OpenAiOptions& o = c.policy.openai;
  const double share = o.limits_per == vlm::LimitsPer::kRun ? 1.0 / s.shard.count : 1.0;
  double requests = 0, tokens = 0, latency = 0;
  for (const EpisodeUse& e : prior) {
    requests += double(e.requests);
    tokens += double(e.prompt_tokens + e.completion_tokens);
    latency += e.latency_s;
  }
  const double go = f->requests_to_go.mid;
  const double tokens_to_go = requests > 0 ? go * tokens / requests : 0;
  const int wanted = c.parallel == kAutoParallel  ? c.max_parallel
                     : c.parallel == kAllParallel ? f->episodes_to_go
                                                  : c.parallel;
  f->in_flight = std::max(1, std::min(wanted, f->episodes_to_go));
  const std::pair<double, const char*> bounds[] = {
      {o.requests_per_minute > 0 ? go / (o.requests_per_minute * share) * 60 : 0,
       "requests_per_minute"},
      {o.tokens_per_minute > 0 ? tokens_to_go / (o.tokens_per_minute * share) * 60 : 0,
       "tokens_per_minute"},
      {requests > 0 ? latency / requests * go / f->in_flight : 0, "latency"}};
  f->wall_s = 0;
  f->wall_bound = "latency";
  for (const auto& [seconds, name] : bounds) {
    if (seconds > f->wall_s) {
      f->wall_s = seconds;
      f->wall_bound = name;
    }
  }
}

// The SR of the episodes with a recorded success; -1 when none has one.
double SuccessRate(const std::vector<EpisodeUse>& episodes) {
  int n = 0, k = 0;
  for (const EpisodeUse& e : episodes) {
    if (e.success < 0) continue;
    ++n;
    k += e.success;
  }
  return n == 0 ? -1 : double(k) / n;
}

// The discordance of a paired comparison: seen between the --like and the
// --compare-to runs on their common episodes, else 2p(1 - p) at the SR p
// of the compare run, the like run or the paper.
double Discordance(const ForecastOptions& o, const std::vector<EpisodeUse>* like,
                   const std::vector<EpisodeUse>* compare, std::string* source) {
  std::string why;
  if (like && compare) {
    std::map<int64_t, int> a;
    for (const EpisodeUse& e : *like) {
      if (e.success >= 0) a[e.episode_id] = e.success;
    }
    int n = 0, d = 0;
    for (const EpisodeUse& e : *compare) {
      auto it = a.find(e.episode_id);
      if (e.success < 0 || it == a.end()) continue;
      ++n;
      d += it->second != e.success;
    }
    if (n > 0 && d > 0) {
      *source = "seen: " + std::to_string(d) + " of the " + std::to_string(n) +
                " episodes both --like " + o.like_dir + " and --compare-to " + o.compare_dir +
                " finished disagree";
      return double(d) / n;
    }
    why = n == 0 ? "the --like and --compare-to runs share no finished episode; "
                 : "the --like and --compare-to runs agree on all " + std::to_string(n) +
                       " common episodes; ";
  }
  double p = compare ? SuccessRate(*compare) : -1;
  std::string of = "of --compare-to " + o.compare_dir;
  if (p < 0 && like) {
    p = SuccessRate(*like);
    of = "of --like " + o.like_dir;
  }
  if (p < 0) {
    p = 0.55;
    of = "the paper's, Table 1";
  }
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.3f", p);
  *source = "assumed: " + why + "2p(1-p) at SR p " + buf + " (" + of +
            "), as if the runs' successes were independent (runs on the same episodes agree "
            "more often, so this overstates it)";
  return 2 * p * (1 - p);
}

Result<Json> Power(const ForecastOptions& o, const Selection& s,
                   const std::vector<EpisodeUse>* like, const std::vector<double>& costs,
                   double batch_discount) {
  if (o.compare_dir.empty() && !(o.detect > 0)) return Json();
  std::vector<EpisodeUse> compare;
  if (!o.compare_dir.empty()) {
    auto read = ReadRunEpisodes(o.compare_dir);
    if (!read.ok()) return read.status().WithContext("--compare-to " + o.compare_dir);
    compare = std::move(*read);
  }
  std::string source;
  const double q = Discordance(o, like, o.compare_dir.empty() ? nullptr : &compare, &source);
  const report::PowerOptions po;  // alpha 0.05, power 0.80
  Json j = {{"test", "exact McNemar, paired, two-sided"},
            {"alpha", po.alpha},
            {"power", po.power},
            {"discordance", q},
            {"discordance_source", source}};
  if (!o.compare_dir.empty()) {
    std::set<int64_t> theirs;
    for (const EpisodeUse& e : compare) {
      if (e.success >= 0) theirs.insert(e.episode_id);
    }
    int64_t n = 0;
    for (const store::Episode& e : s.manifest) n += theirs.count(e.episode_id);
    const double mdd = report::McNemarMinDetectable(n, q, po);
    j["compare_to"] = o.compare_dir;
    j["paired_episodes"] = n;
    j["min_detectable_sr"] = std::isfinite(mdd) ? Json(mdd) : Json();
  }
  if (o.detect > 0) {
    const int64_t n = report::McNemarEpisodesNeeded(o.detect, q, po);
    j["detect"] = o.detect;
    j["episodes_needed"] = n < 0 ? Json() : Json(n);
    if (n > 0) {
      const Total cost = PredictSum(costs, n);
      j["cost_online"] = cost.ToJson();
      j["cost_batch"] = Scaled(cost, batch_discount).ToJson();
    }
  }
  return j;
}

// Why a config sends nothing, or "".
std::string ZeroCostReason(const RunConfig& c) {
  if (c.policy.type != agent::PolicyType::kOpenAi) {
    return std::string("policy ") + NameOf<agent::PolicyType>(agent::kPolicyTypes, c.policy.type) +
           " is scripted: it sends no model requests, so the run costs $0 and no tokens";
  }
  if (c.cache_mode == vlm::CacheMode::kReplay) {
    return "cache.mode replay answers only from the cache: nothing is sent, so the run costs $0";
  }
  return "";
}

// The selection's and the episodes-to-go totals from the prior.
void Totals(const RunConfig& c, const Prior& prior, Forecast* f) {
  const auto& eps = prior.episodes;
  const vlm::PriceTable& price = c.policy.openai.price;
  const std::vector<double> costs =
      Each(eps, [&](const EpisodeUse& e) { return EpisodeCost(e, price); });
  const std::vector<double> requests = Each(eps, [](const EpisodeUse& e) { return e.requests; });
  f->requests = PredictSum(requests, f->episodes);
  f->prompt_tokens = PredictSum(Each(eps, [](auto& e) { return e.prompt_tokens; }), f->episodes);
  f->cached_tokens = PredictSum(Each(eps, [](auto& e) { return e.cached_tokens; }), f->episodes);
  f->completion_tokens =
      PredictSum(Each(eps, [](auto& e) { return e.completion_tokens; }), f->episodes);
  f->cost_online = PredictSum(costs, f->episodes);
  f->cost_batch = Scaled(f->cost_online, price.batch_discount);
  f->requests_to_go = PredictSum(requests, f->episodes_to_go);
  f->cost_to_go_online = PredictSum(costs, f->episodes_to_go);
  f->cost_to_go_batch = Scaled(f->cost_to_go_online, price.batch_discount);
  f->episode_cost = PerEpisode(costs);
  f->cache_bytes = f->requests.mid * prior.cache_bytes_per_request;
  f->cache_bytes_to_go = f->requests_to_go.mid * prior.cache_bytes_per_request;
}

}  // namespace

Result<Forecast> ForecastRun(const RunConfig& c, const ForecastOptions& o) {
  ASSIGN_OR_RETURN(Selection s, Select(c));
  Forecast f;
  f.plan = s.plan;
  f.episodes = static_cast<int>(s.mine.size());
  std::set<int64_t> finished;
  ReadOwnStore(c, s, &f, &finished);
  f.episodes_to_go = f.episodes - static_cast<int>(finished.size());
  Prior prior;
  if (!o.like_dir.empty()) {
    auto like = RunPrior(o.like_dir);
    if (!like.ok()) return like.status().WithContext("--like " + o.like_dir);
    prior = std::move(*like);
  }
  f.zero_cost_reason = ZeroCostReason(c);
  if (f.zero_cost_reason.empty()) {
    ASSIGN_OR_RETURN(Prior paper, PaperPrior(c, s.mine));
    if (prior.episodes.empty()) {
      prior = std::move(paper);
    } else if (prior.cache_bytes_per_request <= 0) {
      prior.cache_bytes_per_request = paper.cache_bytes_per_request;
      prior.sources["cache_bytes"] = paper.sources["cache_bytes"];
    }
    Totals(c, prior, &f);
    WallTime(c, s, prior.episodes, &f);
    f.prior = prior.name;
    f.sources = prior.sources;
  } else {
    f.prior = "none needed";
  }
  const std::vector<double> costs =
      f.zero_cost_reason.empty()
          ? Each(prior.episodes, [&](auto& e) { return EpisodeCost(e, c.policy.openai.price); })
          : std::vector<double>{0.0};
  ASSIGN_OR_RETURN(f.power, Power(o, s, o.like_dir.empty() ? nullptr : &prior.episodes, costs,
                                  c.policy.openai.price.batch_discount));
  return f;
}

Json Forecast::ToJson() const {
  return Json{{"prior", prior},
              {"sources", sources},
              {"zero_cost_reason", zero_cost_reason},
              {"episodes", episodes},
              {"done", done},
              {"failed_final", failed_final},
              {"episodes_to_go", episodes_to_go},
              {"resume_note", resume_note},
              {"requests", requests.ToJson()},
              {"prompt_tokens", prompt_tokens.ToJson()},
              {"cached_tokens", cached_tokens.ToJson()},
              {"completion_tokens", completion_tokens.ToJson()},
              {"cost_online_usd", cost_online.ToJson()},
              {"cost_batch_usd", cost_batch.ToJson()},
              {"requests_to_go", requests_to_go.ToJson()},
              {"cost_to_go_online_usd", cost_to_go_online.ToJson()},
              {"cost_to_go_batch_usd", cost_to_go_batch.ToJson()},
              {"episode_cost_usd", episode_cost.ToJson()},
              {"wall_s", wall_s},
              {"wall_bound", wall_bound},
              {"in_flight", in_flight},
              {"cache_bytes", cache_bytes},
              {"cache_bytes_to_go", cache_bytes_to_go},
              {"power", power}};
}

}  // namespace agnav::jobs
