// `agnav run CONFIG.yaml`: a config's episodes, one after another, into its
// run directory (<run_dir>/run.sqlite), resumable: finished episodes are
// skipped, an unfinished one restarts from its first step.
//
// Thread safety: one Run at a time per run directory.
#pragma once

#include <string>
#include <vector>

#include "agent/harness.h"
#include "agent/openai_policy.h"
#include "base/config.h"
#include "base/status.h"

namespace agnav::jobs {

struct PolicyConfig {
  std::string type = "oracle";    // oracle | random | openai
  uint64_t seed = 0;              // random
  double stop_probability = 0.1;  // random: per decision step
  double oracle_stop_m = 1.5;     // oracle
  agent::OpenAiOptions openai;    // openai: the other keys of `policy`

  Json ToJson() const;  // the keys of `type` only
  static Result<PolicyConfig> FromConfig(ConfigReader* reader);
  // A fresh policy for one episode; openai policies share `limiter`.
  Result<std::unique_ptr<agent::Policy>> Make(const agent::ToolConfig& tools,
                                              const agent::OpenAiHooks& hooks) const;
};

struct RunConfig {
  std::string origin;   // the config file, for messages
  std::string dataset;  // dataset directory
  std::string split = "val_unseen";
  std::vector<int64_t> episodes;  // empty = all of the split
  std::string run_dir;
  agent::HarnessConfig harness;
  render::RenderOptions render;
  PolicyConfig policy;
  double success_distance_m = 3.0;

  Json ToJson() const;  // canonical: the run's identity is its SHA-256
  // Reads the keys of DESIGN.md section 8 that this build knows; unknown keys are errors.
  static Result<RunConfig> FromJson(const Json& root, const std::string& origin);
};

// The built-in config of `agnav demo`: every default, `policy` (oracle or
// random) on `split` of `dataset`, into `run_dir`.
RunConfig DemoRunConfig(const std::string& dataset, const std::string& split,
                        const std::string& run_dir, const std::string& policy);

// Loads CONFIG.yaml and applies `--set key=value` overrides.
Result<RunConfig> LoadRunConfig(const std::string& path, const std::vector<std::string>& sets);

struct RunSummary {
  std::string run_dir;
  int episodes = 0, done = 0, failed = 0, skipped = 0;
  int decision_steps = 0;
  Json aggregate;  // report::Aggregate over done episodes
  Json ToJson() const;
};

// Runs the config; progress on stderr when `progress` is set. `hooks` reach
// the openai policy (tests inject a transport; empty = libcurl). A policy
// that reports ResourceExhausted (quota) stops the run at once with that
// error, leaving its episode unfinished for the next start; other episode
// errors mark the episode failed and the run goes on.
Result<RunSummary> Run(const RunConfig& config, bool progress,
                       const agent::OpenAiHooks& hooks = {});

}  // namespace agnav::jobs
