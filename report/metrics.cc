#include "report/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace agnav::report {
namespace {

double Dist(const Vec3& a, const Vec3& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

}  // namespace

Json EpisodeMetrics::ToJson() const {
  return Json{{"distance_to_goal", distance_to_goal},
              {"success", success},
              {"oracle_success", oracle_success},
              {"spl", spl},
              {"ndtw", ndtw},
              {"sdtw", sdtw},
              {"path_length", path_length},
              {"steps_taken", steps_taken},
              {"collisions", collisions}};
}

EpisodeMetrics EpisodeMetrics::FromJson(const Json& j) {
  auto get = [&](const char* key) {
    return j.contains(key) && j[key].is_number() ? j[key].get<double>()
                                                 : std::numeric_limits<double>::quiet_NaN();
  };
  EpisodeMetrics m;
  m.distance_to_goal = get("distance_to_goal");
  m.success = get("success");
  m.oracle_success = get("oracle_success");
  m.spl = get("spl");
  m.ndtw = get("ndtw");
  m.sdtw = get("sdtw");
  m.path_length = get("path_length");
  m.steps_taken = get("steps_taken");
  m.collisions = get("collisions");
  return m;
}

EpisodeMetrics ComputeVlnce(const Trajectory& t, double success_distance_m) {
  EpisodeMetrics m;
  if (t.path.empty()) {
    m.distance_to_goal = std::numeric_limits<double>::quiet_NaN();
    return m;
  }
  m.distance_to_goal = t.path.back().distance_to_goal_m;
  m.success = t.called_stop && m.distance_to_goal < success_distance_m ? 1 : 0;
  std::vector<Vec3> points;
  points.reserve(t.path.size());
  for (size_t i = 0; i < t.path.size(); ++i) {
    const PathPoint& p = t.path[i];
    if (p.distance_to_goal_m < success_distance_m) m.oracle_success = 1;
    if (i > 0) m.path_length += Dist(t.path[i - 1].position, p.position);
    m.collisions += p.collided ? 1 : 0;
    // habitat's NDTW skips a location equal to the previous one.
    if (points.empty() || Dist(points.back(), p.position) > 0) points.push_back(p.position);
  }
  const double d0 = t.start_distance_m;
  m.spl = m.success * d0 / std::max(d0, m.path_length);
  if (!t.reference.empty()) {
    m.ndtw = std::exp(-Dtw(points, t.reference) / (t.reference.size() * success_distance_m));
  }
  m.sdtw = m.success * m.ndtw;
  m.steps_taken = t.steps_taken;
  return m;
}

Json Aggregate(const std::vector<EpisodeMetrics>& episodes) {
  Json sum = EpisodeMetrics{}.ToJson();
  for (const auto& e : episodes) {
    Json j = e.ToJson();
    for (auto& [k, v] : sum.items()) v = v.get<double>() + j[k].get<double>();
  }
  Json out = Json::object();
  for (auto& [k, v] : sum.items()) {
    // JSON has no NaN: a NaN mean is written as null, never dropped.
    double mean = episodes.empty() ? std::numeric_limits<double>::quiet_NaN()
                                   : v.get<double>() / episodes.size();
    out[k] = std::isnan(mean) ? Json(nullptr) : Json(mean);
  }
  out["episodes"] = episodes.size();
  return out;
}

}  // namespace agnav::report
