// agnav import trajectories FILE --dataset D --episodes SPLIT [--run-dir R]
#include <cstdio>

#include "cli/command.h"
#include "review/import.h"

namespace agnav::cli {

void AddImportCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  CLI::App* import = app->add_subcommand("import", "score results produced elsewhere");
  import->require_subcommand(1);
  auto o = std::make_shared<review::ImportOptions>();
  auto protocol = std::make_shared<std::string>("vlnce");
  auto dtw = std::make_shared<std::string>("fast");
  CLI::App* t = import->add_subcommand(
      "trajectories", "VLN-CE inference-format trajectories, scored on the dataset's navmeshes");
  t->add_option("file", o->file, "{episode_id: [{position, heading, stop}, ...]} (json or .gz)")
      ->required()
      ->check(CLI::ExistingFile);
  t->add_option("--dataset", o->dataset, "dataset directory")->required();
  t->add_option("--episodes", o->split, "the episodes' split")->required();
  t->add_option("--run-dir", o->run_dir, "also store them as a run here");
  t->add_option("--protocol", *protocol, "vlnce | opennav")->capture_default_str();
  t->add_option("--success-distance", o->score.success_distance_m, "metres")->capture_default_str();
  t->add_option("--dtw", *dtw, "fast | exact")->capture_default_str();
  Bind(t, flags, exit_code, [o, protocol, dtw]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(o->score.protocol, report::ParseProtocol(*protocol));
    ASSIGN_OR_RETURN(o->score.dtw, report::ParseDtwMethod(*dtw));
    ASSIGN_OR_RETURN(Json j, review::ImportTrajectories(*o));
    std::fprintf(stderr, "scored %zu episodes of %s: protocol %s, DTW %s%s\n", j["episodes"].size(),
                 o->file.c_str(), protocol->c_str(), dtw->c_str(),
                 o->run_dir.empty() ? "" : (", stored in " + o->run_dir).c_str());
    PrintAggregate(j["aggregate"]);
    return Outcome{j};
  });
}

}  // namespace agnav::cli
