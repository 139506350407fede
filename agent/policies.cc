// The scripted policies: random and oracle.
#include <cmath>

#include "agent/policy.h"
#include "base/sha256.h"

namespace agnav::agent {
namespace {

// A tool call without its id (Reply numbers the calls).
Json ToolCall(const std::string& name, const Json& arguments) {
  return Json{{"type", "function"},
              {"function", {{"name", name}, {"arguments", arguments.dump()}}}};
}

PolicyReply Reply(std::vector<Json> calls, const EpisodeView& v) {
  PolicyReply r;
  Json tc = Json::array();
  for (size_t i = 0; i < calls.size(); ++i) {
    calls[i]["id"] =
        "call_" + std::to_string(v.step) + "_" + std::to_string(v.turn) + "_" + std::to_string(i);
    tc.push_back(calls[i]);
  }
  r.message = {{"role", "assistant"}, {"content", nullptr}, {"tool_calls", tc}};
  return r;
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

class RandomPolicy : public Policy {
 public:
  RandomPolicy(uint64_t seed, double p_stop) : seed_(seed), p_stop_(p_stop) {}
  std::string name() const override { return "random"; }
  Result<PolicyReply> Respond(const ChatRequest&, const EpisodeView& v) override {
    const int64_t id = v.episode->episode_id;
    if (v.turn == 0 && Uniform01(seed_, id, v.step, 0, 0) < p_stop_) {
      return Reply({ToolCall("stop", Json::object())}, v);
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

class OraclePolicy : public Policy {
 public:
  explicit OraclePolicy(const OracleOptions& o) : o_(o) {}
  std::string name() const override { return "oracle"; }

  Result<PolicyReply> Respond(const ChatRequest& request, const EpisodeView& v) override {
    if (v.turn == 0) return Plan(v);
    // The last tool message answers our query_depth (turn 1) or move_to (later turns).
    const Json& last = request.messages.back();
    if (v.turn == 1 && last.value("role", "") == "tool") {
      Json result = Json::parse(last.value("content", "{}"), nullptr, false);
      if (result.is_object() && result.contains("points")) {
        for (size_t i = 0; i < result["points"].size() && i < candidates_.size(); ++i) {
          const Json& p = result["points"][i];
          double depth = p.value("depth_m", 0.0);
          bool visible = depth > 0 && std::abs(depth - candidates_[i].expected_depth) <
                                          0.1 * candidates_[i].expected_depth + 0.3;
          candidates_[i].usable = visible && p["preview"].value("action", "") == "execute";
        }
      }
      next_ = 0;
    }
    while (next_ < candidates_.size() && !candidates_[next_].usable) ++next_;
    if (next_ >= candidates_.size()) {
      PolicyReply r;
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

  Result<PolicyReply> Plan(const EpisodeView& v) {
    candidates_.clear();
    std::vector<Vec3> goals;
    for (const auto& g : v.episode->goals) goals.push_back(g.position);
    nav::GeodesicPath path = v.query->Geodesic(v.pose->position, goals);
    if (!path.reachable || path.distance_m < o_.stop_m) {
      return Reply({ToolCall("stop", Json::object())}, v);
    }
    // Points along the path, far to near; the nearest visible floor wins last.
    Json points = Json::array();
    // Floor is in view from 1.25 m out (HFOV 90 at 1.25 m camera height):
    // walk along the path and keep points 1.4 to lookahead_m away in a
    // straight line, far first. Paths hug corners at the agent radius, where
    // the safety corridor touches the wall: also try points shifted sideways.
    const Vec3& at = v.pose->position;
    std::vector<Vec3> along;
    for (double s = path.distance_m; s > 0; s -= 0.25) {
      Vec3 p = PointAlong(path.points, s);
      double d = std::hypot(p[0] - at[0], p[2] - at[2]);
      if (d >= 1.4 && d <= o_.lookahead_m) along.push_back(p);
    }
    // At most five spread-out distances, three points each.
    const size_t picks = std::min<size_t>(5, along.size());
    for (size_t i = 0; i < picks && points.size() < 16; ++i) {
      const Vec3& p = along[picks == 1 ? 0 : i * (along.size() - 1) / (picks - 1)];
      double dx = p[0] - at[0], dz = p[2] - at[2], len = std::hypot(dx, dz);
      for (double shift : {0.0, 0.2, -0.2}) {
        Vec3 q = {p[0] - dz / len * shift, p[1], p[2] + dx / len * shift};
        if (shift != 0 && !v.query->IsNavigable(q)) continue;
        auto c = Project(*v.rig, *v.pose, q);
        if (!c) continue;
        candidates_.push_back(*c);
        points.push_back({{"view", c->view}, {"u", c->u}, {"v", c->v}});
      }
    }
    if (points.empty()) {
      // The path bends right beside the agent: aim at the goal direction's floor farther out.
      PolicyReply r;
      r.message = {{"role", "assistant"}, {"content", "The path is out of view."}};
      return r;
    }
    return Reply({ToolCall("query_depth", {{"points", points}})}, v);
  }

  static Vec3 PointAlong(const std::vector<Vec3>& pts, double s) {
    for (size_t i = 1; i < pts.size(); ++i) {
      double len = std::hypot(pts[i][0] - pts[i - 1][0], pts[i][2] - pts[i - 1][2]);
      if (s <= len && len > 0) {
        double t = s / len;
        return {pts[i - 1][0] + t * (pts[i][0] - pts[i - 1][0]),
                pts[i - 1][1] + t * (pts[i][1] - pts[i - 1][1]),
                pts[i - 1][2] + t * (pts[i][2] - pts[i - 1][2])};
      }
      s -= len;
    }
    return pts.back();
  }

  // The view and pixel where world floor point p appears, with its z-depth.
  static std::optional<Candidate> Project(const render::Rig& rig, const Pose& pose, const Vec3& p) {
    Vec3 d = {p[0] - pose.position[0], p[1] - pose.position[1] - rig.camera_height_m,
              p[2] - pose.position[2]};
    Vec3 agent = render::RotateY(d, -pose.yaw);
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
  size_t next_ = 0;
};

}  // namespace

std::unique_ptr<Policy> NewRandomPolicy(uint64_t seed, double stop_probability) {
  return std::make_unique<RandomPolicy>(seed, stop_probability);
}

std::unique_ptr<Policy> NewOraclePolicy(const OracleOptions& options) {
  return std::make_unique<OraclePolicy>(options);
}

}  // namespace agnav::agent
