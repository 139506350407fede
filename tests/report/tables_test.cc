#include "report/tables.h"

#include <cstdlib>
#include <filesystem>

#include "base/file.h"
#include "store/run_store.h"
#include "tests/test_util.h"

namespace agnav::report {
namespace {

// A run store of three episodes: two done (metrics by hand), one pending.
// Episode 1's first step: query_depth of 3 points, a blocked move_to, an
// executed one (rho 1.5, theta -10 deg); its second: stop. Model calls:
// latencies 1, 2, 3 s and one answer from the cache.
std::string MakeRun(const testing::TempDir& dir, const std::string& name, const Json& policy,
                    const Json& harness, double success) {
  const std::string path = dir / (name + ".sqlite");
  auto store = store::RunStore::Open(path, true);
  EXPECT_TRUE(store.ok());
  Json config = {
      {"policy", policy},
      {"harness", harness},
      {"sim", {{"views", 4}}},
      {"metrics", {{"protocol", "vlnce"}, {"success_distance_m", 3.0}, {"dtw", "fast"}}}};
  std::vector<store::RunEpisode> manifest = {{1, "s"}, {2, "s"}, {3, "s"}};
  EXPECT_TRUE((*store)->Initialise(config, name, manifest).ok());
  for (int64_t id : {1, 2}) {
    EXPECT_TRUE((*store)->BeginEpisode(id, Json::object()).ok());
    store::StepRecord a;
    a.episode_id = id;
    a.step = 0;
    a.vlm_calls = {
        {{"turn", 0},
         {"latency_s", 1.0 * id},
         {"cached", false},
         {"usage", {{"prompt_tokens", 100}, {"completion_tokens", 10}, {"cost_usd", 0.5}}}},
        {{"turn", 1}, {"latency_s", id == 1 ? 3.0 : 0.0}, {"cached", id == 2}}};
    a.tool_calls = {{{"turn", 0},
                     {"name", "query_depth"},
                     {"status", "ok"},
                     {"arguments", {{"points", Json::array({1, 2, 3})}}},
                     {"result", Json::object()}},
                    {{"turn", 0},
                     {"name", "move_to"},
                     {"status", "ok"},
                     {"arguments", Json::object()},
                     {"result", {{"action", "reselect"}, {"reason", "blocked"}}}},
                    {{"turn", 1},
                     {"name", "move_to"},
                     {"status", "ok"},
                     {"arguments", Json::object()},
                     {"result", {{"action", "execute"}, {"rho_m", 1.5}, {"theta_deg", -10.0}}}}};
    store::StepRecord b;
    b.episode_id = id;
    b.step = 1;
    b.tool_calls = {{{"turn", 0}, {"name", "stop"}, {"status", "ok"}, {"result", Json::object()}}};
    EXPECT_TRUE((*store)->CommitStep(a).ok());
    EXPECT_TRUE((*store)->CommitStep(b).ok());
    store::RunEpisode e{id, "s", store::kEpisodeDone, "stop"};
    e.metrics = {{"distance_to_goal", 1.0 + id},
                 {"success", id == 1 ? success : 0.0},
                 {"oracle_success", 1.0},
                 {"spl", 0.4},
                 {"ndtw", 0.6},
                 {"sdtw", 0.3},
                 {"path_length", 5.0},
                 {"steps_taken", 20.0},
                 {"collisions", 0.0}};
    EXPECT_TRUE((*store)->FinishEpisode(e).ok());
  }
  return path;
}

const Json kFull = {{"tools", {"query_depth", "recall", "move_to", "stop"}}, {"map_image", true}};

TEST(TablesTest, PaperTablesLabelRunsRankColumnsAndListWhatIsMissing) {
  testing::TempDir dir;
  auto a = LoadRunReport(MakeRun(dir, "a", {{"type", "openai"}, {"model", "gpt_test"}}, kFull, 1.0),
                         std::nullopt);
  ASSERT_OK_R(a);
  Json no_depth = {{"tools", {"recall", "move_to", "stop"}}, {"map_image", true}};
  auto b = LoadRunReport(
      MakeRun(dir, "b", {{"type", "openai"}, {"model", "gpt_test"}}, no_depth, 0.0), std::nullopt);
  ASSERT_OK_R(b);
  EXPECT_EQ(a->Label(TableKind::kMain), "AgenticNav-gpt_test");
  EXPECT_EQ(b->Label(TableKind::kAblation), "w/o Depth Tool");
  EXPECT_EQ(a->Label(TableKind::kAblation), "full");
  EXPECT_EQ(a->Label(TableKind::kBackbone), "gpt_test");
  EXPECT_EQ(a->not_done, std::vector<int64_t>{3});
  // SR 50% against 0%: a is best (bold), b second (underlined); NE 2.5 m both.
  TableOptions no_ci;
  no_ci.intervals = false;
  std::string md =
      RenderTable(TableKind::kAblation, {*a, *b}, {}, TableFormat::kMarkdown, no_ci);
  EXPECT_NE(md.find("| full | **50.00** | **40.00** | **100.00** | **60.00** | **2.50** | 2/3 |"),
            std::string::npos)
      << md;
  // With intervals (the default): SR over {1, 0} resamples to 0, 50 or 100
  // (a quarter, a half, a quarter), so its 95% interval is [0, 100]; SPL is
  // 40 in both episodes.
  const std::string with_ci =
      RenderTable(TableKind::kAblation, {*a, *b}, {}, TableFormat::kMarkdown);
  EXPECT_NE(with_ci.find("| full | **50.00** [0.0, 100.0] | **40.00** [40.0, 40.0] |"),
            std::string::npos)
      << with_ci;
  EXPECT_NE(md.find("| w/o Depth Tool | <u>0.00</u> |"), std::string::npos) << md;
  EXPECT_NE(md.find("protocol vlnce: success is STOP called within < 3.0 m of the goal "
                    "(VLN-CE/Habitat); FastDTW radius 1"), std::string::npos);
  EXPECT_NE(md.find("1 not done and 0 failed episodes left out: 3."), std::string::npos) << md;
  // LaTeX: booktabs, ranks, escaped labels.
  std::string tex = RenderTable(TableKind::kMain, {*a, *b}, {}, TableFormat::kLatex);
  for (const char* want : {"\\toprule", "\\midrule", "\\bottomrule", "\\textbf{50.00}",
                           "\\underline{0.00}", "AgenticNav-gpt\\_test"}) {
    EXPECT_NE(tex.find(want), std::string::npos) << want << "\n" << tex;
  }
  // CSV: full precision, a quoted label.
  std::string csv = RenderTable(TableKind::kAblation, {*a, *b}, {}, TableFormat::kCsv, no_ci);
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "row,group,SR,SPL,OSR,nDTW,NE,N");
  EXPECT_NE(csv.find("full,agnav runs,50,40,100,60,2.5,2/3"), std::string::npos) << csv;
}

TEST(TablesTest, ToolStatisticsCountWhatTheStepsRecorded) {
  testing::TempDir dir;
  auto a = LoadRunReport(MakeRun(dir, "a", {{"type", "openai"}, {"model", "m"}}, kFull, 1.0),
                         std::nullopt);
  ASSERT_OK_R(a);
  const Json& t = a->tools;
  EXPECT_EQ(t["episodes"], 2);
  EXPECT_EQ(t["steps"], 4);
  EXPECT_DOUBLE_EQ(t["tools"]["move_to"]["per_step"].get<double>(), 1.0);  // 4 calls, 4 steps
  EXPECT_DOUBLE_EQ(t["tools"]["move_to"]["per_episode"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(t["points_per_depth_query"].get<double>(), 3.0);
  EXPECT_DOUBLE_EQ(t["reselect_rate"]["blocked"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(t["mean_rho_m"].get<double>(), 1.5);
  EXPECT_DOUBLE_EQ(t["mean_abs_theta_deg"].get<double>(), 10.0);
  // Turns: 2 in each episode's first step, 0 in its second (no model call
  // recorded): 4 turns over 4 steps.
  EXPECT_DOUBLE_EQ(t["turns_per_step"].get<double>(), 1.0);
  EXPECT_EQ(t["prompt_tokens"], 200);
  EXPECT_DOUBLE_EQ(t["cost_usd"].get<double>(), 1.0);
  // Not cached: 1, 3 (episode 1) and 2 (episode 2); nearest rank.
  EXPECT_DOUBLE_EQ(t["latency_s"]["p50"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(t["latency_s"]["p99"].get<double>(), 3.0);
  EXPECT_DOUBLE_EQ(t["cache_hit_rate"].get<double>(), 0.25);
  EXPECT_EQ(t["end_reasons"]["stop"], 2);
  std::string md = RenderTable(TableKind::kTools, {*a}, {}, TableFormat::kMarkdown);
  EXPECT_NE(md.find("| reselect blocked | 0.500 |"), std::string::npos) << md;
}

TEST(TablesTest, PaperBaselinesAreBuiltInAndBadFilesNameTheRow) {
  auto paper = LoadBaselines("paper");
  ASSERT_OK_R(paper);
  EXPECT_EQ(paper->size(), 27u);
  int main_rows = 0;
  for (const Baseline& b : *paper) {
    EXPECT_FALSE(b.source.empty()) << b.label;
    main_rows += b.table == "main";
    if (b.label == "AgenticNav-GPT-5.5 (paper)") {
      EXPECT_EQ(b.row["SR"], 55);
      EXPECT_EQ(b.row["SPL"], 48.41);
    }
  }
  EXPECT_EQ(main_rows, 16);
  std::string md = RenderTable(TableKind::kBackbone, {}, *paper, TableFormat::kMarkdown);
  EXPECT_NE(
      md.find("| GPT-5.5 (paper) | **55.00** | **48.41** | **65.00** | **63.41** | **5.19** |"),
      std::string::npos)
      << md;
  EXPECT_NE(md.find("AgenticNav Table 4"), std::string::npos);
  testing::TempDir dir;
  ASSERT_OK(WriteFileAtomic(dir / "b.yaml", "rows:\n  - {table: main, label: X, SR: 3}\n"));
  auto bad = LoadBaselines(dir / "b.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("rows[0]"), std::string::npos) << bad.status().message();
}

// The LaTeX compiles: pdflatex (Debian's texlive, installed by
// container/install-deps.sh) on a document with every table.
TEST(TablesTest, LatexTablesCompileWithPdflatex) {
  testing::TempDir dir;
  auto a = LoadRunReport(
      MakeRun(dir, "a", {{"type", "openai"}, {"model", "gpt_5.5 & co"}}, kFull, 1.0), std::nullopt);
  ASSERT_OK_R(a);
  auto paper = LoadBaselines("paper");
  ASSERT_OK_R(paper);
  std::string doc = "\\documentclass{article}\n\\usepackage{booktabs}\n\\begin{document}\n";
  for (TableKind k :
       {TableKind::kMain, TableKind::kAblation, TableKind::kBackbone, TableKind::kTools}) {
    doc += RenderTable(k, {*a}, *paper, TableFormat::kLatex) + "\\clearpage\n";
  }
  doc += "\\end{document}\n";
  ASSERT_OK(WriteFileAtomic(dir / "tables.tex", doc));
  const std::string cmd = "cd '" + std::string(dir.path()) +
                          "' && pdflatex -interaction=nonstopmode -halt-on-error tables.tex "
                          "> pdflatex.log 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(rc, 0) << *ReadFile(dir / "pdflatex.log");
  EXPECT_TRUE(std::filesystem::exists(dir / "tables.pdf"));
}

}  // namespace
}  // namespace agnav::report
