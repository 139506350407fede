// agnav run CONFIG.yaml [--set key=value ...] [--shard i/n] [--parallel K] [--force-new]
//           [--plan [--like RUN_DIR] [--compare-to RUN_DIR] [--detect D]]
#include <cstdio>

#include "base/redact.h"
#include "base/stop_signal.h"
#include "cli/command.h"
#include "jobs/forecast.h"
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
  auto forecast = std::make_shared<jobs::ForecastOptions>();
  cmd->add_option("--like", forecast->like_dir,
                  "with --plan: forecast from this finished run directory's episodes (default: "
                  "the paper's protocol, with its assumptions named)");
  cmd->add_option("--compare-to", forecast->compare_dir,
                  "with --plan: the smallest SR difference against this run that the episodes "
                  "detect (80% power, alpha 0.05, paired McNemar)");
  cmd->add_option("--detect", forecast->detect,
                  "with --plan: how many episodes (and what cost) an SR difference this large "
                  "needs, e.g. 0.05")
      ->check(CLI::Range(1e-6, 1.0));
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
       [config, sets, force_new, shard, parallel, store_dir, plan, print_config, wait, forecast,
        &flags]() -> Result<Outcome> {
         ASSIGN_OR_RETURN(jobs::RunConfig c, jobs::LoadRunConfig(*config, *sets));
         c.force_new = *force_new;
         c.wait_for_lock = *wait;
         c.shard = *shard;
         if (*parallel > 0) c.parallel = *parallel;
         if (!store_dir->empty()) c.store_dir = *store_dir;
         const bool forecasting =
             !forecast->like_dir.empty() || !forecast->compare_dir.empty() || forecast->detect > 0;
         if (forecasting && (!*plan || *print_config)) {
           return Status::InvalidArgument("--like, --compare-to and --detect go with --plan");
         }
         if (*plan && *print_config) {
           ASSIGN_OR_RETURN(jobs::RunPlan p, jobs::PlanRun(c));
           Outcome o{p.ToJson()};
           ASSIGN_OR_RETURN(Json merged, jobs::LoadRunConfigJson(*config, *sets));
           o.summary["config"] = merged;
           o.summary["identity"] = c.ToJson();
           // A base_url's credentials are secrets too.
           if (!flags.json) std::printf("%s\n", Redact(merged.dump(2)).c_str());
           return o;
         }
         if (*plan) {
           ASSIGN_OR_RETURN(jobs::Forecast f, jobs::ForecastRun(c, *forecast));
           const jobs::RunPlan& p = f.plan;
           Outcome o{p.ToJson()};
           o.summary["forecast"] = f.ToJson();
           if (!flags.json) {
             // These five lines first, as they were: the sbatch template reads them.
             std::printf("run_dir=%s\nshard=%s\nstore=%s\ncache=%s\nepisodes=%d\n",
                         p.run_dir.c_str(), p.shard.ToString().c_str(), p.store.c_str(),
                         p.cache.c_str(), p.shard_episodes);
             for (const std::string& line : f.Lines()) std::printf("%s\n", Redact(line).c_str());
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
