// The HTML viewer shows what the model did: markers where its tool calls
// pointed (checked on Chromium screenshots, pixel by pixel), readable tool
// tables, the trajectory panel, previous/next links, the index grouped by
// outcome, runs side by side, and plots with round ticks.
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "base/file.h"
#include "store/run_store.h"
#include "tests/test_util.h"

namespace agnav {
namespace {

using Json = nlohmann::json;
using testing::RunAgnav;

constexpr int kSize = 128;  // the runs' views: 128 x 128

std::string Chromium(const testing::TempDir& dir, const std::string& tag) {
  return "timeout 120 chromium --headless --no-sandbox --disable-gpu --disable-dev-shm-usage "
         "--force-device-scale-factor=1 --hide-scrollbars --user-data-dir='" +
         dir / ("profile-" + tag) + "' ";
}

std::string Dom(const testing::TempDir& dir, const std::string& page, const std::string& tag) {
  const std::string out = dir / (tag + ".dom");
  const std::string cmd = Chromium(dir, tag) + "--dump-dom 'file://" + page + "' > '" + out +
                          "' 2> '" + dir / (tag + ".log") + "'";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto d = ReadFile(out);
  return d.ok() ? *d : "";
}

cv::Mat Screenshot(const testing::TempDir& dir, const std::string& page, const std::string& tag,
                   int w, int h) {
  const std::string png = dir / (tag + ".png");
  const std::string cmd = Chromium(dir, tag) + "--window-size=" + std::to_string(w) + "," +
                          std::to_string(h) + " --screenshot='" + png + "' 'file://" + page +
                          "' > /dev/null 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return cv::imread(png, cv::IMREAD_COLOR);
}

class ReportViewerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    const testing::TempDir& dir = *dir_;
    auto synth = RunAgnav("synth --out '" + dir / "synth" + "' --scenes 1 --episodes 3 --seed 5 " +
                          "--dataset '" + dir / "ds" + "'");
    ASSERT_EQ(synth.exit_code, 0) << synth.err;
    for (const auto& [name, policy] :
         {std::pair<std::string, std::string>{"oracle", "{type: oracle}"},
          {"random", "{type: random, seed: 3}"}}) {
      const std::string config = dir / (name + ".yaml");
      ASSERT_TRUE(WriteFileAtomic(config, "dataset: " + dir / "ds" + "\nsplit: val\nrun_dir: " +
                                              dir / name + "\nsim: {width: 128, height: 128}\n" +
                                              "policy: " + policy + "\n")
                      .ok());
      auto run = RunAgnav("run '" + config + "'");
      ASSERT_EQ(run.exit_code, 0) << run.err;
    }
    auto report = RunAgnav("report '" + dir / "oracle" + "' '" + dir / "random" +
                           "' --format html --out '" + dir / "html" + "'");
    ASSERT_EQ(report.exit_code, 0) << report.err;
  }
  static void TearDownTestSuite() { delete dir_; }
  static inline testing::TempDir* dir_ = nullptr;
};

// A disc the viewer draws, in drawing order: query points, then moves.
struct Disc {
  int episode, step, view;
  double x, y;  // pixel centre
  cv::Vec3b bgr;
  std::string what;
};

double Centre(double t) { return std::clamp(std::floor(t * kSize), 0.0, kSize - 1.0) + 0.5; }

// Every disc of a run's steps, per (episode, step, view), in drawing order.
std::vector<Disc> Discs(const std::string& run_sqlite) {
  std::vector<Disc> out;
  auto store = store::RunStore::OpenReadOnly(run_sqlite);
  EXPECT_TRUE(store.ok());
  if (!store.ok()) return out;
  auto episodes = (*store)->Episodes();
  for (const auto& e : *episodes) {
    auto steps = (*store)->LoadSteps(e.episode_id);
    for (const auto& s : *steps) {
      std::vector<Disc> moves;
      for (const Json& c : s.tool_calls) {
        const Json& r = c["result"];
        if (c["name"] == "query_depth") {
          for (const Json& p : r["points"]) {
            if (!p.contains("depth_m")) continue;
            out.push_back({int(e.episode_id), s.step, int(p["view"].get<double>()),
                           Centre(p["u"].get<double>()), Centre(p["v"].get<double>()),
                           cv::Vec3b(0x00, 0xd4, 0xff), "query"});
          }
        } else if (c["name"] == "move_to" && c["arguments"].contains("u")) {
          const Json& a = c["arguments"];
          const bool executed = r.value("action", "") == "execute";
          moves.push_back({int(e.episode_id), s.step, a["view"].get<int>(),
                           Centre(a["u"].get<double>()), Centre(a["v"].get<double>()),
                           executed ? cv::Vec3b(0x00, 0xc0, 0x00) : cv::Vec3b(0x00, 0x00, 0xe0),
                           executed ? "move_to executed" : "move_to reselect"});
        }
      }
      out.insert(out.end(), moves.begin(), moves.end());
    }
  }
  return out;
}

TEST_F(ReportViewerTest, MarkersAreDrawnWhereTheCallsWere) {
  int checked = 0, red = 0, green = 0, yellow = 0;
  for (const std::string run : {"oracle", "random"}) {
    const std::vector<Disc> discs = Discs(*dir_ / (run + "/run.sqlite"));
    const std::string run_dir = run == "oracle" ? "run0" : "run1";
    for (size_t i = 0; i < discs.size(); ++i) {
      const Disc& d = discs[i];
      // The disc shows its own colour where nothing drawn later covers it
      // (discs have a 4 px radius at full size).
      bool covered = false;
      for (size_t j = i + 1; j < discs.size(); ++j) {
        const Disc& o = discs[j];
        covered |= o.episode == d.episode && o.step == d.step && o.view == d.view &&
                   std::hypot(o.x - d.x, o.y - d.y) < 6;
      }
      if (covered) continue;
      const bool is_red = d.what == "move_to reselect", is_green = d.what == "move_to executed";
      // One disc of each kind per run is enough (each screenshot costs a browser start).
      if ((is_red && red >= 2) || (is_green && green >= 2) || (!is_red && !is_green && yellow >= 2))
        continue;
      const std::string base = *dir_ / ("html/" + run_dir + "/img/") +
                               ("ep" + std::to_string(d.episode) + "_s" + std::to_string(d.step) +
                                "_v" + std::to_string(d.view));
      // A window larger than the view (headless Chromium scales pages in
      // windows below its minimum size); the view is its top-left corner.
      cv::Mat shot = Screenshot(*dir_, base + ".html", "shot" + std::to_string(checked), 400, 400);
      ASSERT_FALSE(shot.empty()) << base;
      ASSERT_EQ(shot.cols, 400);
      const cv::Vec3b at = shot.at<cv::Vec3b>(int(d.y), int(d.x));
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(at[c], d.bgr[c], 24) << run << " " << d.what << " at (" << d.x << ", " << d.y
                                         << ") of " << base << ".html";
      }
      // Away from every disc the view is the image the model saw.
      cv::Mat jpeg = cv::imread(base + ".jpg", cv::IMREAD_COLOR);
      ASSERT_FALSE(jpeg.empty());
      for (const cv::Point corner : {cv::Point(2, 2), cv::Point(kSize - 3, 2)}) {
        bool near = false;
        for (const Disc& o : discs) {
          near |= o.episode == d.episode && o.step == d.step && o.view == d.view &&
                  std::hypot(o.x - corner.x, o.y - corner.y) < 40;
        }
        if (near) continue;
        const cv::Vec3b seen = shot.at<cv::Vec3b>(corner), sent = jpeg.at<cv::Vec3b>(corner);
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(seen[c], sent[c], 12) << base << " corner";
      }
      ++checked;
      red += is_red;
      green += is_green;
      yellow += !is_red && !is_green;
    }
  }
  EXPECT_GE(green, 2);
  EXPECT_GE(red, 1);  // the random policy walks into walls
  EXPECT_GE(yellow, 1);
}

TEST_F(ReportViewerTest, PagesShowToolTablesTrajectoryNavigationAndRunsSideBySide) {
  auto episodes = store::RunStore::OpenReadOnly(*dir_ / "oracle/run.sqlite");
  ASSERT_TRUE(episodes.ok());
  auto list = (*episodes)->Episodes();
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 3u);
  const std::string first = std::to_string((*list)[0].episode_id);
  const std::string second = std::to_string((*list)[1].episode_id);
  const std::string page =
      Dom(*dir_, *dir_ / "html/run0/episode-" + first + ".html", "episode");
  for (const std::string& want : std::vector<std::string>{
           "class=\"depth\"", "class=\"moves\"", "raw tool calls (JSON)", "class=\"view\"",
        "class=\"mark\"", "preview", "executed: turn", "rel=\"next\" href=\"episode-" + second,
        "../compare/episode-" + first + ".html", "class=\"goal-radius\"", "class=\"start\"",
        "class=\"end\"", "class=\"node\"", "success within 3.0 m"}) {
    EXPECT_NE(page.find(want), std::string::npos) << want;
  }
  EXPECT_EQ(page.find("<script"), std::string::npos);
  // The run's index: episodes grouped by outcome, each group with SR and NE.
  const std::string index = Dom(*dir_, *dir_ / "html/run0/index.html", "run-index");
  EXPECT_NE(index.find("<h2 class=\"outcome\">success: "), std::string::npos) << index;
  const std::string random_index = Dom(*dir_, *dir_ / "html/run1/index.html", "random-index");
  EXPECT_TRUE(random_index.find("stopped short: ") != std::string::npos ||
              random_index.find("ran out of steps: ") != std::string::npos)
      << random_index;
  // Side by side: both runs' paths on one map, each named as in the tables.
  const std::string side = Dom(*dir_, *dir_ / "html/compare/episode-" + first + ".html", "side");
  EXPECT_NE(side.find(">Oracle</text>"), std::string::npos) << side;
  EXPECT_NE(side.find(">Random</text>"), std::string::npos);
  size_t ends = 0;
  for (size_t at = 0; (at = side.find("class=\"end\"", at)) != std::string::npos; ++at) ++ends;
  EXPECT_EQ(ends, 2u);
  EXPECT_NE(side.find("../run1/episode-" + first + ".html"), std::string::npos);
  // Plots: round ticks (0, 0.2, ... or 0, 5, 10, ...), a legend naming the runs.
  const std::string top = Dom(*dir_, *dir_ / "html/index.html", "index");
  EXPECT_NE(top.find("class=\"legend\""), std::string::npos);
  EXPECT_NE(top.find(">Oracle SR</text>"), std::string::npos);
  EXPECT_NE(top.find(">Random SR</text>"), std::string::npos);
  std::vector<std::vector<double>> plots;
  for (size_t at = 0; (at = top.find("class=\"ytick\"", at)) != std::string::npos; ++at) {
    const size_t open = top.find('>', at) + 1;
    const double v = std::stod(top.substr(open, top.find('<', open) - open));
    if (v == 0 || plots.empty()) plots.emplace_back();
    plots.back().push_back(v);
  }
  ASSERT_GE(plots.size(), 3u);
  for (const auto& ticks : plots) {
    ASSERT_GE(ticks.size(), 2u);
    const double step = ticks[1] - ticks[0];
    const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
    EXPECT_TRUE(std::abs(mantissa - 1) < 1e-6 || std::abs(mantissa - 2) < 1e-6 ||
                std::abs(mantissa - 5) < 1e-6)
        << step;
    for (size_t i = 0; i < ticks.size(); ++i) EXPECT_NEAR(ticks[i], i * step, 1e-9);
  }
  EXPECT_EQ(plots[0], (std::vector<double>{0, 0.2, 0.4, 0.6, 0.8, 1.0}));  // SR within k steps
}

}  // namespace
}  // namespace agnav
