// The run half of `agnav demo` on a dataset already ingested: for each
// policy (the oracle and the random baseline), its config written out with
// every default, its shards run by local worker processes (resumable: a
// second demo skips what is done), merged, and its report loaded.
// Synthesizing and ingesting the dataset (ingest/) and printing (cli/) are
// the caller's.
//
// Thread safety: one demo at a time per output directory.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "jobs/local_workers.h"
#include "jobs/merge.h"
#include "report/tables.h"

namespace agnav::jobs {

// One policy's run.
struct DemoRun {
  std::string policy;   // oracle | random
  std::string config;   // <out_dir>/configs/<policy>.yaml
  std::string run_dir;  // <out_dir>/runs/<policy>
  std::vector<WorkerResult> workers;
  int done = 0, skipped = 0;  // summed over the workers; skipped: done before
  MergeResult merge;
  report::RunReport report;  // scored under the config's protocol (vlnce)
  Json ToJson() const;       // {config, run_dir, workers, merge, done, skipped, aggregate}
};

struct DemoOptions {
  std::string dataset_dir;  // an ingested dataset
  std::string split = "val";
  std::string out_dir;  // configs/ and runs/ go here
  int workers = 2;      // local worker processes per policy, one shard each, [1, 64]
  std::vector<std::string> policies = {"oracle", "random"};
  std::string agnav;  // the binary the workers run (default: this one)
  // Told before a policy's workers start and after its report is loaded.
  std::function<void(const DemoRun&)> on_start;
  std::function<void(const DemoRun&)> on_done;
};

struct DemoResult {
  // A stop signal reached the workers: they committed what they had; a
  // second demo resumes. `runs` then holds the policies finished before.
  bool stopped = false;
  std::vector<DemoRun> runs;
};

// Errors: a config that does not load, a worker that failed (its exit code
// and the tail of its log), a merge that cannot be made.
Result<DemoResult> RunDemo(const DemoOptions& options);

// The built-in config of `agnav demo` as a YAML file's text: every default,
// `policy` (oracle or random) on `split` of `dataset`, into `run_dir` (the
// demo writes it for its workers).
std::string DemoRunConfigYaml(const std::string& dataset, const std::string& split,
                              const std::string& run_dir, const std::string& policy);

}  // namespace agnav::jobs
