// The scripted policies: random and oracle (agent/policies.h).
#include <algorithm>
#include <cmath>

#include "agent/policies.h"
#include "agent/tools.h"
#include "base/sha256.h"
#include "nav/motion.h"

namespace agnav::agent {
namespace {

// A tool call without its id (Reply numbers the calls).
Json ToolCall(const std::string& name, const Json& arguments) {
  return Json{{"type", "function"},
              {"function", {{"name", name}, {"arguments", arguments.dump()}}}};
}

vlm::PolicyReply Reply(std::vector<Json> calls, const EpisodeView& v) {
  vlm::PolicyReply r;
  Json tc = Json::array();
  for (size_t i = 0; i < calls.size(); ++i) {
    calls[i]["id"] =
        "call_" + std::to_string(v.step) + "_" + std::to_string(v.turn) + "_" + std::to_string(i);
    tc.push_back(calls[i]);
  }
  r.message = {{"role", "assistant"}, {"content", nullptr}, {"tool_calls", tc}};
  return r;
}

// True when the request offers move_to_candidate (harness.action: candidates).
bool CandidateMode(const vlm::ChatRequest& request, const EpisodeView& v) {
  if (v.candidates == nullptr) return false;
  for (const Json& t : request.tools) {
    if (t.contains("function") && t["function"].value("name", "") == "move_to_candidate")
      return true;
  }
  return false;
}

// splitmix64 of a key: deterministic per (seed, episode, step, turn, draw).
double Uniform01(uint64_t seed, int64_t episode, int step, int turn, int draw) {
  uint64_t z = seed ^ (uint64_t(episode) * 0x9E3779B97F4A7C15ULL) ^ (uint64_t(step) << 40) ^
               (uint64_t(turn) << 20) ^ uint64_t(draw);
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return (z >> 11) * (1.0 / 9007199254740992.0);
}

class RandomPolicy : public HarnessPolicy {
 public:
  RandomPolicy(uint64_t seed, double p_stop) : seed_(seed), p_stop_(p_stop) {}
  std::string name() const override { return "random"; }
  Result<vlm::PolicyReply> RespondTo(const vlm::ChatRequest& request,
                                     const EpisodeView& v) override {
    const int64_t id = v.episode->episode_id;
    if (v.turn == 0 && Uniform01(seed_, id, v.step, 0, 0) < p_stop_) {
      return Reply({ToolCall("stop", Json::object())}, v);
    }
    if (CandidateMode(request, v)) {
      const int n = static_cast<int>(v.candidates->size());
      if (n == 0) return Reply({ToolCall("stop", Json::object())}, v);
      const int pick =
          std::min(n - 1, static_cast<int>(Uniform01(seed_, id, v.step, v.turn, 1) * n));
      return Reply({ToolCall("move_to_candidate", {{"candidate", pick}})}, v);
    }
    int views = v.rig->views;
    int view =
        std::min(views - 1, static_cast<int>(Uniform01(seed_, id, v.step, v.turn, 1) * views));
    double u = Uniform01(seed_, id, v.step, v.turn, 2);
    double vv = 0.55 + 0.4 * Uniform01(seed_, id, v.step, v.turn, 3);
    return Reply({ToolCall("move_to", {{"view", view}, {"u", u}, {"v", vv}})}, v);
  }

 private:
  uint64_t seed_;
  double p_stop_;
};

class OraclePolicy : public HarnessPolicy {
 public:
  explicit OraclePolicy(const OracleOptions& o) : o_(o) {}
  std::string name() const override { return "oracle"; }

  Result<vlm::PolicyReply> RespondTo(const vlm::ChatRequest& request,
                                     const EpisodeView& v) override {
    if (CandidateMode(request, v)) return PickCandidate(v);
    if (v.turn == 0) return Plan(v);
    // The last tool message answers our query_depth (turn 1) or move_to (later turns).
    const Json& last = request.messages.back();
    if (v.turn == 1 && last.value("role", "") == "tool") {
      Json result = Json::parse(last.value("content", "{}"), nullptr, false);
      if (result.is_object() && result.contains("points")) {
        for (size_t i = 0; i < result["points"].size() && i < candidates_.size(); ++i) {
          const Json& p = result["points"][i];
          candidates_[i].usable = Visible(candidates_[i], p.value("depth_m", 0.0)) &&
                                  p["preview"].value("action", "") == "execute";
        }
      }
      next_ = 0;
    }
    while (next_ < candidates_.size() && !candidates_[next_].usable) ++next_;
    if (next_ >= candidates_.size() && distance_ < o_.close_enough_m) {
      return Reply({ToolCall("stop", Json::object())}, v);  // nothing in view gets closer
    }
    if (next_ >= candidates_.size()) {
      vlm::PolicyReply r;
      r.message = {{"role", "assistant"}, {"content", "No safe target in view."}};
      return r;
    }
    const Candidate& c = candidates_[next_++];
    return Reply({ToolCall("move_to", {{"view", c.view}, {"u", c.u}, {"v", c.v}})}, v);
  }

 private:
  struct Candidate {
    int view;
    double u, v, expected_depth;
    bool usable = false;
  };

  // With candidates: the one whose landing (simulated, sliding included) is
  // geodesically nearest the goal, if it gets closer; else stop.
  Result<vlm::PolicyReply> PickCandidate(const EpisodeView& v) {
    std::vector<Vec3> goals;
    for (const auto& g : v.episode->goals) goals.push_back(g.position);
    nav::GeodesicPath path = v.query->Geodesic(v.pose->position, goals);
    if (!path.reachable || path.distance_m < o_.stop_m) {
      return Reply({ToolCall("stop", Json::object())}, v);
    }
    int best = -1;
    double best_d = path.distance_m - 0.25;
    for (size_t i = 0; i < v.candidates->size(); ++i) {
      const agent::Candidate& k = (*v.candidates)[i];
      Pose land = *v.pose;
      nav::ExecuteMove(*v.query, k.theta, k.rho, &land);
      nav::GeodesicPath g = v.query->Geodesic(land.position, goals);
      if (g.reachable && g.distance_m < best_d) {
        best_d = g.distance_m;
        best = static_cast<int>(i);
      }
    }
    if (best < 0) return Reply({ToolCall("stop", Json::object())}, v);
    return Reply({ToolCall("move_to_candidate", {{"candidate", best}})}, v);
  }

  Result<vlm::PolicyReply> Plan(const EpisodeView& v) {
    candidates_.clear();
    std::vector<Vec3> goals;
    for (const auto& g : v.episode->goals) goals.push_back(g.position);
    nav::GeodesicPath path = v.query->Geodesic(v.pose->position, goals);
    distance_ = path.reachable ? path.distance_m : INFINITY;
    if (!path.reachable || path.distance_m < o_.stop_m) {
      return Reply({ToolCall("stop", Json::object())}, v);
    }
    // Candidate floor points on a polar grid around the agent, from 1.4 m
    // (the floor is in view from 1.25 m out: VFOV 90 at 1.25 m camera height)
    // to lookahead_m, ranked by the geodesic distance to the goal of where
    // move_to would land (rho falls short of the target by the margin).
    // query_depth then tells which of them are actually in sight.
    const Vec3& at = v.pose->position;
    struct Ranked {
      double landing_distance;
      Candidate c;
    };
    std::vector<Ranked> ranked;
    for (int b = 0; b < 72; ++b) {
      const double bearing = 2 * M_PI * b / 72;
      for (double r = 1.5; r <= o_.lookahead_m + 1e-9; r += 0.5) {
        const Vec3 q = at + r * Forward(bearing);
        if (!v.query->IsNavigable(q)) continue;
        // Where move_to would leave the agent: simulated, sliding included.
        const ToolConfig& t = o_.tools;
        const double rho =
            t.step_m * std::floor(std::min(t.rho_max_m, r - t.margin_m) / t.step_m + 1e-9);
        if (rho < t.step_m) continue;
        Pose land = *v.pose;
        nav::ExecuteMove(*v.query, nav::WrapAngle(bearing - v.pose->yaw), rho, &land);
        nav::GeodesicPath g = v.query->Geodesic(land.position, goals);
        if (!g.reachable) continue;
        auto c = Project(*v.rig, *v.pose, q);
        // Privileged look at the depth: drop points hidden behind a wall
        // (the navmesh continues in the next room); query_depth confirms.
        if (c && Visible(*c, DepthAt(*v.observation, *v.rig, *c))) {
          ranked.push_back({g.distance_m, *c});
        }
      }
    }
    std::stable_sort(ranked.begin(), ranked.end(), [](const Ranked& a, const Ranked& b) {
      return a.landing_distance < b.landing_distance;
    });
    // The best 16 that move_to would execute (the same safety check, run
    // privileged here; query_depth then reports it to the record): moves
    // that gain at least 0.25 m of geodesic distance; when none is in sight
    // (the path turns a corner close by), any gain; when none either, the
    // least loss, so the agent steps out of the trap instead of waiting
    // (there is no turn tool: every decision must move). Close to the goal,
    // only a real gain is worth a move. `ranked` is sorted, so each looser
    // gain only extends the prefix the previous one searched.
    body_.Build(*v.observation, *v.rig, o_.tools);
    Json points = Json::array();
    size_t i = 0;
    for (double min_gain : {0.25, 1e-3, -double(INFINITY)}) {
      for (; i < ranked.size() && points.size() < 16; ++i) {
        if (ranked[i].landing_distance > path.distance_m - min_gain) break;
        if (!PlanMove(*v.observation, *v.rig, body_, ranked[i].c.view, ranked[i].c.u, ranked[i].c.v,
                      o_.tools)
                 .execute()) {
          continue;
        }
        candidates_.push_back(ranked[i].c);
        points.push_back({{"view", ranked[i].c.view}, {"u", ranked[i].c.u}, {"v", ranked[i].c.v}});
      }
      if (!points.empty() || path.distance_m < o_.close_enough_m) break;
    }
    if (points.empty() && path.distance_m < o_.close_enough_m) {
      return Reply({ToolCall("stop", Json::object())}, v);  // nothing in view gets closer
    }
    if (points.empty()) {
      vlm::PolicyReply r;
      r.message = {{"role", "assistant"}, {"content", "The path is out of view."}};
      return r;
    }
    return Reply({ToolCall("query_depth", {{"points", points}})}, v);
  }

  // A floor point is in sight when the depth at its pixel is about its own
  // (the navmesh lies up to a cell height above the floor, so rays reach a
  // little farther).
  static bool Visible(const Candidate& c, double depth) {
    return depth > 0 && std::abs(depth - c.expected_depth) < 0.2 * c.expected_depth + 0.3;
  }
  static double DepthAt(const render::Observation& obs, const render::Rig& rig,
                        const Candidate& c) {
    Pixel px = PixelAt(rig.camera, c.u, c.v);
    return obs.views[c.view].DepthAt(px.x, px.y);
  }

  // The view and pixel where world floor point p appears, with its z-depth.
  static std::optional<Candidate> Project(const render::Rig& rig, const Pose& pose, const Vec3& p) {
    const Vec3 d = (p - pose.position) - rig.camera_height_m * Vec3::UnitY();  // from the camera
    const Vec3 agent = render::RotateY(d, -pose.yaw);
    for (int k = 0; k < rig.views; ++k) {
      Vec3 cam = render::RotateY(agent, -rig.ViewYaw(k));
      auto uv = rig.camera.Project(cam);
      if (!uv || (*uv)[0] < 0.02 || (*uv)[0] > 0.98 || (*uv)[1] < 0.02 || (*uv)[1] > 0.98) continue;
      return Candidate{k, (*uv)[0], (*uv)[1], -cam[2]};
    }
    return std::nullopt;
  }

  OracleOptions o_;
  std::vector<Candidate> candidates_;
  BodyPoints body_;             // body-height points of the step's observation
  double distance_ = INFINITY;  // geodesic distance to the goal at this step
  size_t next_ = 0;
};

}  // namespace

Result<vlm::PolicyReply> HarnessPolicy::Respond(const vlm::ChatRequest& request,
                                                const vlm::AskedAt& at) {
  const auto* view = dynamic_cast<const EpisodeView*>(&at);
  if (view == nullptr) {
    return Status::InvalidArgument(at.Describe() + ": the " + name() +
                                   " policy answers the harness only (it reads its EpisodeView)");
  }
  return RespondTo(request, *view);
}

std::unique_ptr<vlm::Policy> NewRandomPolicy(uint64_t seed, double stop_probability) {
  return std::make_unique<RandomPolicy>(seed, stop_probability);
}

std::unique_ptr<vlm::Policy> NewOraclePolicy(const OracleOptions& options) {
  return std::make_unique<OraclePolicy>(options);
}

}  // namespace agnav::agent
