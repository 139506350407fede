#include "agent/harness.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <cstdio>

#include "agent/images.h"
#include "base/base64.h"
#include "base/clock.h"
#include "nav/motion.h"

namespace agnav::agent {

// The placeholder values of the templates (defined below).
std::map<std::string, std::string> SystemValues(const HarnessConfig& c);
std::map<std::string, std::string> StepValues(const HarnessConfig& c,
                                              const std::string& instruction, int step,
                                              const std::string& history);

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
  for (const std::string& t : enabled_tools) {
    if (t != "query_depth" && t != "recall" && t != "move_to" && t != "stop") {
      return Status::InvalidArgument("tools: unknown tool '" + t + "'");
    }
  }
  if (!HasTool("move_to")) return Status::InvalidArgument("tools must include move_to");
  if (action != "pixel" && action != "candidates") {
    return Status::InvalidArgument("action must be pixel or candidates, not '" + action + "'");
  }
  if (candidates.max_candidates < 1 || candidates.max_candidates > 32) {
    return Status::InvalidArgument("max_candidates must be in [1, 32]");
  }
  if (!(candidates.bin_deg > 0 && candidates.bin_deg <= 45)) {
    return Status::InvalidArgument("candidate_bin_deg must be in (0, 45]");
  }
  if (!(candidates.nms_deg >= 0 && candidates.nms_deg <= 180)) {
    return Status::InvalidArgument("candidate_nms_deg must be in [0, 180]");
  }
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    return Status::InvalidArgument("jpeg_quality must be in [1, 100]");
  }
  if (map_size_px < 64 || map_size_px > 4096) {
    return Status::InvalidArgument("map_size_px must be in [64, 4096]");
  }
  return Status::Ok();
}

bool HarnessConfig::HasTool(const std::string& name) const {
  return std::find(enabled_tools.begin(), enabled_tools.end(), name) != enabled_tools.end();
}

Json HarnessConfig::ToJson() const {
  Json sim = rig.ToJson();
  sim["max_decisions"] = max_decisions;
  sim["max_actions"] = max_actions;
  sim["max_snap_m"] = max_snap_m;
  Json harness = tools.ToJson();
  harness["max_turns_per_step"] = max_turns_per_step;
  harness["recall_cache"] = recall_cache;
  harness["tools"] = enabled_tools;
  harness["images"] = images;
  harness["depth_images"] = depth_images;
  harness["map_image"] = map_image;
  harness["jpeg_quality"] = jpeg_quality;
  harness["map_size_px"] = map_size_px;
  harness["action"] = action;
  if (action == "candidates") {
    harness["max_candidates"] = candidates.max_candidates;
    harness["candidate_bin_deg"] = candidates.bin_deg;
    harness["candidate_nms_deg"] = candidates.nms_deg;
  }
  // The templates' text, not their directory, is what changes the prompts.
  harness["prompts"] = {
      {"system", SystemTemplate()}, {"step", prompts.step}, {"reminder", prompts.reminder}};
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
  RETURN_IF_ERROR(harness->Get("tools", &c.enabled_tools));
  RETURN_IF_ERROR(harness->Get("images", &c.images));
  RETURN_IF_ERROR(harness->Get("depth_images", &c.depth_images));
  RETURN_IF_ERROR(harness->Get("map_image", &c.map_image));
  RETURN_IF_ERROR(harness->Get("jpeg_quality", &c.jpeg_quality));
  RETURN_IF_ERROR(harness->Get("map_size_px", &c.map_size_px));
  RETURN_IF_ERROR(harness->Get("prompt_dir", &c.prompt_dir));
  RETURN_IF_ERROR(harness->Get("action", &c.action));
  RETURN_IF_ERROR(harness->Get("max_candidates", &c.candidates.max_candidates));
  RETURN_IF_ERROR(harness->Get("candidate_bin_deg", &c.candidates.bin_deg));
  RETURN_IF_ERROR(harness->Get("candidate_nms_deg", &c.candidates.nms_deg));
  if (Status s = c.Validate(); !s.ok()) {
    return Status::InvalidArgument(sim->origin() + ": sim/harness: " + s.message());
  }
  auto prompts = PromptTemplates::Load(c.prompt_dir);
  if (!prompts.ok())
    return prompts.status().WithContext(harness->origin() + ": harness.prompt_dir");
  c.prompts = std::move(prompts).value();
  // Every placeholder must be one the harness fills.
  RETURN_IF_ERROR(FillTemplate(c.SystemTemplate(), SystemValues(c), "system.txt").status());
  RETURN_IF_ERROR(FillTemplate(c.prompts.step, StepValues(c, "", 0, ""), "step.txt").status());
  RETURN_IF_ERROR(FillTemplate(c.prompts.reminder, {}, "reminder.txt").status());
  return c;
}

std::map<std::string, std::string> SystemValues(const HarnessConfig& c) {
  char step_deg[32], step_m[32], rho_max[32], margin[32];
  std::snprintf(step_deg, sizeof(step_deg), "%g", 360.0 / c.rig.views);
  std::snprintf(step_m, sizeof(step_m), "%g", c.tools.step_m);
  std::snprintf(rho_max, sizeof(rho_max), "%g", c.tools.rho_max_m);
  std::snprintf(margin, sizeof(margin), "%g", c.tools.margin_m);
  return {{"views", std::to_string(c.rig.views)},
          {"view_step_deg", step_deg},
          {"step_m", step_m},
          {"rho_max_m", rho_max},
          {"margin_m", margin}};
}

std::map<std::string, std::string> StepValues(const HarnessConfig& c,
                                              const std::string& instruction, int step,
                                              const std::string& history) {
  return {{"instruction", instruction},
          {"step", std::to_string(step)},
          {"max_decisions", std::to_string(c.max_decisions)},
          {"history", history.empty() ? "(none yet)" : history}};
}

Json StepTimings::ToJson() const {
  return Json{{"render_s", render_s}, {"views_s", views_s},   {"map_s", map_s},
              {"tools_s", tools_s},   {"policy_s", policy_s}, {"sink_s", sink_s}};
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
  Json all = Json::array(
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
       c.action == "candidates"
           ? fn("move_to_candidate", "Turn and walk to the numbered candidate move `candidate`.",
                {{"type", "object"},
                 {"properties",
                  {{"candidate",
                    {{"type", "integer"},
                     {"minimum", 0},
                     {"description", "a candidate number shown on the views"}}}}},
                 {"required", {"candidate"}},
                 {"additionalProperties", false}})
           : fn("move_to", "Walk towards the surface seen at pixel (u, v) of view `view`.", point),
       fn("stop", "End the episode here.",
          {{"type", "object"}, {"properties", Json::object()}, {"additionalProperties", false}})});
  Json enabled = Json::array();
  for (const Json& t : all) {
    std::string name = t["function"]["name"];
    if (name == "move_to_candidate") name = "move_to";  // stands for it
    if (c.HasTool(name)) enabled.push_back(t);
  }
  return enabled;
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

Json TextPart(const std::string& text) { return Json{{"type", "text"}, {"text", text}}; }

Json ImagePart(const std::string& mime, const std::string& bytes) {
  return Json{{"type", "image_url"},
              {"image_url", {{"url", "data:" + mime + ";base64," + Base64Encode(bytes)}}}};
}

// "step 3: turned -20 deg and walked 1.50 m (collided)".
std::string HistoryLine(int step, bool moved, bool stopped, const MovePlan& plan,
                        const std::vector<nav::SubStep>& substeps) {
  char buf[160];
  if (stopped) {
    std::snprintf(buf, sizeof(buf), "step %d: stopped", step);
  } else if (!moved) {
    std::snprintf(buf, sizeof(buf), "step %d: did not move", step);
  } else {
    bool collided = false;
    for (const auto& s : substeps) collided |= s.collided;
    std::snprintf(buf, sizeof(buf), "step %d: turned %+.0f deg and walked %.2f m%s", step,
                  plan.theta * 180 / M_PI, plan.rho, collided ? " (collided)" : "");
  }
  return buf;
}

// "Candidates (numbered on the views): 0: view 1, turn +32 deg, walk 2.50 m; ...".
std::string CandidateText(const std::vector<Candidate>& candidates) {
  if (candidates.empty()) return "No candidate moves this step (nothing free in view).";
  std::string out = "Candidate moves (numbered on the views):";
  for (size_t i = 0; i < candidates.size(); ++i) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), "%s %zu: view %d, turn %+.0f deg, walk %.2f m",
                  i == 0 ? "" : ";", i, candidates[i].view, candidates[i].theta * 180 / M_PI,
                  candidates[i].rho);
    out += buf;
  }
  return out;
}

std::string HistoryText(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& l : lines) out += (out.empty() ? "" : "; ") + l;
  return out;
}

// Adds the lifetime of a scope to *total.
class Timed {
 public:
  explicit Timed(double* total) : total_(total) {}
  ~Timed() { *total_ += watch_.Seconds(); }

 private:
  double* total_;
  Stopwatch watch_;
};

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
  BodyPoints body;  // the step's body-height points, shared by all its plans
  const Json tools = ToolSchemas(c);
  ASSIGN_OR_RETURN(const std::string system_prompt,
                   FillTemplate(c.SystemTemplate(), SystemValues(c), "system.txt"));
  ASSIGN_OR_RETURN(const std::string reminder,
                   FillTemplate(c.prompts.reminder, {}, "reminder.txt"));
  std::vector<std::string> history;           // compact history H_t: one line per past step
  std::vector<Vec3> nodes;                    // pose of each decision node (B_t)
  std::vector<Vec3> dense = {pose.position};  // the dense path so far (B_t)
  std::deque<std::pair<std::pair<int, int>, std::string>>
      recall_cache;  // C_t: (node, view) -> JPEG
  for (int step = 0; step < c.max_decisions; ++step) {
    {
      Timed t(&out.timings.render_s);
      renderer->RenderInto(c.rig, pose, &obs);
    }
    // Per view, on the render threads (idle between renders): the safety
    // check's body-height points, the JPEG view and the depth PNG, one task each.
    const int views = c.rig.views;
    const bool jpeg = c.images || c.HasTool("recall");
    // With candidates the JPEGs show them, so the points come first.
    const bool with_candidates = c.action == "candidates";
    std::vector<Result<std::string>> jpegs(views, std::string()), pngs(views, std::string());
    std::vector<Candidate> candidates;
    std::vector<std::vector<Marker>> markers(views);
    {
      Timed t(&out.timings.views_s);
      body.Prepare(obs, c.tools);
      auto task = [&](int j, int) {
        const int k = j % views;
        switch (j / views) {
          case 0:
            body.CollectView(obs, k, c.rig, c.tools);
            break;
          case 1:
            if (jpeg) jpegs[k] = EncodeJpeg(obs.views[k], c.jpeg_quality, markers[k]);
            break;
          default:
            if (c.depth_images) pngs[k] = EncodeDepthPng(obs.views[k], renderer->max_depth_m());
        }
      };
      if (with_candidates) {
        renderer->pool()->ParallelFor(views, task);
        candidates = ProposeCandidates(obs, c.rig, body, c.tools, c.candidates);
        markers = CandidateMarkers(candidates, views);
        renderer->pool()->ParallelFor(2 * views, [&](int j, int w) { task(j + views, w); });
      } else {
        renderer->pool()->ParallelFor(3 * views, task);
      }
    }
    store::StepRecord rec;
    rec.episode_id = ep.episode_id;
    rec.step = step;
    rec.pose_before = PoseJson(pose);
    ChatRequest req;
    req.tools = tools;
    req.messages.push_back({{"role", "system"}, {"content", system_prompt}});
    ASSIGN_OR_RETURN(
        std::string step_text,
        FillTemplate(c.prompts.step, StepValues(c, ep.instruction_text, step, HistoryText(history)),
                     "step.txt"));
    Json content = Json::array({TextPart(step_text)});
    // The views, C_t for recall, and B_t.
    for (int k = 0; k < views; ++k) {
      if (!jpegs[k].ok()) return jpegs[k].status();
      if (!pngs[k].ok()) return pngs[k].status();
      std::string jpeg = std::move(jpegs[k]).value();
      char caption[64];
      std::snprintf(caption, sizeof(caption), "View %d (%+.0f deg):", k,
                    c.rig.ViewYaw(k) * 180 / M_PI);
      if (c.images) {
        content.push_back(TextPart(caption));
        content.push_back(ImagePart("image/jpeg", jpeg));
      }
      if (c.depth_images) {
        std::string png = std::move(pngs[k]).value();
        content.push_back(TextPart(std::string("Depth of view ") + std::to_string(k) +
                                   " (white = near, black = 10 m or more):"));
        content.push_back(ImagePart("image/png", png));
      }
      if (c.HasTool("recall") && c.recall_cache > 0) {
        recall_cache.emplace_back(std::make_pair(step, k), std::move(jpeg));
        while (static_cast<int>(recall_cache.size()) > c.recall_cache) recall_cache.pop_front();
      }
    }
    if (with_candidates) content.push_back(TextPart(CandidateText(candidates)));
    nodes.push_back(pose.position);
    if (c.map_image) {
      MapImageOptions mo;
      mo.size_px = c.map_size_px;
      Timed t(&out.timings.map_s);
      ASSIGN_OR_RETURN(std::string png, DrawMapImage({nodes, dense, pose}, mo));
      content.push_back(TextPart("Map image (your path so far; the numbers are recall nodes):"));
      content.push_back(ImagePart("image/png", png));
    }
    req.messages.push_back({{"role", "user"}, {"content", content}});
    bool moved = false, stopped = false;
    MovePlan last_plan;
    std::vector<nav::SubStep> substeps;
    EpisodeView view{&ep, &query, &pose, &obs, &c.rig, step, 0, &candidates};
    for (int turn = 0; turn < c.max_turns_per_step && !moved && !stopped; ++turn) {
      view.turn = turn;
      Stopwatch policy_time;
      ASSIGN_OR_RETURN(PolicyReply reply, policy->Respond(req, view));
      out.timings.policy_s += policy_time.Seconds();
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
        req.messages.push_back({{"role", "user"}, {"content", reminder}});
        continue;
      }
      Timed tools_time(&out.timings.tools_s);
      Json recalled = Json::array();  // recall images: a user message after the tool messages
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
        } else if ((name == "move_to" && with_candidates) ||
                   (name == "move_to_candidate" && !with_candidates) ||
                   (!c.HasTool(name == "move_to_candidate" ? "move_to" : name) && !name.empty())) {
          result = {{"error", "tool '" + name + "' is not available in this run"}};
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
              last_plan = plan;
              substeps = nav::ExecuteMove(query, plan.theta, plan.rho, &pose);
              moved = true;
              out.actions +=
                  static_cast<int>(std::lround(std::abs(plan.theta) * 180 / M_PI / nav::kTurnDeg)) +
                  static_cast<int>(substeps.size());
            } else {
              Count(&out.counters, std::string("reselect_") + ReselectName(plan.reselect));
            }
          }
        } else if (name == "move_to_candidate") {
          const bool shaped = args.is_object() && args.size() == 1 && args.contains("candidate") &&
                              args["candidate"].is_number_integer();
          const int64_t id = shaped ? args["candidate"].get<int64_t>() : -1;
          if (!shaped) {
            result = {{"error", "move_to_candidate takes {candidate}, an integer"}};
            status = "invalid";
          } else if (id < 0 || id >= static_cast<int64_t>(candidates.size())) {
            result = {{"error", "no candidate " + std::to_string(id) + " (this step has " +
                                    std::to_string(candidates.size()) + ")"}};
            status = "invalid";
          } else {
            const Candidate& k = candidates[id];
            last_plan = MovePlan();
            last_plan.theta = k.theta;
            last_plan.rho = k.rho;
            result = PlanJson(last_plan);
            substeps = nav::ExecuteMove(query, k.theta, k.rho, &pose);
            moved = true;
            out.actions +=
                static_cast<int>(std::lround(std::abs(k.theta) * 180 / M_PI / nav::kTurnDeg)) +
                static_cast<int>(substeps.size());
          }
        } else if (name == "stop") {
          stopped = true;
          out.called_stop = true;
          out.actions += 1;
          result = {{"result", "stopped"}};
        } else if (name == "recall" && c.HasTool("recall")) {
          const bool shaped = args.is_object() && args.size() == 2 && args.contains("node") &&
                              args["node"].is_number_integer() && args.contains("view") &&
                              args["view"].is_number_integer();
          const std::string* image = nullptr;
          if (shaped) {
            auto key = std::make_pair(args["node"].get<int>(), args["view"].get<int>());
            for (const auto& [k, jpeg] : recall_cache) {
              if (k == key) image = &jpeg;
            }
          }
          if (!shaped) {
            result = {{"error", "recall takes {node, view}, both integers"}};
            status = "invalid";
          } else if (image == nullptr) {
            result = {{"error", "no image of node " + args["node"].dump() + " view " +
                                    args["view"].dump() + " (nodes 0.." + std::to_string(step) +
                                    "; older ones may have left the cache)"}};
            status = "invalid";
          } else {
            result = {{"result", "node " + args["node"].dump() + " view " + args["view"].dump() +
                                     ": the image follows in the next user message"}};
            recalled.push_back(TextPart("Recalled node " + args["node"].dump() + ", view " +
                                        args["view"].dump() + ":"));
            recalled.push_back(ImagePart("image/jpeg", *image));
            Count(&out.counters, "recall_images");
          }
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
      if (!recalled.empty()) req.messages.push_back({{"role", "user"}, {"content", recalled}});
    }
    if (!moved && !stopped) Count(&out.counters, "turn_limit_steps");
    for (const auto& s : substeps) {
      rec.path.push_back(
          {s.position[0], s.position[1], s.position[2], distance(s.position), s.collided});
    }
    rec.pose_after = PoseJson(pose);
    rec.actions = out.actions;
    dense.insert(dense.end(), substeps.size(), Vec3{});
    for (size_t i = 0; i < substeps.size(); ++i)
      dense[dense.size() - substeps.size() + i] = substeps[i].position;
    history.push_back(HistoryLine(step, moved, stopped, last_plan, substeps));
    {
      Timed t(&out.timings.sink_s);
      RETURN_IF_ERROR(sink(rec));
    }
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
