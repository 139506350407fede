#include "agent/harness.h"
#include "agent/policies.h"

#include <stb/stb_image.h>

#include <functional>

#include "agent/images.h"
#include "base/base64.h"
#include "nav/motion.h"
#include "nav/scene_nav.h"
#include "tests/scene_builder.h"
#include "tests/test_util.h"

namespace agnav::agent {
namespace {

// A policy that answers from a script of (step, turn) -> assistant message,
// and keeps every request it got.
class ScriptedPolicy : public vlm::Policy {
 public:
  using Script = std::function<Json(int step, int turn)>;
  explicit ScriptedPolicy(Script s) : script_(std::move(s)) {}
  std::string name() const override { return "scripted"; }
  Result<vlm::PolicyReply> Respond(const vlm::ChatRequest& request,
                                   const vlm::AskedAt& v) override {
    requests.push_back(request.messages);
    vlm::PolicyReply r;
    r.message = script_(v.step, v.turn);
    r.message["role"] = "assistant";
    return r;
  }
  std::vector<Json> requests;

 private:
  Script script_;
};

Json Calls(std::vector<std::pair<std::string, Json>> calls) {
  Json tc = Json::array();
  int i = 0;
  for (auto& [name, args] : calls) {
    tc.push_back({{"id", "c" + std::to_string(i++)},
                  {"type", "function"},
                  {"function", {{"name", name}, {"arguments", args.dump()}}}});
  }
  return Json{{"content", nullptr}, {"tool_calls", tc}};
}

std::unique_ptr<sim::SceneSession> Room() {
  store::ScenePack pack;
  pack.mesh =
      testing::SceneBuilder().Floor(-6, -6, 6, 6).Box({-6, 0, -6.2f}, {6, 2.5f, -6}).Build();
  nav::SceneNavReport report;
  EXPECT_TRUE(nav::AddNavMesh(nav::SceneNavOptions{}, &pack, &report).ok());
  auto s = sim::SceneSession::FromPack(std::move(pack), "room", "room.agscene");
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return std::move(s).value();
}

store::Episode Walk() {
  store::Episode e;
  e.episode_id = 3;
  e.instruction_text = "Walk to the far wall.";
  e.start_position = {0, 0, 2};
  e.goals = {{{0, 0, -4}, 3.0}};
  return e;
}

HarnessConfig Config() {
  HarnessConfig c;
  c.sim.rig.camera.width = c.sim.rig.camera.height = 96;
  c.prompts = *PromptTemplates::Load("");
  c.sim.max_decisions = 4;
  return c;
}

// The image of a user content part, decoded from its data URL.
std::string ImageBytes(const Json& part) {
  std::string url = part["image_url"]["url"];
  return *Base64Decode(url.substr(url.find(',') + 1));
}

TEST(HarnessTest, RecallReturnsTheImageOfThatNodeAndViewAfterTheToolMessages) {
  auto session = Room();
  auto query = session->NewQuery();
  render::Renderer renderer(session->render_scene(), render::RenderOptions{});
  ScriptedPolicy policy([](int step, int turn) {
    if (step == 0) return Calls({{"move_to", {{"view", 0}, {"u", 0.5}, {"v", 0.8}}}});
    if (turn == 0) {
      return Calls(
          {{"recall", {{"node", 0}, {"view", 1}}}, {"recall", {{"node", 5}, {"view", 0}}}});
    }
    return Calls({{"stop", Json::object()}});
  });
  std::vector<store::StepRecord> steps;
  auto r = RunEpisode(*session, **query, Walk(), Config(), &policy, &renderer,
                      [&](const store::StepRecord& s) {
                        steps.push_back(s);
                        return Status::Ok();
                      });
  ASSERT_OK_R(r);
  EXPECT_EQ(r->end_reason, "stop");
  ASSERT_EQ(steps.size(), 2u);
  ASSERT_EQ(policy.requests.size(), 3u);
  // Step 0's prompt: system, then one user message with the step text, four
  // captioned views and the map image.
  const Json& step0 = policy.requests[0];
  ASSERT_EQ(step0.size(), 2u);
  const Json& parts = step0[1]["content"];
  ASSERT_EQ(parts.size(), 1u + 2 * 4 + 2);
  EXPECT_EQ(parts[3]["text"], "View 1 (+90 deg):");
  const std::string view1_at_node0 = ImageBytes(parts[4]);
  EXPECT_EQ(view1_at_node0.substr(0, 2), "\xFF\xD8");  // a JPEG
  // Step 1, turn 1: tool messages for both calls, then the recalled image.
  const Json& turn1 = policy.requests[2];
  const Json& tool_a = turn1[turn1.size() - 3];
  const Json& tool_b = turn1[turn1.size() - 2];
  EXPECT_EQ(tool_a["role"], "tool");
  EXPECT_EQ(tool_a["tool_call_id"], "c0");
  EXPECT_EQ(tool_b["tool_call_id"], "c1");
  EXPECT_NE(tool_b["content"].get<std::string>().find("no node 5 view 0"), std::string::npos);
  const Json& user = turn1.back();
  EXPECT_EQ(user["role"], "user");
  EXPECT_EQ(user["content"][0]["text"], "Recalled node 0, view 1:");
  EXPECT_EQ(ImageBytes(user["content"][1]), view1_at_node0);
  EXPECT_EQ(r->counters["recall_images"], 1);
  EXPECT_EQ(r->counters["invalid_calls"], 1);
  // No textual history by default (the paper's memory is the map image and
  // recall): step 1's text is step 0's but for the numbers.
  const std::string text0 = policy.requests[0][1]["content"][0]["text"];
  const std::string text1 = policy.requests[1][1]["content"][0]["text"];
  EXPECT_EQ(text1.find("History"), std::string::npos) << text1;
  std::string renumbered = text0;
  renumbered.replace(renumbered.find("step 0 of"), 9, "step 1 of");
  EXPECT_EQ(text1, renumbered);
  // harness.history: actions adds a line per earlier step (agnav's option).
  HarnessConfig with_history = Config();
  with_history.history = agent::HistoryMode::kActions;
  ScriptedPolicy told = policy;
  told.requests.clear();
  ASSERT_OK_R(RunEpisode(*session, **query, Walk(), with_history, &told, &renderer,
                         [](const store::StepRecord&) { return Status::Ok(); }));
  EXPECT_NE(
      told.requests[1][1]["content"][0]["text"].get<std::string>().find("History: step 0: turned"),
      std::string::npos);

  // By default C_t holds the whole episode; with a smaller bound, an image
  // that left it is said to have left (not to be missing).
  EXPECT_EQ(Config().RecallCapacity(), 4 * 4);
  HarnessConfig small = Config();
  small.recall_cache = 4;  // step 1's four views push out step 0's
  ScriptedPolicy again = policy;
  again.requests.clear();
  auto evicted = RunEpisode(*session, **query, Walk(), small, &again, &renderer,
                            [](const store::StepRecord&) { return Status::Ok(); });
  ASSERT_OK_R(evicted);
  const Json& late = again.requests[2];
  const std::string said = late[late.size() - 2]["content"];  // the answer to recall(0, 1)
  EXPECT_NE(said.find("node 0 view 1 has left the recall cache (it keeps the last 4 images"),
            std::string::npos)
      << said;
}

TEST(HarnessTest, DisabledToolsAreNotOfferedAndCallingOneIsAnError) {
  auto session = Room();
  auto query = session->NewQuery();
  render::Renderer renderer(session->render_scene(), render::RenderOptions{});
  HarnessConfig c = Config();
  c.enabled_tools = {"move_to", "stop"};
  c.map_image = false;
  c.images = false;
  ScriptedPolicy policy([](int, int turn) {
    if (turn == 0)
      return Calls({{"query_depth", {{"points", {{{"view", 0}, {"u", 0.5}, {"v", 0.5}}}}}}});
    return Calls({{"stop", Json::object()}});
  });
  auto r = RunEpisode(*session, **query, Walk(), c, &policy, &renderer,
                      [](const store::StepRecord&) { return Status::Ok(); });
  ASSERT_OK_R(r);
  Json schemas = ToolSchemas(c);
  ASSERT_EQ(schemas.size(), 2u);
  EXPECT_EQ(schemas[0]["function"]["name"], "move_to");
  EXPECT_EQ(r->counters["invalid_calls"], 1);
  EXPECT_EQ(policy.requests[0][1]["content"].size(), 1u);  // text only: no views, no map
  const Json& tool = policy.requests[1].back();
  EXPECT_NE(tool["content"].get<std::string>().find("not available"), std::string::npos);
}

TEST(HarnessTest, TheTurnLimitEndsAStepWithoutMoving) {
  auto session = Room();
  auto query = session->NewQuery();
  render::Renderer renderer(session->render_scene(), render::RenderOptions{});
  HarnessConfig c = Config();
  c.max_turns_per_step = 3;
  c.sim.max_decisions = 2;
  ScriptedPolicy policy([](int, int) { return Json{{"content", "thinking..."}}; });
  std::vector<store::StepRecord> steps;
  auto r =
      RunEpisode(*session, **query, Walk(), c, &policy, &renderer, [&](const store::StepRecord& s) {
        steps.push_back(s);
        return Status::Ok();
      });
  ASSERT_OK_R(r);
  EXPECT_EQ(r->end_reason, "max_decisions");
  EXPECT_EQ(r->counters["reminders"], 6);
  EXPECT_EQ(r->counters["turn_limit_steps"], 2);
  EXPECT_EQ(steps[1].pose_after, steps[0].pose_before);  // never moved
  EXPECT_EQ(policy.requests.size(), 6u);
}

// Table 3's waypoint row: the model gets move_to_candidate instead of
// move_to, the candidates listed in the step prompt and drawn on the views;
// a candidate id executes its (theta, rho); a bad id or move_to is an error.
TEST(HarnessTest, CandidateActionExecutesThePickedCandidate) {
  auto session = Room();
  auto query = session->NewQuery();
  render::Renderer renderer(session->render_scene(), render::RenderOptions{});
  HarnessConfig c = Config();
  c.action = agent::ActionMode::kCandidates;
  c.prompts = *PromptTemplates::Load("");
  ASSERT_OK(c.Validate());
  std::vector<Candidate> offered;
  ScriptedPolicy policy([&](int step, int turn) {
    if (step == 0 && turn == 0) {
      return Calls({{"move_to", {{"view", 0}, {"u", 0.5}, {"v", 0.8}}},
                    {"move_to_candidate", {{"candidate", 99}}}});
    }
    if (step == 0) return Calls({{"move_to_candidate", {{"candidate", 0}}}});
    return Calls({{"stop", Json::object()}});
  });
  // Keep what the harness offered at step 0 (the policy sees it in EpisodeView).
  class Spy : public HarnessPolicy {
   public:
    Spy(vlm::Policy* inner, std::vector<Candidate>* out) : inner_(inner), out_(out) {}
    std::string name() const override { return "spy"; }
    Result<vlm::PolicyReply> RespondTo(const vlm::ChatRequest& r, const EpisodeView& v) override {
      if (v.step == 0) *out_ = *v.candidates;
      return inner_->Respond(r, v);
    }
    vlm::Policy* inner_;
    std::vector<Candidate>* out_;
  } spy(&policy, &offered);
  std::vector<store::StepRecord> steps;
  auto r =
      RunEpisode(*session, **query, Walk(), c, &spy, &renderer, [&](const store::StepRecord& s) {
        steps.push_back(s);
        return Status::Ok();
      });
  ASSERT_OK_R(r);
  Json schemas = ToolSchemas(c);
  std::vector<std::string> names;
  for (const Json& t : schemas) names.push_back(t["function"]["name"]);
  EXPECT_EQ(names,
            (std::vector<std::string>{"query_depth", "recall", "move_to_candidate", "stop"}));
  EXPECT_EQ(r->counters["invalid_calls"], 2);  // move_to, and candidate 99
  ASSERT_FALSE(offered.empty());
  // The prompt lists them; the system prompt is the candidates one.
  const Json& user = policy.requests[0][1]["content"];
  bool listed = false;
  for (const Json& part : user) {
    if (part.value("type", "") == "text" &&
        part["text"].get<std::string>().find("Candidate moves") != std::string::npos) {
      listed = true;
    }
  }
  EXPECT_TRUE(listed);
  EXPECT_NE(policy.requests[0][0]["content"].get<std::string>().find("move_to_candidate"),
            std::string::npos);
  // Candidate 0 was executed: turn by its theta, walk its rho.
  ASSERT_GE(steps.size(), 1u);
  EXPECT_NEAR(steps[0].pose_after["yaw"].get<double>(),
              nav::WrapAngle(steps[0].pose_before["yaw"].get<double>() + offered[0].theta), 1e-9);
  double walked = 0;
  Vec3 prev = steps[0].pose_before["position"].get<Vec3>();
  for (const auto& p : steps[0].path) {
    walked += std::hypot(p[0].get<double>() - prev[0], p[2].get<double>() - prev[2]);
    prev = {p[0].get<double>(), p[1].get<double>(), p[2].get<double>()};
  }
  EXPECT_NEAR(walked, offered[0].rho, 1e-6);  // open floor: no sliding
  EXPECT_EQ(r->end_reason, "stop");
}

// The oracle climbs a staircase (0.17 m risers, 0.3 m treads) through
// move_to on rendered pixels: the navmesh joins the floors (nav's
// climb_test) and the motion model steps up it.
TEST(HarnessTest, TheOracleClimbsAStaircaseThroughMoveTo) {
  testing::SceneBuilder b;
  b.Floor(0, 0, 3, 3);
  const int steps = 6;
  for (int i = 0; i < steps; ++i) {
    const float x = 3 + 0.3f * i, y = 0.17f * i;
    b.Quad({x, y, 3}, {0, 0, -3}, {0, 0.17f, 0});
    b.Floor(x, 0, x + 0.3f, 3, y + 0.17f);
  }
  b.Floor(4.8f, 0, 8.8f, 3, 1.02f);
  b.Box({-0.2f, 0, -0.2f}, {9, 3.5f, 0});  // walls along the sides, for something to see
  b.Box({-0.2f, 0, 3}, {9, 3.5f, 3.2f});
  store::ScenePack pack;
  pack.mesh = b.Build();
  nav::SceneNavReport report;
  ASSERT_OK(nav::AddNavMesh(nav::SceneNavOptions{}, &pack, &report));
  EXPECT_EQ(report.islands, 1);
  auto session = sim::SceneSession::FromPack(std::move(pack), "stairs", "stairs.agscene");
  ASSERT_OK_R(session);
  auto query = (*session)->NewQuery();
  ASSERT_OK_R(query);
  render::Renderer renderer((*session)->render_scene(), render::RenderOptions{});
  store::Episode e;
  e.episode_id = 9;
  e.instruction_text = "Go up the stairs and stop on the landing.";
  e.start_position = {1, 0, 1.5};
  e.start_rotation = {0, -std::sin(M_PI / 4), 0, std::cos(M_PI / 4)};  // facing +x
  e.goals = {{{7.5, 1.02, 1.5}, 3.0}};
  HarnessConfig c = Config();
  c.sim.max_decisions = 12;
  OracleOptions oo;
  oo.tools = c.tools;
  auto oracle = NewOraclePolicy(oo);
  std::vector<store::StepRecord> recorded;
  auto r = RunEpisode(**session, **query, e, c, oracle.get(), &renderer,
                      [&](const store::StepRecord& s) {
                        recorded.push_back(s);
                        return Status::Ok();
                      });
  ASSERT_OK_R(r);
  EXPECT_EQ(r->end_reason, "stop");
  ASSERT_FALSE(recorded.empty());
  const Json& last = recorded.back().pose_after["position"];
  EXPECT_GT(last[1].get<double>(), 0.9) << last.dump();  // up on the landing
  int moves = 0;
  for (const auto& s : recorded) {
    for (const Json& call : s.tool_calls)
      moves += call["name"] == "move_to" && call["status"] == "ok";
  }
  EXPECT_GE(moves, 2);
}

TEST(MapImageTest, NodesAreWhereTheyWereAndNumberedFromZero) {
  MapInput in;
  in.nodes = {{0, 0, 0}, {2, 0, 0}};
  in.path = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  in.pose = {{2, 0, 0}, 0};
  MapImageOptions o;  // 384 px; extent max(2, 6) * 1.2 = 7.2 m, centred at x = 1
  auto png = DrawMapImage(in, o);
  ASSERT_OK_R(png);
  int w = 0, h = 0, n = 0;
  unsigned char* px = stbi_load_from_memory(reinterpret_cast<const unsigned char*>(png->data()),
                                            static_cast<int>(png->size()), &w, &h, &n, 3);
  ASSERT_NE(px, nullptr);
  ASSERT_EQ(w, 384);
  auto at = [&](int x, int y) {
    const unsigned char* p = px + 3 * (size_t(y) * w + x);
    return std::array<int, 3>{p[0], p[1], p[2]};
  };
  // Node 0 at x = (0 - 1) * 384 / 7.2 + 192 = 138.7, y = 192: its red disc
  // (left of the white label).
  auto node = at(133, 192);
  EXPECT_GT(node[0], 150);
  EXPECT_LT(node[1], 90);
  // Far from everything: white.
  EXPECT_EQ(at(192, 40), (std::array<int, 3>{255, 255, 255}));
  stbi_image_free(px);
  // Deterministic bytes.
  EXPECT_EQ(*DrawMapImage(in, o), *png);
}

}  // namespace
}  // namespace agnav::agent
