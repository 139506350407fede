// `agnav run` (jobs/run.h): one run process, from its setup to its
// summary. Its parts: the run config (run_config.cc), what the process works
// on and its run store (run_plan.h), one episode from its stored record to
// its end (episode_run.h), and the provider watch (provider_watch.h). Here
// is the session that holds them together: the shared hooks, the run lock,
// the cache and the store, the workers keeping jobs.parallel episodes in
// flight (with jobs.parallel: auto's retargeting), and the finish.
//
// The batch rounds are not separated from it: their machinery is
// vlm/batch.h's, and what a run does with them is four lines of its life
// (open them in Setup, attach the store, let every worker thread join and
// leave them, count them in Finish), each at the point of the session it
// belongs to.
#include "jobs/run.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <map>
#include <optional>
#include <thread>

#include "base/clock.h"
#include "base/file.h"
#include "base/log.h"
#include "base/progress.h"
#include "base/sha256.h"
#include "base/stop_signal.h"
#include "base/thread_pool.h"
#include "jobs/episode_run.h"
#include "jobs/forecast.h"
#include "jobs/provider_watch.h"
#include "jobs/run_lock.h"
#include "jobs/run_plan.h"
#include "jobs/scene_cache.h"
#include "jobs/shard.h"
#include "jobs/status.h"
#include "report/metrics.h"
#include "store/run_store.h"
#include "vlm/batch.h"

namespace agnav::jobs {
namespace {

// Adds a committed step's policy calls to the summary.
void CountCalls(const store::StepRecord& s, RunSummary* out) {
  for (const Json& call : s.vlm_calls) {
    if (call.value("cached", false)) {
      ++out->cache_hits;
      continue;
    }
    const Json& usage = call.value("usage", Json::object());
    if (!usage.is_object() || usage.empty()) continue;  // scripted policies send nothing
    if (usage.value("finish_reason", Json()) == "length") ++out->truncated_answers;
    ++out->requests;
    out->attempts += call.value("attempts", 1);
    out->prompt_tokens += usage.value("prompt_tokens", 0);
    out->completion_tokens += usage.value("completion_tokens", 0);
    out->cost_usd += usage.value("cost_usd", 0.0);
  }
}

// "steps 514, 3 in flight, 1.23M tokens, 210 cached, $3.41, 2 failed" for the progress line.
std::string ProgressDetail(const RunSummary& s, int in_flight) {
  char buf[192];
  const double tokens = static_cast<double>(s.prompt_tokens + s.completion_tokens);
  const char* unit = tokens >= 1e6 ? "M" : (tokens >= 1e3 ? "k" : "");
  const double scaled = tokens >= 1e6 ? tokens / 1e6 : (tokens >= 1e3 ? tokens / 1e3 : tokens);
  std::snprintf(buf, sizeof(buf), "steps %d, %d in flight, %.*f%s tokens, %lld cached, $%.2f",
                s.decision_steps, in_flight, unit[0] ? 2 : 0, scaled, unit,
                static_cast<long long>(s.cache_hits), s.cost_usd);
  std::string out = buf;
  if (s.failed > 0) out += ", " + std::to_string(s.failed) + " failed";
  return out;
}

// The rate limiter of this process: the run's limits split over its
// shards (policy.limits_per: run), or the process's own.
std::shared_ptr<vlm::RateLimiter> ShardLimiter(const vlm::OpenAiOptions& o, const Shard& shard,
                                               const vlm::OpenAiHooks& hooks) {
  const double share = o.limits_per == vlm::LimitsPer::kRun ? 1.0 / shard.count : 1.0;
  if (share < 1 && (o.requests_per_minute > 0 || o.tokens_per_minute > 0)) {
    log::Info(
        "shard {}: {:g} requests and {:g} tokens a minute, 1/{} of the run's limits "
        "(policy.limits_per: run)",
        shard.ToString(), o.requests_per_minute * share, o.tokens_per_minute * share, shard.count);
  }
  return std::make_shared<vlm::RateLimiter>(o.requests_per_minute * share,
                                            o.tokens_per_minute * share, hooks.sleep, hooks.clock);
}

// One `agnav run` process: setup (the selection, the shared hooks, the run
// lock, the cache, the store), the workers keeping `jobs.parallel` episodes
// in flight, and the finish (flush, stop reason, aggregate). The workers
// share one render pool, one scene cache and the rate limiter.
class RunSession {
 public:
  RunSession(const RunConfig& c, bool show_progress, const vlm::OpenAiHooks& hooks)
      : c_(c), show_progress_(show_progress), shared_(hooks) {}
  // Batch mode: the rounds (perhaps the caller's) let go of the store first.
  ~RunSession() {
    if (shared_.batch) shared_.batch->Detach();
  }

  Result<RunSummary> Execute() {
    RETURN_IF_ERROR(Setup());
    PlanTodo();
    progress_->AddSkipped(summary_.skipped + skipped_failed_);
    render_pool_ = render::NewRenderPool(c_.render.threads);
    scenes_ = std::make_unique<SceneCache>(selection_.dataset.get(),
                                           static_cast<size_t>(c_.scene_cache_mb) << 20);
    episode_ = EpisodeShare();
    const bool all = c_.parallel == kAllParallel;
    // Batch mode: rounds, not rate limits, set the pace (every episode
    // thread takes part in them, so none may be held back).
    auto_parallel_ = c_.parallel == kAutoParallel && !shared_.batch;
    const int wanted =
        all ? int(todo_.size()) : (c_.parallel == kAutoParallel ? c_.max_parallel : c_.parallel);
    const int k = std::max(1, std::min<int>(wanted, int(todo_.size())));
    // auto: one until an answer's latency is known; a policy with no rate
    // limits to use (oracle, random, replay) runs them all.
    target_ = auto_parallel_ && shared_.limiter ? 1 : k;
    if (shared_.batch) shared_.batch->SetWorkers(k);
    {
      ProviderWatch watch(shared_.gate, store_.get(), [this](const ProviderView& view) {
        {
          std::lock_guard<std::mutex> lock(mu_);
          provider_wait_ = view.waiting;
          progress_->SetPaused(view.paused);
          progress_->SetDetail(Detail());
        }
        progress_->Refresh();
      });
      std::vector<std::thread> threads;
      auto work = [this] {
        Worker();
        if (shared_.batch) shared_.batch->Leave();
      };
      for (int i = 1; i < k; ++i) threads.emplace_back(work);
      work();
      for (auto& t : threads) t.join();
      watch.Stop();
    }
    return Finish();
  }

  // jobs.parallel: auto. From the latency of the step's model calls (a
  // moving average) and the tokens they used: enough episodes in flight to
  // send at the run's limits (each episode has one request out at a time),
  // a quarter more for the harness's own time, at most jobs.max_parallel;
  // with no limit set, jobs.max_parallel. REQUIRES: mu_ held.
  void Retarget(const store::StepRecord& s) {
    for (const Json& call : s.vlm_calls) {
      if (call.value("cached", false)) continue;
      const Json& lat = call.value("latency_s", Json());
      if (!lat.is_number() || !(lat.get<double>() >= 0)) continue;
      latency_s_ = latency_s_ < 0 ? lat.get<double>() : 0.8 * latency_s_ + 0.2 * lat.get<double>();
      const Json& usage = call.value("usage", Json());
      if (usage.is_object()) {
        const double t = usage.value("prompt_tokens", 0.0) + usage.value("completion_tokens", 0.0);
        if (t > 0) tokens_per_call_ = tokens_per_call_ < 0 ? t : 0.8 * tokens_per_call_ + 0.2 * t;
      }
    }
    const int most = std::min<int>(c_.max_parallel, int(todo_.size()));
    if (latency_s_ < 0) {
      // Only answers from the cache so far (a resume, a replay): they use no
      // limit, so as many as allowed; the first real call sets the pace.
      if (target_ != most && !s.vlm_calls.empty()) {
        target_ = most;
        slots_cv_.notify_all();
      }
      return;
    }
    if (!shared_.limiter) return;
    double rate = -1;  // requests a second the limits allow
    if (shared_.limiter->requests_per_minute() > 0)
      rate = shared_.limiter->requests_per_minute() / 60;
    if (shared_.limiter->tokens_per_minute() > 0 && tokens_per_call_ > 0) {
      const double by_tokens = shared_.limiter->tokens_per_minute() / 60 / tokens_per_call_;
      rate = rate < 0 ? by_tokens : std::min(rate, by_tokens);
    }
    const int want = rate < 0 ? most : int(std::ceil(rate * (latency_s_ + 0.05) * 1.25));
    const int target = std::max(1, std::min(most, want));
    if (target != target_) {
      log::Debug("jobs.parallel auto: {} episodes in flight ({:.2f} s a request)", target,
                 latency_s_);
      target_ = target;
      slots_cv_.notify_all();
    }
  }

  // The progress line's detail. REQUIRES: mu_ held.
  std::string Detail() const {
    std::string d = ProgressDetail(summary_, in_flight_);
    if (shared_.limiter && shared_.limiter->requests_per_minute() > 0 && run_time_.Seconds() > 1) {
      char buf[96];
      std::snprintf(buf, sizeof(buf), ", %.0f requests/min (limit %g)",
                    double(summary_.requests) * 60 / run_time_.Seconds(),
                    shared_.limiter->requests_per_minute());
      d += buf;
    }
    if (auto_parallel_) d += " (jobs.parallel auto: " + std::to_string(target_) + ")";
    if (!spend_.empty()) d += ", " + spend_;
    if (!provider_wait_.empty()) d += ", " + provider_wait_;
    return d;
  }

 private:
  // An episode of this invocation ended, its steps having paid `cost`: the
  // spend, its limit and this process's projected total with its range,
  // for the progress line ("spent $3.41 of $10.00 (policy.max_cost_usd),
  // projected $7.20 ($6.10-$8.30)"). REQUIRES: mu_ held.
  void Project(double cost) {
    if (c_.policy.type != agent::PolicyType::kOpenAi) return;
    done_costs_.push_back(cost);
    ++ended_;
    double mine = cost_before_ + summary_.cost_usd;
    std::string text = "spent " + vlm::FormatUsd(mine);
    if (shared_.budget) {
      const vlm::Budget::Snapshot b = shared_.budget->Now();
      mine = b.shard_spent_usd;
      text = "spent " + vlm::FormatUsd(b.spent_usd) + " " + shared_.budget->DescribeLimit();
    }
    const int left = std::max(0, int(todo_.size()) - ended_);
    const CostProjection p = ProjectCost(done_costs_, left, mine);
    if (p.known) {
      text += ", projected " + vlm::FormatUsd(p.total) + " (" + vlm::FormatUsd(p.p10) + "-" +
              vlm::FormatUsd(p.p90) + ")" + (selection_.shard.count > 1 ? " for this shard" : "");
    }
    spend_ = text;
  }

  bool ShouldStop() const { return stopping_.load() || StopSignal() != 0; }

  // Everything before the first episode; a policy that cannot be made (a
  // missing API key) stops the run before anything is written.
  Status Setup() {
    summary_.run_dir = c_.run_dir;
    ASSIGN_OR_RETURN(selection_, Select(c_));
    const Shard& shard = selection_.shard;
    if (shard.count > 1) {
      log::Info("shard {} (from {}): {} of {} episodes", shard.ToString(), shard.source,
                selection_.mine.size(), selection_.manifest.size());
    }
    summary_.shard = shard.ToString();
    if (c_.policy.type == agent::PolicyType::kOpenAi) {
      if (!shared_.limiter) shared_.limiter = ShardLimiter(c_.policy.openai, shard, shared_);
      if (!shared_.gate) {
        shared_.gate = std::make_shared<vlm::RequestGate>(c_.policy.openai.Outage(), shared_.sleep,
                                                          shared_.clock);
      }
    }
    auto outer = shared_.cancelled;
    shared_.cancelled = [outer, this] { return ShouldStop() || (outer && outer()); };
    if (!shared_.abandon) {
      // A second signal, or the first one's grace spent (jobs.stop_grace_s).
      shared_.abandon = [grace = c_.stop_grace_s] {
        return StopSignalCount() >= 2 || SecondsSinceStopSignal() >= grace;
      };
    }
    mode_ = c_.cache_mode;
    RETURN_IF_ERROR(MakeDirs(c_.run_dir));
    if (!c_.store_dir.empty()) RETURN_IF_ERROR(MakeDirs(c_.store_dir));
    const RunPlan& plan = selection_.plan;
    // One writer per store: the lock sits in the run directory even when the
    // store is on node-local disk, so a requeued task and its original meet.
    ASSIGN_OR_RETURN(RunLock lock, RunLock::Acquire(plan.store, c_.run_dir, c_.wait_for_lock,
                                                    [this] { return ShouldStop(); }));
    lock_.emplace(std::move(lock));
    if (c_.policy.type == agent::PolicyType::kOpenAi && mode_ != vlm::CacheMode::kOff) {
      // A shard's own cache unless one is configured (merge combines them).
      if (mode_ == vlm::CacheMode::kReplay && !FileExists(plan.cache)) {
        return Status::NotFound(c_.origin + ": cache.mode is replay but " + plan.cache +
                                " does not exist");
      }
      ASSIGN_OR_RETURN(cache_, store::ResponseCache::Open(plan.cache, /*create=*/true));
    }
    const bool batch = c_.policy.type == agent::PolicyType::kOpenAi &&
                       c_.policy.openai.mode == vlm::PolicyMode::kBatch &&
                       mode_ != vlm::CacheMode::kReplay;
    if (batch && !shared_.batch) {
      vlm::BatchHooks bh;
      bh.transport = shared_.transport;
      bh.sleep = shared_.sleep;
      bh.cancelled = shared_.cancelled;
      ASSIGN_OR_RETURN(shared_.batch, vlm::BatchRounds::Open(c_.policy.openai, bh));
    }
    if (!batch) shared_.batch.reset();
    RETURN_IF_ERROR(c_.policy.Make(c_.harness.tools, shared_, cache_, mode_).status());
    RETURN_IF_ERROR(OpenRunStore());
    RETURN_IF_ERROR(OpenBudget(batch));
    // Batches an earlier start left in flight are polled, never sent again.
    if (shared_.batch) RETURN_IF_ERROR(shared_.batch->Attach(store_.get()));
    return Status::Ok();
  }

  // policy.max_cost_usd: the run's ledger in the run directory (beside the
  // locks, which every shard reaches), begun at what the store says was
  // spent; a replay pays nothing.
  Status OpenBudget(bool batch) {
    if (c_.policy.type != agent::PolicyType::kOpenAi || mode_ == vlm::CacheMode::kReplay) {
      return Status::Ok();
    }
    const vlm::OpenAiOptions& o = c_.policy.openai;
    if (!(o.max_cost_usd > 0) || shared_.budget) return Status::Ok();
    vlm::Budget::Options bo;
    bo.limit_usd = o.max_cost_usd;
    bo.scope = o.max_cost_scope;
    bo.shard = selection_.shard.ToString();
    bo.shards = selection_.shard.count;
    ASSIGN_OR_RETURN(shared_.budget, vlm::Budget::Open(bo, c_.run_dir + "/spend.sqlite",
                                                       cost_before_, c_.force_new));
    if (batch && shared_.batch) shared_.batch->SetBudget(shared_.budget);
    return Status::Ok();
  }

  // The store, initialised with this process's episodes and the run's identity.
  Status OpenRunStore() {
    store_path_ = selection_.plan.store;
    summary_.store = store_path_;
    if (c_.force_new && FileExists(store_path_)) {
      log::Warn("{}: --force-new: discarding the run store (the response cache is kept)",
                store_path_);
      RETURN_IF_ERROR(RemoveStore(store_path_));
    }
    const Json config = c_.ToJson();
    const std::string config_sha = Sha256Hex(std::string_view(config.dump()));
    ASSIGN_OR_RETURN(store_, OpenStore(store_path_, config_sha));
    std::vector<store::RunEpisode> mine;
    for (const auto& e : selection_.mine) {
      store::RunEpisode r;
      r.episode_id = e.episode_id;
      r.scene_id = e.scene_id;
      r.info = {{"instruction", e.instruction_text}};
      mine.push_back(r);
    }
    RETURN_IF_ERROR(store_->Initialise(config, config_sha, mine));
    RETURN_IF_ERROR(StoreIdentity(store_.get(), config_sha, selection_.manifest, selection_.shard,
                                  c_.max_attempts));
    RETURN_IF_ERROR(store_->SetRunInfo("location", c_.LocationJson().dump()));
    RETURN_IF_ERROR(store_->SetRunInfo("provider_outage", ""));  // an earlier start's
    RETURN_IF_ERROR(store_->SetRunInfo("requests_waiting", ""));
    ASSIGN_OR_RETURN(std::vector<store::RunEpisode> state, store_->Episodes());
    for (auto& e : state) status_[e.episode_id] = e;
    ASSIGN_OR_RETURN(store::RunStore::Usage usage, store_->StepUsage());
    cost_before_ = usage.cost_usd;
    return Status::Ok();
  }

  // What to run: not done, and not failed out of its attempts.
  void PlanTodo() {
    summary_.episodes = static_cast<int>(selection_.mine.size());
    for (const store::Episode& ep : selection_.mine) {
      const store::RunEpisode& rec = status_[ep.episode_id];
      if (rec.status == store::kEpisodeDone) {
        ++summary_.skipped;
        ++summary_.done;
      } else if (rec.status == store::kEpisodeFailed && rec.failures >= c_.max_attempts) {
        ++summary_.failed;
        ++summary_.failed_final;
        ++skipped_failed_;
        summary_.failures.emplace_back(ep.episode_id, rec.error);
      } else {
        todo_.push_back(&ep);
      }
    }
    if (skipped_failed_ > 0) {
      log::Warn(
          "{}: {} episodes failed {} times and are not tried again (agnav status {} lists "
          "them; --set jobs.max_attempts=N allows more)",
          store_path_, skipped_failed_, c_.max_attempts, c_.run_dir);
    }
    Progress::Options po;
    po.enabled = show_progress_;
    progress_ = std::make_unique<Progress>("episodes", selection_.mine.size(), po);
  }

  // Runs one episode to its end (true: done or failed) or to a stop
  // (false: left running), and counts it; only store errors and the
  // errors that stop the run are returned (jobs/episode_run.h).
  Result<bool> RunOne(const store::Episode& ep) {
    store::RunEpisode rec;
    {
      std::lock_guard<std::mutex> lock(mu_);
      rec = status_[ep.episode_id];
    }
    Result<bool> ended = RunEpisodeToEnd(episode_, ep, &rec);
    if (!ended.ok()) {
      stopping_ = true;  // no worker starts or pays for anything more
      return ended.status();
    }
    if (!*ended) return false;
    std::lock_guard<std::mutex> lock(mu_);
    Project(episode_cost_[ep.episode_id]);
    episode_cost_.erase(ep.episode_id);
    if (rec.status == store::kEpisodeDone) {
      ++summary_.done;
    } else {
      ++summary_.failed;
      summary_.failures.emplace_back(ep.episode_id, rec.error);
      if (rec.failures >= c_.max_attempts) ++summary_.failed_final;
    }
    status_[ep.episode_id] = rec;
    return true;
  }

  // What every episode shares (jobs/episode_run.h). REQUIRES: after Setup.
  EpisodeContext EpisodeShare() {
    EpisodeContext x;
    x.config = &c_;
    x.scenes = scenes_.get();
    x.render_pool = render_pool_.get();
    x.store = store_.get();
    x.make_policy = [this] { return c_.policy.Make(c_.harness.tools, shared_, cache_, mode_); };
    x.on_step = [this](const store::StepRecord& s) {
      {
        std::lock_guard<std::mutex> lock(mu_);
        const double before = summary_.cost_usd;
        CountCalls(s, &summary_);
        episode_cost_[s.episode_id] += summary_.cost_usd - before;
        ++summary_.decision_steps;
        if (auto_parallel_) Retarget(s);
        progress_->SetDetail(Detail());
      }
      progress_->Refresh();
    };
    x.should_stop = [this] { return ShouldStop(); };
    return x;
  }

  void Worker() {
    while (!ShouldStop()) {
      // No new episode starts while the provider is out.
      if (shared_.gate) {
        Status held = shared_.gate->HoldWhileOutage([this] { return ShouldStop(); });
        if (held.code() == Status::Code::kUnreachable) {
          std::lock_guard<std::mutex> lock(mu_);
          stopping_ = true;
          if (fatal_.ok()) fatal_ = held;
          return;
        }
        if (!held.ok()) return;
      }
      {
        // jobs.parallel: auto: no more in flight than the rate limits can use.
        std::unique_lock<std::mutex> lock(mu_);
        while (in_flight_ >= target_ && !ShouldStop()) {
          slots_cv_.wait_for(lock, std::chrono::milliseconds(200));
        }
        if (ShouldStop()) return;
        ++in_flight_;
      }
      const size_t i = next_++;
      if (i >= todo_.size()) {
        std::lock_guard<std::mutex> lock(mu_);
        --in_flight_;
        slots_cv_.notify_all();
        return;
      }
      Result<bool> finished = RunOne(*todo_[i]);
      std::lock_guard<std::mutex> lock(mu_);
      --in_flight_;
      slots_cv_.notify_all();
      if (!finished.ok()) {
        stopping_ = true;  // no worker starts or pays for anything more
        if (fatal_.ok()) fatal_ = finished.status();
      }
      progress_->SetDetail(Detail());
      if (finished.ok() && *finished) progress_->Add();
    }
  }

  // The flush, the stop reason and the aggregate over every done episode,
  // including those of earlier starts.
  Result<RunSummary> Finish() {
    progress_->Finish();
    if (cache_ && fatal_.code() != Status::Code::kDataLoss) {
      RETURN_IF_ERROR(FlushCache(cache_.get()));
    }
    // The spending limit: said with what was spent once the requests in
    // flight are back.
    if (fatal_.code() == Status::Code::kOverBudget && shared_.budget) {
      fatal_ = shared_.budget->Reached();
    }
    RETURN_IF_ERROR(fatal_);
    if (StopSignal() != 0) {
      summary_.stopped_by = StopSignalName(StopSignal());
      log::Warn("{}: stopped by {}; every committed step is kept, rerun to resume", store_path_,
                summary_.stopped_by);
    }
    ASSIGN_OR_RETURN(std::vector<store::RunEpisode> state, store_->Episodes());
    std::vector<report::EpisodeMetrics> done;
    for (const auto& e : state) {
      if (e.status == store::kEpisodePending || e.status == store::kEpisodeRunning) {
        ++summary_.unfinished;
      }
      if (e.status != store::kEpisodeDone || e.metrics.is_null()) continue;
      done.push_back(report::EpisodeMetrics::FromJson(e.metrics));
    }
    summary_.aggregate = report::Aggregate(done);
    if (shared_.batch) {
      const vlm::BatchRounds::Stats b = shared_.batch->stats();
      summary_.batch_rounds = b.rounds;
      summary_.batch_requests = b.requests;
      summary_.batch_resumed = b.resumed;
      summary_.batch_wait_s = b.wait_s;
    }
    return summary_;
  }

  const RunConfig& c_;
  const bool show_progress_;
  vlm::OpenAiHooks shared_;  // the caller's hooks, with the run's limiter, gate and stop
  RunSummary summary_;
  Selection selection_;
  vlm::CacheMode mode_ = vlm::CacheMode::kOff;
  std::shared_ptr<store::ResponseCache> cache_;
  std::optional<RunLock> lock_;
  std::string store_path_;
  std::unique_ptr<store::RunStore> store_;
  std::vector<const store::Episode*> todo_;
  int skipped_failed_ = 0;
  std::unique_ptr<Progress> progress_;
  std::unique_ptr<ThreadPool> render_pool_;
  std::unique_ptr<SceneCache> scenes_;
  std::atomic<bool> stopping_{false};  // a fatal error or a stop signal: no new work
  EpisodeContext episode_;             // what every episode shares
  std::mutex mu_;  // guards summary_, status_, fatal_, in_flight_, provider_wait_
  std::map<int64_t, store::RunEpisode> status_;
  Status fatal_;
  int in_flight_ = 0;
  std::string provider_wait_;         // "16 requests waiting 2:40, oldest since T", or ""
  std::condition_variable slots_cv_;  // in_flight_ fell below target_, or target_ changed
  // The spend on the progress line (Project; guarded by mu_): what each
  // episode in flight paid so far, and each ended one.
  std::map<int64_t, double> episode_cost_;
  std::vector<double> done_costs_;
  int ended_ = 0;
  double cost_before_ = 0;  // what the store's steps had paid before this start
  std::string spend_;       // "spent $3.41 of $10.00 (policy.max_cost_usd), projected ..."
  bool auto_parallel_ = false;
  int target_ = 1;               // episodes in flight at most (guarded by mu_)
  double latency_s_ = -1;        // moving average of a model call's latency (-1: none yet)
  double tokens_per_call_ = -1;  // ... and of its tokens
  Stopwatch run_time_;
  std::atomic<size_t> next_{0};
};

}  // namespace

Result<RunSummary> Run(const RunConfig& c, bool show_progress, const vlm::OpenAiHooks& hooks) {
  RunSession session(c, show_progress, hooks);
  return session.Execute();
}

}  // namespace agnav::jobs
