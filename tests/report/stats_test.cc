// Intervals and paired tests against closed forms and against independent
// implementations (a different generator and sampler) within Monte-Carlo
// noise.
#include "report/stats.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/test_util.h"

namespace agnav::report {
namespace {

using testing::IndependentBootstrap;

TEST(StatsTest, McNemarExactPIsTheTwoSidedBinomialTail) {
  // b = 1, c = 9: 2 * (C(10,0) + C(10,1)) / 2^10.
  EXPECT_NEAR(McNemarExactP(1, 9), 2.0 * 11 / 1024, 1e-12);
  EXPECT_NEAR(McNemarExactP(9, 1), 2.0 * 11 / 1024, 1e-12);
  EXPECT_NEAR(McNemarExactP(0, 10), 2.0 / 1024, 1e-12);
  EXPECT_EQ(McNemarExactP(0, 0), 1.0);
  EXPECT_EQ(McNemarExactP(5, 5), 1.0);  // capped
  // b = 7, c = 18, n = 25: the tail summed with exact integer binomials.
  double tail = 0, binom = 1;  // C(25, 0)
  for (int k = 0; k <= 7; ++k) {
    tail += binom;
    binom = binom * (25 - k) / (k + 1);
  }
  EXPECT_NEAR(McNemarExactP(7, 18), 2 * tail / std::pow(2.0, 25), 1e-12);
  EXPECT_NEAR(McNemarExactP(7, 18), 0.043285, 1e-6);
  // Large n stays finite and in (0, 1].
  const double big = McNemarExactP(4000, 4200);
  EXPECT_GT(big, 0);
  EXPECT_LT(big, 0.05);
}

TEST(StatsTest, BootstrapIntervalOfASuccessRate) {
  std::vector<double> sr(100, 0.0);
  std::fill(sr.begin(), sr.begin() + 55, 1.0);
  BootstrapOptions o;
  const auto ci = BootstrapMeanIntervals({sr}, o);
  ASSERT_EQ(ci.size(), 1u);
  const auto [lo, hi] = IndependentBootstrap(sr, 20000, 7);
  EXPECT_NEAR(ci[0].lo, lo, 0.011);
  EXPECT_NEAR(ci[0].hi, hi, 0.011);
  // About +-10 points, as the normal approximation says (1.96 * 0.0497).
  EXPECT_NEAR(ci[0].lo, 0.45, 0.015);
  EXPECT_NEAR(ci[0].hi, 0.65, 0.015);
  // Reproducible bit for bit; another seed moves it only by noise.
  const auto again = BootstrapMeanIntervals({sr}, o);
  EXPECT_EQ(again[0].lo, ci[0].lo);
  EXPECT_EQ(again[0].hi, ci[0].hi);
  o.seed = 99;
  const auto other = BootstrapMeanIntervals({sr}, o);
  EXPECT_NEAR(other[0].lo, ci[0].lo, 0.015);
}

TEST(StatsTest, BootstrapEdgeCases) {
  BootstrapOptions o;
  o.resamples = 500;
  const double nan = std::nan("");
  const auto ci = BootstrapMeanIntervals({{2, 2, 2}, {1, nan, 3}, {}}, o);
  EXPECT_EQ(ci[0].lo, 2);
  EXPECT_EQ(ci[0].hi, 2);
  EXPECT_TRUE(std::isnan(ci[1].lo));  // a NaN episode: no interval, as the mean is NaN
  EXPECT_TRUE(ci[1].ToJson().is_null());
  EXPECT_TRUE(std::isnan(ci[2].lo));
  EXPECT_EQ(ci[0].ToJson(), Json::array({2.0, 2.0}));
  o.resamples = 10;
  EXPECT_FALSE(o.Validate().ok());
}

TEST(StatsTest, PairedPermutationPOfAllPositiveDifferences) {
  BootstrapOptions o;
  o.resamples = 200000;
  // 10 differences all +1: exactly 2 of 2^10 sign patterns are as extreme.
  const double p = PairedPermutationP(std::vector<double>(10, 1.0), o);
  EXPECT_NEAR(p, 2.0 / 1024, 0.0005);
  EXPECT_EQ(PairedPermutationP(std::vector<double>(10, 0.0), o), 1.0);
  // Symmetric differences: nowhere near significant.
  EXPECT_GT(PairedPermutationP({1, -1, 2, -2, 0.5, -0.5}, o), 0.9);
}

TEST(StatsTest, ComparePairedOnCommonEpisodes) {
  EpisodeMetricsById a, b;
  // 30 common episodes: a succeeds on 0..14, b on 5..24; 31 only in a, 40 only in b.
  for (int64_t id = 0; id < 30; ++id) {
    const double sa = id < 15 ? 1 : 0, sb = id >= 5 && id < 25 ? 1 : 0;
    a[id] = {{"success", sa}, {"oracle_success", sa}, {"spl", 0.5 * sa}, {"ndtw", 0.4},
             {"sdtw", 0.4 * sa}, {"distance_to_goal", 3.0}, {"path_length", 8.0}};
    b[id] = {{"success", sb}, {"oracle_success", sb}, {"spl", 0.6 * sb}, {"ndtw", 0.4},
             {"sdtw", 0.4 * sb}, {"distance_to_goal", 3.0}, {"path_length", nullptr}};
  }
  a[31] = {{"success", 1}};
  b[40] = {{"success", 1}};
  BootstrapOptions o;
  auto c = ComparePaired(a, b, o);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->common.size(), 30u);
  EXPECT_EQ(c->only_a, std::vector<int64_t>{31});
  EXPECT_EQ(c->only_b, std::vector<int64_t>{40});
  const PairedMetric& sr = c->metrics.at("success");
  EXPECT_NEAR(sr.a, 0.5, 1e-12);
  EXPECT_NEAR(sr.b, 20.0 / 30, 1e-12);
  EXPECT_NEAR(sr.diff, 5.0 / 30, 1e-12);
  EXPECT_EQ(sr.test, "mcnemar_exact");
  EXPECT_NEAR(sr.p_value, McNemarExactP(5, 10), 1e-12);  // 0..4 only a, 15..24 only b
  EXPECT_LT(sr.ci95.lo, sr.diff);
  EXPECT_GT(sr.ci95.hi, sr.diff);
  const PairedMetric& ndtw = c->metrics.at("ndtw");
  EXPECT_EQ(ndtw.test, "paired_permutation");
  EXPECT_EQ(ndtw.p_value, 1.0);  // no difference at all
  EXPECT_EQ(ndtw.ci95.lo, 0);
  EXPECT_TRUE(std::isnan(c->metrics.at("path_length").b));  // b never measured it
  const Json j = c->ToJson();
  EXPECT_EQ(j["common_episodes"], 30);
  EXPECT_TRUE(j["metrics"]["path_length"]["ci95"].is_null());
  EXPECT_NE(RenderComparison(*c, "A", "B").find("success: not significant at 0.05"),
            std::string::npos);
  EpisodeMetricsById none;
  none[99] = {{"success", 1}};
  auto disjoint = ComparePaired(a, none, o);
  EXPECT_FALSE(disjoint.ok());
  EXPECT_NE(disjoint.status().message().find("share no"), std::string::npos);
}

}  // namespace
}  // namespace agnav::report
