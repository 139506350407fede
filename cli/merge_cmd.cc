// agnav merge RUN_DIR | agnav status RUN_DIR
#include <cstdio>

#include "cli/command.h"
#include "jobs/merge.h"
#include "jobs/status.h"
#include "nav/query.h"

namespace agnav::cli {
namespace {

std::string Ids(const std::vector<int64_t>& ids) {
  std::string s;
  for (size_t i = 0; i < ids.size() && i < 20; ++i) s += (i ? " " : "") + std::to_string(ids[i]);
  return s + (ids.size() > 20 ? " ..." : "");
}

void PrintFailures(const std::vector<store::RunEpisode>& failures, int max_shown) {
  for (size_t i = 0; i < failures.size() && static_cast<int>(i) < max_shown; ++i) {
    const auto& e = failures[i];
    std::fprintf(stderr, "  failed: episode %lld (%s, %d failures in %d starts): %s\n",
                 (long long)e.episode_id, e.scene_id.c_str(), e.failures, e.attempts,
                 e.error.c_str());
  }
  if (static_cast<int>(failures.size()) > max_shown) {
    std::fprintf(stderr, "  ... and %zu more (--json lists all)\n", failures.size() - max_shown);
  }
}

}  // namespace

void AddMergeCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cmd = app->add_subcommand(
      "merge", "combine a run's shard files and caches into run.sqlite (idempotent)");
  cmd->add_option("run_dir", *dir, "run directory")->required()->check(CLI::ExistingDirectory);
  Bind(cmd, flags, exit_code, [dir]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(jobs::MergeResult m, jobs::Merge(*dir));
    Outcome o{m.ToJson()};
    if (m.nothing_to_merge) {
      std::fprintf(stderr, "%s: an unsharded run; run.sqlite is the run, nothing to merge\n",
                   dir->c_str());
      return o;
    }
    std::fprintf(stderr,
                 "merged %d of %d shards of run %s into %s: %d episodes, %d done, %d failed, %d "
                 "unfinished\n",
                 m.shards_found, m.shard_count, m.run_id.substr(0, 12).c_str(), m.out.c_str(),
                 m.episodes, m.done, m.failed, m.unfinished);
    if (!m.missing_shards.empty()) {
      std::vector<int64_t> shards(m.missing_shards.begin(), m.missing_shards.end());
      std::fprintf(stderr, "  missing shards (no file): %s; their %zu episodes: %s\n",
                   Ids(shards).c_str(), m.missing.size(), Ids(m.missing).c_str());
    }
    PrintFailures(m.failures, 20);
    if (!m.cache.empty()) {
      std::fprintf(stderr, "  response cache %s: %lld entries added\n", m.cache.c_str(),
                   (long long)m.cache_entries_added);
    }
    if (m.done != m.episodes) o.exit_code = kExitPartial;
    return o;
  });
}

void AddStatusCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cmd =
      app->add_subcommand("status", "a run's progress per shard, its failures and its cost");
  cmd->add_option("run_dir", *dir, "run directory")->required()->check(CLI::ExistingDirectory);
  Bind(cmd, flags, exit_code, [dir]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(jobs::RunStatus r, jobs::InspectRun(*dir));
    std::fprintf(stderr, "run %s (run id %s): %d episodes", dir->c_str(),
                 r.run_id.substr(0, 12).c_str(), r.manifest_episodes);
    if (r.shard_count > 0) std::fprintf(stderr, ", %d shards", r.shard_count);
    if (r.merged)
      std::fprintf(stderr, r.merge_stale ? ", merged (stale: merge again)" : ", merged");
    std::fprintf(stderr, "\n  %-12s %8s %6s %6s %8s %8s %7s %8s %7s %10s %9s\n", "shard",
                 "episodes", "done", "failed", "running", "pending", "steps", "requests", "cached",
                 "tokens", "cost $");
    auto row = [](const jobs::StoreStatus& s) {
      std::fprintf(
          stderr, "  %-12s %8d %6d %6d %8d %8d %7lld %8lld %7lld %10lld %9.4f\n", s.shard.c_str(),
          s.episodes, s.done, s.failed, s.running, s.pending, (long long)s.usage.steps,
          (long long)s.usage.requests, (long long)s.usage.cache_hits,
          (long long)(s.usage.prompt_tokens + s.usage.completion_tokens), s.usage.cost_usd);
    };
    for (const auto& s : r.stores) row(s);
    if (r.stores.size() > 1) row(r.total);
    for (int i : r.missing_shards) {
      std::fprintf(stderr, "  %-12s not started (no file)\n",
                   (std::to_string(i) + "/" + std::to_string(r.shard_count)).c_str());
    }
    if (r.total.usage.cached_cost_usd > 0) {
      std::fprintf(stderr, "  answered from the cache: calls that cost $%.4f when sent\n",
                   r.total.usage.cached_cost_usd);
    }
    if (!r.spend.line.empty()) std::fprintf(stderr, "  %s\n", r.spend.line.c_str());
    if (r.total.nav_limit_hits > 0) {
      std::fprintf(stderr,
                   "  %lld geodesic queries in %d episodes ran past their search budget "
                   "(nav.query habitat: %d nodes, %d polygons, answered \"no path\" as "
                   "habitat-sim answers them; large: partial paths)\n",
                   (long long)r.total.nav_limit_hits, r.total.nav_limit_episodes,
                   nav::kHabitatMaxNodes, nav::kHabitatMaxPolys);
    }
    if (!r.total.in_progress.empty()) {
      std::fprintf(stderr,
                   "  running (in flight, or cut short and resumed on the next start): %s\n",
                   Ids(r.total.in_progress).c_str());
    }
    for (const auto& s : r.stores) {
      if (!s.provider_wait.empty()) {
        std::fprintf(stderr, "  %s: %s\n", s.shard.c_str(), s.provider_wait.c_str());
      }
      if (!s.batch_line.empty()) {
        std::fprintf(stderr, "  %s: %d batch rounds, %lld requests; %s\n", s.shard.c_str(),
                     s.batch_rounds, static_cast<long long>(s.batch_requests),
                     s.batch_line.c_str());
      }
    }
    PrintFailures(r.total.failures, 20);
    if (r.total.failed_final > 0) {
      std::fprintf(stderr, "  %d failed for good (out of attempts: --set jobs.max_attempts=N)\n",
                   r.total.failed_final);
    }
    return Outcome{r.ToJson()};
  });
}

}  // namespace agnav::cli
