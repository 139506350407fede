#include "report/power.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "report/stats.h"

namespace agnav::report {
namespace {

// Binomial terms further than this many standard deviations from the mean
// are below e^-800 of it: nothing a double holds.
constexpr double kTailSigmas = 40;

// log(i!) for i in [0, n], as McNemarExactP takes it (lgamma), so the
// critical values below agree with its p-values.
std::vector<double> LogFactorials(int64_t n) {
  std::vector<double> lf(n + 1);
  for (int64_t i = 0; i <= n; ++i) lf[i] = std::lgamma(i + 1.0);
  return lf;
}

// The largest m with 2 P(X <= m) < alpha, X ~ Binomial(d, 1/2): McNemarExactP
// rejects d discordant pairs exactly where the smaller count is <= m; -1
// where no count is rejected.
int64_t CriticalCount(int64_t d, double alpha, const std::vector<double>& lf) {
  const double log_half_d = d * std::log(0.5);
  const int64_t first =
      std::max<int64_t>(0, static_cast<int64_t>(d / 2.0 - kTailSigmas * std::sqrt(d / 4.0)));
  double p = 0;
  int64_t m = -1;
  for (int64_t k = first; 2 * k <= d; ++k) {
    p += std::exp(lf[d] - lf[k] - lf[d - k] + log_half_d);
    if (2 * p >= alpha) break;
    m = k;
  }
  return m;
}

// P(lo <= X <= hi), X ~ Binomial(d, pi), over the terms a double holds.
double BinomialMass(int64_t d, double pi, int64_t lo, int64_t hi, const std::vector<double>& lf) {
  if (pi <= 0) return lo <= 0 && 0 <= hi ? 1 : 0;
  if (pi >= 1) return lo <= d && d <= hi ? 1 : 0;
  const double mean = d * pi, spread = kTailSigmas * std::sqrt(d * pi * (1 - pi)) + 1;
  lo = std::max<int64_t>({lo, 0, static_cast<int64_t>(mean - spread)});
  hi = std::min<int64_t>({hi, d, static_cast<int64_t>(mean + spread) + 1});
  const double log_pi = std::log(pi), log_rest = std::log1p(-pi);
  double p = 0;
  for (int64_t c = lo; c <= hi; ++c)
    p += std::exp(lf[d] - lf[c] - lf[d - c] + c * log_pi + (d - c) * log_rest);
  return p;
}

bool ValidOptions(const PowerOptions& o) {
  return o.alpha > 0 && o.alpha < 0.5 && o.power > 0 && o.power < 1;
}

}  // namespace

double McNemarPower(int64_t n, double q, double delta, double alpha) {
  if (n < 0 || n > kMaxPowerEpisodes || !(q >= 0 && q <= 1) || !(std::abs(delta) <= q) ||
      !(alpha > 0 && alpha < 1)) {
    return kNaN;
  }
  if (n == 0 || q == 0) return 0;
  const std::vector<double> lf = LogFactorials(n);
  const double pi = (q + std::abs(delta)) / (2 * q);  // P(the better run only | discordant)
  const double mean = n * q, spread = kTailSigmas * std::sqrt(n * q * (1 - q)) + 1;
  const int64_t d_lo = std::max<int64_t>(0, static_cast<int64_t>(mean - spread));
  const int64_t d_hi = std::min<int64_t>(n, static_cast<int64_t>(mean + spread) + 1);
  double power = 0;
  for (int64_t d = d_lo; d <= d_hi; ++d) {
    const double weight = BinomialMass(n, q, d, d, lf);
    const int64_t m = CriticalCount(d, alpha, lf);
    if (weight == 0 || m < 0) continue;
    power += weight * (BinomialMass(d, pi, 0, m, lf) + BinomialMass(d, pi, d - m, d, lf));
  }
  return std::min(power, 1.0);
}

double McNemarMinDetectable(int64_t n, double q, const PowerOptions& o) {
  if (!ValidOptions(o) || !(q > 0 && q <= 1)) return kNaN;
  if (!(McNemarPower(n, q, q, o.alpha) >= o.power)) return kNaN;
  double lo = 0, hi = q;  // power(lo) < target <= power(hi)
  while (hi - lo > 1e-7) {
    const double mid = (lo + hi) / 2;
    (McNemarPower(n, q, mid, o.alpha) >= o.power ? hi : lo) = mid;
  }
  return hi;
}

int64_t McNemarEpisodesNeeded(double delta, double q, const PowerOptions& o) {
  if (!ValidOptions(o) || !(delta > 0 && delta <= q && q <= 1)) return -1;
  auto enough = [&](int64_t n) { return McNemarPower(n, q, delta, o.alpha) >= o.power; };
  int64_t hi = 2;
  while (!enough(hi)) {
    if (hi >= kMaxPowerEpisodes) return -1;
    hi = std::min(2 * hi, kMaxPowerEpisodes);
  }
  int64_t lo = hi / 2;  // not enough (or 1)
  while (hi - lo > 1) {
    const int64_t mid = lo + (hi - lo) / 2;
    (enough(mid) ? hi : lo) = mid;
  }
  return hi;
}

int64_t McNemarMaxDiscordant(int64_t k, double alpha) {
  if (k < 1 || !(alpha > 0 && alpha < 1)) return -1;
  int64_t last = -1;
  for (int64_t d = k; d <= kMaxPowerEpisodes; d += 2) {
    if (McNemarExactP((d - k) / 2, (d + k) / 2) >= alpha) break;
    last = d;
  }
  return last;
}

double PairedMinDetectable(int64_t n, double sd, const PowerOptions& o) {
  if (n < 2 || !ValidOptions(o) || !(sd >= 0)) return kNaN;
  return (NormalQuantile(1 - o.alpha / 2) + NormalQuantile(o.power)) * sd / std::sqrt(double(n));
}

double NormalQuantile(double p) {
  if (!(p > 0 && p < 1)) return kNaN;
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                                 -2.759285104469687e+02, 1.383577518672690e+02,
                                 -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                                 -1.556989798598866e+02, 6.680131188771972e+01,
                                 -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                                 -2.400758277161838e+00, -2.549732539343734e+00,
                                 4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01,
                                 2.445134137142996e+00, 3.754408661907416e+00};
  auto tail = [&](double pt) {  // the lower tail, pt < 0.02425
    const double t = std::sqrt(-2 * std::log(pt));
    return (((((c[0] * t + c[1]) * t + c[2]) * t + c[3]) * t + c[4]) * t + c[5]) /
           ((((d[0] * t + d[1]) * t + d[2]) * t + d[3]) * t + 1);
  };
  double x;
  if (p < 0.02425) {
    x = tail(p);
  } else if (p > 1 - 0.02425) {
    x = -tail(1 - p);
  } else {
    const double t = p - 0.5, r = t * t;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * t /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  }
  // One Halley step on Phi(x) = p.
  const double e = 0.5 * std::erfc(-x / std::sqrt(2.0)) - p;
  const double u = e * std::sqrt(2 * M_PI) * std::exp(x * x / 2);
  return x - u / (1 + x * u / 2);
}

}  // namespace agnav::report
