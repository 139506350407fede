// Statistical power of paired comparisons: what a set of episodes can tell
// apart, before a run is paid for and beside every paired test after it.
//
// Success rate: the two-sided exact McNemar test (stats.h McNemarExactP) on
// n paired episodes. A pair is discordant (one run succeeds, the other
// fails) with probability q, and the SR difference b - a is delta, so a pair
// is "b only" with probability (q + delta) / 2 and "a only" with (q -
// delta) / 2. The number of discordant pairs D is Binomial(n, q); given D =
// d, the "b only" count is Binomial(d, (q + delta) / (2q)), and the test
// rejects where McNemarExactP < alpha. Power sums both exactly (no normal
// approximation): the exact test's power zig-zags with n and d, which an
// approximation hides.
//
// Continuous metrics (SPL, nDTW, ...): the paired test's normal
// approximation, (z_{1-alpha/2} + z_power) sd / sqrt(n), sd that of the
// per-episode differences.
//
// Thread safety: pure functions.
#pragma once

#include <cstdint>

namespace agnav::report {

struct PowerOptions {
  double alpha = 0.05;  // two-sided level, in (0, 0.5)
  double power = 0.80;  // in (0, 1)
};

// The largest n the exact computations take (a cost cap: the work grows
// with n^1.5); beyond it the functions return NaN or -1.
inline constexpr int64_t kMaxPowerEpisodes = 200000;

// The power of the exact McNemar test at level `alpha` on n paired episodes
// with discordance q and SR difference delta (|delta| <= q <= 1). NaN for
// arguments out of range.
double McNemarPower(int64_t n, double q, double delta, double alpha);

// The smallest SR difference (> 0) that n episodes with discordance q
// detect with the options' power, to 1e-6; NaN when even delta = q (every
// discordant pair going one way) falls short, or q = 0.
double McNemarMinDetectable(int64_t n, double q, const PowerOptions& o);

// The fewest episodes that detect an SR difference delta at discordance q
// with the options' power (the smallest n at or above which power first
// reaches it, found by bisection); -1 when more than kMaxPowerEpisodes.
int64_t McNemarEpisodesNeeded(double delta, double q, const PowerOptions& o);

// The largest number of discordant pairs d for which an SR difference of k
// pairs (d = b + c, k = c - b >= 1, same parity) is still significant at
// alpha; -1 when none is. (On 100 episodes an 11-point gain: 25, from 18
// against 7, p 0.043; 19 against 8 gives p 0.052.)
int64_t McNemarMaxDiscordant(int64_t k, double alpha);

// The smallest mean paired difference a normal-approximation paired test
// detects: (z_{1-alpha/2} + z_power) sd / sqrt(n). NaN when n < 2.
double PairedMinDetectable(int64_t n, double sd, const PowerOptions& o);

// The standard normal quantile (Acklam's rational approximation refined by
// one Halley step: about 1e-15 relative). NaN outside (0, 1).
double NormalQuantile(double p);

}  // namespace agnav::report
