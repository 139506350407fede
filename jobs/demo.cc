#include "jobs/demo.h"

#include "base/exit_codes.h"
#include "base/file.h"
#include "jobs/run.h"

namespace agnav::jobs {
namespace {

// The error of a worker that did not finish: its exit code and its log's tail.
Status WorkerFailed(const DemoRun& run, const WorkerResult& w) {
  auto log = ReadFile(w.log);
  const std::string tail =
      log.ok() ? log->substr(log->size() > 600 ? log->size() - 600 : 0) : "";
  return Status::Internal("demo: worker " + w.shard.ToString() + " of " + run.policy + " exited " +
                          std::to_string(w.exit_code) + " (" + w.log + "):\n" + tail);
}

}  // namespace

Json DemoRun::ToJson() const {
  Json shards = Json::array();
  for (const auto& w : workers) {
    shards.push_back({{"shard", w.shard.ToString()},
                      {"exit_code", w.exit_code},
                      {"log", w.log},
                      {"summary", w.summary}});
  }
  return Json{{"config", config},    {"run_dir", run_dir}, {"workers", shards},
              {"merge", merge.ToJson()}, {"done", done},   {"skipped", skipped},
              {"aggregate", report.aggregate}};
}

std::string DemoRunConfigYaml(const std::string& dataset, const std::string& split,
                              const std::string& run_dir, const std::string& policy) {
  const Json q = Json::array({dataset, split, run_dir});  // JSON strings are YAML strings
  return "# agnav demo: policy " + policy + " with every default (DESIGN.md section 8)\n" +
         "dataset: " + q[0].dump() + "\nsplit: " + q[1].dump() + "\nrun_dir: " + q[2].dump() +
         "\npolicy: {type: " + policy + (policy == "random" ? ", seed: 1" : "") + "}\n";
}

Result<DemoResult> RunDemo(const DemoOptions& o) {
  if (o.workers < 1 || o.workers > 64) {
    return Status::InvalidArgument("demo: workers must be in [1, 64]");
  }
  const std::string self = o.agnav.empty() ? SelfExecutable() : o.agnav;
  DemoResult result;
  for (const std::string& policy : o.policies) {
    DemoRun run;
    run.policy = policy;
    run.run_dir = o.out_dir + "/runs/" + policy;
    run.config = o.out_dir + "/configs/" + policy + ".yaml";
    RETURN_IF_ERROR(MakeDirs(o.out_dir + "/configs"));
    RETURN_IF_ERROR(
        WriteFileAtomic(run.config, DemoRunConfigYaml(o.dataset_dir, o.split, run.run_dir, policy)));
    RETURN_IF_ERROR(LoadRunConfig(run.config, {}).status());  // before any worker starts
    if (o.on_start) o.on_start(run);
    ASSIGN_OR_RETURN(run.workers, RunLocalShards(self, run.config, run.run_dir, o.workers));
    for (const auto& w : run.workers) {
      if (w.exit_code == kExitStopped) result.stopped = true;
      if (w.exit_code != kExitOk && w.exit_code != kExitStopped) return WorkerFailed(run, w);
      if (w.summary.is_object()) {
        run.done += w.summary.value("done", 0);
        run.skipped += w.summary.value("skipped", 0);
      }
    }
    if (result.stopped) return result;
    ASSIGN_OR_RETURN(run.merge, Merge(run.run_dir));
    ASSIGN_OR_RETURN(run.report, report::LoadRunReport(run.run_dir, std::nullopt));
    if (o.on_done) o.on_done(run);
    result.runs.push_back(std::move(run));
  }
  return result;
}

}  // namespace agnav::jobs
