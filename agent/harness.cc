#include "agent/harness.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <map>

#include "agent/images.h"
#include "agent/policies.h"
#include "base/base64.h"
#include "base/clock.h"
#include "base/json.h"
#include "nav/motion.h"
#include "vlm/answer.h"

namespace agnav::agent {

Status HarnessConfig::Validate() const {
  RETURN_IF_ERROR(sim.Validate());
  RETURN_IF_ERROR(tools.Validate());
  if (max_turns_per_step < 1 || max_turns_per_step > 64) {
    return Status::InvalidArgument("max_turns_per_step must be in [1, 64]");
  }
  if (recall_cache < -1 || recall_cache > 100000) {
    return Status::InvalidArgument(
        "recall_cache must be in [0, 100000] (or unset: views x max_decisions, the episode)");
  }
  for (const std::string& t : enabled_tools) {
    if (t != "query_depth" && t != "recall" && t != "move_to" && t != "stop") {
      return Status::InvalidArgument("tools: unknown tool '" + t + "'");
    }
  }
  if (!HasTool("move_to")) return Status::InvalidArgument("tools must include move_to");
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
  Json harness = tools.ToJson();
  harness["max_turns_per_step"] = max_turns_per_step;
  harness["recall_cache"] = RecallCapacity();
  harness["tools"] = enabled_tools;
  harness["images"] = images;
  harness["depth_images"] = depth_images;
  harness["map_image"] = map_image;
  harness["jpeg_quality"] = jpeg_quality;
  harness["map_size_px"] = map_size_px;
  if (image_detail != ImageDetail::kUnset) harness["image_detail"] = image_detail_name();
  harness["action"] = NameOf<ActionMode>(kActionModes, action);
  if (with_candidates()) {
    harness["max_candidates"] = candidates.max_candidates;
    harness["candidate_bin_deg"] = candidates.bin_deg;
    harness["candidate_nms_deg"] = candidates.nms_deg;
  }
  harness["history"] = NameOf<HistoryMode>(kHistoryModes, history);
  // The prompts' text, not their directory, is what changes the answers.
  auto system = SystemPrompt();
  auto reminder = Reminder();
  harness["prompts"] = {{"system", system.ok() ? *system : ""},
                        {"step", prompts.texts.count("step") ? prompts.texts.at("step") : ""},
                        {"reminder", reminder.ok() ? *reminder : ""}};
  return Json{{"sim", sim.ToJson()}, {"harness", harness}};
}

Result<HarnessConfig> HarnessConfig::FromConfig(const sim::SimOptions& sim, ConfigReader* harness) {
  HarnessConfig c;
  c.sim = sim;
  ASSIGN_OR_RETURN(c.tools, ToolConfig::FromConfig(harness));
  RETURN_IF_ERROR(harness->Get("max_turns_per_step", &c.max_turns_per_step));
  RETURN_IF_ERROR(harness->Get("recall_cache", &c.recall_cache));
  RETURN_IF_ERROR(harness->Get("tools", &c.enabled_tools));
  RETURN_IF_ERROR(harness->Get("images", &c.images));
  RETURN_IF_ERROR(harness->Get("depth_images", &c.depth_images));
  RETURN_IF_ERROR(harness->Get("map_image", &c.map_image));
  RETURN_IF_ERROR(harness->Get("jpeg_quality", &c.jpeg_quality));
  RETURN_IF_ERROR(harness->Get("map_size_px", &c.map_size_px));
  RETURN_IF_ERROR(harness->GetEnum<ImageDetail>("image_detail", kImageDetails, &c.image_detail));
  RETURN_IF_ERROR(harness->Get("prompt_dir", &c.prompt_dir));
  RETURN_IF_ERROR(harness->GetEnum<ActionMode>("action", kActionModes, &c.action));
  RETURN_IF_ERROR(harness->Get("max_candidates", &c.candidates.max_candidates));
  RETURN_IF_ERROR(harness->Get("candidate_bin_deg", &c.candidates.bin_deg));
  RETURN_IF_ERROR(harness->Get("candidate_nms_deg", &c.candidates.nms_deg));
  RETURN_IF_ERROR(harness->GetEnum<HistoryMode>("history", kHistoryModes, &c.history));
  RETURN_IF_ERROR(harness->InContext(c.Validate()));
  auto prompts = PromptTemplates::Load(c.prompt_dir);
  if (!prompts.ok())
    return prompts.status().WithContext(harness->origin() + ": harness.prompt_dir");
  c.prompts = std::move(prompts).value();
  // Every placeholder must be one the harness fills.
  RETURN_IF_ERROR(
      c.SystemPrompt().status().WithContext(harness->origin() + ": harness.prompt_dir"));
  RETURN_IF_ERROR(c.Reminder().status().WithContext(harness->origin() + ": harness.prompt_dir"));
  RETURN_IF_ERROR(
      c.StepText("", 0, "").status().WithContext(harness->origin() + ": harness.prompt_dir"));
  return c;
}

namespace {

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

// "a, b or c".
std::string OrList(const std::vector<std::string>& items) {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) {
    out += (i == 0 ? "" : (i + 1 == items.size() ? " or " : ", ")) + items[i];
  }
  return out;
}

}  // namespace

Result<std::string> HarnessConfig::SystemPrompt() const {
  const bool candidates = with_candidates();
  const std::map<std::string, std::string> values = {
      {"views", std::to_string(sim.rig.views)},
      {"view_step_deg", Number(360.0 / sim.rig.views)},
      {"step_m", Number(tools.step_m)},
      {"rho_max_m", Number(tools.rho_max_m)},
      {"margin_m", Number(tools.margin_m)},
      {"max_depth_m", Number(depth_range_m)},
      {"recall_nodes", map_image ? "the numbers on the map image"
                                 : "node i is where decision step i began, counting from 0"}};
  // The inputs this run shows, then the tools it offers, each described once.
  std::string inputs;
  for (const auto& [on, name] :
       {std::pair{candidates, "input_candidates"}, std::pair{depth_images, "input_depth"},
        std::pair{map_image, "input_map"}}) {
    if (!on) continue;
    ASSIGN_OR_RETURN(std::string t, prompts.Get(name));
    ASSIGN_OR_RETURN(std::string filled, FillTemplate(t, values, std::string(name) + ".txt"));
    inputs += "\n" + filled + "\n";
  }
  std::string tool_text;
  for (const char* tool : {"query_depth", "recall", "move_to", "stop"}) {
    if (!HasTool(tool)) continue;
    std::string name = std::string("tool_") + tool;
    if (candidates && name == "tool_query_depth") name = "tool_query_depth_candidates";
    if (candidates && name == "tool_move_to") name = "tool_move_to_candidate";
    ASSIGN_OR_RETURN(std::string t, prompts.Get(name));
    ASSIGN_OR_RETURN(std::string filled, FillTemplate(t, values, name + ".txt"));
    tool_text += (tool_text.empty() ? "" : "\n") + filled;
  }
  std::string step_end = candidates ? "a move_to_candidate" : "a move_to that executes";
  if (HasTool("stop")) step_end += ", or with stop";
  std::map<std::string, std::string> all = values;
  all["inputs"] = inputs;
  all["tools"] = tool_text;
  all["step_end"] = step_end;
  ASSIGN_OR_RETURN(std::string system, prompts.Get("system"));
  return FillTemplate(system, all, "system.txt");
}

Result<std::string> HarnessConfig::Reminder() const {
  std::vector<std::string> names;
  for (const char* tool : {"query_depth", "recall", "move_to", "stop"}) {
    if (!HasTool(tool)) continue;
    names.push_back(std::string(tool) == "move_to" && with_candidates() ? "move_to_candidate"
                                                                        : tool);
  }
  ASSIGN_OR_RETURN(std::string t, prompts.Get("reminder"));
  return FillTemplate(t, {{"tool_names", OrList(names)}}, "reminder.txt");
}

Result<std::string> HarnessConfig::StepText(const std::string& instruction, int step,
                                            const std::string& history_text) const {
  ASSIGN_OR_RETURN(std::string t, prompts.Get("step"));
  const std::string h = history != HistoryMode::kActions
                            ? ""
                            : " History: " + (history_text.empty() ? "(none yet)" : history_text);
  return FillTemplate(t,
                      {{"instruction", instruction},
                       {"step", std::to_string(step)},
                       {"max_decisions", std::to_string(sim.max_decisions)},
                       {"history", h}},
                      "step.txt");
}

Json StepTimings::ToJson() const {
  return Json{{"render_s", render_s}, {"views_s", views_s},   {"map_s", map_s},
              {"tools_s", tools_s},   {"policy_s", policy_s}, {"sink_s", sink_s}};
}

Json ToolSchemas(const HarnessConfig& c) {
  const int last = c.sim.rig.views - 1;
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
       c.with_candidates()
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
      return Status::InvalidArgument("unknown argument '" + Excerpt(k, 64) + "'");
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

Json ImagePart(const std::string& mime, const std::string& bytes, const std::string& detail) {
  Json image = {{"url", "data:" + mime + ";base64," + Base64Encode(bytes)}};
  if (!detail.empty()) image["detail"] = detail;
  return Json{{"type", "image_url"}, {"image_url", image}};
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

// What a tool call did: its result for the model and its status
// (ok | invalid | ignored) for the statistics.
struct ToolOutcome {
  Json result;
  std::string status = "ok";
};

ToolOutcome Invalid(const std::string& error) { return ToolOutcome{{{"error", error}}, "invalid"}; }

// One episode in flight (RunEpisode's state): the step loop, one handler
// per tool, and the action accounting in one place (Move).
class EpisodeRun {
 public:
  EpisodeRun(const nav::NavQuery& query, const store::Episode& ep, const HarnessConfig& c,
             vlm::Policy* policy, render::Renderer* renderer, const StepSink& sink)
      : query_(query), ep_(ep), c_(c), policy_(policy), renderer_(renderer), sink_(sink) {
    for (const auto& g : ep.goals) goals_.push_back(g.position);
  }

  Result<EpisodeResult> Run(const Pose& start) {
    pose_ = start;
    dense_ = {pose_.position};
    tools_ = ToolSchemas(c_);
    ASSIGN_OR_RETURN(system_prompt_, c_.SystemPrompt());
    ASSIGN_OR_RETURN(reminder_, c_.Reminder());
    for (int step = 0; step < c_.sim.max_decisions; ++step) {
      RETURN_IF_ERROR(Step(step));
      out_.decision_steps = step + 1;
      if (now_.stopped) {
        out_.end_reason = "stop";
        return out_;
      }
      if (out_.actions >= c_.sim.max_actions) {
        out_.end_reason = "max_actions";
        return out_;
      }
    }
    out_.end_reason = "max_decisions";
    return out_;
  }

 private:
  // What the model can do within one decision step, and what it did.
  struct StepState {
    int step = 0, turn = 0;
    bool moved = false, stopped = false;
    MovePlan plan;  // the executed move
    std::vector<nav::SubStep> substeps;
    Json recalled = Json::array();  // recall images: a user message after the tool messages
  };
  using Handler = ToolOutcome (EpisodeRun::*)(const Json& args);

  Status Step(int step) {
    now_ = StepState();
    now_.step = step;
    RETURN_IF_ERROR(PrepareViews());
    store::StepRecord rec;
    rec.episode_id = ep_.episode_id;
    rec.step = step;
    rec.pose_before = PoseJson(pose_);
    vlm::ChatRequest req;
    req.tools = tools_;
    req.messages.push_back({{"role", "system"}, {"content", system_prompt_}});
    ASSIGN_OR_RETURN(Json content, StepContent());
    req.messages.push_back({{"role", "user"}, {"content", std::move(content)}});
    for (int turn = 0; turn < c_.max_turns_per_step && !now_.moved && !now_.stopped; ++turn) {
      now_.turn = turn;
      RETURN_IF_ERROR(Turn(&req, &rec));
    }
    if (!now_.moved && !now_.stopped) Count(&out_.counters, "turn_limit_steps");
    return FinishStep(&rec);
  }

  // Renders the views at the pose and, per view on the render threads (idle
  // between renders), the safety check's body-height points, the JPEG view
  // and the depth PNG. With candidates the JPEGs show them, so the points
  // come first.
  Status PrepareViews() {
    {
      Timed t(&out_.timings.render_s);
      renderer_->RenderInto(c_.sim.rig, pose_, &obs_);
    }
    const int views = c_.sim.rig.views;
    const bool jpeg = c_.images || c_.HasTool("recall");
    const bool with_candidates = c_.with_candidates();
    std::vector<Result<std::string>> jpegs(views, std::string()), pngs(views, std::string());
    std::vector<std::vector<Marker>> markers(views);
    candidates_.clear();
    Timed t(&out_.timings.views_s);
    body_.Prepare(obs_, c_.tools);
    auto task = [&](int j, int) {
      const int k = j % views;
      switch (j / views) {
        case 0:
          body_.CollectView(obs_, k, c_.sim.rig, c_.tools);
          break;
        case 1:
          if (jpeg) jpegs[k] = EncodeJpeg(obs_.views[k], c_.jpeg_quality, markers[k]);
          break;
        default:
          if (c_.depth_images) pngs[k] = EncodeDepthPng(obs_.views[k], renderer_->max_depth_m());
      }
    };
    if (with_candidates) {
      renderer_->pool()->ParallelFor(views, task);
      candidates_ = ProposeCandidates(obs_, c_.sim.rig, body_, c_.tools, c_.candidates);
      markers = CandidateMarkers(candidates_, views);
      renderer_->pool()->ParallelFor(2 * views, [&](int j, int w) { task(j + views, w); });
    } else {
      renderer_->pool()->ParallelFor(3 * views, task);
    }
    jpegs_.assign(views, std::string());
    pngs_.assign(views, std::string());
    for (int k = 0; k < views; ++k) {
      if (!jpegs[k].ok()) return jpegs[k].status();
      if (!pngs[k].ok()) return pngs[k].status();
      jpegs_[k] = std::move(jpegs[k]).value();
      pngs_[k] = std::move(pngs[k]).value();
    }
    return Status::Ok();
  }

  // The step's user message: the step text, the views, B_t; and C_t keeps
  // the views for recall.
  Result<Json> StepContent() {
    const int step = now_.step;
    ASSIGN_OR_RETURN(std::string step_text,
                     c_.StepText(ep_.instruction_text, step, HistoryText(history_)));
    Json content = Json::array({TextPart(step_text)});
    for (int k = 0; k < c_.sim.rig.views; ++k) {
      char caption[64];
      std::snprintf(caption, sizeof(caption), "View %d (%+.0f deg):", k,
                    c_.sim.rig.ViewYaw(k) * 180 / M_PI);
      if (c_.images) {
        content.push_back(TextPart(caption));
        content.push_back(ImagePart("image/jpeg", jpegs_[k], c_.image_detail_name()));
      }
      if (c_.depth_images) {
        char depth_caption[96];
        std::snprintf(depth_caption, sizeof(depth_caption),
                      "Depth of view %d (white = near, black = %g m or more):", k,
                      renderer_->max_depth_m());
        content.push_back(TextPart(depth_caption));
        content.push_back(ImagePart("image/png", pngs_[k], c_.image_detail_name()));
      }
      if (c_.HasTool("recall") && c_.RecallCapacity() > 0) {
        recall_cache_.emplace_back(std::make_pair(step, k), std::move(jpegs_[k]));
        while (static_cast<int>(recall_cache_.size()) > c_.RecallCapacity()) {
          recall_cache_.pop_front();
        }
      }
    }
    if (c_.with_candidates()) content.push_back(TextPart(CandidateText(candidates_)));
    nodes_.push_back(pose_.position);
    if (c_.map_image) {
      MapImageOptions mo;
      mo.size_px = c_.map_size_px;
      Timed t(&out_.timings.map_s);
      ASSIGN_OR_RETURN(std::string png, DrawMapImage({nodes_, dense_, pose_}, mo));
      content.push_back(TextPart("Map image (your path so far; the numbers are recall nodes):"));
      content.push_back(ImagePart("image/png", png, c_.image_detail_name()));
    }
    return content;
  }

  // One policy turn: its answer, and every tool call of it answered.
  Status Turn(vlm::ChatRequest* req, store::StepRecord* rec) {
    EpisodeView view;
    view.episode_id = ep_.episode_id;
    view.step = now_.step;
    view.turn = now_.turn;
    view.episode = &ep_;
    view.query = &query_;
    view.pose = &pose_;
    view.observation = &obs_;
    view.rig = &c_.sim.rig;
    view.candidates = &candidates_;
    Stopwatch policy_time;
    ASSIGN_OR_RETURN(vlm::PolicyReply reply, policy_->Respond(*req, view));
    out_.timings.policy_s += policy_time.Seconds();
    rec->vlm_calls.push_back({{"turn", now_.turn},
                              {"cache_key", reply.cache_key},
                              {"usage", reply.usage},
                              {"latency_s", reply.latency_s},
                              {"attempts", reply.attempts},
                              {"cached", reply.cached}});
    // Any policy's message is judged as a server's is (a cache may hold anything).
    if (Status shape = vlm::CheckAssistantMessage(reply.message); !shape.ok()) {
      return shape.WithContext("episode " + std::to_string(ep_.episode_id) + " step " +
                               std::to_string(now_.step) + " turn " + std::to_string(now_.turn) +
                               ": the policy's answer");
    }
    const std::vector<vlm::ToolCallItem> calls = vlm::ReadToolCalls(
        reply.message, "call_" + std::to_string(now_.step) + "_" + std::to_string(now_.turn));
    // In a shape the provider takes back (a null content without calls is
    // refused on the next turn, and a cached answer would make it stick).
    req->messages.push_back(vlm::EchoedMessage(reply.message, calls));
    if (calls.empty()) {
      // Reasoning models that spend the completion budget end with "length".
      if (reply.usage.is_object() && reply.usage.value("finish_reason", Json()) == "length") {
        Count(&out_.counters, "truncated_answers");
      }
      if (vlm::IsEmptyAnswer(reply.message)) Count(&out_.counters, "empty_answers");
      Count(&out_.counters, "reminders");
      req->messages.push_back({{"role", "user"}, {"content", reminder_}});
      return Status::Ok();
    }
    Timed tools_time(&out_.timings.tools_s);
    now_.recalled = Json::array();
    for (const vlm::ToolCallItem& call : calls) {
      ToolOutcome o = Execute(call);
      const std::string& name = call.name;
      Count(&out_.counters, "calls_" + (name.empty() ? std::string("unnamed") : name));
      if (o.status == "invalid") Count(&out_.counters, "invalid_calls");
      rec->tool_calls.push_back({{"turn", now_.turn},
                                 {"id", call.id},
                                 {"name", name},
                                 {"arguments", call.arguments},
                                 {"result", o.result},
                                 {"status", o.status}});
      req->messages.push_back(
          {{"role", "tool"}, {"tool_call_id", call.id}, {"content", DumpJson(o.result)}});
    }
    // Calls past the cap are answered as refused, not asked for again (and paid for again).
    if (const size_t refused = vlm::RefusedToolCalls(reply.message); refused > 0) {
      Count(&out_.counters, "refused_calls", static_cast<int>(refused));
      now_.recalled.push_back(
          TextPart(std::to_string(refused) +
                   " more tool calls of your last answer were not run: too many "
                   "calls in one turn (at most " +
                   std::to_string(vlm::kMaxToolCallsPerAnswer) + ")."));
    }
    if (!now_.recalled.empty()) {
      req->messages.push_back({{"role", "user"}, {"content", now_.recalled}});
    }
    return Status::Ok();
  }

  // One tool call, through the table of handlers.
  ToolOutcome Execute(const vlm::ToolCallItem& call) {
    static const std::map<std::string, Handler> kHandlers = {
        {"query_depth", &EpisodeRun::QueryDepthTool},
        {"recall", &EpisodeRun::RecallTool},
        {"move_to", &EpisodeRun::MoveToTool},
        {"move_to_candidate", &EpisodeRun::MoveToCandidateTool},
        {"stop", &EpisodeRun::StopTool}};
    if (now_.moved || now_.stopped) {
      return ToolOutcome{{{"error", "ignored: the step already ended with an earlier call"}},
                         "ignored"};
    }
    if (!call.error.empty()) return Invalid(call.error);
    const std::string& name = call.name;
    const bool candidates = c_.with_candidates();
    auto handler = kHandlers.find(name);
    if (handler == kHandlers.end()) return Invalid("unknown tool '" + Excerpt(name, 64) + "'");
    if ((name == "move_to" && candidates) || (name == "move_to_candidate" && !candidates) ||
        !c_.HasTool(name == "move_to_candidate" ? "move_to" : name)) {
      return Invalid("tool '" + name + "' is not available in this run");
    }
    return (this->*handler->second)(call.arguments);
  }

  ToolOutcome QueryDepthTool(const Json& args) {
    Json points = args.is_object() ? args.value("points", Json()) : Json();
    if (!points.is_array() || points.empty() || points.size() > 16 || args.size() != 1) {
      return Invalid("query_depth takes {points: [{view, u, v}, ...]} (1 to 16 points)");
    }
    ToolOutcome o{{{"points", Json::array()}}, "ok"};
    for (const Json& p : points) {
      auto a = PointArgs(p);
      if (!a.ok()) {
        o.result["points"].push_back({{"error", a.status().message()}});
        o.status = "invalid";
        continue;
      }
      DepthSample s = QueryDepth(obs_, c_.sim.rig, body_, int((*a)[0]), (*a)[1], (*a)[2], c_.tools);
      if (!s.in_range) o.status = "invalid";
      Json point = {{"view", (*a)[0]},        {"u", (*a)[1]},     {"v", (*a)[2]},
                    {"depth_m", s.depth_m},   {"min_m", s.min_m}, {"mean_m", s.mean_m},
                    {"median_m", s.median_m}, {"valid", s.valid}};
      // As Habitat's depth sensor: a surface beyond its range reads the range.
      if (s.depth_m >= renderer_->max_depth_m() - 1e-4) {
        point["clipped"] = true;
        point["note"] = "beyond the depth sensor's range: at least this far";
      }
      // With waypoint candidates there are no pixel moves to preview.
      if (!c_.with_candidates()) point["preview"] = PlanJson(s.preview);
      o.result["points"].push_back(std::move(point));
    }
    return o;
  }

  ToolOutcome MoveToTool(const Json& args) {
    auto a = PointArgs(args);
    if (!a.ok()) return Invalid(a.status().message());
    MovePlan plan = PlanMove(obs_, c_.sim.rig, body_, int((*a)[0]), (*a)[1], (*a)[2], c_.tools);
    ToolOutcome o{PlanJson(plan), plan.reselect == Reselect::kOutOfRange ? "invalid" : "ok"};
    if (plan.execute()) {
      Move(plan);
    } else {
      Count(&out_.counters, std::string("reselect_") + ReselectName(plan.reselect));
    }
    return o;
  }

  ToolOutcome MoveToCandidateTool(const Json& args) {
    const bool shaped = args.is_object() && args.size() == 1 && args.contains("candidate") &&
                        args["candidate"].is_number_integer();
    if (!shaped) return Invalid("move_to_candidate takes {candidate}, an integer");
    const int64_t id = args["candidate"].get<int64_t>();
    if (id < 0 || id >= static_cast<int64_t>(candidates_.size())) {
      return Invalid("no candidate " + std::to_string(id) + " (this step has " +
                     std::to_string(candidates_.size()) + ")");
    }
    MovePlan plan;
    plan.theta = candidates_[id].theta;
    plan.rho = candidates_[id].rho;
    Move(plan);
    return ToolOutcome{PlanJson(plan), "ok"};
  }

  ToolOutcome StopTool(const Json&) {
    now_.stopped = true;
    out_.called_stop = true;
    out_.actions += 1;
    return ToolOutcome{{{"result", "stopped"}}, "ok"};
  }

  ToolOutcome RecallTool(const Json& args) {
    const bool shaped = args.is_object() && args.size() == 2 && args.contains("node") &&
                        args["node"].is_number_integer() && args.contains("view") &&
                        args["view"].is_number_integer();
    if (!shaped) return Invalid("recall takes {node, view}, both integers");
    const std::string node = args["node"].dump(), view = args["view"].dump();
    const std::string* image = nullptr;
    const auto key = std::make_pair(args["node"].get<int64_t>(), args["view"].get<int64_t>());
    for (const auto& [k, jpeg] : recall_cache_) {
      if (k.first == key.first && k.second == key.second) image = &jpeg;
    }
    if (image == nullptr) {
      const bool exists = key.first >= 0 && key.first <= now_.step && key.second >= 0 &&
                          key.second < c_.sim.rig.views;
      if (exists) {
        return Invalid("node " + node + " view " + view +
                       " has left the recall cache (it keeps the last " +
                       std::to_string(c_.RecallCapacity()) + " images: harness.recall_cache)");
      }
      return Invalid("no node " + node + " view " + view + " (nodes 0.." +
                     std::to_string(now_.step) + ", views 0.." +
                     std::to_string(c_.sim.rig.views - 1) + ")");
    }
    now_.recalled.push_back(TextPart("Recalled node " + node + ", view " + view + ":"));
    now_.recalled.push_back(ImagePart("image/jpeg", *image, c_.image_detail_name()));
    Count(&out_.counters, "recall_images");
    return ToolOutcome{{{"result", "node " + node + " view " + view +
                                       ": the image follows in the next user message"}},
                       "ok"};
  }

  // Executes an accepted move: turns in 15-degree actions, then forward
  // steps through try_step (nav/motion.h). The only place actions are counted.
  void Move(const MovePlan& plan) {
    now_.plan = plan;
    now_.substeps = nav::ExecuteMove(query_, plan.theta, plan.rho, &pose_);
    now_.moved = true;
    out_.actions +=
        static_cast<int>(std::lround(std::abs(plan.theta) * 180 / M_PI / nav::kTurnDeg)) +
        static_cast<int>(now_.substeps.size());
  }

  // The dense path with its distances, the pose after, the sink.
  Status FinishStep(store::StepRecord* rec) {
    for (const auto& s : now_.substeps) {
      nav::GeodesicPath g = query_.Geodesic(s.position, goals_);
      rec->path.push_back({s.position[0], s.position[1], s.position[2],
                           g.reachable ? g.distance_m : INFINITY, s.collided});
      dense_.push_back(s.position);
    }
    rec->pose_after = PoseJson(pose_);
    rec->actions = out_.actions;
    history_.push_back(HistoryLine(now_.step, now_.moved, now_.stopped, now_.plan, now_.substeps));
    Timed t(&out_.timings.sink_s);
    return sink_(*rec);
  }

  const nav::NavQuery& query_;
  const store::Episode& ep_;
  const HarnessConfig& c_;
  vlm::Policy* policy_;
  render::Renderer* renderer_;
  const StepSink& sink_;
  std::vector<Vec3> goals_;
  Json tools_;
  std::string system_prompt_, reminder_;

  Pose pose_;
  EpisodeResult out_;
  render::Observation obs_;
  BodyPoints body_;  // the step's body-height points, shared by all its plans
  std::vector<std::string> jpegs_, pngs_;
  std::vector<Candidate> candidates_;
  std::vector<std::string> history_;  // one line per past step (harness.history)
  std::vector<Vec3> nodes_;           // pose of each decision node (B_t)
  std::vector<Vec3> dense_;           // the dense path so far (B_t)
  std::deque<std::pair<std::pair<int64_t, int64_t>, std::string>> recall_cache_;  // C_t
  StepState now_;
};

}  // namespace

Result<EpisodeResult> RunEpisode(const sim::SceneSession& session, const nav::NavQuery& query,
                                 const store::Episode& ep, const HarnessConfig& c,
                                 vlm::Policy* policy, render::Renderer* renderer,
                                 const StepSink& sink) {
  Pose start{ep.start_position, nav::YawFromQuaternion(ep.start_rotation)};
  auto snapped = session.Snap(query, start, c.sim.max_snap_m);
  if (!snapped.ok())
    return snapped.status().WithContext("episode " + std::to_string(ep.episode_id));
  EpisodeRun run(query, ep, c, policy, renderer, sink);
  return run.Run(snapped->pose);
}

}  // namespace agnav::agent
