// agnav synth
#include "cli/command.h"
#include "ingest/ingest.h"
#include "ingest/synth_apartment.h"

namespace agnav::cli {

Result<Json> RunSynth(const ingest::SynthOptions& options, const std::string& dataset_dir) {
  ASSIGN_OR_RETURN(ingest::SynthIngestResult r, ingest::SynthAndIngest(options, dataset_dir));
  for (const auto& f : r.written.scenes) {
    std::fprintf(stderr,
                 "wrote %s: %d rooms, %d doors, %d signs, %d objects, %lld triangles, %d "
                 "episodes\n",
                 f.glb_path.c_str(), f.rooms, f.doors, f.signs, f.objects, (long long)f.triangles,
                 f.episodes);
  }
  if (r.written.episodes > 0) {
    std::fprintf(stderr, "wrote %s and %s (%d episodes)\n", r.written.episodes_path.c_str(),
                 r.written.gt_path.c_str(), r.written.episodes);
  }
  Json out = r.ToJson();
  out["out"] = options.out_dir;
  out["seed"] = options.seed;
  return out;
}

void AddSynthCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  auto opt = std::make_shared<ingest::SynthOptions>();
  auto dataset = std::make_shared<std::string>();
  CLI::App* cmd = app->add_subcommand("synth", "write procedural textured apartments (.glb)");
  cmd->add_option("--out", opt->out_dir, "output directory (scenes/<id>.glb)")->required();
  cmd->add_option("--scenes", opt->scenes, "number of apartments")->capture_default_str();
  cmd->add_option("--seed", opt->seed, "random seed; same seed, same bytes")->capture_default_str();
  cmd->add_option("--rooms", opt->apartment.rooms, "rooms per apartment [2, 16]")
      ->capture_default_str();
  cmd->add_option("--target-tris", opt->apartment.target_tris,
                  "tessellate to about this many triangles (0 = natural)")
      ->capture_default_str();
  cmd->add_option("--episodes", opt->episodes, "R2R-CE episodes in total (spread over the scenes)")
      ->capture_default_str();
  cmd->add_option("--split", opt->split, "episode split name")->capture_default_str();
  cmd->add_option("--dataset", *dataset, "also ingest the scenes (and episodes) into this dataset");
  Bind(cmd, flags, exit_code, [opt, dataset]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(Json j, RunSynth(*opt, *dataset));
    return Outcome{j};
  });
}

}  // namespace agnav::cli
