// agnav rescore RUN_DIR [--protocol P] [--success-distance D] [--dtw M]
#include <cstdio>

#include "base/file.h"
#include "cli/command.h"
#include "report/export.h"
#include "report/rescore.h"
#include "report/stats.h"

namespace agnav::cli {
namespace {

struct RescoreFlags {
  std::string run_dir, protocol, dtw;
  double success_distance_m = 0;  // 0 = the run's own
  report::BootstrapOptions bootstrap;
};

// The run's own metrics options, then the flags.
Result<report::ScoreOptions> ScoreOptionsOf(const std::string& run_dir, const RescoreFlags& f) {
  const std::string path = report::RunStorePath(run_dir);
  ASSIGN_OR_RETURN(auto store, report::OpenRun(run_dir));
  ASSIGN_OR_RETURN(Json config, store->Config());
  Json metrics = report::StoredMetricsConfig(config);
  if (!f.protocol.empty()) metrics["protocol"] = f.protocol;
  if (!f.dtw.empty()) metrics["dtw"] = f.dtw;
  if (f.success_distance_m != 0) metrics["success_distance_m"] = f.success_distance_m;
  ConfigReader reader(metrics, path, "metrics");
  return report::ScoreOptions::FromConfig(&reader);
}

void AddBootstrapFlags(CLI::App* cmd, report::BootstrapOptions* o) {
  cmd->add_option("--bootstrap", o->resamples, "bootstrap resamples for the 95% intervals")
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "seed of the resampling (fixed: reproducible intervals)")
      ->capture_default_str();
}

Result<Outcome> Rescore(const RescoreFlags& f) {
  const std::string path = report::RunStorePath(f.run_dir);
  RETURN_IF_ERROR(f.bootstrap.Validate());
  ASSIGN_OR_RETURN(report::ScoreOptions options, ScoreOptionsOf(f.run_dir, f));
  ASSIGN_OR_RETURN(report::RescoredRun r, report::Rescore(path, options));
  ASSIGN_OR_RETURN(report::EpisodeMetricsById by_id, report::EpisodeMetricsOf(r.episodes, path));
  const Json intervals = report::AggregateIntervals(by_id, f.bootstrap);
  std::fprintf(stderr, "rescored %s: protocol %s, success distance %.2f m, DTW %s\n", path.c_str(),
               report::ProtocolName(options.protocol), options.success_distance_m,
               report::DtwMethodName(options.dtw));
  if (!r.not_done.empty()) {
    std::string ids;
    for (size_t i = 0; i < r.not_done.size() && i < 20; ++i) {
      ids += (i ? ", " : "") + std::to_string(r.not_done[i]);
    }
    if (r.not_done.size() > 20) ids += ", ...";
    std::fprintf(stderr, "  %zu episodes not done (not scored): %s\n", r.not_done.size(),
                 ids.c_str());
  }
  PrintAggregate(r.aggregate, intervals);
  Json out = r.ToJson();
  out["aggregate_ci95"] = intervals;
  out["bootstrap"] = {{"resamples", f.bootstrap.resamples},
                      {"seed", f.bootstrap.seed},
                      {"method", "percentile bootstrap of the mean over episodes"}};
  return Outcome{out};
}

struct CompareFlags {
  std::string run_a, run_b;
  RescoreFlags score;  // protocol, dtw, success distance, bootstrap
};

Result<Outcome> Compare(const CompareFlags& f, bool json) {
  RETURN_IF_ERROR(f.score.bootstrap.Validate());
  ASSIGN_OR_RETURN(report::ScoreOptions oa, ScoreOptionsOf(f.run_a, f.score));
  ASSIGN_OR_RETURN(report::ScoreOptions ob, ScoreOptionsOf(f.run_b, f.score));
  if (oa.ToJson() != ob.ToJson()) {
    return Status::InvalidArgument(
        "the runs were scored differently (" + f.run_a + ": " + oa.ToJson().dump() + ", " +
        f.run_b + ": " + ob.ToJson().dump() +
        "): compare them under one with --protocol, --dtw and --success-distance");
  }
  const std::string pa = report::RunStorePath(f.run_a), pb = report::RunStorePath(f.run_b);
  ASSIGN_OR_RETURN(report::RescoredRun ra, report::Rescore(pa, oa));
  ASSIGN_OR_RETURN(report::RescoredRun rb, report::Rescore(pb, ob));
  ASSIGN_OR_RETURN(report::EpisodeMetricsById a, report::EpisodeMetricsOf(ra.episodes, pa));
  ASSIGN_OR_RETURN(report::EpisodeMetricsById b, report::EpisodeMetricsOf(rb.episodes, pb));
  auto compared = report::ComparePaired(a, b, f.score.bootstrap);
  if (!compared.ok()) return compared.status().WithContext(f.run_a + " vs " + f.run_b);
  Json out = compared->ToJson();
  out["options"] = oa.ToJson();
  out["bootstrap"] = {{"resamples", f.score.bootstrap.resamples}, {"seed", f.score.bootstrap.seed}};
  if (json) return Outcome{out};
  std::printf("%s\n", report::RenderComparison(*compared, f.run_a, f.run_b).c_str());
  return Outcome{Json(nullptr)};
}

Result<Outcome> Export(const std::string& run_dir, const std::string& format,
                       const std::string& out, bool json) {
  if (json && out.empty()) {
    return Status::InvalidArgument("--json needs --out: without it the export itself is stdout");
  }
  const std::string path = report::RunStorePath(run_dir);
  ASSIGN_OR_RETURN(report::ExportFormat f, report::ParseExportFormat(format));
  ASSIGN_OR_RETURN(std::string text, report::ExportRun(path, f));
  if (out.empty()) {
    std::fwrite(text.data(), 1, text.size(), stdout);
    return Outcome{Json(nullptr)};
  }
  RETURN_IF_ERROR(WriteFileAtomic(out, text));
  std::fprintf(stderr, "wrote %s (%zu bytes)\n", out.c_str(), text.size());
  return Outcome{Json{{"out", out}, {"bytes", text.size()}}};
}

}  // namespace

void AddExportCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  auto run_dir = std::make_shared<std::string>();
  auto format = std::make_shared<std::string>("vlnce");
  auto out = std::make_shared<std::string>();
  CLI::App* cmd = app->add_subcommand(
      "export", "a run's trajectories in VLN-CE's inference format, or its metrics as JSON lines");
  cmd->add_option("run_dir", *run_dir, "run directory (or its run.sqlite)")->required();
  cmd->add_option("--format", *format, "vlnce | jsonl")->capture_default_str();
  cmd->add_option("--out", *out, "file to write (default: stdout)");
  Bind(cmd, flags, exit_code,
       [=, &flags]() { return Export(*run_dir, *format, *out, flags.json); });
}

void AddRescoreCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  auto f = std::make_shared<RescoreFlags>();
  CLI::App* cmd = app->add_subcommand(
      "rescore", "recompute a run's metrics from its stored trajectories (no simulator, no VLM)");
  cmd->add_option("run_dir", f->run_dir, "run directory (or its run.sqlite)")->required();
  cmd->add_option("--protocol", f->protocol, "vlnce | opennav (default: the run's)");
  cmd->add_option("--success-distance", f->success_distance_m,
                  "success distance in metres (default: the run's)");
  cmd->add_option("--dtw", f->dtw, "fast (FastDTW radius 1, as published) | exact");
  AddBootstrapFlags(cmd, &f->bootstrap);
  Bind(cmd, flags, exit_code, [f]() { return Rescore(*f); });
}

void AddCompareCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  auto f = std::make_shared<CompareFlags>();
  CLI::App* cmd = app->add_subcommand(
      "compare",
      "paired comparison of two runs on their common episodes: differences, paired "
      "95% intervals and p-values (exact McNemar for SR/OSR, permutation otherwise)");
  cmd->add_option("run_a", f->run_a, "run directory (or its run.sqlite): the reference")
      ->required();
  cmd->add_option("run_b", f->run_b, "run directory: diff = b - a")->required();
  cmd->add_option("--protocol", f->score.protocol, "vlnce | opennav (default: the runs')");
  cmd->add_option("--success-distance", f->score.success_distance_m,
                  "success distance in metres (default: the runs')");
  cmd->add_option("--dtw", f->score.dtw, "fast | exact (default: the runs')");
  AddBootstrapFlags(cmd, &f->score.bootstrap);
  Bind(cmd, flags, exit_code, [f, &flags]() { return Compare(*f, flags.json); });
}

}  // namespace agnav::cli
