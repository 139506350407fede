// The forecast in words (Forecast::Lines, jobs/forecast.h): one line a
// figure, each total with its P10-P90, none empty.
#include <cmath>
#include <cstdio>

#include "jobs/forecast.h"

namespace agnav::jobs {
namespace {

std::string Format(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, v);
  return buf;
}

// 1234 -> "1234"; 1.23e6 -> "1.23M".
std::string Count(double v) {
  if (v >= 1e9) return Format("%.2fG", v / 1e9);
  if (v >= 1e6) return Format("%.2fM", v / 1e6);
  if (v >= 1e4) return Format("%.1fk", v / 1e3);
  return Format("%.0f", v);
}

std::string Bytes(double v) {
  if (v >= 1e9) return Format("%.2f GB", v / 1e9);
  if (v >= 1e6) return Format("%.1f MB", v / 1e6);
  return Format("%.0f kB", v / 1e3);
}

std::string Duration(double s) {
  if (s >= 2 * 86400) return Format("%.1f days", s / 86400);
  if (s >= 3600) return Format("%.1f h", s / 3600);
  if (s >= 60) return Format("%.0f min", s / 60);
  return Format("%.0f s", s);
}

// "$3.21 [P10 $2.80, P90 $3.70]"
std::string Ranged(const Total& t, std::string (*f)(double)) {
  return f(t.mid) + " [P10 " + f(t.p10) + ", P90 " + f(t.p90) + "]";
}

void PowerLines(const Json& p, std::vector<std::string>* out) {
  if (!p.is_object()) return;
  const std::string q = Format("%.3f", p.value("discordance", 0.0));
  if (p.contains("compare_to")) {
    const Json& mdd = p["min_detectable_sr"];
    const std::string n = std::to_string(p.value("paired_episodes", 0));
    out->push_back("  power: " + n + " episodes paired with --compare-to " +
                   p.value("compare_to", "") + " detect an SR difference of " +
                   (mdd.is_number() ? Format("%.3f", mdd.get<double>()) + " or more"
                                    : std::string("none (too few discordant pairs can occur)")) +
                   " at 80% power, alpha 0.05 (exact McNemar, discordance " + q + ")");
  }
  if (p.contains("detect")) {
    const std::string d = Format("%.3f", p.value("detect", 0.0));
    const Json& n = p["episodes_needed"];
    if (!n.is_number()) {
      out->push_back("  power: an SR difference of " + d + " cannot be detected at discordance " +
                     q +
                     " (it needs a difference at most the discordance, and at most 200000 "
                     "episodes)");
    } else {
      Total cost;
      if (p.contains("cost_online")) {
        cost = {p["cost_online"].value("mid", 0.0), p["cost_online"].value("p10", 0.0),
                p["cost_online"].value("p90", 0.0)};
      }
      out->push_back("  power: an SR difference of " + d + " needs " +
                     std::to_string(n.get<int64_t>()) +
                     " paired episodes at 80% power, alpha "
                     "0.05 (discordance " +
                     q + "): " + Ranged(cost, vlm::FormatUsd) + " online");
    }
  }
  out->push_back("  power: discordance " + p.value("discordance_source", std::string()));
}

}  // namespace

std::vector<std::string> Forecast::Lines() const {
  std::vector<std::string> out;
  const std::string go = std::to_string(episodes_to_go) + " of " + std::to_string(episodes);
  if (!zero_cost_reason.empty()) {
    out.push_back("forecast: zero cost: " + zero_cost_reason);
    out.push_back("  resume: " + resume_note + " (" + go + " episodes to go)");
    PowerLines(power, &out);
    return out;
  }
  out.push_back("forecast: prior " + prior);
  out.push_back("  requests: " + Ranged(requests, Count) + " for " + std::to_string(episodes) +
                " episodes (" + Format("%.1f", episodes ? requests.mid / episodes : 0) +
                " an episode)");
  out.push_back("  input tokens billed: " + Ranged(prompt_tokens, Count) + ", " +
                Count(cached_tokens.mid) + " of them cached prefix; output tokens " +
                Ranged(completion_tokens, Count));
  out.push_back("  cost online: " + Ranged(cost_online, vlm::FormatUsd) + "; in batch mode " +
                Ranged(cost_batch, vlm::FormatUsd));
  out.push_back("  cost an episode: " + vlm::FormatUsd(episode_cost.mid) + " mean, P10 " +
                vlm::FormatUsd(episode_cost.p10) + ", P90 " + vlm::FormatUsd(episode_cost.p90) +
                " in the prior");
  if (cost_online.mid <= 0) out.push_back("  note: policy.price is not set: $0 at its prices");
  out.push_back("  resume: a resumed run still costs " + vlm::FormatUsd(cost_to_go_online.mid) +
                " of " + vlm::FormatUsd(cost_online.mid) + " (" + go + " episodes to go; P10 " +
                vlm::FormatUsd(cost_to_go_online.p10) + ", P90 " +
                vlm::FormatUsd(cost_to_go_online.p90) + ")");
  out.push_back("  resume: " + resume_note);
  out.push_back("  wall time: " + Duration(wall_s) +
                " online for the episodes to go, governed by " + wall_bound + " (" +
                std::to_string(in_flight) + " episodes in flight at most)");
  out.push_back("  cache disk: " + Bytes(cache_bytes) + " for the selection, " +
                Bytes(cache_bytes_to_go) + " of it still to write");
  PowerLines(power, &out);
  if (sources.is_object()) {
    for (const auto& [figure, source] : sources.items()) {
      if (source.is_string())
        out.push_back("  source of " + figure + ": " + source.get<std::string>());
    }
  }
  return out;
}

}  // namespace agnav::jobs
