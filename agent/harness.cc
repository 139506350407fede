#include "agent/harness.h"

#include <cmath>
#include <cstdio>

#include "nav/motion.h"

namespace agnav::agent {

Status HarnessConfig::Validate() const {
  RETURN_IF_ERROR(rig.Validate());
  RETURN_IF_ERROR(tools.Validate());
  if (max_decisions < 1 || max_decisions > 500) {
    return Status::InvalidArgument("max_decisions must be in [1, 500]");
  }
  if (max_actions < 1 || max_actions > 5000) {
    return Status::InvalidArgument("max_actions must be in [1, 5000]");
  }
  if (max_turns_per_step < 1 || max_turns_per_step > 64) {
    return Status::InvalidArgument("max_turns_per_step must be in [1, 64]");
  }
  if (recall_cache < 0 || recall_cache > 4096) {
    return Status::InvalidArgument("recall_cache must be in [0, 4096]");
  }
  return Status::Ok();
}

Json HarnessConfig::ToJson() const {
  Json sim = rig.ToJson();
  sim["max_decisions"] = max_decisions;
  sim["max_actions"] = max_actions;
  sim["max_snap_m"] = max_snap_m;
  Json harness = tools.ToJson();
  harness["max_turns_per_step"] = max_turns_per_step;
  harness["recall_cache"] = recall_cache;
  return Json{{"sim", sim}, {"harness", harness}};
}

Result<HarnessConfig> HarnessConfig::FromConfig(ConfigReader* sim, ConfigReader* harness) {
  HarnessConfig c;
  ASSIGN_OR_RETURN(c.rig, render::Rig::FromConfig(sim));
  RETURN_IF_ERROR(sim->Get("max_decisions", &c.max_decisions));
  RETURN_IF_ERROR(sim->Get("max_actions", &c.max_actions));
  RETURN_IF_ERROR(sim->Get("max_snap_m", &c.max_snap_m));
  ASSIGN_OR_RETURN(c.tools, ToolConfig::FromConfig(harness));
  RETURN_IF_ERROR(harness->Get("max_turns_per_step", &c.max_turns_per_step));
  RETURN_IF_ERROR(harness->Get("recall_cache", &c.recall_cache));
  RETURN_IF_ERROR(sim->InContext(c.Validate()));
  return c;
}

Json ToolSchemas(const HarnessConfig& c) {
  const int last = c.rig.views - 1;
  auto view = Json{{"type", "integer"},
                   {"minimum", 0},
                   {"maximum", last},
                   {"description", "view index: 0 ahead, increasing to the left"}};
  auto coord = [](const char* what) {
    return Json{{"type", "number"}, {"minimum", 0}, {"maximum", 1}, {"description", what}};
  };
  auto fn = [](const char* name, const char* doc, Json params) {
    return Json{{"type", "function"},
                {"function", {{"name", name}, {"description", doc}, {"parameters", params}}}};
  };
  Json point = {
      {"type", "object"},
      {"properties",
       {{"view", view}, {"u", coord("0 left .. 1 right")}, {"v", coord("0 top .. 1 bottom")}}},
      {"required", {"view", "u", "v"}},
      {"additionalProperties", false}};
  return Json::array(
      {fn("query_depth",
          "Metric depth at pixels, 5x5 depth statistics, and the move_to preview (theta, rho).",
          {{"type", "object"},
           {"properties",
            {{"points", {{"type", "array"}, {"items", point}, {"minItems", 1}, {"maxItems", 16}}}}},
           {"required", {"points"}},
           {"additionalProperties", false}}),
       fn("recall", "The cached RGB image of view `view` at past decision node `node`.",
          {{"type", "object"},
           {"properties", {{"node", {{"type", "integer"}, {"minimum", 0}}}, {"view", view}}},
           {"required", {"node", "view"}},
           {"additionalProperties", false}}),
       fn("move_to", "Walk towards the surface seen at pixel (u, v) of view `view`.", point),
       fn("stop", "End the episode here.",
          {{"type", "object"}, {"properties", Json::object()}, {"additionalProperties", false}})});
}

namespace {

Json PoseJson(const Pose& p) { return Json{{"position", p.position}, {"yaw", p.yaw}}; }

// Reads {view, u, v} with nothing else; an error text otherwise.
Result<std::array<double, 3>> PointArgs(const Json& a) {
  if (!a.is_object()) return Status::InvalidArgument("arguments must be an object");
  for (const auto& [k, v] : a.items()) {
    if (k != "view" && k != "u" && k != "v") {
      return Status::InvalidArgument("unknown argument '" + k + "'");
    }
  }
  if (!a.contains("view") || !a["view"].is_number_integer()) {
    return Status::InvalidArgument("'view' must be an integer");
  }
  if (!a.contains("u") || !a["u"].is_number() || !a.contains("v") || !a["v"].is_number()) {
    return Status::InvalidArgument("'u' and 'v' must be numbers in [0, 1]");
  }
  return std::array<double, 3>{a["view"].get<double>(), a["u"].get<double>(), a["v"].get<double>()};
}

Json PlanJson(const MovePlan& p) {
  if (p.execute()) {
    return Json{{"action", "execute"}, {"theta_deg", p.theta * 180 / M_PI}, {"rho_m", p.rho}};
  }
  Json j = {
      {"action", "reselect"}, {"reason", ReselectName(p.reselect)}, {"message", p.Describe()}};
  if (p.reselect == Reselect::kBlocked) j["blocked_at_m"] = p.blocked_at_m;
  return j;
}

void Count(Json* counters, const std::string& key, int n = 1) {
  (*counters)[key] = counters->value(key, 0) + n;
}

}  // namespace

Result<EpisodeResult> RunEpisode(const sim::SceneSession& session, const nav::NavQuery& query,
                                 const store::Episode& ep, const HarnessConfig& c, Policy* policy,
                                 render::Renderer* renderer, const StepSink& sink) {
  const std::string where = "episode " + std::to_string(ep.episode_id);
  Pose start{ep.start_position, nav::YawFromQuaternion(ep.start_rotation)};
  auto snapped = session.Snap(query, start, c.max_snap_m);
  if (!snapped.ok()) return snapped.status().WithContext(where);
  Pose pose = snapped->pose;
  std::vector<Vec3> goals;
  for (const auto& g : ep.goals) goals.push_back(g.position);
  auto distance = [&](const Vec3& p) {
    nav::GeodesicPath g = query.Geodesic(p, goals);
    return g.reachable ? g.distance_m : INFINITY;
  };

  EpisodeResult out;
  render::Observation obs;
  std::vector<double> body;  // the step's body-height points, shared by all its plans
  const Json tools = ToolSchemas(c);
  Json history = Json::array();  // compact history H_t: one line per past step
  for (int step = 0; step < c.max_decisions; ++step) {
    renderer->RenderInto(c.rig, pose, &obs);
    BodyHeightPoints(obs, c.rig, c.tools, &body);
    store::StepRecord rec;
    rec.episode_id = ep.episode_id;
    rec.step = step;
    rec.pose_before = PoseJson(pose);
    ChatRequest req;
    req.tools = tools;
    std::string views;
    for (int k = 0; k < c.rig.views; ++k) {
      char buf[64];
      std::snprintf(buf, sizeof(buf), "%sview %d (%+.0f deg)", k ? ", " : "", k,
                    c.rig.ViewYaw(k) * 180 / M_PI);
      views += buf;
    }
    req.messages.push_back({{"role", "system"},
                            {"content",
                             "You navigate a house by calling tools. View 0 looks "
                             "ahead; view k is turned 360k/N degrees to the left. "
                             "Pixels (u, v) are in [0, 1], u to the right, v down."}});
    req.messages.push_back(
        {{"role", "user"},
         {"content", "Instruction: " + ep.instruction_text + "\nStep " + std::to_string(step) +
                         ". Views: " + views + ".\nHistory: " + history.dump()}});
    bool moved = false, stopped = false;
    std::vector<nav::SubStep> substeps;
    EpisodeView view{&ep, &query, &pose, &obs, &c.rig, step, 0};
    for (int turn = 0; turn < c.max_turns_per_step && !moved && !stopped; ++turn) {
      view.turn = turn;
      ASSIGN_OR_RETURN(PolicyReply reply, policy->Respond(req, view));
      rec.vlm_calls.push_back({{"turn", turn},
                               {"cache_key", reply.cache_key},
                               {"usage", reply.usage},
                               {"latency_s", reply.latency_s},
                               {"attempts", reply.attempts},
                               {"cached", reply.cached}});
      Json msg = reply.message;
      req.messages.push_back(msg);
      const Json calls = msg.value("tool_calls", Json::array());
      if (calls.empty()) {
        Count(&out.counters, "reminders");
        req.messages.push_back({{"role", "user"},
                                {"content",
                                 "Answer with a tool call: query_depth, recall, "
                                 "move_to or stop."}});
        continue;
      }
      for (const Json& call : calls) {
        const std::string id = call.value("id", "");
        const std::string name =
            call.contains("function") ? call["function"].value("name", "") : "";
        Json args = Json::parse(
            call.contains("function") ? call["function"].value("arguments", "") : std::string(),
            nullptr, false);
        Json result;
        std::string status = "ok";
        if (moved || stopped) {
          result = {{"error", "ignored: the step already ended with an earlier call"}};
          status = "ignored";
        } else if (args.is_discarded()) {
          result = {{"error", "arguments are not valid JSON"}};
          status = "invalid";
        } else if (name == "query_depth") {
          Json points = args.is_object() ? args.value("points", Json()) : Json();
          if (!points.is_array() || points.empty() || points.size() > 16 || args.size() != 1) {
            result = {
                {"error", "query_depth takes {points: [{view, u, v}, ...]} (1 to 16 points)"}};
            status = "invalid";
          } else {
            result = {{"points", Json::array()}};
            for (const Json& p : points) {
              auto a = PointArgs(p);
              if (!a.ok()) {
                result["points"].push_back({{"error", a.status().message()}});
                status = "invalid";
                continue;
              }
              DepthSample s = QueryDepth(obs, c.rig, body, int((*a)[0]), (*a)[1], (*a)[2], c.tools);
              if (!s.in_range) status = "invalid";
              result["points"].push_back({{"view", (*a)[0]},
                                          {"u", (*a)[1]},
                                          {"v", (*a)[2]},
                                          {"depth_m", s.depth_m},
                                          {"min_m", s.min_m},
                                          {"mean_m", s.mean_m},
                                          {"median_m", s.median_m},
                                          {"valid", s.valid},
                                          {"preview", PlanJson(s.preview)}});
            }
          }
        } else if (name == "move_to") {
          auto a = PointArgs(args);
          if (!a.ok()) {
            result = {{"error", a.status().message()}};
            status = "invalid";
          } else {
            MovePlan plan = PlanMove(obs, c.rig, body, int((*a)[0]), (*a)[1], (*a)[2], c.tools);
            result = PlanJson(plan);
            if (plan.reselect == Reselect::kOutOfRange) status = "invalid";
            if (plan.execute()) {
              substeps = nav::ExecuteMove(query, plan.theta, plan.rho, &pose);
              moved = true;
              out.actions +=
                  static_cast<int>(std::lround(std::abs(plan.theta) * 180 / M_PI / nav::kTurnDeg)) +
                  static_cast<int>(substeps.size());
            } else {
              Count(&out.counters, std::string("reselect_") + ReselectName(plan.reselect));
            }
          }
        } else if (name == "stop") {
          stopped = true;
          out.called_stop = true;
          out.actions += 1;
          result = {{"result", "stopped"}};
        } else if (name == "recall") {
          result = {{"error", "recall is not available in this build of the harness"}};
          status = "invalid";
        } else {
          result = {{"error", "unknown tool '" + name + "'"}};
          status = "invalid";
        }
        Count(&out.counters, "calls_" + (name.empty() ? std::string("unnamed") : name));
        if (status == "invalid") Count(&out.counters, "invalid_calls");
        rec.tool_calls.push_back({{"turn", turn},
                                  {"id", id},
                                  {"name", name},
                                  {"arguments", args.is_discarded() ? Json(nullptr) : args},
                                  {"result", result},
                                  {"status", status}});
        req.messages.push_back(
            {{"role", "tool"}, {"tool_call_id", id}, {"content", result.dump()}});
      }
    }
    if (!moved && !stopped) Count(&out.counters, "turn_limit_steps");
    for (const auto& s : substeps) {
      rec.path.push_back(
          {s.position[0], s.position[1], s.position[2], distance(s.position), s.collided});
    }
    rec.pose_after = PoseJson(pose);
    rec.actions = out.actions;
    history.push_back(moved ? "moved to " + PoseJson(pose)["position"].dump() : "no move");
    RETURN_IF_ERROR(sink(rec));
    out.decision_steps = step + 1;
    if (stopped) {
      out.end_reason = "stop";
      return out;
    }
    if (out.actions >= c.max_actions) {
      out.end_reason = "max_actions";
      return out;
    }
  }
  out.end_reason = "max_decisions";
  return out;
}

}  // namespace agnav::agent
