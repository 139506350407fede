// agnav demo: the built-in default job: synthesize apartments with episodes
// and ingest them (ingest::SynthAndIngest), run the oracle and the random
// policy on them, each sharded over local worker processes, merge the
// shards (jobs::RunDemo), and print their metrics and the report.
#include "base/file.h"
#include "base/stop_signal.h"
#include "cli/command.h"
#include "ingest/synth_apartment.h"
#include "jobs/demo.h"
#include "report/tables.h"
#include "store/dataset.h"

namespace agnav::cli {
namespace {

// What the demo's dataset holds: its scenes, splits and first episodes.
Result<Json> PrintDataset(const std::string& dataset_dir) {
  ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(dataset_dir, /*create=*/false));
  ASSIGN_OR_RETURN(auto scenes, dataset->ListScenes());
  ASSIGN_OR_RETURN(auto splits, dataset->CountEpisodes());
  std::fprintf(stderr, "\nagnav demo: dataset %s\n", dataset_dir.c_str());
  std::fprintf(stderr, "  %-12s %10s %8s %9s %12s %12s  %s\n", "scene", "triangles", "textures",
               "materials", "source B", "pack B", "bounds (m)");
  Json scene_list = Json::array();
  for (const auto& s : scenes) {
    const Vec3 size = s.bounds_max - s.bounds_min;
    std::fprintf(stderr, "  %-12s %10llu %8llu %9llu %12llu %12llu  %.1f x %.1f x %.1f\n",
                 s.scene_id.c_str(), (unsigned long long)s.triangles,
                 (unsigned long long)s.textures, (unsigned long long)s.materials,
                 (unsigned long long)s.source_bytes, (unsigned long long)s.pack_bytes, size.x(),
                 size.y(), size.z());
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
  return Json{{"scenes", scene_list}, {"splits", splits}};
}

void PrintStart(const jobs::DemoRun& run, int workers) {
  std::fprintf(stderr, "\npolicy %s: agnav run %s --shard i/%d, %d local workers\n",
               run.policy.c_str(), run.config.c_str(), workers, workers);
}

void PrintDone(const jobs::DemoRun& run) {
  for (const auto& w : run.workers) {
    if (!w.summary.is_object()) continue;
    std::fprintf(stderr, "  worker %s: %d episodes, %d done (%d from before), log %s\n",
                 w.shard.ToString().c_str(), w.summary.value("episodes", 0),
                 w.summary.value("done", 0), w.summary.value("skipped", 0), w.log.c_str());
  }
  std::fprintf(stderr, "  merged %d shards into %s: %d of %d episodes done\n",
               run.merge.shards_found, run.merge.out.c_str(), run.merge.done, run.merge.episodes);
  std::fprintf(stderr, "policy %s (%s), protocol vlnce:\n", run.policy.c_str(),
               run.run_dir.c_str());
  PrintAggregate(run.report.aggregate);
}

// The main table with the paper's published rows, and the tool statistics
// (agnav report writes these and more, also as HTML).
Status PrintReport(const jobs::DemoResult& demo, const std::string& out) {
  std::vector<report::RunReport> reports;
  for (const auto& run : demo.runs) reports.push_back(run.report);
  ASSIGN_OR_RETURN(auto paper, report::LoadBaselines("paper"));
  const std::string text =
      "\n" +
      report::RenderTable(report::TableKind::kMain, reports, paper,
                          report::TableFormat::kMarkdown) +
      "\n" +
      report::RenderTable(report::TableKind::kTools, reports, {}, report::TableFormat::kMarkdown);
  std::fputs(text.c_str(), stderr);
  std::fprintf(
      stderr,
      "\nHTML report: agnav report %s/runs/oracle %s/runs/random --format html --out %s/report\n",
      out.c_str(), out.c_str(), out.c_str());
  return Status::Ok();
}

}  // namespace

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
    const std::string dataset_dir = *out + "/dataset";
    ASSIGN_OR_RETURN(Json synth, RunSynth(*opt, dataset_dir));
    ASSIGN_OR_RETURN(Json dataset, PrintDataset(dataset_dir));
    InstallStopSignalHandlers();  // Ctrl-C: the workers commit and stop; wait for them
    jobs::DemoOptions d;
    d.dataset_dir = dataset_dir;
    d.split = opt->split;
    d.out_dir = *out;
    d.workers = *workers;
    d.on_start = [n = *workers](const jobs::DemoRun& run) { PrintStart(run, n); };
    d.on_done = PrintDone;
    ASSIGN_OR_RETURN(jobs::DemoResult demo, jobs::RunDemo(d));
    Json runs = Json::object();
    for (const auto& run : demo.runs) runs[run.policy] = run.ToJson();
    if (demo.stopped) {
      std::fprintf(stderr, "demo stopped by a signal; rerun agnav demo to resume\n");
      return Outcome{Json{{"stopped", true}, {"runs", runs}}, kExitStopped};
    }
    RETURN_IF_ERROR(PrintReport(demo, *out));
    return Outcome{Json{{"dataset", dataset_dir},
                        {"synth", synth},
                        {"scenes", dataset["scenes"]},
                        {"splits", dataset["splits"]},
                        {"runs", runs}}};
  });
}

}  // namespace agnav::cli
