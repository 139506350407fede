#include "nav/motion.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "base/file.h"
#include "tests/scene_builder.h"
#include "tests/test_util.h"

namespace agnav::nav {
namespace {

using Json = nlohmann::json;

TEST(MotionTest, YawConventions) {
  // Hand-computed pure-yaw quaternions [x, y, z, w] (regression: this test
  // used to compare YawFromQuaternion with its own formula).
  const double h = std::sqrt(0.5);
  EXPECT_NEAR(YawFromQuaternion({0, 0, 0, 1}), 0.0, 1e-12);
  EXPECT_NEAR(YawFromQuaternion({0, h, 0, h}), M_PI / 2, 1e-12);    // 90 degrees left
  EXPECT_NEAR(YawFromQuaternion({0, -h, 0, h}), -M_PI / 2, 1e-12);  // 90 degrees right
  EXPECT_NEAR(YawFromQuaternion({0, 1, 0, 0}), M_PI, 1e-12);        // turned around: +pi, not -pi
  // -q is the same rotation as q: 2 atan2(-h, -h) = -270 degrees wraps to +90.
  EXPECT_NEAR(YawFromQuaternion({0, -h, 0, -h}), M_PI / 2, 1e-12);
  // w < 0: 2 atan2(y, w) = 199.387 degrees, wrapped to -160.613 degrees.
  EXPECT_NEAR(YawFromQuaternion({0, 0.9857222714611324, 0, -0.168379344177086}),
              -160.6127918859706 * M_PI / 180, 1e-9);
  Vec3 f = Forward(0);
  EXPECT_EQ(f[2], -1);
  Vec3 left = Forward(M_PI / 2);  // turned left (counter-clockwise from above): facing -X
  EXPECT_NEAR(left[0], -1, 1e-12);
  EXPECT_NEAR(WrapAngle(3 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(WrapAngle(-M_PI), M_PI, 1e-12);
}

TEST(MotionTest, MoveToTurnsThenTakesWholeSteps) {
  auto nm = NavMesh::Bake(testing::SceneBuilder().Floor(-5, -5, 5, 5).Build(), NavMeshSettings{});
  auto q = NavQuery::Create(**nm);
  AgentState s{{0, 0, 0}, 0};
  auto steps = ExecuteMove(**q, M_PI / 2, 1.1, &s);  // 90 deg left, 1.1 m -> 4 steps
  ASSERT_EQ(steps.size(), 4u);
  for (size_t i = 0; i < steps.size(); ++i) {
    EXPECT_NEAR(steps[i].position[0], -0.25 * (i + 1), 1e-5);
    EXPECT_NEAR(steps[i].position[2], 0, 1e-5);
    EXPECT_FALSE(steps[i].collided);
  }
  EXPECT_TRUE(ExecuteMove(**q, 0, 0.2, &s).empty());
  // Walking into the boundary: the last steps collide and stop at the edge.
  AgentState t{{0, 0, 0}, 0};
  auto into = ExecuteMove(**q, 0, 6.0, &t);
  ASSERT_EQ(into.size(), 24u);
  EXPECT_TRUE(into.back().collided);
  EXPECT_NEAR(into.back().position[2], -4.875, 0.03);
}

// Regression: floor(rho / 0.25) was cast to int unchecked, so an infinite or
// huge rho (from Python, say) was undefined behaviour.
TEST(MotionTest, AHugeRhoIsCappedAndANanRhoIsNoMove) {
  auto nm = NavMesh::Bake(testing::SceneBuilder().Floor(-5, -5, 5, 5).Build(), NavMeshSettings{});
  auto q = NavQuery::Create(**nm);
  for (double rho : {1e300, double(INFINITY)}) {
    AgentState s{{0, 0, 0}, 0};
    EXPECT_EQ(ExecuteMove(**q, 0, rho, &s).size(), size_t(kMaxMoveSteps));
  }
  AgentState s{{0, 0, 0}, 0};
  EXPECT_TRUE(ExecuteMove(**q, 0, NAN, &s).empty());
  EXPECT_TRUE(ExecuteMove(**q, 0, -3, &s).empty());
}

// The convention test on real data: replaying the ground-truth actions of
// the 100 R2R-CE episodes on an open flat floor reproduces the gt (x, z)
// locations up to each episode's first sliding step. This pins the yaw
// sign, the quaternion order and the -Z forward axis.
TEST(MotionTest, GtActionReplayReproducesR2rCeLocations) {
  Json eps =
      Json::parse(*ReadGzipFile(testing::SharedData("r2r_ce/OpenNav_R2R-CE_100_bertidx.json.gz")));
  Json gt = Json::parse(*ReadGzipFile(testing::SharedData("r2r_ce/val_unseen_gt.json.gz")));
  int compared = 0, episodes = 0;
  for (const Json& e : eps["episodes"]) {
    const Json& g = gt[std::to_string(e["episode_id"].get<int>())];
    std::vector<std::array<double, 3>> locs =
        g["locations"].get<std::vector<std::array<double, 3>>>();
    float x0 = 1e9, x1 = -1e9, z0 = 1e9, z1 = -1e9;
    for (const auto& p : locs) {
      x0 = std::min<float>(x0, p[0]);
      x1 = std::max<float>(x1, p[0]);
      z0 = std::min<float>(z0, p[2]);
      z1 = std::max<float>(z1, p[2]);
    }
    Vec3 start = e["start_position"].get<Vec3>();
    auto scene =
        testing::SceneBuilder().Floor(x0 - 3, z0 - 3, x1 + 3, z1 + 3, float(start[1])).Build();
    auto nm = NavMesh::Bake(scene, NavMeshSettings{});
    ASSERT_OK_R(nm);
    auto q = NavQuery::Create(**nm);
    AgentState s{start, YawFromQuaternion(e["start_rotation"].get<std::array<double, 4>>())};
    size_t k = 0;  // index into locs of the last position reached
    bool slid = false;
    for (int a : g["actions"]) {
      double yaw_before = s.yaw;
      auto step = Apply(**q, static_cast<Action>(a), &s);
      if (!step || slid) continue;
      ++k;
      // Dead reckoning from the previous gt location tells a sliding step.
      Vec3 f = Forward(yaw_before);
      double ex = locs[k - 1][0] + 0.25 * f[0], ez = locs[k - 1][2] + 0.25 * f[2];
      if (std::hypot(locs[k][0] - ex, locs[k][2] - ez) > 1e-4) {
        slid = true;
        continue;
      }
      ASSERT_FALSE(step->collided) << "episode " << e["episode_id"] << " step " << k;
      ASSERT_NEAR(step->position[0], locs[k][0], 1e-4)
          << "episode " << e["episode_id"] << " step " << k;
      ASSERT_NEAR(step->position[2], locs[k][2], 1e-4)
          << "episode " << e["episode_id"] << " step " << k;
      ++compared;
    }
    ++episodes;
  }
  EXPECT_EQ(episodes, 100);
  // 3611 of 3638 forward steps dead-reckon exactly (r2r_format.md); those
  // before each episode's first sliding step (3034) are compared.
  EXPECT_GT(compared, 3000);
  std::printf("compared %d forward steps over %d episodes\n", compared, episodes);
}

}  // namespace
}  // namespace agnav::nav
