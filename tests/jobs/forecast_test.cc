// `agnav run --plan`'s forecast (issue 33): a finished run of 20 episodes
// as the prior predicts a second run of 20 others, the resume figure after
// a run stopped by the quota, the power lines, hostile --like directories,
// and the paper prior named when there is no --like. Against the fake
// provider, with a scripted model whose turns and steps vary by episode.
#include <httplib.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "base/file.h"
#include "jobs/forecast.h"
#include "jobs/run.h"
#include "report/power.h"
#include "store/dataset.h"
#include "store/run_store.h"
#include "tests/fake_openai.h"
#include "tests/provider_fixture.h"
#include "tests/test_util.h"

namespace agnav::jobs {
namespace {

using testing::Call;
using testing::Completion;

uint64_t Fnv(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

// A model whose episodes differ: it stops at step 1 + h % 3 (h: a hash of
// the instruction) and, on the steps the hash's bits say, queries depth
// before it moves. Its usage grows with the request.
void Varied(const httplib::Request& q, httplib::Response& r) {
  const Json body = Json::parse(q.body);
  const std::string text = body["messages"][1]["content"][0]["text"];
  const std::string instruction = text.substr(0, text.find('\n'));
  const size_t at = text.find("Decision step ");
  const int step = at == std::string::npos ? 0 : std::atoi(text.c_str() + at + 14);
  const uint64_t h = Fnv(instruction);
  const int turns = testing::AssistantTurns(q);
  const bool look = turns == 0 && ((h >> (8 + step)) & 1);
  // A move the safety check rejects is tried in the next view.
  const std::string move = R"({"view":)" + std::to_string(turns % 4) + R"(,"u":0.5,"v":0.85})";
  Json call = look ? Call("q", "query_depth", R"({"points":[{"view":0,"u":0.5,"v":0.8}]})")
              : step >= 1 + int(h % 3) ? Call("s", "stop", "{}")
                                       : Call("m", "move_to", move);
  const int64_t prompt = int64_t(q.body.size() / 8);
  const Json usage = {{"prompt_tokens", prompt},
                      {"completion_tokens", 40 + 30 * turns},
                      {"prompt_tokens_details", {{"cached_tokens", prompt / 2}}}};
  r.set_content(Completion({{"content", nullptr}, {"tool_calls", {call}}}, usage).dump(),
                "application/json");
}

const Json kPrice = {
    {"input_per_mtok", 1.25}, {"cached_input_per_mtok", 0.125}, {"output_per_mtok", 10.0}};

class ForecastTest : public testing::ProviderTest {
 protected:
  ForecastTest() : ProviderTest("sk-test-FORECAST-0123456789abcdef") {}
  void SetUp() override {
    ProviderTest::SetUp();
    ASSERT_OK(testing::SynthDataset(dir_, 40, 2, 7));
    auto ds = store::Dataset::Open(dir_ / "ds", false);
    ASSERT_OK(ds.status());
    auto eps = (*ds)->LoadEpisodes("val");
    ASSERT_OK(eps.status());
    ASSERT_EQ(eps->size(), 40u);
    // Alternate episodes, so both halves span both apartments: a prior
    // from one scene says little about another's geometry.
    for (size_t i = 0; i < eps->size(); ++i) {
      (i % 2 == 0 ? first_ : second_).push_back((*eps)[i].episode_id);
    }
    server_.Script({Varied});
  }
  // A run of `episodes` into dir_/<run>, at kPrice.
  Json Root(const std::string& run, const std::vector<int64_t>& episodes) {
    Json root = ProviderTest::Root(dir_, run, {{"price", kPrice}, {"requests_per_minute", 60}});
    root["episodes"] = episodes;
    return root;
  }
  Result<Forecast> Plan(const Json& root, const ForecastOptions& o = {}) {
    ASSIGN_OR_RETURN(RunConfig c, RunConfig::FromJson(root, "test.yaml"));
    return ForecastRun(c, o);
  }
  static std::string Text(const Forecast& f) {
    std::string s;
    for (const auto& line : f.Lines()) s += line + "\n";
    return s;
  }

  testing::TempDir dir_;
  std::vector<int64_t> first_, second_;
};

// The issue's test: --plan --like a finished run of 20 episodes predicts a
// second run of 20 other episodes: requests within 15%, cost within 20%;
// and then says what a resumed run still costs (nothing: all done).
TEST_F(ForecastTest, PlanLikeAFinishedRunOfTwentyPredictsASecondRun) {
  auto a = RunRoot(Root("a", first_));
  ASSERT_OK(a.status());
  ASSERT_EQ(a->done, 20);
  const Json b_root = Root("b", second_);
  auto f = Plan(b_root, {.like_dir = dir_ / "a"});
  ASSERT_OK(f.status());
  EXPECT_EQ(f->episodes, 20);
  EXPECT_EQ(f->episodes_to_go, 20);
  EXPECT_NE(f->prior.find("run " + dir_ / "a" + " (20 finished episodes"), std::string::npos);
  auto b = RunRoot(b_root);
  ASSERT_OK(b.status());
  ASSERT_EQ(b->done, 20);
  std::printf(
      "forecast of b from a: %.1f requests [%.1f, %.1f], actual %lld; $%.5f [%.5f, "
      "%.5f], actual $%.5f (a: %lld requests, $%.5f)\n",
      f->requests.mid, f->requests.p10, f->requests.p90, (long long)b->requests, f->cost_online.mid,
      f->cost_online.p10, f->cost_online.p90, b->cost_usd, (long long)a->requests, a->cost_usd);
  EXPECT_NEAR(f->requests.mid, double(b->requests), 0.15 * double(b->requests));
  EXPECT_NEAR(f->cost_online.mid, b->cost_usd, 0.20 * b->cost_usd);
  EXPECT_LE(f->requests.p10, f->requests.mid);
  EXPECT_GE(f->requests.p90, f->requests.mid);
  EXPECT_NEAR(f->cost_batch.mid, 0.5 * f->cost_online.mid, 1e-12);
  // The prior's cost per episode is the run's own, recomputed from its tokens.
  EXPECT_NEAR(f->episode_cost.mid * 20, a->cost_usd, 1e-9 + 1e-6 * a->cost_usd);
  // 60 requests a minute govern (the fake answers at once).
  EXPECT_EQ(f->wall_bound, "requests_per_minute");
  EXPECT_NEAR(f->wall_s, f->requests_to_go.mid, 1e-9);
  EXPECT_GT(f->cache_bytes, 0);
  // Resumed now, the second run costs nothing more.
  auto again = Plan(b_root, {.like_dir = dir_ / "a"});
  ASSERT_OK(again.status());
  EXPECT_EQ(again->done, 20);
  EXPECT_EQ(again->episodes_to_go, 0);
  EXPECT_EQ(again->cost_to_go_online.mid, 0);
  EXPECT_NE(Text(*again).find("a resumed run still costs $0.00 of "), std::string::npos)
      << Text(*again);
  EXPECT_NE(Text(*again).find("(0 of 20 episodes to go"), std::string::npos);
}

// Stopped by the quota part way: the done episodes cost nothing, the rest
// (the one cut short included, at full cost, as the note says) the prior's mean.
TEST_F(ForecastTest, AResumedRunStillCostsOnlyTheEpisodesToGo) {
  ASSERT_OK(RunRoot(Root("a", first_)).status());
  server_.Script({testing::QuotaAfter(40, Varied)});
  const Json b_root = Root("b", second_);
  auto stopped = RunRoot(b_root);
  ASSERT_FALSE(stopped.ok());
  ASSERT_EQ(stopped.status().code(), Status::Code::kResourceExhausted);
  int done = 0;
  for (const auto& e : testing::StoredEpisodes(dir_ / "b")) done += e.status == store::kEpisodeDone;
  ASSERT_GT(done, 0);
  ASSERT_LT(done, 20);
  auto f = Plan(b_root, {.like_dir = dir_ / "a"});
  ASSERT_OK(f.status());
  EXPECT_EQ(f->done, done);
  EXPECT_EQ(f->episodes_to_go, 20 - done);
  const double per_episode = f->cost_online.mid / 20;
  EXPECT_NEAR(f->cost_to_go_online.mid, per_episode * (20 - done), 1e-12);
  char want[160];
  std::snprintf(want, sizeof(want), "a resumed run still costs $%.4f of $%.4f (%d of 20 episodes",
                f->cost_to_go_online.mid, f->cost_online.mid, 20 - done);
  const std::string text = Text(*f);
  EXPECT_NE(text.find(want), std::string::npos) << want << "\n" << text;
  EXPECT_NE(text.find("started and unfinished, counted at full cost"), std::string::npos) << text;
}

// A run store holding `successes` (episode -> 0/1) as finished episodes.
void WriteOutcomes(const std::string& dir, const std::map<int64_t, int>& successes) {
  ASSERT_OK(MakeDirs(dir));
  auto store = store::RunStore::Open(dir + "/run.sqlite", true);
  ASSERT_OK(store.status());
  std::vector<store::RunEpisode> eps;
  for (const auto& [id, s] : successes) eps.push_back({.episode_id = id, .scene_id = "x"});
  ASSERT_OK((*store)->Initialise(Json{{"compare", true}}, "sha", eps));
  for (auto e : eps) {
    e.status = store::kEpisodeDone;
    e.metrics = {{"success", double(successes.at(e.episode_id))}};
    ASSERT_OK((*store)->FinishEpisode(e));
  }
}

// --compare-to a run that disagrees with the --like run on 5 of their 20
// common episodes: discordance 0.25. A 5-point difference then needs 817
// pairs by the exact test (summed independently, in Python, over
// Binomial(n, q) discordant pairs and the exact McNemar's critical counts,
// found by the same doubling and bisection); the normal approximation
// (1.96 sqrt(q) + 0.8416 sqrt(q - 0.05^2))^2 / 0.05^2 says 783. Its cost
// is that many times the prior's mean cost.
TEST_F(ForecastTest, PowerLinesUseTheDiscordanceSeenBetweenTheRuns) {
  auto a = RunRoot(Root("a", first_));
  ASSERT_OK(a.status());
  std::map<int64_t, int> other;
  int flipped = 0;
  for (const auto& e : testing::StoredEpisodes(dir_ / "a")) {
    const int s = e.metrics.value("success", 0.0) > 0.5;
    other[e.episode_id] = flipped < 5 ? 1 - s : s;
    ++flipped;
  }
  for (size_t i = 0; i < second_.size(); ++i) other[second_[i]] = int(i % 2);
  ASSERT_NO_FATAL_FAILURE(WriteOutcomes(dir_ / "other", other));
  auto f = Plan(Root("b", second_),
                {.like_dir = dir_ / "a", .compare_dir = dir_ / "other", .detect = 0.05});
  ASSERT_OK(f.status());
  const Json& p = f->power;
  ASSERT_TRUE(p.is_object());
  EXPECT_DOUBLE_EQ(p["discordance"].get<double>(), 0.25);
  EXPECT_NE(p["discordance_source"].get<std::string>().find("seen: 5 of the 20"),
            std::string::npos);
  const double z = 1.959963984540054 * 0.5 + 0.8416212335729143 * std::sqrt(0.25 - 0.0025);
  const double by_hand = z * z / 0.0025;  // 782.5
  const int64_t needed = p["episodes_needed"].get<int64_t>();
  std::printf("a 0.05 SR difference at q 0.25: %lld pairs (normal approximation %.1f)\n",
              (long long)needed, by_hand);
  EXPECT_EQ(needed, report::McNemarEpisodesNeeded(0.05, 0.25, {}));
  EXPECT_EQ(needed, 817);
  EXPECT_NEAR(double(needed), by_hand, 40);
  EXPECT_NEAR(p["cost_online"]["mid"].get<double>(), double(needed) * a->cost_usd / 20,
              1e-6 * a->cost_usd * needed);
  // The 20 episodes of b that `other` finished detect no difference at
  // q 0.25: at most 5 discordant pairs are expected, and 5 of 5 one way
  // has p = 2 / 2^5 = 0.0625 > 0.05.
  EXPECT_EQ(p["paired_episodes"], 20);
  EXPECT_TRUE(p["min_detectable_sr"].is_null());
  EXPECT_TRUE(std::isnan(report::McNemarMinDetectable(20, 0.25, {})));
  const std::string text = Text(*f);
  EXPECT_NE(text.find("power: an SR difference of 0.050 needs " + std::to_string(needed) +
                      " paired episodes"),
            std::string::npos)
      << text;
  // Without --like the discordance is assumed from the compare run's SR.
  auto assumed = Plan(Root("b", second_), {.compare_dir = dir_ / "other"});
  ASSERT_OK(assumed.status());
  double sr = 0;
  for (const auto& [id, s] : other) sr += s / double(other.size());
  EXPECT_NEAR(assumed->power["discordance"].get<double>(), 2 * sr * (1 - sr), 1e-12);
  EXPECT_NE(assumed->power["discordance_source"].get<std::string>().find("assumed"),
            std::string::npos);
}

// A --like directory that is missing, not a run directory, or holds a
// damaged store is an error naming it, never a forecast.
TEST_F(ForecastTest, AHostileLikeDirectoryIsAnErrorNamingIt) {
  const Json root = Root("b", second_);
  const std::string missing = dir_ / "no-such-run";
  const std::string empty = dir_ / "empty";
  const std::string garbage = dir_ / "garbage";
  const std::string truncated = dir_ / "truncated";
  ASSERT_OK(MakeDirs(empty));
  ASSERT_OK(MakeDirs(garbage));
  ASSERT_OK(WriteFileAtomic(garbage + "/run.sqlite", std::string(8192, 'x')));
  ASSERT_OK(RunRoot(Root("a", first_)).status());
  ASSERT_OK(MakeDirs(truncated));
  auto bytes = ReadFile(dir_ / "a/run.sqlite");
  ASSERT_OK(bytes.status());
  ASSERT_OK(WriteFileAtomic(truncated + "/run.sqlite", bytes->substr(0, bytes->size() / 3)));
  for (const std::string& dir : {missing, empty, garbage, truncated}) {
    auto f = Plan(root, {.like_dir = dir});
    ASSERT_FALSE(f.ok()) << dir;
    EXPECT_NE(f.status().message().find(dir), std::string::npos) << f.status().ToString();
    auto g = Plan(root, {.compare_dir = dir});
    ASSERT_FALSE(g.ok()) << dir;
    EXPECT_NE(g.status().message().find(dir), std::string::npos) << g.status().ToString();
  }
  // A finished oracle run made no model call: nothing to forecast from.
  Json oracle = Root("oracle", first_);
  oracle["policy"] = {{"type", "oracle"}};
  ASSERT_OK(testing::RunTree(oracle).status());
  auto f = Plan(root, {.like_dir = dir_ / "oracle"});
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.status().message().find("made a model call"), std::string::npos);
}

// No --like: the paper's protocol, named, with each assumption's source;
// an oracle config costs nothing and says why.
TEST_F(ForecastTest, WithoutLikeThePaperPriorIsNamed) {
  auto f = Plan(Root("b", second_));
  ASSERT_OK(f.status());
  EXPECT_NE(f->prior.find("the paper's protocol"), std::string::npos);
  const std::string text = Text(*f);
  EXPECT_NE(text.find("forecast: prior the paper's protocol"), std::string::npos) << text;
  EXPECT_NE(text.find("source of decisions: assumed"), std::string::npos) << text;
  EXPECT_NE(text.find("source of success_rate: 0.55 (Table 1"), std::string::npos) << text;
  EXPECT_GT(f->requests.mid, 20 * 2);  // at least 2 turns a step, a step and a stop
  EXPECT_GT(f->cost_online.mid, 0);
  EXPECT_LT(f->cost_online.p10, f->cost_online.p90);
  EXPECT_EQ(text.find("\n\n"), std::string::npos);  // the sbatch template reads every line
  Json oracle = Root("oracle", second_);
  oracle["policy"] = {{"type", "oracle"}};
  auto z = Plan(oracle);
  ASSERT_OK(z.status());
  EXPECT_NE(Text(*z).find("forecast: zero cost: policy oracle is scripted"), std::string::npos)
      << Text(*z);
  EXPECT_EQ(z->cost_online.mid, 0);
}

// The progress line's projection: spent plus the mean of the episodes
// seen times those left; no spread from identical costs; unknown before
// any episode has finished.
TEST(ProjectCostTest, SpentPlusTheMeanTimesWhatIsLeft) {
  const CostProjection same = ProjectCost({0.5, 0.5, 0.5}, 10, 2.0);
  EXPECT_TRUE(same.known);
  EXPECT_DOUBLE_EQ(same.total, 7.0);
  EXPECT_DOUBLE_EQ(same.p10, 7.0);
  EXPECT_DOUBLE_EQ(same.p90, 7.0);
  const CostProjection none = ProjectCost({}, 10, 2.0);
  EXPECT_FALSE(none.known);
  EXPECT_DOUBLE_EQ(none.total, 2.0);
  // Costs 0 and 1 alike: the total of 100 more is 50 +- about 5 * 1.28 (the
  // draw) widened by the uncertainty of a mean from two values.
  const CostProjection spread = ProjectCost({0.0, 1.0}, 100, 0);
  EXPECT_DOUBLE_EQ(spread.total, 50);
  EXPECT_LT(spread.p10, 50 - 5);
  EXPECT_GT(spread.p90, 50 + 5);
  // The normal branch (past 1000 episodes) agrees with the draw's width.
  const Total big = PredictSum({0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0}, 4000);
  EXPECT_DOUBLE_EQ(big.mid, 2000);
  EXPECT_LT(big.p10, big.mid);
  EXPECT_GT(big.p90, big.mid);
}

// End to end through the binary: the five plan lines first, unchanged,
// the forecast after them, all of it in --json; a hostile --like exits
// non-zero naming it.
TEST_F(ForecastTest, TheCommandPrintsThePlanLinesThenTheForecast) {
  ASSERT_OK(RunRoot(Root("a", first_)).status());
  const std::string config = testing::WriteConfigFile(dir_, "b", Root("b", second_));
  auto r =
      testing::RunAgnav("run '" + config + "' --plan --like '" + dir_ / "a" + "' --detect 0.1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string head = "run_dir=" + dir_ / "b" + "\nshard=0/1\nstore=" + dir_ / "b" +
                           "/run.sqlite\ncache=" + dir_ / "b" + "/responses.sqlite\nepisodes=20\n";
  EXPECT_EQ(r.out.substr(0, head.size()), head) << r.out;
  EXPECT_NE(r.out.find("\nforecast: prior run " + dir_ / "a"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("a resumed run still costs"), std::string::npos) << r.out;
  auto j = testing::RunAgnav("--json run '" + config + "' --plan --like '" + dir_ / "a" + "'");
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const Json summary = Json::parse(j.out);
  EXPECT_EQ(summary["shard_episodes"], 20);
  EXPECT_GT(summary["forecast"]["requests"]["mid"].get<double>(), 0);
  EXPECT_EQ(summary["forecast"]["episodes_to_go"], 20);
  auto bad = testing::RunAgnav("run '" + config + "' --plan --like '" + dir_ / "nothing" + "'");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find(dir_ / "nothing"), std::string::npos) << bad.err;
  auto alone = testing::RunAgnav("run '" + config + "' --like '" + dir_ / "a" + "'");
  EXPECT_NE(alone.exit_code, 0);
  EXPECT_NE(alone.err.find("go with --plan"), std::string::npos) << alone.err;
}

}  // namespace
}  // namespace agnav::jobs
