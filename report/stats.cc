#include "report/stats.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "report/power.h"

namespace agnav::report {

uint64_t UniformIndex(std::mt19937_64& rng, uint64_t n) {
  uint64_t x = rng();
  __uint128_t m = static_cast<__uint128_t>(x) * n;
  uint64_t low = static_cast<uint64_t>(m);
  if (low < n) {
    const uint64_t threshold = (0 - n) % n;
    while (low < threshold) {
      x = rng();
      m = static_cast<__uint128_t>(x) * n;
      low = static_cast<uint64_t>(m);
    }
  }
  return static_cast<uint64_t>(m >> 64);
}

double SortedQuantile(const std::vector<double>& x, double p) {
  if (x.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double h = (x.size() - 1) * p;
  const size_t lo = static_cast<size_t>(std::floor(h));
  if (lo + 1 >= x.size()) return x.back();
  return x[lo] + (h - lo) * (x[lo + 1] - x[lo]);
}

namespace {

double Mean(const std::vector<double>& x) {
  if (x.empty()) return kNaN;
  double s = 0;
  for (double v : x) s += v;
  return s / x.size();
}

// The sample standard deviation (n - 1); NaN for fewer than 2 values or a NaN.
double SampleSd(const std::vector<double>& x) {
  if (x.size() < 2) return kNaN;
  const double mean = Mean(x);
  double ss = 0;
  for (double v : x) ss += (v - mean) * (v - mean);
  return std::sqrt(ss / double(x.size() - 1));
}

double Value(const Json& metrics, const std::string& name) {
  const Json& v = metrics.is_object() ? metrics.value(name, Json(nullptr)) : Json(nullptr);
  return v.is_number() ? v.get<double>() : kNaN;
}

}  // namespace

const std::vector<std::string>& IntervalMetrics() {
  static const std::vector<std::string> names = {
      "success", "oracle_success", "spl", "ndtw", "sdtw", "distance_to_goal", "path_length"};
  return names;
}

bool IsBinaryMetric(const std::string& name) {
  return name == "success" || name == "oracle_success";
}

Status BootstrapOptions::Validate() const {
  if (resamples < 100 || resamples > 1000000) {
    return Status::InvalidArgument("bootstrap resamples must be in [100, 1000000], not " +
                                   std::to_string(resamples));
  }
  if (!(level > 0 && level < 1))
    return Status::InvalidArgument("the interval level must be in (0, 1)");
  return Status::Ok();
}

Json Interval::ToJson() const {
  if (std::isnan(lo) || std::isnan(hi)) return Json(nullptr);
  return Json::array({lo, hi});
}

std::vector<Interval> BootstrapMeanIntervals(const std::vector<std::vector<double>>& columns,
                                             const BootstrapOptions& o) {
  std::vector<Interval> out(columns.size(), Interval{kNaN, kNaN});
  if (columns.empty()) return out;
  const size_t n = columns[0].size();
  std::vector<bool> usable(columns.size());
  bool any = false;
  for (size_t c = 0; c < columns.size(); ++c) {
    usable[c] =
        n > 0 && columns[c].size() == n &&
        std::none_of(columns[c].begin(), columns[c].end(), [](double v) { return std::isnan(v); });
    any = any || usable[c];
  }
  if (!any) return out;
  std::mt19937_64 rng(o.seed);
  std::vector<std::vector<double>> means(columns.size());
  for (auto& m : means) m.reserve(o.resamples);
  std::vector<uint32_t> pick(n);
  for (int r = 0; r < o.resamples; ++r) {
    for (size_t i = 0; i < n; ++i) pick[i] = static_cast<uint32_t>(UniformIndex(rng, n));
    for (size_t c = 0; c < columns.size(); ++c) {
      if (!usable[c]) continue;
      const double* v = columns[c].data();
      double s = 0;
      for (uint32_t i : pick) s += v[i];
      means[c].push_back(s / n);
    }
  }
  const double tail = (1 - o.level) / 2;
  for (size_t c = 0; c < columns.size(); ++c) {
    if (!usable[c]) continue;
    std::sort(means[c].begin(), means[c].end());
    out[c] = {SortedQuantile(means[c], tail), SortedQuantile(means[c], 1 - tail)};
  }
  return out;
}

double McNemarExactP(int64_t b, int64_t c) {
  const int64_t n = b + c;
  if (n <= 0) return 1;
  const int64_t k_max = std::min(b, c);
  // P(X <= k_max), X ~ Binomial(n, 1/2), summed in log space.
  const double log_half_n = n * std::log(0.5);
  double p = 0;
  for (int64_t k = 0; k <= k_max; ++k) {
    p += std::exp(std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0) +
                  log_half_n);
  }
  return std::min(1.0, 2 * p);
}

double PairedPermutationP(const std::vector<double>& diff, const BootstrapOptions& o) {
  if (diff.empty()) return kNaN;
  double observed = 0, scale = 0;
  for (double d : diff) {
    if (std::isnan(d)) return kNaN;
    observed += d;
    scale += std::abs(d);
  }
  if (scale == 0) return 1;
  observed = std::abs(observed);
  // Ties within rounding count as "as extreme".
  const double tolerance = 1e-12 * scale;
  std::mt19937_64 rng(o.seed);
  int64_t extreme = 0;
  for (int r = 0; r < o.resamples; ++r) {
    double s = 0;
    uint64_t bits = 0;
    for (size_t i = 0; i < diff.size(); ++i) {
      if (i % 64 == 0) bits = rng();
      s += (bits & 1) ? diff[i] : -diff[i];
      bits >>= 1;
    }
    if (std::abs(s) >= observed - tolerance) ++extreme;
  }
  return (1.0 + extreme) / (1.0 + o.resamples);
}

Json PairedMetric::ToJson() const {
  auto num = [](double v) { return std::isnan(v) ? Json(nullptr) : Json(v); };
  return Json{{"a", num(a)},
              {"b", num(b)},
              {"diff", num(diff)},
              {"ci95", ci95.ToJson()},
              {"p_value", num(p_value)},
              {"test", test},
              {"min_detectable", num(min_detectable)}};
}

Result<EpisodeMetricsById> EpisodeMetricsOf(const Json& episodes, const std::string& origin) {
  if (!episodes.is_object()) return Status::InvalidArgument(origin + ": no per-episode metrics");
  EpisodeMetricsById out;
  for (const auto& [key, metrics] : episodes.items()) {
    char* end = nullptr;
    const long long id = std::strtoll(key.c_str(), &end, 10);
    if (key.empty() || *end != '\0') {
      return Status::InvalidArgument(origin + ": episode id '" + key + "' is not an integer");
    }
    out[id] = metrics;
  }
  return out;
}

Json Comparison::ToJson() const {
  Json m = Json::object();
  for (const auto& [name, pm] : metrics) m[name] = pm.ToJson();
  return Json{
      {"common_episodes", common.size()}, {"only_a", only_a}, {"only_b", only_b}, {"metrics", m}};
}

Result<Comparison> ComparePaired(const EpisodeMetricsById& a, const EpisodeMetricsById& b,
                                 const BootstrapOptions& o) {
  RETURN_IF_ERROR(o.Validate());
  Comparison out;
  for (const auto& [id, _] : a) (b.count(id) ? out.common : out.only_a).push_back(id);
  for (const auto& [id, _] : b) {
    if (!a.count(id)) out.only_b.push_back(id);
  }
  if (out.common.empty()) {
    return Status::InvalidArgument("the two runs share no done episode: nothing to compare");
  }
  const std::vector<std::string>& names = IntervalMetrics();
  std::vector<std::vector<double>> diffs(names.size());
  for (size_t m = 0; m < names.size(); ++m) {
    PairedMetric& pm = out.metrics[names[m]];
    std::vector<double> va, vb;
    int64_t only_a_ok = 0, only_b_ok = 0;
    for (int64_t id : out.common) {
      const double x = Value(a.at(id), names[m]), y = Value(b.at(id), names[m]);
      va.push_back(x);
      vb.push_back(y);
      diffs[m].push_back(y - x);
      only_a_ok += x > 0.5 && y <= 0.5;
      only_b_ok += y > 0.5 && x <= 0.5;
    }
    pm.a = Mean(va);
    pm.b = Mean(vb);
    pm.diff = Mean(diffs[m]);
    const int64_t n = static_cast<int64_t>(out.common.size());
    if (IsBinaryMetric(names[m])) {
      pm.test = "mcnemar_exact";
      pm.p_value = std::isnan(pm.diff) ? kNaN : McNemarExactP(only_a_ok, only_b_ok);
      pm.min_detectable =
          std::isnan(pm.diff)
              ? kNaN
              : McNemarMinDetectable(n, double(only_a_ok + only_b_ok) / n, PowerOptions{});
    } else {
      pm.test = "paired_permutation";
      pm.p_value = PairedPermutationP(diffs[m], o);
      pm.min_detectable = PairedMinDetectable(n, SampleSd(diffs[m]), PowerOptions{});
    }
  }
  const std::vector<Interval> ci = BootstrapMeanIntervals(diffs, o);
  for (size_t m = 0; m < names.size(); ++m) out.metrics[names[m]].ci95 = ci[m];
  return out;
}

std::string RenderComparison(const Comparison& c, const std::string& name_a,
                             const std::string& name_b) {
  auto num = [](double v, const char* fmt) {
    if (std::isnan(v)) return std::string("n/a");
    char buf[64];
    std::snprintf(buf, sizeof(buf), fmt, v);
    return std::string(buf);
  };
  std::string out = "a = " + name_a + "\nb = " + name_b + "\n" + std::to_string(c.common.size()) +
                    " common episodes";
  if (!c.only_a.empty() || !c.only_b.empty()) {
    out += " (" + std::to_string(c.only_a.size()) + " only in a, " +
           std::to_string(c.only_b.size()) + " only in b, left out)";
  }
  out += "\n\n";
  char line[256];
  std::snprintf(line, sizeof(line), "%-17s %9s %9s %9s  %-21s %9s  %-18s %s\n", "metric", "a", "b",
                "b - a", "95% CI of b - a", "p", "test", "detectable (80%)");
  out += line;
  for (const std::string& name : IntervalMetrics()) {
    const PairedMetric& m = c.metrics.at(name);
    const std::string ci = std::isnan(m.ci95.lo)
                               ? "n/a"
                               : "[" + num(m.ci95.lo, "%.3f") + ", " + num(m.ci95.hi, "%.3f") + "]";
    std::snprintf(line, sizeof(line), "%-17s %9s %9s %9s  %-21s %9s  %-18s %s\n", name.c_str(),
                  num(m.a, "%.3f").c_str(), num(m.b, "%.3f").c_str(), num(m.diff, "%+.3f").c_str(),
                  ci.c_str(), num(m.p_value, "%.3g").c_str(), m.test.c_str(),
                  num(m.min_detectable, "%.3f").c_str());
    out += line;
  }
  out += "\n";
  for (const std::string& name : IntervalMetrics()) {
    const PairedMetric& m = c.metrics.at(name);
    if (std::isnan(m.p_value)) {
      out += name + ": not defined (a value is missing)\n";
    } else {
      out += name + ": " + (m.p_value < 0.05 ? "significant" : "not significant") +
             " at 0.05 (p = " + num(m.p_value, "%.3g") + ", " + m.test + ")";
      if (m.p_value >= 0.05) {
        out += std::isnan(m.min_detectable)
                   ? "; these episodes could detect no difference with 80% power"
                   : "; these episodes detect only a difference of " +
                         num(m.min_detectable, "%.3f") + " or more with 80% power";
      }
      out += "\n";
    }
  }
  return out;
}

Json AggregateIntervals(const EpisodeMetricsById& episodes, const BootstrapOptions& o) {
  const std::vector<std::string>& names = IntervalMetrics();
  std::vector<std::vector<double>> columns(names.size());
  for (const auto& [id, metrics] : episodes) {
    for (size_t m = 0; m < names.size(); ++m) columns[m].push_back(Value(metrics, names[m]));
  }
  const std::vector<Interval> ci = BootstrapMeanIntervals(columns, o);
  Json out = Json::object();
  for (size_t m = 0; m < names.size(); ++m) out[names[m]] = ci[m].ToJson();
  return out;
}

}  // namespace agnav::report
