// agnav synth
#include "cli/command.h"
#include "ingest/ingest.h"
#include "ingest/synth_apartment.h"

namespace agnav::cli {

// Writes the synthetic scenes and, with a dataset, ingests them. Shared with `demo`.
Result<Json> RunSynth(const ingest::SynthOptions& options, const std::string& dataset_dir) {
  ASSIGN_OR_RETURN(ingest::SynthOutput written, ingest::WriteSynthDataset(options));
  const auto& files = written.scenes;
  Json scenes = Json::array();
  std::unique_ptr<store::Dataset> dataset;
  if (!dataset_dir.empty()) {
    ASSIGN_OR_RETURN(dataset, store::Dataset::Open(dataset_dir, /*create=*/true));
  }
  for (const auto& f : files) {
    Json j = {{"scene_id", f.scene_id},   {"glb", f.glb_path}, {"layout", f.layout_path},
              {"triangles", f.triangles}, {"bytes", f.bytes},  {"rooms", f.rooms},
              {"doors", f.doors},         {"signs", f.signs},  {"objects", f.objects}};
    j["episodes"] = f.episodes;
    std::fprintf(
        stderr, "wrote %s: %d rooms, %d doors, %d signs, %d objects, %lld triangles, %d episodes\n",
        f.glb_path.c_str(), f.rooms, f.doors, f.signs, f.objects, (long long)f.triangles,
        f.episodes);
    if (dataset) {
      ingest::SceneIngestRequest req;
      req.files = {f.glb_path};
      req.scene_id = f.scene_id;
      req.import.up = "y";
      ASSIGN_OR_RETURN(auto r, ingest::IngestScene(dataset.get(), req));
      j["ingest"] = r.ToJson();
    }
    scenes.push_back(j);
  }
  Json out = {{"out", options.out_dir},
              {"seed", options.seed},
              {"scenes", scenes},
              {"dataset", dataset_dir.empty() ? Json(nullptr) : Json(dataset_dir)},
              {"episodes", written.episodes}};
  if (written.episodes > 0) {
    out["episodes_file"] = written.episodes_path;
    out["gt_file"] = written.gt_path;
    std::fprintf(stderr, "wrote %s and %s (%d episodes)\n", written.episodes_path.c_str(),
                 written.gt_path.c_str(), written.episodes);
    if (dataset) {
      ASSIGN_OR_RETURN(auto r, ingest::IngestEpisodes(dataset.get(), written.episodes_path,
                                                      written.gt_path, options.split));
      out["ingest_episodes"] = r.ToJson();
    }
  }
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
