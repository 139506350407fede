// The HTML report (`agnav report ... --format html --out DIR`): a
// self-contained directory, no server, no network, no script. index.html
// holds the tables and inline SVG plots (SR and SPL against the number of
// decision steps, tool calls per step, cost per episode); one page per
// episode shows the instruction, the metrics, the top-down trajectory over
// the navmesh with the ground-truth path, and per decision step the views the
// model saw (rendered again at the stored pose: the renderer and the JPEG
// encoder are deterministic), the map image B_t, every tool call with its
// result, and the model's text (from the response cache, when there is one).
// Everything that came from a dataset or a model is escaped.
//
// Thread safety: free functions.
#pragma once

#include <string>
#include <vector>

#include "base/status.h"
#include "report/tables.h"

namespace agnav::review {

struct HtmlReportOptions {
  std::string out_dir;
  bool images = true;         // re-render the views and maps (needs the dataset's scenes)
  int max_episode_pages = 0;  // per run; 0 = all
  report::TableOptions tables;  // intervals, --compare-to
};

// Writes the report of `runs` (as LoadRunReport read them) into out_dir.
// Keys: index, pages, images, notes (what could not be drawn and why).
Result<Json> WriteHtmlReport(const std::vector<report::RunReport>& runs,
                             const std::vector<report::Baseline>& baselines,
                             const HtmlReportOptions& options);

}  // namespace agnav::review
