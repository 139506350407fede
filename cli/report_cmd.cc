// agnav report RUN_DIR... [--table T]... [--format md|latex|csv] [--out DIR]
//              [--baselines FILE|paper] [--protocol P] [--success-distance D] [--dtw M]
#include <cstdio>
#include <filesystem>

#include "base/file.h"
#include "cli/command.h"
#include "report/tables.h"
#include "review/html_report.h"

namespace agnav::cli {
namespace {

struct ReportFlags {
  std::vector<std::string> run_dirs, tables;
  std::string format = "md", out, baselines, protocol, dtw;
  double success_distance_m = 0;
  bool no_images = false;
  bool no_ci = false;
  report::TableOptions table_options;
};

Result<Outcome> Report(const ReportFlags& f, bool json) {
  if (f.format == "html" && f.out.empty()) {
    return Status::InvalidArgument("--format html writes a directory: give --out DIR");
  }
  if (json && f.out.empty()) {
    return Status::InvalidArgument("--json needs --out: without it the tables are stdout");
  }
  ASSIGN_OR_RETURN(report::TableFormat format, report::ParseTableFormat(f.format));
  std::vector<report::TableKind> kinds;
  for (const std::string& t :
       f.tables.empty() ? std::vector<std::string>{"main", "ablation", "backbone", "tools"}
                        : f.tables) {
    ASSIGN_OR_RETURN(report::TableKind k, report::ParseTableKind(t));
    kinds.push_back(k);
  }
  // Re-score only when asked; otherwise each run's stored metrics. With
  // several protocols (--protocol vlnce,opennav), a row per run per protocol.
  std::vector<std::string> protocols;
  for (size_t start = 0; start <= f.protocol.size() && !f.protocol.empty();) {
    const size_t comma = std::min(f.protocol.find(',', start), f.protocol.size());
    protocols.push_back(f.protocol.substr(start, comma - start));
    start = comma + 1;
  }
  if (protocols.empty()) protocols.push_back("");
  std::vector<report::RunReport> runs;
  Json summary_runs = Json::array();
  for (const std::string& protocol : protocols) {
    std::optional<report::ScoreOptions> rescore;
    if (!protocol.empty() || !f.dtw.empty() || f.success_distance_m != 0) {
      Json m = Json::object();
      if (!protocol.empty()) m["protocol"] = protocol;
      if (!f.dtw.empty()) m["dtw"] = f.dtw;
      if (f.success_distance_m != 0) m["success_distance_m"] = f.success_distance_m;
      ConfigReader reader(m, "--protocol/--dtw/--success-distance", "");
      ASSIGN_OR_RETURN(rescore, report::ScoreOptions::FromConfig(&reader));
    }
    for (const std::string& dir : f.run_dirs) {
      ASSIGN_OR_RETURN(report::RunReport r, report::LoadRunReport(dir, rescore));
      if (protocols.size() > 1) r.protocol_tag = protocol;
      summary_runs.push_back({{"run_dir", dir},
                              {"label", r.Label(report::TableKind::kMain)},
                              {"options", r.options.ToJson()},
                              {"aggregate", r.aggregate},
                              {"not_done", r.not_done.size()},
                              {"failed", r.failed.size()}});
      runs.push_back(std::move(r));
    }
  }
  report::TableOptions table_options = f.table_options;
  table_options.intervals = !f.no_ci;
  RETURN_IF_ERROR(table_options.bootstrap.Validate());
  if (!table_options.compare_to.empty()) {
    RETURN_IF_ERROR(
        report::FindRun(runs, table_options.compare_to).status().WithContext("--compare-to"));
  }
  std::vector<report::Baseline> baselines;
  if (!f.baselines.empty()) {
    ASSIGN_OR_RETURN(baselines, report::LoadBaselines(f.baselines));
  }
  if (format == report::TableFormat::kHtml) {
    review::HtmlReportOptions ho;
    ho.out_dir = f.out;
    ho.images = !f.no_images;
    ho.tables = table_options;
    ASSIGN_OR_RETURN(Json written, review::WriteHtmlReport(runs, baselines, ho));
    std::fprintf(stderr, "wrote %s (%lld episode pages, %lld images)\n",
                 written["index"].get<std::string>().c_str(),
                 (long long)written["pages"].get<int64_t>(),
                 (long long)written["images"].get<int64_t>());
    for (const Json& n : written["notes"])
      std::fprintf(stderr, "  %s\n", n.get<std::string>().c_str());
    return Outcome{Json{{"runs", summary_runs}, {"html", written}}};
  }
  Json files = Json::array();
  std::string all;
  for (report::TableKind k : kinds) {
    const std::string text = report::RenderTable(k, runs, baselines, format, table_options);
    if (f.out.empty()) {
      all += (all.empty() ? "" : "\n") + text;
      continue;
    }
    std::error_code ec;
    std::filesystem::create_directories(f.out, ec);
    const std::string path =
        f.out + "/" + report::TableKindName(k) + "." + report::TableFormatExtension(format);
    RETURN_IF_ERROR(WriteFileAtomic(path, text));
    std::fprintf(stderr, "wrote %s\n", path.c_str());
    files.push_back(path);
  }
  if (f.out.empty()) std::fwrite(all.data(), 1, all.size(), stdout);
  return Outcome{Json{{"runs", summary_runs}, {"files", files}}};
}

}  // namespace

void AddReportCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  auto f = std::make_shared<ReportFlags>();
  CLI::App* cmd = app->add_subcommand(
      "report", "the paper's tables (main, ablation, backbone) and per-tool statistics of runs");
  cmd->add_option("run_dirs", f->run_dirs, "run directories (or their run.sqlite)")->required();
  cmd->add_option("--table", f->tables, "main | ablation | backbone | tools (repeatable; all)");
  cmd->add_option("--format", f->format, "md | latex | csv | html")->capture_default_str();
  cmd->add_flag("--no-images", f->no_images, "html: do not re-render the views and map images");
  cmd->add_option("--out", f->out, "directory for <table>.<md|tex|csv> (default: stdout)");
  cmd->add_option("--baselines", f->baselines,
                  "reference rows: a baselines YAML, or `paper` (the AgenticNav paper's)");
  cmd->add_option(
      "--protocol", f->protocol,
      "re-score under vlnce | opennav, or a list (vlnce,opennav): a row per run per protocol");
  cmd->add_option("--success-distance", f->success_distance_m, "re-score with this (m)");
  cmd->add_option("--dtw", f->dtw, "re-score with fast | exact DTW");
  cmd->add_flag("--no-ci", f->no_ci, "no 95% intervals beside the agnav rows' means");
  cmd->add_flag("--latex-ci", f->table_options.latex_intervals, "latex: show the intervals too");
  cmd->add_option("--compare-to", f->table_options.compare_to,
                  "a run's label or directory: each row's SR/SPL difference from it, paired p");
  cmd->add_option("--bootstrap", f->table_options.bootstrap.resamples, "bootstrap resamples")
      ->capture_default_str();
  cmd->add_option("--seed", f->table_options.bootstrap.seed, "seed of the resampling")
      ->capture_default_str();
  Bind(cmd, flags, exit_code, [f, &flags]() { return Report(*f, flags.json); });
}

}  // namespace agnav::cli
