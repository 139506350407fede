// agnav rescore RUN_DIR [--protocol P] [--success-distance D] [--dtw M]
#include <cstdio>

#include "cli/command.h"
#include "base/file.h"
#include "report/export.h"
#include "report/rescore.h"

namespace agnav::cli {
namespace {

struct RescoreFlags {
  std::string run_dir, protocol, dtw;
  double success_distance_m = 0;  // 0 = the run's own
};

Result<Outcome> Rescore(const RescoreFlags& f) {
  const std::string path = report::RunStorePath(f.run_dir);
  // The run's own metrics options, then the flags.
  ASSIGN_OR_RETURN(auto store, report::OpenRun(f.run_dir));
  ASSIGN_OR_RETURN(Json config, store->Config());
  Json metrics = report::StoredMetricsConfig(config);
  if (!f.protocol.empty()) metrics["protocol"] = f.protocol;
  if (!f.dtw.empty()) metrics["dtw"] = f.dtw;
  if (f.success_distance_m != 0) metrics["success_distance_m"] = f.success_distance_m;
  ConfigReader reader(metrics, path, "metrics");
  ASSIGN_OR_RETURN(report::ScoreOptions options, report::ScoreOptions::FromConfig(&reader));
  ASSIGN_OR_RETURN(report::RescoredRun r, report::Rescore(path, options));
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
  PrintAggregate(r.aggregate);
  return Outcome{r.ToJson()};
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
  Bind(cmd, flags, exit_code, [f]() { return Rescore(*f); });
}

}  // namespace agnav::cli
