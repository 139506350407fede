// agnav demo: the built-in default job: synthesize apartments with episodes,
// ingest them, run the oracle and the random policy on them, each sharded
// over local worker processes (resumable: a second demo skips what is
// done), merge the shards and print their metrics and the report.
#include "cli/command.h"
#include "ingest/synth_apartment.h"
#include "base/file.h"
#include "base/stop_signal.h"
#include "jobs/local_workers.h"
#include "jobs/merge.h"
#include "jobs/run.h"
#include "report/tables.h"
#include "store/dataset.h"

namespace agnav::cli {

void AddDemoCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  auto out = std::make_shared<std::string>("demo-data");
  auto opt = std::make_shared<ingest::SynthOptions>();
  opt->scenes = 2;
  opt->seed = 1;
  opt->episodes = 10;
  CLI::App* cmd = app->add_subcommand("demo", "synthesize a dataset, ingest it, print a report");
  cmd->add_option("--out", *out, "working directory")->capture_default_str();
  cmd->add_option("--scenes", opt->scenes, "apartments")->capture_default_str();
  cmd->add_option("--seed", opt->seed, "random seed")->capture_default_str();
  cmd->add_option("--episodes", opt->episodes, "synthetic episodes")->capture_default_str();
  auto workers = std::make_shared<int>(2);
  cmd->add_option("--workers", *workers, "local worker processes, one shard each")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  Bind(cmd, flags, exit_code, [out, opt, workers]() -> Result<Outcome> {
    opt->out_dir = *out + "/synth";
    std::string dataset_dir = *out + "/dataset";
    ASSIGN_OR_RETURN(Json synth, RunSynth(*opt, dataset_dir));
    ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(dataset_dir, /*create=*/false));
    ASSIGN_OR_RETURN(auto scenes, dataset->ListScenes());
    ASSIGN_OR_RETURN(auto splits, dataset->CountEpisodes());
    std::fprintf(stderr, "\nagnav demo: dataset %s\n", dataset_dir.c_str());
    std::fprintf(stderr, "  %-12s %10s %8s %9s %12s %12s  %s\n", "scene", "triangles", "textures",
                 "materials", "source B", "pack B", "bounds (m)");
    Json scene_list = Json::array();
    for (const auto& s : scenes) {
      std::fprintf(stderr, "  %-12s %10llu %8llu %9llu %12llu %12llu  %.1f x %.1f x %.1f\n",
                   s.scene_id.c_str(), (unsigned long long)s.triangles,
                   (unsigned long long)s.textures, (unsigned long long)s.materials,
                   (unsigned long long)s.source_bytes, (unsigned long long)s.pack_bytes,
                   s.bounds_max[0] - s.bounds_min[0], s.bounds_max[1] - s.bounds_min[1],
                   s.bounds_max[2] - s.bounds_min[2]);
      scene_list.push_back({{"scene_id", s.scene_id},
                            {"triangles", s.triangles},
                            {"textures", s.textures},
                            {"pack_bytes", s.pack_bytes}});
    }
    for (const auto& [split, n] : splits)
      std::fprintf(stderr, "  split %s: %lld episodes\n", split.c_str(), (long long)n);
    if (!splits.empty()) {
      ASSIGN_OR_RETURN(auto eps, dataset->LoadEpisodes(splits.begin()->first));
      for (size_t i = 0; i < eps.size() && i < 3; ++i) {
        std::fprintf(stderr, "  episode %lld (%s, %.1f m): %s\n", (long long)eps[i].episode_id,
                     eps[i].scene_id.c_str(), eps[i].geodesic_distance.value_or(0),
                     eps[i].instruction_text.c_str());
      }
    }
    // Each policy: its config written out, its 2 shards run by 2 local
    // worker processes (resumable: a second demo skips what is done), merged.
    InstallStopSignalHandlers();  // Ctrl-C: the workers commit and stop; wait for them
    Json runs = Json::object();
    std::vector<report::RunReport> reports;
    const std::string self = jobs::SelfExecutable();
    for (const char* policy : {"oracle", "random"}) {
      const std::string run_dir = *out + "/runs/" + policy;
      const std::string config = *out + "/configs/" + policy + ".yaml";
      RETURN_IF_ERROR(MakeDirs(*out + "/configs"));
      RETURN_IF_ERROR(WriteFileAtomic(
          config, jobs::DemoRunConfigYaml(dataset_dir, opt->split, run_dir, policy)));
      RETURN_IF_ERROR(jobs::LoadRunConfig(config, {}).status());  // before any worker starts
      std::fprintf(stderr, "\npolicy %s: agnav run %s --shard i/%d, %d local workers\n", policy,
                   config.c_str(), *workers, *workers);
      ASSIGN_OR_RETURN(std::vector<jobs::WorkerResult> ws,
                       jobs::RunLocalShards(self, config, run_dir, *workers));
      Json shards = Json::array();
      int done = 0, skipped = 0;
      bool stopped = false;
      for (const auto& w : ws) {
        shards.push_back({{"shard", w.shard.ToString()},
                          {"exit_code", w.exit_code},
                          {"log", w.log},
                          {"summary", w.summary}});
        if (w.exit_code == kExitStopped) stopped = true;
        if (w.exit_code != kExitOk && w.exit_code != kExitStopped) {
          auto log = ReadFile(w.log);
          std::string tail = log.ok() ? log->substr(log->size() > 600 ? log->size() - 600 : 0) : "";
          return Status::Internal("demo: worker " + w.shard.ToString() + " of " + policy +
                                  " exited " + std::to_string(w.exit_code) + " (" + w.log + "):\n" +
                                  tail);
        }
        if (w.summary.is_object()) {
          done += w.summary.value("done", 0);
          skipped += w.summary.value("skipped", 0);
          std::fprintf(stderr, "  worker %s: %d episodes, %d done (%d from before), log %s\n",
                       w.shard.ToString().c_str(), w.summary.value("episodes", 0),
                       w.summary.value("done", 0), w.summary.value("skipped", 0), w.log.c_str());
        }
      }
      if (stopped) {
        std::fprintf(stderr, "demo stopped by a signal; rerun agnav demo to resume\n");
        return Outcome{Json{{"stopped", true}, {"runs", runs}}, kExitStopped};
      }
      ASSIGN_OR_RETURN(jobs::MergeResult m, jobs::Merge(run_dir));
      std::fprintf(stderr, "  merged %d shards into %s: %d of %d episodes done\n", m.shards_found,
                   m.out.c_str(), m.done, m.episodes);
      ASSIGN_OR_RETURN(report::RunReport r, report::LoadRunReport(run_dir, std::nullopt));
      std::fprintf(stderr, "policy %s (%s), protocol vlnce:\n", policy, run_dir.c_str());
      PrintAggregate(r.aggregate);
      runs[policy] = {{"config", config},        {"run_dir", run_dir}, {"workers", shards},
                      {"merge", m.ToJson()},     {"done", done},       {"skipped", skipped},
                      {"aggregate", r.aggregate}};
      reports.push_back(std::move(r));
    }
    // The report: the main table with the paper's published rows, and the
    // tool statistics (agnav report writes these and more, also as HTML).
    ASSIGN_OR_RETURN(auto paper, report::LoadBaselines("paper"));
    std::string text =
        "\n" +
        report::RenderTable(report::TableKind::kMain, reports, paper,
                            report::TableFormat::kMarkdown) +
        "\n" +
        report::RenderTable(report::TableKind::kTools, reports, {}, report::TableFormat::kMarkdown);
    std::fputs(text.c_str(), stderr);
    std::fprintf(
        stderr,
        "\nHTML report: agnav report %s/runs/oracle %s/runs/random --format html --out %s/report\n",
        out->c_str(), out->c_str(), out->c_str());
    return Outcome{Json{{"dataset", dataset_dir},
                        {"synth", synth},
                        {"scenes", scene_list},
                        {"splits", splits},
                        {"runs", runs}}};
  });
}

}  // namespace agnav::cli
