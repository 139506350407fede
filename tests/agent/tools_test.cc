#include "agent/tools.h"

#include <cmath>

#include "tests/scene_builder.h"
#include "tests/test_util.h"

namespace agnav::agent {
namespace {

render::Rig OneView() {
  render::Rig rig;
  rig.views = 1;
  rig.camera.width = 64;
  rig.camera.height = 64;
  return rig;
}

render::Observation See(const SceneMesh& mesh, const render::Rig& rig) {
  auto scene = render::RenderScene::Build(mesh, "test");
  EXPECT_TRUE(scene.ok());
  render::Renderer r(**scene, render::RenderOptions{});
  return r.Render(rig, Pose{{0, 0, 0}, 0});
}

// Pixel (32, 48) of a 64 x 64, HFOV 90 view from 1.25 m: centre (0.5078, 0.7578),
// ray (0.015625, -0.515625, -1) per unit z-depth, so the floor is hit at
// z-depth 1.25 / 0.515625 = 2.4242 m, 0.0379 m to the right.
constexpr double kDepth = 1.25 / 0.515625;

TEST(ToolsTest, MoveToOnAnOpenFloorMatchesTheClosedForm) {
  render::Rig rig = OneView();
  auto obs = See(testing::SceneBuilder().Floor(-20, -20, 20, 20).Build(), rig);
  ToolConfig c;
  MovePlan p = PlanMove(obs, rig, 0, 0.5, 0.75, c);
  ASSERT_TRUE(p.execute()) << p.Describe();
  double x = 0.015625 * kDepth;
  EXPECT_NEAR(p.target_distance_m, std::hypot(x, kDepth), 1e-3);
  EXPECT_NEAR(p.theta, std::atan2(-x, kDepth), 1e-4);
  EXPECT_DOUBLE_EQ(p.rho, 1.75);  // 0.25 floor((2.4245 - 0.5) / 0.25)
  // The preview of query_depth is exactly what move_to does.
  DepthSample s = QueryDepth(obs, rig, 0, 0.5, 0.75, c);
  EXPECT_NEAR(s.depth_m, kDepth, 1e-3);
  EXPECT_EQ(s.valid, 25);
  EXPECT_EQ(s.preview.rho, p.rho);
  EXPECT_EQ(s.preview.theta, p.theta);
  // rho clipping at rho_max_m, and too short after the margin.
  c.rho_max_m = 1.0;
  EXPECT_DOUBLE_EQ(PlanMove(obs, rig, 0, 0.5, 0.75, c).rho, 1.0);
  c = ToolConfig{};
  c.margin_m = 2.3;
  EXPECT_EQ(PlanMove(obs, rig, 0, 0.5, 0.75, c).reselect, Reselect::kTooShort);
  // Out of range and invalid depth (the empty sky above the horizon).
  c = ToolConfig{};
  EXPECT_EQ(PlanMove(obs, rig, 1, 0.5, 0.75, c).reselect, Reselect::kOutOfRange);
  EXPECT_EQ(PlanMove(obs, rig, 0, 1.5, 0.75, c).reselect, Reselect::kOutOfRange);
  EXPECT_EQ(PlanMove(obs, rig, 0, 0.5, 0.1, c).reselect, Reselect::kInvalidDepth);
  EXPECT_FALSE(QueryDepth(obs, rig, 0, -0.1, 0.5, c).in_range);
}

TEST(ToolsTest, SafetyCheckBlocksBodyHeightAndPassesUnderTableBand) {
  render::Rig rig = OneView();
  // A post 0.1 m wide from 0.2 to 1.0 m high, its face 0.95 m ahead, just
  // right of the ray to the target (which passes at x = 0.015 there).
  auto obs = See(testing::SceneBuilder()
                     .Floor(-20, -20, 20, 20)
                     .Box({0.02f, 0.2f, -1.05f}, {0.12f, 1.0f, -0.95f})
                     .Build(),
                 rig);
  ToolConfig c;
  MovePlan p = PlanMove(obs, rig, 0, 0.5, 0.75, c);
  ASSERT_EQ(p.reselect, Reselect::kBlocked) << p.Describe();
  EXPECT_NEAR(p.blocked_at_m, 0.95, 0.02);
  EXPECT_NE(p.Describe().find("blocked at 0.9"), std::string::npos);
  // With the obstacle band above the post's top (a table-height band), it passes.
  c.body_min_m = 1.1;
  EXPECT_TRUE(PlanMove(obs, rig, 0, 0.5, 0.75, c).execute());
  // A narrower agent slips past on the left.
  c = ToolConfig{};
  c.agent_radius_m = 0.01;
  EXPECT_TRUE(PlanMove(obs, rig, 0, 0.5, 0.75, c).execute());
}

// The free-space proposer on an open floor: every direction is free to
// rho_max, so suppression keeps straight ahead and then the nearest
// directions 15 degrees apart (ties: left before right). A box 2 m ahead
// blocks the bins within 9 degrees of ahead (corridor radius 0.1 against its
// 0.5 m face and sides), so ahead is only 1.5 m free (2 - margin) and the
// longest moves are 12 degrees either side and then 15 degrees apart.
TEST(ToolsTest, CandidatesAreTheLongestFreeDirectionsFifteenDegreesApart) {
  render::Rig rig;  // 4 views of 90 degrees
  rig.camera.width = rig.camera.height = 128;
  ToolConfig c;
  CandidateOptions o;
  auto degrees = [](const std::vector<Candidate>& cs) {
    std::vector<long> out;
    for (const Candidate& k : cs) out.push_back(std::lround(k.theta * 180 / M_PI));
    return out;
  };
  {
    auto obs = See(testing::SceneBuilder().Floor(-20, -20, 20, 20).Build(), rig);
    BodyPoints body;
    body.Build(obs, rig, c);
    std::vector<Candidate> cs = ProposeCandidates(obs, rig, body, c, o);
    EXPECT_EQ(degrees(cs), (std::vector<long>{0, 15, 30, -30, -15}));
    for (const Candidate& k : cs) {
      EXPECT_DOUBLE_EQ(k.rho, 3.0);
      EXPECT_EQ(k.view, 0);
      // The marker is where the floor point 3 m out along theta shows.
      const double z = 3.0 * std::cos(k.theta), x = -3.0 * std::sin(k.theta);
      EXPECT_NEAR(k.u, 0.5 + 0.5 * x / z, 1e-9);
      EXPECT_NEAR(k.v, 0.5 + 0.5 * 1.25 / z, 1e-9);
    }
  }
  auto obs = See(testing::SceneBuilder()
                     .Floor(-20, -20, 20, 20)
                     .Box({-0.25f, 0, -2.5f}, {0.25f, 1.2f, -2.0f})
                     .Build(),
                 rig);
  BodyPoints body;
  body.Build(obs, rig, c);
  std::vector<Candidate> cs = ProposeCandidates(obs, rig, body, c, o);
  EXPECT_EQ(degrees(cs), (std::vector<long>{12, 27, 42, -27, -12}));
  o.max_candidates = 8;
  o.nms_deg = 45;  // farther apart: 12 first (left wins the tie with -12), then -33, 57, ...
  cs = ProposeCandidates(obs, rig, body, c, o);
  EXPECT_EQ(degrees(cs).front(), 12);
  for (size_t i = 1; i < cs.size(); ++i) {
    EXPECT_GE(std::abs(std::remainder(cs[i].theta - cs[i - 1].theta, 2 * M_PI)),
              45 * M_PI / 180 - 1e-9);
  }
}

// Regression: the body points were collected out to rho_max + radius (3.1
// m) but the proposer tests rho_max + margin (3.5 m): an obstacle 3.3 m
// ahead was not seen, and the move ahead came 0.3 m short of its margin.
TEST(ToolsTest, ACandidateKeepsItsMarginFromAnObstacleJustBeyondRhoMax) {
  render::Rig rig;
  rig.camera.width = rig.camera.height = 128;
  ToolConfig c;
  CandidateOptions o;
  auto obs = See(testing::SceneBuilder()
                     .Floor(-20, -20, 20, 20)
                     .Box({-1.0f, 0, -3.6f}, {1.0f, 1.2f, -3.3f})
                     .Build(),
                 rig);
  BodyPoints body;
  body.Build(obs, rig, c);
  // The proposer's corridor ahead (rho_max + margin) meets the box's face.
  EXPECT_NEAR(body.FirstBlocker(0, c.rho_max_m + c.margin_m, c.agent_radius_m), 3.3, 0.06);
  o.nms_deg = 0;
  o.max_candidates = 32;
  for (const Candidate& k : ProposeCandidates(obs, rig, body, c, o)) {
    if (std::abs(k.theta) < 10 * M_PI / 180) {
      EXPECT_LE(k.rho, 2.75) << k.theta;
    }
  }
}

TEST(ToolsTest, DepthStatisticsAtADepthEdge) {
  render::Rig rig = OneView();
  // A wall 2 m ahead covering the left half of the view (x < 0).
  auto obs = See(testing::SceneBuilder().Quad({-10, -5, -2}, {10, 0, 0}, {0, 20, 0}).Build(), rig);
  ToolConfig c;
  // Pixel 32 is the first column right of the edge: its 5x5 window spans
  // columns 30..34, two of them on the wall.
  DepthSample s = QueryDepth(obs, rig, 0, 32.5 / 64, 0.3, c);
  EXPECT_EQ(s.depth_m, 0);  // nothing behind the edge within 10 m
  EXPECT_EQ(s.valid, 10);
  EXPECT_NEAR(s.min_m, 2.0, 1e-4);
  EXPECT_NEAR(s.median_m, 2.0, 1e-4);
  EXPECT_EQ(s.preview.reselect, Reselect::kInvalidDepth);
}

}  // namespace
}  // namespace agnav::agent
