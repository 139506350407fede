// The paper's tables from runs (DESIGN.md section 7): the main comparison,
// the tool ablation and the VLM backbone tables, with rows labelled from
// each run's config and reference rows from a baselines file, plus a
// per-tool statistics table; as Markdown, LaTeX (booktabs, best bold,
// second underlined per column) or CSV. Every table says which protocol and
// DTW it used and over how many episodes each mean is; episodes not done
// (missing, failed) are listed, never dropped silently.
//
// Thread safety: free functions; runs are read through read-only run stores.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "report/metrics.h"
#include "report/stats.h"

namespace agnav::report {

enum class TableKind { kMain, kAblation, kBackbone, kTools };
Result<TableKind> ParseTableKind(const std::string& name);  // main | ablation | backbone | tools
const char* TableKindName(TableKind k);

enum class TableFormat { kMarkdown, kLatex, kCsv, kHtml };
// md | latex | csv | html (an HTML fragment: a <table> and its caption)
Result<TableFormat> ParseTableFormat(const std::string& name);
const char* TableFormatExtension(TableFormat f);  // md | tex | csv | html

// Text as HTML, escaped (& < > " ').
std::string HtmlEscape(const std::string& text);

// One run as the tables see it.
struct RunReport {
  std::string run_dir;
  Json config;  // the run's resolved config
  // Where it ran: {dataset, run_dir, policy: transport} as the last start
  // stored it (older stores: {dataset} from the config).
  Json location;
  ScoreOptions options;                                 // what `aggregate` was scored under
  Json aggregate;                                       // habitat-lab names, fractions; "episodes"
  int manifest = 0;                                     // episodes of the run
  std::vector<int64_t> not_done;                        // pending or running: not scored
  std::vector<std::pair<int64_t, std::string>> failed;  // episode id, error
  Json tools;                                           // per-tool statistics (ToolStatistics)
  // Done episodes with geodesic queries that ran past their search budget
  // (habitat's: answered "no path"), and those queries (nav/query.h).
  int nav_limit_episodes = 0;
  int64_t nav_limit_hits = 0;
  Json episodes = Json::object();  // done episode id (string) -> metrics, as `aggregate`
  // When a report shows each run under several protocols (`agnav report
  // --protocol vlnce,opennav`): the protocol's name, appended to the label
  // ("AgenticNav-gpt-5.5 [opennav]") and named in the table's caption.
  std::string protocol_tag;
  // The row label of this run in table `kind` (model, ablation switches,
  // views; the protocol tag when there is one).
  std::string Label(TableKind kind) const;
  std::string BaseLabel(TableKind kind) const;  // without the protocol tag
};

// Reads RUN_DIR/run.sqlite (or a run store file). With `rescore`, the
// episodes are re-scored under it; otherwise the stored metrics are used.
Result<RunReport> LoadRunReport(const std::string& run_dir,
                                const std::optional<ScoreOptions>& rescore);

// Published rows: {table, label, source, group?, SR, SPL, OSR, nDTW, NE
// (percent and metres), depth_input?, trained_modules?, episodic_zero_shot?}.
struct Baseline {
  std::string table, label, source, group;
  Json row;
};
// From a YAML/JSON file with `rows: [...]`; "paper" is the built-in copy of
// report/baselines/agenticnav-paper.yaml (the AgenticNav paper's Tables 1, 3, 4).
Result<std::vector<Baseline>> LoadBaselines(const std::string& path_or_paper);

struct TableOptions {
  // Each agnav row's 95% percentile-bootstrap interval beside its mean
  // ("55.00 [45.0, 65.0]") in md, csv (as extra columns) and html; in LaTeX
  // only with `latex_intervals`. Published rows have none.
  bool intervals = true;
  bool latex_intervals = false;
  BootstrapOptions bootstrap;
  // With a row label (or run directory) of one of `runs`: columns with each
  // agnav row's SR and SPL difference from it on their common episodes and
  // the paired p-values (exact McNemar, paired permutation).
  std::string compare_to;
};

// The run of `runs` that `label` names (its label in any table, or its run
// directory); NotFound listing the labels there are.
Result<const RunReport*> FindRun(const std::vector<RunReport>& runs, const std::string& label);

// Table `kind` over `runs` (and the baselines of that table) in `format`.
std::string RenderTable(TableKind kind, const std::vector<RunReport>& runs,
                        const std::vector<Baseline>& baselines, TableFormat format,
                        const TableOptions& options = TableOptions());

}  // namespace agnav::report
