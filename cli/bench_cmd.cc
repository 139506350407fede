// agnav bench ingest | render | step | replay | report | python: flags here, the work in bench/.
#include "bench/ingest_bench.h"
#include "bench/python_bench.h"
#include "bench/replay_bench.h"
#include "bench/report_bench.h"
#include "bench/scene_bench.h"
#include "bench/step_bench.h"
#include "cli/command.h"

namespace agnav::cli {
namespace {

struct BenchIngestFlags {
  std::vector<std::string> files;
  std::string up = "y", shared = "../shared/data", work = "bench-work";
  int64_t synth_tris = 1'000'000;
  int repeats = 3;
};

void PrintRenderScene(const Json& j) {
  const Json& r = j["rays_per_s"];
  std::fprintf(stderr,
               "%s: %lld tris; rgbd %.2f / raw %.2f Mrays/s at 1 thread (%.2fx), %.2f / %.2f at 2 "
               "(%.2fx); observation %.1f ms (2 threads)\n",
               j["scene"].get<std::string>().c_str(), (long long)j["triangles"].get<int64_t>(),
               r["rgbd_1t"].get<double>() / 1e6, r["raw_1t"].get<double>() / 1e6,
               j["rgbd_over_raw_1t"].get<double>(), r["rgbd_2t"].get<double>() / 1e6,
               r["raw_2t"].get<double>() / 1e6, j["rgbd_over_raw_2t"].get<double>(),
               j["observation_ms_2t"].get<double>());
  std::fprintf(stderr,
               "  back-face culling: raw with the filter / without %.3fx (1 thread), %.3fx (2)\n",
               j["culled_over_raw_1t"].get<double>(), j["culled_over_raw_2t"].get<double>());
  if (j.contains("navmesh_bake_s")) {
    std::fprintf(stderr,
                 "  navmesh bake %.3f s (%d polygons); geodesic queries/s: %.0f habitat, %.0f "
                 "large (x%.2f; %d/%d pairs equal)\n",
                 j["navmesh_bake_s"].get<double>(), j["navmesh_polygons"].get<int>(),
                 j["geodesic_queries_per_s"].get<double>(),
                 j["geodesic_queries_per_s_large"].get<double>(),
                 j["habitat_vs_large"].get<double>(), j["pairs_equal_in_both_modes"].get<int>(),
                 j["pairs"].get<int>());
  }
}

// `agnav bench python`: runs the module's own benchmark (agnav.bench) with
// the interpreter it was built for.
Result<Outcome> RunBenchPython(const bench::BenchPythonOptions& options) {
#ifndef AGNAV_PYTHON_DIR
  (void)options;
  return Status::Unsupported("agnav was built without the Python module (-DAGNAV_PYTHON=OFF)");
#else
  bench::BenchPythonOptions o = options;
  o.python_dir = AGNAV_PYTHON_DIR;
  o.interpreter = AGNAV_PYTHON_INTERPRETER;
  ASSIGN_OR_RETURN(Json j, bench::BenchPython(o));
  std::fprintf(stderr,
               "%s, %d views %dx%d: Python get_observations() %.1f Hz, C++ render %.1f Hz "
               "(%.2fx); two Simulators on two threads %.2fx one\n",
               j.value("scene", std::string()).c_str(), o.views, o.size, o.size,
               j["python_rate_hz"].get<double>(), j["cpp_rate_hz"].get<double>(),
               j["python_over_cpp"].get<double>(), j["two_threads_over_one"].get<double>());
  if (j.contains("env_step_over_cpp")) {
    std::fprintf(stderr,
                 "  agnav.vlnce.Env.step (RGB 224, depth 256) %.1f Hz, C++ render of both %.1f Hz "
                 "(%.2fx)\n",
                 j["env_step_rate_hz"].get<double>(), j["env_cpp_rate_hz"].get<double>(),
                 j["env_step_over_cpp"].get<double>());
  }
  return Outcome{j};
#endif
}

void AddBenchIngest(CLI::App* bench, const GlobalFlags& flags, int* exit_code) {
  auto f = std::make_shared<BenchIngestFlags>();
  CLI::App* ing = bench->add_subcommand("ingest", "pack size and load time vs Assimp import");
  ing->add_option("files", f->files, "mesh files (default: a synth scene and the shared meshes)")
      ->check(CLI::ExistingFile);
  ing->add_option("--up", f->up, "up axis of the given files")
      ->check(CLI::IsMember({"x", "y", "z", "-x", "-y", "-z"}));
  ing->add_option("--shared", f->shared, "shared data directory for the default inputs")
      ->capture_default_str();
  ing->add_option("--synth-tris", f->synth_tris, "triangles of the default synth scene (0 = none)")
      ->capture_default_str();
  ing->add_option("--work", f->work, "scratch directory")->capture_default_str();
  ing->add_option("--repeats", f->repeats, "timed repetitions (median)")->capture_default_str();
  Bind(ing, flags, exit_code, [f]() -> Result<Outcome> {
    bench::BenchIngestOptions opt;
    opt.work_dir = f->work + "/dataset";
    opt.repeats = f->repeats;
    for (const auto& file : f->files) opt.inputs.push_back({file, f->up, ""});
    if (f->files.empty()) {
      std::vector<std::string> skipped;
      ASSIGN_OR_RETURN(
          opt.inputs, bench::DefaultBenchIngestInputs(f->shared, f->work, f->synth_tris, &skipped));
      for (const auto& p : skipped) {
        std::fprintf(stderr, "bench ingest: %s not found, skipped (see --shared)\n", p.c_str());
      }
    }
    if (opt.inputs.empty()) return Status::InvalidArgument("nothing to benchmark");
    ASSIGN_OR_RETURN(Json j, bench::BenchIngest(opt));
    for (const auto& s : j["scenes"]) {
      std::fprintf(stderr,
                   "%-28s %9lld tris  src %10lld B  pack %10lld B (%.2fx)  ingest %.3f s  "
                   "load %.4f s vs assimp %.4f s  speedup %.1fx\n",
                   s["label"].get<std::string>().c_str(), (long long)s["triangles"].get<int64_t>(),
                   (long long)s["source_bytes"].get<int64_t>(),
                   (long long)s["pack_bytes"].get<int64_t>(),
                   s["pack_to_source_size"].get<double>(), s["ingest_s"].get<double>(),
                   s["pack_load_s"].get<double>(), s["assimp_import_s"].get<double>(),
                   s["load_speedup"].get<double>());
    }
    return Outcome{j};
  });
}

void AddBenchRender(CLI::App* bench, const GlobalFlags& flags, int* exit_code) {
  auto rf = std::make_shared<bench::BenchRenderOptions>();
  CLI::App* ren =
      bench->add_subcommand("render", "RGB-D rig vs raw Embree packets; navmesh bake and queries");
  ren->add_option("--dataset", rf->dataset, "dataset of the scene to measure");
  ren->add_option("--scene", rf->scene, "scene id (with --dataset)");
  ren->add_option("--shared", rf->shared, "shared data directory for the default scenes")
      ->capture_default_str();
  ren->add_option("--synth-tris", rf->synth_tris, "triangles of the default synth scene (0 = none)")
      ->capture_default_str();
  ren->add_option("--work", rf->work, "scratch directory")->capture_default_str();
  ren->add_option("--min-seconds", rf->min_seconds, "time spent per measurement")
      ->capture_default_str();
  ren->add_option("--poses", rf->poses, "random navigable poses cycled through")
      ->capture_default_str();
  AddRigSizeFlags(ren, &rf->rig);
  Bind(ren, flags, exit_code, [rf]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(Json out, bench::BenchRender(*rf));
    for (const Json& j : out["scenes"]) PrintRenderScene(j);
    return Outcome{out};
  });
}

void AddBenchStep(CLI::App* bench, const GlobalFlags& flags, int* exit_code) {
  auto sf = std::make_shared<bench::BenchStepOptions>();
  CLI::App* st =
      bench->add_subcommand("step", "a decision step: the harness's own time vs rendering");
  st->add_option("--synth-tris", sf->synth_tris, "triangles of the synthetic apartment")
      ->capture_default_str();
  st->add_option("--episodes", sf->episodes, "oracle episodes")->capture_default_str();
  st->add_option("--threads", sf->threads, "render threads (0 = all cores)")->capture_default_str();
  st->add_option("--work", sf->work, "scratch directory")->capture_default_str();
  AddRigSizeFlags(st, &sf->rig);
  Bind(st, flags, exit_code, [sf]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(Json j, bench::BenchStep(*sf));
    const Json& m = j["per_step_ms"];
    std::fprintf(
        stderr,
        "%lld steps: render %.2f ms; harness %.2f ms = views (safety points, images) %.2f + "
        "map %.2f + tools %.2f + cache %.2f + commit %.2f; harness / render = %.3f "
        "(oracle planning %.2f ms apart)\n",
        (long long)j["steps"].get<int64_t>(), m["render"].get<double>(),
        j["harness_ms_per_step"].get<double>(), m["views"].get<double>(), m["map"].get<double>(),
        m["tools"].get<double>(), m["cache_lookup"].get<double>(), m["commit"].get<double>(),
        j["harness_over_render"].get<double>(), m["oracle_policy"].get<double>());
    return Outcome{j};
  });
}

void AddBenchReplay(CLI::App* bench, const GlobalFlags& flags, int* exit_code) {
  auto pf = std::make_shared<bench::BenchReplayOptions>();
  CLI::App* rp = bench->add_subcommand(
      "replay", "a finished run replayed from its cache (no model) at --parallel 1, 2, 4, 8");
  rp->add_option("--episodes", pf->episodes, "synthetic episodes")->capture_default_str();
  rp->add_option("--scenes", pf->scenes, "synthetic apartments")->capture_default_str();
  rp->add_option("--parallel", pf->parallel, "episodes in flight, one replay each (e.g. 1,2,4,8)")
      ->delimiter(',')
      ->capture_default_str();
  rp->add_option("--width", pf->width, "view width")->capture_default_str();
  rp->add_option("--height", pf->height, "view height")->capture_default_str();
  rp->add_option("--work", pf->work, "scratch directory")->capture_default_str();
  Bind(rp, flags, exit_code, [pf]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(Json j, bench::BenchReplay(*pf));
    std::fprintf(stderr,
                 "%lld episodes, %lld decision steps, %lld model calls; recording %.1f s "
                 "(%.2f episodes/s)\n",
                 (long long)j["episodes"].get<int64_t>(), (long long)j["steps"].get<int64_t>(),
                 (long long)j["model_calls"].get<int64_t>(), j["record"]["seconds"].get<double>(),
                 j["record"]["episodes_per_s"].get<double>());
    for (const Json& r : j["replay"]) {
      std::fprintf(
          stderr,
          "  replay --parallel %d: %.1f s, %.2f episodes/s, %.1f steps/s, %lld HTTP "
          "requests, %.2fx --parallel %d, %.2fx the recording%s\n",
          r["parallel"].get<int>(), r["seconds"].get<double>(), r["episodes_per_s"].get<double>(),
          r["steps_per_s"].get<double>(), (long long)r["http_requests"].get<int64_t>(),
          r["speedup_vs_first"].get<double>(), pf->parallel.front(), r["vs_record"].get<double>(),
          r["identical_results"].get<bool>() ? "" : " (RESULTS DIFFER)");
    }
    Outcome o{j};
    if (!j["identical_results"].get<bool>()) o.exit_code = kExitError;
    return o;
  });
}

void AddBenchPython(CLI::App* bench, const GlobalFlags& flags, int* exit_code) {
  auto pyf = std::make_shared<bench::BenchPythonOptions>();
  CLI::App* pyb = bench->add_subcommand(
      "python", "the Python module's get_observations() vs the C++ render of the same rig");
  pyb->add_option("--dataset", pyf->dataset, "dataset (default: a synthetic scene in --work)");
  pyb->add_option("--scene", pyf->scene, "scene id (with --dataset)");
  pyb->add_option("--size", pyf->size, "view width and height")->capture_default_str();
  pyb->add_option("--views", pyf->views, "views")->capture_default_str();
  pyb->add_option("--renders", pyf->renders, "renders per round")->capture_default_str();
  pyb->add_option("--work", pyf->work, "scratch directory")->capture_default_str();
  Bind(pyb, flags, exit_code, [pyf]() { return RunBenchPython(*pyf); });
}

void AddBenchReport(CLI::App* bench, const GlobalFlags& flags, int* exit_code) {
  auto bf = std::make_shared<bench::BenchReportOptions>();
  CLI::App* rep = bench->add_subcommand(
      "report", "re-scoring synthetic trajectories vs reading them from the run store");
  rep->add_option("--episodes", bf->episodes, "synthetic episodes")->capture_default_str();
  rep->add_option("--steps", bf->steps, "moves per episode")->capture_default_str();
  rep->add_option("--work", bf->work, "scratch directory")->capture_default_str();
  Bind(rep, flags, exit_code, [bf]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(Json j, bench::BenchReport(*bf));
    std::fprintf(stderr,
                 "%lld episodes (%lld points): read %.2f s; rescore %.2f s (%.0f episodes/s, "
                 "%.2fx reading), exact DTW %.2f s (%.2fx)\n",
                 (long long)j["episodes"].get<int64_t>(), (long long)j["points"].get<int64_t>(),
                 j["read_s"].get<double>(), j["rescore_s"].get<double>(),
                 j["episodes_per_s"].get<double>(), j["rescore_over_read"].get<double>(),
                 j["rescore_exact_s"].get<double>(), j["rescore_exact_over_read"].get<double>());
    std::fprintf(stderr,
                 "  95%% intervals of 7 metrics (%lld resamples): %.3f s (%.2fx rescoring); "
                 "paired comparison %.3f s\n",
                 (long long)j["bootstrap_resamples"].get<int64_t>(), j["intervals_s"].get<double>(),
                 j["intervals_over_rescore"].get<double>(), j["compare_s"].get<double>());
    return Outcome{j};
  });
}

}  // namespace

void AddBenchCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  CLI::App* bench =
      app->add_subcommand("bench", "benchmarks (figures as ratios against a baseline)");
  bench->require_subcommand(1);
  AddBenchIngest(bench, flags, exit_code);
  AddBenchRender(bench, flags, exit_code);
  AddBenchStep(bench, flags, exit_code);
  AddBenchReplay(bench, flags, exit_code);
  AddBenchPython(bench, flags, exit_code);
  AddBenchReport(bench, flags, exit_code);
}

}  // namespace agnav::cli
