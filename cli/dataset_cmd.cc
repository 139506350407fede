// agnav dataset info | check
#include <cstdio>

#include "cli/command.h"
#include "ingest/dataset_info.h"

namespace agnav::cli {
void AddDatasetCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  CLI::App* dataset = app->add_subcommand("dataset", "what a dataset holds, and its checks");
  dataset->require_subcommand(1);

  auto dir = std::make_shared<std::string>();
  CLI::App* info = dataset->add_subcommand(
      "info",
      "its scenes (where each navmesh came from) and splits (episodes, the check of "
      "info.geodesic_distance against the navmeshes)");
  info->add_option("--dataset", *dir, "dataset directory")
      ->required()
      ->check(CLI::ExistingDirectory);
  Bind(info, flags, exit_code, [dir]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(auto ds, store::Dataset::Open(*dir, /*create=*/false));
    ASSIGN_OR_RETURN(ingest::DatasetInfo d, ingest::DescribeDataset(ds.get()));
    std::fprintf(stderr, "dataset %s: %zu scenes, %zu splits\n", dir->c_str(), d.scenes.size(),
                 d.splits.size());
    for (const auto& s : d.scenes) {
      std::fprintf(stderr, "  scene %-16s %9llu triangles, navmesh %s%s%s", s.scene_id.c_str(),
                   (unsigned long long)s.triangles, s.navmesh_source.c_str(),
                   s.navmesh_file.empty() ? "" : " from ", s.navmesh_file.c_str());
      if (!s.error.empty()) {
        std::fprintf(stderr, ": %s", s.error.c_str());
      } else if (s.navmesh_source != "none") {
        std::fprintf(stderr, " (%d polygons, %d islands)", s.polygons, s.islands);
      }
      std::fprintf(stderr, "\n");
    }
    for (const auto& s : d.splits) {
      std::fprintf(stderr, "  split %s: %lld episodes\n", s.split.c_str(), (long long)s.episodes);
      if (s.check) {
        PrintGeodesicCheck(*s.check, "    ");
      } else if (!s.error.empty()) {
        std::fprintf(stderr, "    check damaged: %s\n", s.error.c_str());
      } else {
        std::fprintf(stderr, "    not checked (agnav dataset check --split %s)\n", s.split.c_str());
      }
    }
    return Outcome{d.ToJson()};
  });

  auto cdir = std::make_shared<std::string>();
  auto split = std::make_shared<std::string>();
  CLI::App* check = dataset->add_subcommand(
      "check",
      "recompute every episode's info.geodesic_distance on the scenes' navmeshes "
      "(habitat-sim's queries) and store the figure (ingest does this already)");
  check->add_option("--dataset", *cdir, "dataset directory")
      ->required()
      ->check(CLI::ExistingDirectory);
  check->add_option("--split", *split, "split name, e.g. val_unseen")->required();
  Bind(check, flags, exit_code, [cdir, split]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(auto ds, store::Dataset::Open(*cdir, /*create=*/false));
    ASSIGN_OR_RETURN(ingest::GeodesicCheck c, ingest::RecheckSplit(ds.get(), *split));
    PrintGeodesicCheck(c);
    return Outcome{c.ToJson()};
  });
}

}  // namespace agnav::cli
