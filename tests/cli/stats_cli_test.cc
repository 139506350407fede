// Intervals and paired tests end to end: two runs whose per-episode
// outcomes are set by hand (trajectories imported on a synthetic scene),
// `agnav rescore --json` intervals against an independent bootstrap,
// `agnav compare` against the exact McNemar p-value and an independent
// paired bootstrap, and the tables that carry them.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

#include "base/file.h"
#include "tests/test_util.h"

namespace agnav {
namespace {

using Json = nlohmann::json;
using testing::RunAgnav;

constexpr int kRunEpisodes = 40;

double Binomial(int n, int k) {
  double c = 1;
  for (int i = 0; i < k; ++i) c = c * (n - i) / (i + 1);
  return c;
}

class StatsCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    const testing::TempDir& dir = *dir_;
    auto synth =
        RunAgnav("synth --out '" + dir / "synth" + "' --scenes 1 --episodes " +
                 std::to_string(kRunEpisodes) + " --seed 21 --dataset '" + dir / "ds" + "'");
    ASSERT_EQ(synth.exit_code, 0) << synth.err;
    ASSERT_TRUE(WriteFileAtomic(dir / "oracle.yaml",
                                "dataset: " + dir / "ds" +
                                    "\nsplit: val\nrun_dir: " + dir / "oracle" +
                                    "\nsim: {width: 96, height: 96}\npolicy: {type: oracle}\n")
                    .ok());
    auto run = RunAgnav("run '" + dir / "oracle.yaml" + "'");
    ASSERT_EQ(run.exit_code, 0) << run.err;
    auto exported = RunAgnav("export '" + dir / "oracle" + "' --format vlnce");
    ASSERT_EQ(exported.exit_code, 0) << exported.err;
    const Json full = Json::parse(exported.out);
    ASSERT_EQ(full.size(), size_t(kRunEpisodes));
    // Run a follows the oracle on ids with i % 3 != 0, run b on i % 4 != 1;
    // elsewhere each stops where it starts.
    int index = 0;
    Json a = Json::object(), b = Json::object(), half1 = Json::object(), half2 = Json::object();
    for (const auto& [id, states] : full.items()) {
      Json stay = Json::array({states[0]});
      stay[0]["stop"] = true;
      a[id] = index % 3 != 0 ? states : stay;
      b[id] = index % 4 != 1 ? states : stay;
      (index < kRunEpisodes / 2 ? half1 : half2)[id] = states;
      ++index;
    }
    for (const auto& [name, j] :
         {std::pair<std::string, Json>{"a", a}, {"b", b}, {"half1", half1}, {"half2", half2}}) {
      ASSERT_TRUE(WriteFileAtomic(dir / (name + ".json"), j.dump()).ok());
      auto imported = RunAgnav("import trajectories '" + dir / (name + ".json") + "' --dataset '" +
                               dir / "ds" + "' --episodes val --run-dir '" + dir / name + "'");
      ASSERT_EQ(imported.exit_code, 0) << imported.err;
    }
  }
  static void TearDownTestSuite() { delete dir_; }

  // Episode id -> metrics of an imported run, as rescore scores it.
  static Json Rescored(const std::string& run, const std::string& extra = "") {
    auto r = RunAgnav("--json rescore '" + *dir_ / run + "' " + extra);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.exit_code == 0 ? Json::parse(r.out) : Json();
  }
  static inline testing::TempDir* dir_ = nullptr;
};

std::vector<double> Column(const Json& episodes, const std::string& metric) {
  std::vector<double> out;
  for (const auto& [id, m] : episodes.items()) out.push_back(m[metric].get<double>());
  return out;
}

TEST_F(StatsCliTest, RescoreIntervalsAgreeWithAnIndependentBootstrap) {
  const Json r = Rescored("a", "--bootstrap 40000");
  ASSERT_TRUE(r.contains("aggregate_ci95")) << r.dump();
  const std::vector<double> sr = Column(r["episodes"], "success");
  // The hand-set outcomes: 26 or 27 of 40 (the oracle succeeds on all).
  const double mean = r["aggregate"]["success"].get<double>();
  EXPECT_GE(mean, 0.6);
  EXPECT_LE(mean, 0.7);
  for (const char* metric : {"success", "spl", "ndtw", "distance_to_goal"}) {
    const auto [lo, hi] =
        testing::IndependentBootstrap(Column(r["episodes"], metric), 40000, 12345);
    const Json& ci = r["aggregate_ci95"][metric];
    ASSERT_TRUE(ci.is_array()) << metric << ": " << ci;
    // Monte-Carlo noise of a 2.5% quantile over 40000 resamples, plus one
    // step of the SR grid (1/40) where the two fall either side of it.
    const double tolerance = std::string(metric) == "success" ? 1.0 / kRunEpisodes + 1e-9 : 0.02;
    const double scale = std::string(metric) == "distance_to_goal" ? 10 : 1;
    EXPECT_NEAR(ci[0].get<double>(), lo, tolerance * scale) << metric;
    EXPECT_NEAR(ci[1].get<double>(), hi, tolerance * scale) << metric;
    EXPECT_LE(ci[0].get<double>(), r["aggregate"][metric].get<double>()) << metric;
    EXPECT_GE(ci[1].get<double>(), r["aggregate"][metric].get<double>()) << metric;
  }
  // The default (10,000 resamples, the documented seed) is reproducible.
  const Json once = Rescored("a"), twice = Rescored("a");
  EXPECT_EQ(once["aggregate_ci95"], twice["aggregate_ci95"]);
  EXPECT_EQ(once["bootstrap"]["resamples"], 10000);
  EXPECT_NE(Rescored("a", "--seed 7")["aggregate_ci95"]["spl"], once["aggregate_ci95"]["spl"]);
  EXPECT_NE(RunAgnav("rescore '" + *dir_ / "a" + "' --bootstrap 5").exit_code, 0);
}

TEST_F(StatsCliTest, CompareGivesTheExactMcNemarPAndAPairedInterval) {
  const Json ea = Rescored("a")["episodes"], eb = Rescored("b")["episodes"];
  int only_a = 0, only_b = 0;
  std::vector<double> spl_diff;
  for (const auto& [id, m] : ea.items()) {
    const bool sa = m["success"].get<double>() > 0, sb = eb[id]["success"].get<double>() > 0;
    only_a += sa && !sb;
    only_b += sb && !sa;
    spl_diff.push_back(eb[id]["spl"].get<double>() - m["spl"].get<double>());
  }
  ASSERT_GT(only_a + only_b, 0);
  const int n = only_a + only_b, k = std::min(only_a, only_b);
  double tail = 0;
  for (int i = 0; i <= k; ++i) tail += Binomial(n, i);
  const double mcnemar = std::min(1.0, 2 * tail / std::pow(2.0, n));
  auto c = RunAgnav("--json compare '" + *dir_ / "a" + "' '" + *dir_ / "b" + "' --bootstrap 40000");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  const Json j = Json::parse(c.out);
  EXPECT_EQ(j["common_episodes"], kRunEpisodes);
  const Json& sr = j["metrics"]["success"];
  EXPECT_EQ(sr["test"], "mcnemar_exact");
  EXPECT_NEAR(sr["p_value"].get<double>(), mcnemar, 1e-6);
  EXPECT_NEAR(sr["diff"].get<double>(), double(only_b - only_a) / kRunEpisodes, 1e-12);
  const Json& spl = j["metrics"]["spl"];
  EXPECT_EQ(spl["test"], "paired_permutation");
  const auto [lo, hi] = testing::IndependentBootstrap(spl_diff, 40000, 12345);
  EXPECT_NEAR(spl["ci95"][0].get<double>(), lo, 0.02);
  EXPECT_NEAR(spl["ci95"][1].get<double>(), hi, 0.02);
  for (const char* key : {"a", "b", "diff", "ci95", "p_value", "test"}) {
    for (const char* metric :
         {"success", "oracle_success", "spl", "ndtw", "sdtw", "distance_to_goal", "path_length"}) {
      EXPECT_TRUE(j["metrics"][metric].contains(key)) << metric << "." << key;
    }
  }
  // The text form: a table and a line per metric.
  auto text = RunAgnav("compare '" + *dir_ / "a" + "' '" + *dir_ / "b" + "'");
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("40 common episodes"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find(std::string("success: ") +
                          (mcnemar < 0.05 ? "significant" : "not significant") + " at 0.05"),
            std::string::npos)
      << text.out;
  // Runs over different episodes: only the common ones, the rest named;
  // none in common is refused.
  auto part = RunAgnav("--json compare '" + *dir_ / "half1" + "' '" + *dir_ / "a" + "'");
  ASSERT_EQ(part.exit_code, 0) << part.err;
  EXPECT_EQ(Json::parse(part.out)["common_episodes"], kRunEpisodes / 2);
  EXPECT_EQ(Json::parse(part.out)["only_b"].size(), size_t(kRunEpisodes / 2));
  auto none = RunAgnav("compare '" + *dir_ / "half1" + "' '" + *dir_ / "half2" + "'");
  EXPECT_NE(none.exit_code, 0);
  EXPECT_NE(none.err.find("share no"), std::string::npos) << none.err;
  // Scored differently: refused unless one protocol is named.
  EXPECT_EQ(
      RunAgnav("compare '" + *dir_ / "a" + "' '" + *dir_ / "b" + "' --protocol opennav").exit_code,
      0);
}

TEST_F(StatsCliTest, TablesCarryIntervalsAndPairedDifferences) {
  const std::string runs = "'" + *dir_ / "a" + "' '" + *dir_ / "b" + "'";
  const Json ra = Rescored("a");
  auto md = RunAgnav("report " + runs + " --table main --baselines paper");
  ASSERT_EQ(md.exit_code, 0) << md.err;
  // SR of run a in percent with its interval, one decimal.
  char expect[64];
  std::snprintf(expect, sizeof(expect), "%.2f [%.1f, %.1f]",
                100 * ra["aggregate"]["success"].get<double>(),
                100 * ra["aggregate_ci95"]["success"][0].get<double>(),
                100 * ra["aggregate_ci95"]["success"][1].get<double>());
  std::string bare = md.out;  // without the rank markup
  for (const std::string mark : {"**", "<u>", "</u>"}) {
    for (size_t at; (at = bare.find(mark)) != std::string::npos;) bare.erase(at, mark.size());
  }
  EXPECT_NE(bare.find(expect), std::string::npos) << expect << "\n" << md.out;
  EXPECT_NE(md.out.find("95% percentile-bootstrap interval"), std::string::npos);
  EXPECT_NE(md.out.find("they have no intervals"), std::string::npos);
  int published = 0;
  for (size_t at = 0, end; at < md.out.size(); at = end + 1) {
    end = std::min(md.out.find('\n', at), md.out.size());
    const std::string line = md.out.substr(at, end - at);
    if (line.find("| pub. |") == std::string::npos) continue;
    ++published;
    EXPECT_EQ(line.find(" ["), std::string::npos) << "a published row got an interval: " << line;
  }
  EXPECT_GT(published, 3);
  auto plain = RunAgnav("report " + runs + " --table main --no-ci");
  ASSERT_EQ(plain.exit_code, 0);
  EXPECT_EQ(plain.out.find(" ["), std::string::npos) << plain.out;
  auto csv = RunAgnav("report " + runs + " --table main --format csv");
  ASSERT_EQ(csv.exit_code, 0);
  EXPECT_NE(csv.out.find("SR ci95 lo,SR ci95 hi"), std::string::npos) << csv.out;
  auto latex = RunAgnav("report " + runs + " --table main --format latex");
  EXPECT_EQ(latex.out.find("scriptsize"), std::string::npos);  // behind the switch
  auto latex_ci = RunAgnav("report " + runs + " --table main --format latex --latex-ci");
  EXPECT_NE(latex_ci.out.find("{\\scriptsize ["), std::string::npos) << latex_ci.out;
  // --compare-to: b's difference from a, with the McNemar p of `compare`.
  auto vs = RunAgnav("report " + runs + " --table main --compare-to '" + *dir_ / "a" + "'");
  ASSERT_EQ(vs.exit_code, 0) << vs.err;
  auto c = RunAgnav("--json compare '" + *dir_ / "a" + "' '" + *dir_ / "b" + "'");
  const Json j = Json::parse(c.out);
  std::snprintf(expect, sizeof(expect), "| %+.1f | %.3f |",
                100 * j["metrics"]["success"]["diff"].get<double>(),
                j["metrics"]["success"]["p_value"].get<double>());
  EXPECT_NE(vs.out.find(expect), std::string::npos) << expect << "\n" << vs.out;
  EXPECT_NE(vs.out.find("| ref |"), std::string::npos) << vs.out;
  auto unknown = RunAgnav("report " + runs + " --table main --compare-to nobody");
  EXPECT_NE(unknown.exit_code, 0);
  EXPECT_NE(unknown.err.find("no run labelled 'nobody'"), std::string::npos) << unknown.err;
}

}  // namespace
}  // namespace agnav
