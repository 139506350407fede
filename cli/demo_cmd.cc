// agnav demo: the built-in default job: synthesize apartments with episodes,
// ingest them, run the oracle and the random policy on them (resumable: a
// second demo skips what is done) and print their metrics and the report.
#include "cli/command.h"
#include "ingest/synth_apartment.h"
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
  Bind(cmd, flags, exit_code, [out, opt]() -> Result<Outcome> {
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
    Json runs = Json::object();
    std::vector<report::RunReport> reports;
    for (const char* policy : {"oracle", "random"}) {
      jobs::RunConfig c =
          jobs::DemoRunConfig(dataset_dir, opt->split, *out + "/runs/" + policy, policy);
      ASSIGN_OR_RETURN(jobs::RunSummary s, jobs::Run(c, /*progress=*/true));
      std::fprintf(stderr, "\npolicy %s (%s), protocol vlnce:\n", policy, s.run_dir.c_str());
      PrintAggregate(s.aggregate);
      runs[policy] = s.ToJson();
      ASSIGN_OR_RETURN(report::RunReport r, report::LoadRunReport(s.run_dir, std::nullopt));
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
