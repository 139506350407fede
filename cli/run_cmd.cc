// agnav run CONFIG.yaml [--set key=value ...] [--shard i/n] [--parallel K] [--force-new]
#include <cstdio>

#include "base/redact.h"
#include "base/stop_signal.h"
#include "cli/command.h"
#include "jobs/run.h"

namespace agnav::cli {

void PrintAggregate(const Json& aggregate, const Json& intervals) {
  std::fprintf(stderr, "  %-10s", "episodes");
  std::fprintf(stderr, " %lld\n", (long long)aggregate.value("episodes", 0));
  const std::pair<const char*, const char*> kRows[] = {
      {"NE", "distance_to_goal"}, {"SR", "success"},
      {"OSR", "oracle_success"},  {"SPL", "spl"},
      {"nDTW", "ndtw"},           {"SDTW", "sdtw"},
      {"TL", "path_length"},      {"steps", "steps_taken"}};
  for (const auto& [label, key] : kRows) {
    const Json& v = aggregate.value(key, Json(nullptr));
    const Json ci = intervals.is_object() ? intervals.value(key, Json()) : Json();
    if (v.is_number() && ci.is_array() && ci.size() == 2) {
      std::fprintf(stderr, "  %-10s %.3f  [%.3f, %.3f]\n", label, v.get<double>(),
                   ci[0].get<double>(), ci[1].get<double>());
    } else if (v.is_number()) {
      std::fprintf(stderr, "  %-10s %.3f\n", label, v.get<double>());
    } else {
      std::fprintf(stderr, "  %-10s n/a\n", label);
    }
  }
}

void AddRunCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  auto config = std::make_shared<std::string>();
  auto sets = std::make_shared<std::vector<std::string>>();
  CLI::App* cmd = app->add_subcommand("run", "run a config's episodes into its run directory");
  cmd->add_option("config", *config, "run config (YAML)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--set", *sets, "override a config key: a.b=value (repeatable)");
  auto force_new = std::make_shared<bool>(false);
  auto parallel = std::make_shared<int>(0);
  auto store_dir = std::make_shared<std::string>();
  auto plan = std::make_shared<bool>(false);
  cmd->add_option("--store-dir", *store_dir,
                  "write this process's run store and cache here instead of run_dir (node-local "
                  "disk; copy them back when done)");
  cmd->add_flag("--plan", *plan,
                "print where this process would write (run_dir=, shard=, store=, cache= lines) "
                "and exit");
  auto print_config = std::make_shared<bool>(false);
  cmd->add_flag("--print-config", *print_config,
                "with --plan: print the config as read (its bases merged, --set applied)");
  cmd->add_option("--parallel", *parallel,
                  "episodes in flight in this process (default: jobs.parallel: 1, or auto)")
      ->check(CLI::Range(1, 1024));
  auto shard = std::make_shared<std::string>();
  cmd->add_option("--shard", *shard,
                  "run shard i of n (i/n); default: the array job's environment (Slurm, "
                  "Kubernetes Indexed Job, AWS Batch), else all");
  auto wait = std::make_shared<bool>(false);
  cmd->add_flag("--wait", *wait,
                "when another agnav is writing this run store, wait for it to end (default: "
                "refuse at once, naming it)");
  cmd->add_flag("--force-new", *force_new,
                "discard the run directory's run store and start over (the cache is kept)");
  Bind(cmd, flags, exit_code,
       [config, sets, force_new, shard, parallel, store_dir, plan, print_config, wait,
        &flags]() -> Result<Outcome> {
         ASSIGN_OR_RETURN(jobs::RunConfig c, jobs::LoadRunConfig(*config, *sets));
         c.force_new = *force_new;
         c.wait_for_lock = *wait;
         c.shard = *shard;
         if (*parallel > 0) c.parallel = *parallel;
         if (!store_dir->empty()) c.store_dir = *store_dir;
         if (*plan) {
           ASSIGN_OR_RETURN(jobs::RunPlan p, jobs::PlanRun(c));
           Outcome o{p.ToJson()};
           if (*print_config) {
             ASSIGN_OR_RETURN(Json merged, jobs::LoadRunConfigJson(*config, *sets));
             o.summary["config"] = merged;
             o.summary["identity"] = c.ToJson();
             // A base_url's credentials are secrets too.
             if (!flags.json) std::printf("%s\n", Redact(merged.dump(2)).c_str());
             return o;
           }
           if (!flags.json) {
             std::printf("run_dir=%s\nshard=%s\nstore=%s\ncache=%s\nepisodes=%d\n",
                         p.run_dir.c_str(), p.shard.ToString().c_str(), p.store.c_str(),
                         p.cache.c_str(), p.shard_episodes);
           }
           return o;
         }
         InstallStopSignalHandlers();
         ASSIGN_OR_RETURN(jobs::RunSummary s, jobs::Run(c, /*progress=*/true));
         std::fprintf(
             stderr,
             "run %s (shard %s): %d episodes, %d done (%d from before), %d failed; protocol "
             "%s, DTW %s\n",
             s.store.c_str(), s.shard.c_str(), s.episodes, s.done, s.skipped, s.failed,
             report::ProtocolName(c.score.protocol), report::DtwMethodName(c.score.dtw));
         for (const auto& [id, error] : s.failures) {
           std::fprintf(stderr, "  failed: episode %lld: %s\n", (long long)id,
                        Redact(error).c_str());
         }
         if (s.requests + s.cache_hits > 0) {
           std::fprintf(
               stderr,
               "  model calls: %lld sent (%lld attempts), %lld from the cache; tokens %lld in, "
               "%lld out; cost $%.4f\n",
               (long long)s.requests, (long long)s.attempts, (long long)s.cache_hits,
               (long long)s.prompt_tokens, (long long)s.completion_tokens, s.cost_usd);
         }
         if (s.batch_rounds + s.batch_resumed > 0) {
           std::fprintf(stderr,
                        "  batch mode: %d rounds, %lld requests, %.1f s waited; %lld answers "
                        "from batches of an earlier start\n",
                        s.batch_rounds, (long long)s.batch_requests, s.batch_wait_s,
                        (long long)s.batch_resumed);
         }
         if (s.truncated_answers > 0) {
           std::fprintf(stderr,
                        "  %lld answers were cut off at the completion budget (finish_reason "
                        "length); raise policy.max_tokens if they lack tool calls\n",
                        (long long)s.truncated_answers);
         }
         PrintAggregate(s.aggregate);
         Outcome o{s.ToJson()};
         if (!s.stopped_by.empty()) {
           std::fprintf(stderr, "  stopped by %s with %d episodes unfinished; rerun to resume\n",
                        s.stopped_by.c_str(), s.unfinished);
           o.exit_code = kExitStopped;
         } else if (s.failed > 0) {
           o.exit_code = kExitPartial;
         }
         return o;
       });
}

}  // namespace agnav::cli
