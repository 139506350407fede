// agnav bench ingest
#include <filesystem>

#include "cli/command.h"
#include "ingest/ingest_bench.h"
#include "ingest/synth_apartment.h"

namespace agnav::cli {
namespace {

struct BenchIngestFlags {
  std::vector<std::string> files;
  std::string up = "y", shared = "../shared/data", work = "bench-work";
  int64_t synth_tris = 1'000'000;
  int repeats = 3;
};

}  // namespace

void AddBenchCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  CLI::App* bench = app->add_subcommand("bench", "benchmarks (figures as ratios against a baseline)");
  bench->require_subcommand(1);
  auto f = std::make_shared<BenchIngestFlags>();
  CLI::App* ing = bench->add_subcommand("ingest", "pack size and load time vs Assimp import");
  ing->add_option("files", f->files, "mesh files (default: a synth scene and the shared meshes)")
      ->check(CLI::ExistingFile);
  ing->add_option("--up", f->up, "up axis of the given files")->check(CLI::IsMember({"y", "z"}));
  ing->add_option("--shared", f->shared, "shared data directory for the default inputs")
      ->capture_default_str();
  ing->add_option("--synth-tris", f->synth_tris, "triangles of the default synth scene (0 = none)")
      ->capture_default_str();
  ing->add_option("--work", f->work, "scratch directory")->capture_default_str();
  ing->add_option("--repeats", f->repeats, "timed repetitions (median)")->capture_default_str();
  Bind(ing, flags, exit_code, [f]() -> Result<Outcome> {
    ingest::BenchIngestOptions opt;
    opt.work_dir = f->work + "/dataset";
    opt.repeats = f->repeats;
    for (const auto& file : f->files) opt.inputs.push_back({file, f->up, ""});
    if (f->files.empty()) {
      if (f->synth_tris > 0) {
        ingest::SynthOptions s;
        s.out_dir = f->work + "/synth";
        s.scenes = 1;
        s.seed = 7;
        s.apartment.target_tris = f->synth_tris;
        ASSIGN_OR_RETURN(auto written, ingest::WriteSynthScenes(s));
        opt.inputs.push_back({written[0].glb_path, "y", "synth_" + std::to_string(f->synth_tris) + "_tris"});
      }
      const std::pair<const char*, const char*> kShared[] = {
          {"scenes/habitat_simple_room/simple_room.glb", "z"},
          {"scenes/habitat_stage_floor1/stage_floor1.glb", "y"},
          {"scenes/redwood_apartment_frag_115/frag_115.ply", "y"}};
      for (const auto& [rel, up] : kShared) {
        std::string p = f->shared + "/" + rel;
        if (std::filesystem::exists(p)) {
          opt.inputs.push_back({p, up, std::filesystem::path(p).filename().string()});
        } else {
          std::fprintf(stderr, "bench ingest: %s not found, skipped (see --shared)\n", p.c_str());
        }
      }
    }
    if (opt.inputs.empty()) return Status::InvalidArgument("nothing to benchmark");
    ASSIGN_OR_RETURN(Json j, ingest::BenchIngest(opt));
    for (const auto& s : j["scenes"]) {
      std::fprintf(stderr, "%-28s %9lld tris  src %10lld B  pack %10lld B (%.2fx)  ingest %.3f s  "
                   "load %.4f s vs assimp %.4f s  speedup %.1fx\n",
                   s["label"].get<std::string>().c_str(), (long long)s["triangles"].get<int64_t>(),
                   (long long)s["source_bytes"].get<int64_t>(), (long long)s["pack_bytes"].get<int64_t>(),
                   s["pack_to_source_size"].get<double>(), s["ingest_s"].get<double>(),
                   s["pack_load_s"].get<double>(), s["assimp_import_s"].get<double>(),
                   s["load_speedup"].get<double>());
    }
    return Outcome{j};
  });
}

}  // namespace agnav::cli
