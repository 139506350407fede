// Intervals and paired tests for the means of per-episode metrics: the
// 95% percentile-bootstrap interval of a run's mean, and the paired
// comparison of two runs on the episodes they share (a paired bootstrap
// interval of the difference, the exact McNemar test for the binary
// metrics, a paired sign-flip permutation test for the continuous ones).
//
// Reproducible by construction: resampling draws from std::mt19937_64
// (whose sequence the C++ standard fixes) through agnav's own unbiased
// range reduction, never through std::uniform_int_distribution (whose
// algorithm differs between standard libraries). The same seed, the same
// episodes and the same resample count give the same bits on every machine.
// Quantiles interpolate linearly between order statistics (numpy's default,
// "type 7").
//
// Thread safety: pure functions.
#pragma once

#include <cstdint>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"

namespace agnav::report {

// What an empty or undefined statistic is (a mean of no episodes).
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The metrics that get intervals (habitat-lab names, as EpisodeMetrics::ToJson).
const std::vector<std::string>& IntervalMetrics();
// An unbiased index in [0, n) from `rng` (Lemire's multiply-and-reject),
// the same on every standard library. REQUIRES: n > 0.
uint64_t UniformIndex(std::mt19937_64& rng, uint64_t n);
// The p-th quantile of sorted `x`, linear between order statistics (type
// 7); NaN when `x` is empty.
double SortedQuantile(const std::vector<double>& x, double p);

// Whether a metric is 0/1 per episode (success, oracle_success): McNemar.
bool IsBinaryMetric(const std::string& name);

struct BootstrapOptions {
  static constexpr uint64_t kDefaultSeed = 20241105;  // documented in the README
  int resamples = 10000;                              // [100, 1000000]
  uint64_t seed = kDefaultSeed;
  double level = 0.95;
  Status Validate() const;
};

struct Interval {
  double lo, hi;        // NaN when not defined (no episodes, or a NaN value)
  Json ToJson() const;  // [lo, hi], or null
};

// The percentile-bootstrap interval of the mean of each column. Every
// column must have the same length n (one value per episode); all columns
// share the resampled episode indices. A column holding a NaN, or n = 0,
// gets a NaN interval.
std::vector<Interval> BootstrapMeanIntervals(const std::vector<std::vector<double>>& columns,
                                             const BootstrapOptions& options);

// Two-sided exact McNemar p-value for `b` pairs where only the first run
// succeeded and `c` where only the second did: 2 * P(X <= min(b, c)) for X ~
// Binomial(b + c, 1/2), capped at 1 (1 when there is no discordant pair).
double McNemarExactP(int64_t b, int64_t c);

// Two-sided paired sign-flip permutation p-value of the mean of `diff`
// (b - a per episode): (1 + #{|mean of randomly signed diffs| >= |mean|}) /
// (1 + resamples). 1 when every difference is 0; NaN on a NaN difference.
double PairedPermutationP(const std::vector<double>& diff, const BootstrapOptions& options);

// The paired comparison of metric values of the same episodes in run a and b.
struct PairedMetric {
  double a = 0, b = 0, diff = 0;  // means; diff = b - a
  Interval ci95{0, 0};            // paired bootstrap interval of diff
  double p_value = 1;
  std::string test;  // "mcnemar_exact" | "paired_permutation"
  // The smallest |diff| these episodes detect with 80% power at 0.05
  // (power.h): for SR/OSR the exact McNemar test's at the discordance seen,
  // else the paired normal approximation's at the differences' spread. NaN
  // when not defined (no discordant pair, a missing value, too few episodes).
  double min_detectable = 0;
  Json ToJson() const;
};

// Per-episode metrics of a run: episode id -> {metric: value} (null = NaN).
using EpisodeMetricsById = std::map<int64_t, Json>;
// From a RescoredRun's `episodes` (string ids -> metrics).
Result<EpisodeMetricsById> EpisodeMetricsOf(const Json& episodes, const std::string& origin);

struct Comparison {
  std::vector<int64_t> common, only_a, only_b;
  std::map<std::string, PairedMetric> metrics;  // IntervalMetrics()
  // {common_episodes, only_a, only_b, metrics: {name: PairedMetric}, bootstrap}
  Json ToJson() const;
};

// Compares the runs on their common episodes; InvalidArgument when they
// share none.
Result<Comparison> ComparePaired(const EpisodeMetricsById& a, const EpisodeMetricsById& b,
                                 const BootstrapOptions& options);

// A short text table of the comparison (a, b, diff, interval, p, test),
// then one line per metric saying whether the difference is significant
// at 0.05.
std::string RenderComparison(const Comparison& c, const std::string& name_a,
                             const std::string& name_b);

// {metric: [lo, hi] | null} over the episodes' IntervalMetrics().
Json AggregateIntervals(const EpisodeMetricsById& episodes, const BootstrapOptions& options);

}  // namespace agnav::report
