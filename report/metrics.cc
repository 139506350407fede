#include "report/metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace agnav::report {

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

int64_t NavLimitHits(const Json& metrics) {
  if (!metrics.is_object()) return 0;
  auto it = metrics.find("nav_limit_hits");
  return it != metrics.end() && it->is_number_integer() ? it->get<int64_t>() : 0;
}

Result<Protocol> ParseProtocol(const std::string& name) {
  if (name == "vlnce") return Protocol::kVlnce;
  if (name == "opennav") return Protocol::kOpenNav;
  return Status::InvalidArgument("protocol must be vlnce or opennav, not '" + name + "'");
}

const char* ProtocolName(Protocol p) { return p == Protocol::kVlnce ? "vlnce" : "opennav"; }

Status ScoreOptions::Validate() const {
  if (!(success_distance_m > 0 && success_distance_m <= 100)) {
    return Status::InvalidArgument("success_distance_m must be in (0, 100]");
  }
  return Status::Ok();
}

Result<ScoreOptions> ScoreOptions::FromConfig(ConfigReader* r) {
  ScoreOptions o;
  std::string protocol = ProtocolName(o.protocol), dtw = DtwMethodName(o.dtw);
  RETURN_IF_ERROR(r->Get("protocol", &protocol));
  RETURN_IF_ERROR(r->Get("success_distance_m", &o.success_distance_m));
  RETURN_IF_ERROR(r->Get("dtw", &dtw));
  auto p = ParseProtocol(protocol);
  RETURN_IF_ERROR(r->InContext(p.status()));
  o.protocol = *p;
  auto d = ParseDtwMethod(dtw);
  RETURN_IF_ERROR(r->InContext(d.status()));
  o.dtw = *d;
  RETURN_IF_ERROR(r->InContext(o.Validate()));
  return o;
}

Json ScoreOptions::ToJson() const {
  return Json{{"protocol", ProtocolName(protocol)},
              {"success_distance_m", success_distance_m},
              {"dtw", DtwMethodName(dtw)}};
}

std::string ScoreOptions::Describe() const {
  char d[16];
  std::snprintf(d, sizeof(d), "%.1f", success_distance_m);
  const std::string rule =
      protocol == Protocol::kVlnce
          ? std::string("vlnce: success is STOP called within < ") + d +
                " m of the goal (VLN-CE/Habitat)"
          : std::string("opennav: success is ending within <= ") + d +
                " m of the goal, STOP not required, the last move left out of the path "
                "(Open-Nav's evaluator)";
  return rule + "; " + (dtw == DtwMethod::kFast ? "FastDTW radius 1" : "exact DTW");
}

namespace {

EpisodeMetrics ScoreVlnce(const Trajectory& t, const ScoreOptions& o) {
  const double sd = o.success_distance_m;
  EpisodeMetrics m;
  m.distance_to_goal = t.path.back().distance_to_goal_m;
  m.success = t.called_stop && m.distance_to_goal < sd ? 1 : 0;
  std::vector<Vec3> points;
  points.reserve(t.path.size());
  for (size_t i = 0; i < t.path.size(); ++i) {
    const PathPoint& p = t.path[i];
    if (p.distance_to_goal_m < sd) m.oracle_success = 1;
    if (i > 0) m.path_length += Distance(t.path[i - 1].position, p.position);
    m.collisions += p.collided ? 1 : 0;
    // habitat's NDTW skips a location equal to the previous one.
    if (points.empty() || Distance(points.back(), p.position) > 0) points.push_back(p.position);
  }
  const double d0 = t.start_distance_m;
  m.spl = m.success * d0 / std::max(d0, m.path_length);
  if (!t.reference.empty()) {
    m.ndtw = std::exp(-DtwBy(o.dtw, points, t.reference) / (t.reference.size() * sd));
  }
  m.sdtw = m.success * m.ndtw;
  m.steps_taken = t.steps_taken;
  return m;
}

EpisodeMetrics ScoreOpenNav(const Trajectory& t, const ScoreOptions& o) {
  const double sd = o.success_distance_m;
  EpisodeMetrics m;
  // D: the start, then each move's endpoint where the position changed.
  std::vector<double> d = {t.path.front().distance_to_goal_m};
  Vec3 last = t.path.front().position;
  int moves = 0;
  for (size_t i = 1; i < t.path.size(); ++i) {
    moves = std::max(moves, t.path[i].move);
    const bool end_of_move = i + 1 == t.path.size() || t.path[i + 1].move != t.path[i].move;
    if (end_of_move && Distance(t.path[i].position, last) > 0) {
      d.push_back(t.path[i].distance_to_goal_m);
      last = t.path[i].position;
    }
  }
  m.distance_to_goal = d.back();
  m.success = m.distance_to_goal <= sd ? 1 : 0;
  for (double x : d) m.oracle_success = std::max(m.oracle_success, x <= sd ? 1.0 : 0.0);
  // P: the start and every sub-step of moves 1 .. N-1 (the last move's are
  // never appended by Open-Nav's evaluator).
  std::vector<Vec3> p = {t.path.front().position};
  int collided = 0;
  for (size_t i = 1; i < t.path.size(); ++i) {
    if (t.path[i].move >= moves) continue;
    m.path_length += Distance(p.back(), t.path[i].position);
    p.push_back(t.path[i].position);
    collided += t.path[i].collided ? 1 : 0;
  }
  m.collisions = p.size() > 1 ? double(collided) / (p.size() - 1) : 0;
  const double d0 = d.front();
  m.spl = m.success * d0 / std::max(d0, m.path_length);
  if (!t.reference.empty()) {
    m.ndtw = std::exp(-DtwBy(o.dtw, p, t.reference) / (t.reference.size() * sd));
  }
  m.sdtw = m.success * m.ndtw;
  m.steps_taken = moves;
  return m;
}

}  // namespace

EpisodeMetrics Score(const Trajectory& t, const ScoreOptions& o) {
  if (t.path.empty()) {
    EpisodeMetrics m;
    m.distance_to_goal = std::numeric_limits<double>::quiet_NaN();
    return m;
  }
  return o.protocol == Protocol::kVlnce ? ScoreVlnce(t, o) : ScoreOpenNav(t, o);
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
