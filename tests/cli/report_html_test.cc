// The HTML report opened in headless Chromium: the index and an episode page
// render (tables, plots, views) with no script errors, and an instruction
// holding markup shows as text.
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>

#include "base/file.h"
#include "store/sqlite.h"
#include "tests/test_util.h"

namespace agnav {
namespace {

using Json = nlohmann::json;
using testing::RunAgnav;

// The DOM Chromium builds from `page` after loading it, and its log.
struct Browsed {
  int rc = -1;
  std::string dom, log;
};
Browsed Browse(const testing::TempDir& dir, const std::string& page, const std::string& tag) {
  const std::string dom = dir / (tag + ".dom"), log = dir / (tag + ".log");
  const std::string cmd =
      "timeout 120 chromium --headless --no-sandbox --disable-gpu --disable-dev-shm-usage "
      "--enable-logging=stderr --v=0 --user-data-dir='" +
      dir / ("profile-" + tag) + "' --dump-dom 'file://" + page + "' > '" + dom + "' 2> '" + log +
      "'";
  Browsed b;
  b.rc = std::system(cmd.c_str());
  auto d = ReadFile(dom), l = ReadFile(log);
  b.dom = d.ok() ? *d : "";
  b.log = l.ok() ? *l : "";
  return b;
}

TEST(ReportHtmlTest, IndexAndEpisodePagesRenderInChromiumAndMarkupStaysText) {
  testing::TempDir dir;
  auto synth = RunAgnav("synth --out '" + dir / "synth" + "' --scenes 1 --episodes 2 --seed 5 " +
                        "--dataset '" + dir / "ds" + "'");
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
  const std::string config = dir / "run.yaml";
  ASSERT_OK(
      WriteFileAtomic(config, "dataset: " + dir / "ds" + "\nsplit: val\nrun_dir: " + dir / "r" +
                                  "\nsim: {width: 128, height: 128}\npolicy: {type: oracle}\n"));
  auto run = RunAgnav("run '" + config + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  // An instruction with markup, as a dataset could carry it.
  const std::string evil =
      "<script>document.title='pwned'</script><img src=x onerror=\"document.title='pwned'\">"
      "Walk past the <b>sofa</b> & stop";
  {
    store::Db::Options o;
    o.create = false;
    auto db = store::Db::Open(dir / "r/run.sqlite", o);
    ASSERT_OK_R(db);
    auto q = (*db)->Prepare(
        "UPDATE episodes SET info = json_set(info, '$.instruction', ?) WHERE episode_id = "
        "(SELECT MIN(episode_id) FROM episodes)");
    ASSERT_OK_R(q);
    q->Bind(1, evil);
    ASSERT_OK(q->Run());
  }
  auto report = RunAgnav("--json report '" + dir / "r" + "' --format html --out '" + dir / "html" +
                         "' --baselines paper");
  ASSERT_EQ(report.exit_code, 0) << report.err;
  Json written = Json::parse(report.out)["html"];
  EXPECT_EQ(written["pages"], 2);
  EXPECT_GT(written["images"].get<int>(), 2 * 5);  // 4 views and a map a step

  Browsed index = Browse(dir, dir / "html/index.html", "index");
  ASSERT_EQ(index.rc, 0) << index.log;
  for (const char* want : {"<title>agnav report</title>", "R2R-CE comparison", "<table>", "<svg",
                           "SR and SPL within k decision steps", "Tool calls per decision step",
                           "AgenticNav-GPT-5.5 (paper)", "run0/index.html"}) {
    EXPECT_NE(index.dom.find(want), std::string::npos) << want;
  }
  // The episode page of the first episode (the one with the markup).
  std::string first;
  for (const auto& f : std::filesystem::directory_iterator(dir / "html/run0")) {
    const std::string name = f.path().filename().string();
    if (name.rfind("episode-", 0) == 0 && (first.empty() || name < first)) first = name;
  }
  ASSERT_FALSE(first.empty());
  Browsed page = Browse(dir, dir / "html/run0/" + first, "episode");
  ASSERT_EQ(page.rc, 0) << page.log;
  // Had the markup run, the title would read "pwned"; it shows as text instead.
  EXPECT_NE(page.dom.find("<title>Episode "), std::string::npos) << "a script ran";
  EXPECT_EQ(page.dom.find("<title>pwned"), std::string::npos) << "a script ran";
  EXPECT_EQ(page.dom.find("<img src=\"x\""), std::string::npos);
  EXPECT_NE(page.dom.find("&lt;script&gt;document.title="), std::string::npos) << page.dom;
  EXPECT_NE(page.dom.find("Walk past the &lt;b&gt;sofa&lt;/b&gt; &amp; stop"), std::string::npos);
  EXPECT_EQ(page.dom.find("<script"), std::string::npos);
  EXPECT_NE(page.dom.find("top-down trajectory"), std::string::npos);
  EXPECT_NE(page.dom.find("<polygon"), std::string::npos);     // the navmesh under the paths
  EXPECT_NE(page.dom.find("query_depth"), std::string::npos);  // the oracle's tool calls
  // The views it references exist (a self-contained directory).
  size_t at = page.dom.find("src=\"img/");
  ASSERT_NE(at, std::string::npos);
  const std::string src = page.dom.substr(at + 5, page.dom.find('"', at + 5) - at - 5);
  EXPECT_TRUE(std::filesystem::exists(dir / "html/run0/" + src)) << src;
  // No script errors on either page.
  for (const Browsed* b : {&index, &page}) {
    EXPECT_EQ(b->log.find("Uncaught"), std::string::npos) << b->log;
    EXPECT_EQ(b->log.find("CONSOLE"), std::string::npos) << b->log;
  }
}

}  // namespace
}  // namespace agnav

namespace agnav {
namespace {

// --out DIR is written only when empty or holding an earlier agnav report:
// a user's index.html is kept, and an earlier report's stale pages are
// removed, nothing else.
TEST(ReportHtmlTest, TheOutputDirectoryKeepsAUsersFilesAndLosesStalePages) {
  testing::TempDir dir;
  auto synth = RunAgnav("synth --out '" + dir / "synth" + "' --scenes 1 --episodes 2 --seed 5 " +
                        "--dataset '" + dir / "ds" + "'");
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
  for (const char* name : {"a", "b"}) {
    const std::string config = dir / (std::string(name) + ".yaml");
    ASSERT_OK(WriteFileAtomic(config, "dataset: " + dir / "ds" + "\nsplit: val\nrun_dir: " +
                                          dir / name +
                                          "\nsim: {width: 64, height: 64}\npolicy: {type: "
                                          "oracle}\n"));
    ASSERT_EQ(RunAgnav("run '" + config + "'").exit_code, 0);
  }
  // A user's directory: refused, untouched.
  ASSERT_OK(MakeDirs(dir / "mine"));
  ASSERT_OK(WriteFileAtomic(dir / "mine/index.html", "my notes"));
  auto refused = RunAgnav("report '" + dir / "a" + "' --format html --out '" + dir / "mine" + "'");
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("holds files but no earlier agnav report"), std::string::npos)
      << refused.err;
  EXPECT_EQ(*ReadFile(dir / "mine/index.html"), "my notes");
  // Two runs, then one: the second run's pages go, a user's file beside stays.
  const std::string out = "' --format html --out '" + dir / "html" + "'";
  ASSERT_EQ(RunAgnav("report '" + dir / "a" + "' '" + dir / "b" + out).exit_code, 0);
  ASSERT_TRUE(std::filesystem::exists(dir / "html/run1/index.html"));
  ASSERT_OK(WriteFileAtomic(dir / "html/README.txt", "mine"));
  auto again = RunAgnav("report '" + dir / "a" + out);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "html/run1"));
  EXPECT_TRUE(std::filesystem::exists(dir / "html/run0/index.html"));
  EXPECT_EQ(*ReadFile(dir / "html/README.txt"), "mine");
}

}  // namespace
}  // namespace agnav
