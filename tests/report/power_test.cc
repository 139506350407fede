#include "report/power.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <utility>

#include "report/stats.h"

namespace agnav::report {
namespace {

// The figures, from the exact binomial: on 100 episodes an 11-point
// SR gain is significant only with at most 25 discordant pairs.
TEST(PowerTest, AnElevenPointGainIsSignificantOnlyWithAtMostTwentyFiveDiscordantPairs) {
  EXPECT_NEAR(McNemarExactP(7, 18), 0.043, 0.0005);
  EXPECT_NEAR(McNemarExactP(8, 19), 0.052, 0.0005);
  EXPECT_EQ(McNemarMaxDiscordant(11, 0.05), 25);
  // 2 * 0.5^k < 0.05 from k = 6 on: one discordant pair each way is never enough.
  EXPECT_EQ(McNemarMaxDiscordant(5, 0.05), -1);
  EXPECT_EQ(McNemarMaxDiscordant(6, 0.05), 6);
}

// Power summed by hand on a case small enough to enumerate: n = 6, every
// pair discordant (q = 1), delta = 1/3, so a pair is "b only" with 2/3. With
// 6 discordant pairs the exact test rejects only 0 or 6 of one kind
// (2 * 0.5^6 = 0.031; 2 * 7/64 = 0.22), so power = (2/3)^6 + (1/3)^6.
TEST(PowerTest, PowerOfATinyDesignIsTheHandSum) {
  const double expected = std::pow(2.0 / 3, 6) + std::pow(1.0 / 3, 6);
  EXPECT_NEAR(McNemarPower(6, 1.0, 1.0 / 3, 0.05), expected, 1e-12);
  // No discordance, no power; delta above q is impossible.
  EXPECT_EQ(McNemarPower(100, 0.0, 0.0, 0.05), 0);
  EXPECT_TRUE(std::isnan(McNemarPower(100, 0.2, 0.3, 0.05)));
  EXPECT_TRUE(std::isnan(McNemarPower(-1, 0.2, 0.1, 0.05)));
}

// Exact power against 10,000 simulated paired runs of 100 episodes, each
// tested with McNemarExactP: within 3.5 binomial standard errors.
TEST(PowerTest, ExactPowerMatchesTenThousandSimulatedPairedRuns) {
  std::mt19937_64 rng(20261224);
  auto uniform = [&] { return (rng() >> 11) * 0x1.0p-53; };
  for (const auto& [q, delta] : {std::pair{0.25, 0.11}, {0.30, 0.08}, {0.15, 0.10}}) {
    const int kRuns = 10000, kEpisodes = 100;
    int rejected = 0;
    for (int r = 0; r < kRuns; ++r) {
      int64_t a_only = 0, b_only = 0;
      for (int e = 0; e < kEpisodes; ++e) {
        const double x = uniform();
        if (x < (q - delta) / 2) {
          ++a_only;
        } else if (x < q) {
          ++b_only;
        }
      }
      rejected += McNemarExactP(a_only, b_only) < 0.05;
    }
    const double simulated = double(rejected) / kRuns;
    const double exact = McNemarPower(kEpisodes, q, delta, 0.05);
    const double se = std::sqrt(exact * (1 - exact) / kRuns);
    EXPECT_NEAR(simulated, exact, 3.5 * se + 1e-9) << "q " << q << " delta " << delta;
  }
}

TEST(PowerTest, TheMinimumDetectableDifferenceHasThePowerAskedAndNoLess) {
  const PowerOptions o;  // 0.05, 80%
  const double mdd = McNemarMinDetectable(100, 0.25, o);
  ASSERT_FALSE(std::isnan(mdd));
  EXPECT_GE(McNemarPower(100, 0.25, mdd, 0.05), 0.80);
  EXPECT_LT(McNemarPower(100, 0.25, mdd - 1e-4, 0.05), 0.80);
  // 100 episodes at a quarter discordant cannot see much under 12 points
  // (the 11-point case above is significant only at 25 or fewer pairs).
  EXPECT_GT(mdd, 0.11);
  EXPECT_LT(mdd, 0.20);
  // More episodes see less; q = 0 or an impossible power gives NaN.
  EXPECT_LT(McNemarMinDetectable(1839, 0.25, o), mdd / 3);
  EXPECT_TRUE(std::isnan(McNemarMinDetectable(100, 0.0, o)));
  EXPECT_TRUE(std::isnan(McNemarMinDetectable(3, 0.25, o)));
}

TEST(PowerTest, EpisodesNeededIsTheFirstCountWithThePower) {
  const PowerOptions o;
  const int64_t n = McNemarEpisodesNeeded(0.05, 0.25, o);
  ASSERT_GT(n, 0);
  EXPECT_GE(McNemarPower(n, 0.25, 0.05, 0.05), 0.80);
  EXPECT_LT(McNemarPower(n - 1, 0.25, 0.05, 0.05), 0.80);
  // The normal approximation, ((1.96 sqrt(q) + 0.84 sqrt(q - d^2)) / d)^2 = 781, is close.
  EXPECT_NEAR(double(n), 781, 40);
  EXPECT_EQ(McNemarEpisodesNeeded(0.3, 0.25, o), -1);  // delta > q
}

TEST(PowerTest, NormalQuantileAndThePairedApproximation) {
  EXPECT_NEAR(NormalQuantile(0.975), 1.959963984540054, 1e-12);
  EXPECT_NEAR(NormalQuantile(0.8), 0.8416212335729143, 1e-12);
  EXPECT_NEAR(NormalQuantile(0.001), -3.090232306167813, 1e-11);
  EXPECT_TRUE(std::isnan(NormalQuantile(1.0)));
  // (1.96 + 0.84) * 0.3 / sqrt(100).
  EXPECT_NEAR(PairedMinDetectable(100, 0.3, PowerOptions{}), 2.8015852 * 0.03, 1e-6);
  EXPECT_TRUE(std::isnan(PairedMinDetectable(1, 0.3, PowerOptions{})));
}

}  // namespace
}  // namespace agnav::report
