// Queries as habitat-sim's PathFinder answers them (nav/query.h, kHabitat),
// each against a closed form or an independent computation.
#include <DetourNavMesh.h>

#include <Eigen/Core>
#include <cmath>
#include <limits>

#include "nav/query.h"
#include "tests/nav/world.h"
#include "tests/scene_builder.h"
#include "tests/test_util.h"

namespace agnav::nav {
namespace {

// Where the navmesh of the floor [-5, 5]^2 ends along +x at z = 0 (its
// eroded edge), from a point beside it (within the 2 m snapping box).
double EdgeX(const NavQuery& q, double y) { return q.SnapPoint({6, y, 0}).point[0]; }

TEST(HabitatQueryTest, AGoalAboveTheFloorGivesHabitatsDistance) {
  // habitat passes the requested start and end to findStraightPath, and
  // Detour keeps a requested point's height inside its polygon: the straight
  // path climbs to the goal. agnav once passed the snapped points (4.0 here).
  testing::NavWorld w = testing::MakeNavWorld(testing::SceneBuilder().Floor(-5, -5, 5, 5).Build());
  const double h = *w.query->FloorHeight({0, 0, 0});
  GeodesicPath p = w.query->Geodesic({-2, h, 0}, {{2, h + 0.4, 0}});
  ASSERT_TRUE(p.reachable);
  EXPECT_NEAR(p.distance_m, std::hypot(4.0, 0.4), 1e-5);  // 4.01995, not 4.0
  ASSERT_EQ(p.points.size(), 2u);
  EXPECT_NEAR(p.points.back()[1], h + 0.4, 1e-6);
  // The snapped points alone would give the flat distance.
  GeodesicPath flat = w.query->Geodesic({-2, h, 0}, {{2, h, 0}});
  EXPECT_NEAR(flat.distance_m, 4.0, 1e-5);
  // The trivial path: snapped start and end approximately equal.
  GeodesicPath same = w.query->Geodesic({1, h, 1}, {{1, h + 1.5, 1}});
  EXPECT_TRUE(same.reachable);
  EXPECT_EQ(same.distance_m, 0.0);
}

TEST(HabitatQueryTest, ACorridorPastHabitatsBudgetIsNoPathThereAndFiniteInLargeMode) {
  const SceneMesh hall = testing::PillarHall(300);
  auto mesh = NavMesh::Bake(hall, NavMeshSettings{});
  ASSERT_OK_R(mesh);
  ASSERT_EQ((*mesh)->island_count(), 1);
  ASSERT_GT((*mesh)->polygon_count(), kHabitatMaxPolys);
  NavQueryOptions large;
  large.mode = QueryMode::kLarge;
  auto hq = NavQuery::Create(**mesh);
  auto lq = NavQuery::Create(**mesh, large);
  ASSERT_OK_R(hq);
  ASSERT_OK_R(lq);
  const double y = *(*hq)->FloorHeight({0.3, 0, 0.8});
  const Vec3 a{0.3, y, 0.8}, b{0.5 * 300 + 0.7, y, 0.8};
  GeodesicPath h = (*hq)->Geodesic(a, {b});
  EXPECT_FALSE(h.reachable);
  EXPECT_FALSE(h.partial);
  EXPECT_TRUE(h.hit_limit);
  EXPECT_TRUE(std::isinf(h.distance_m));
  EXPECT_EQ((*hq)->limit_hits(), 1);
  GeodesicPath l = (*lq)->Geodesic(a, {b});
  ASSERT_TRUE(l.reachable);
  EXPECT_FALSE(l.hit_limit);
  // The pillars leave a free band along z = 0.8 (0.65 .. 0.95 once eroded):
  // a straight line through 300 pillars' polygons.
  EXPECT_NEAR(l.distance_m, b[0] - a[0], 1e-3);
  EXPECT_EQ((*lq)->limit_hits(), 0);
  // A short stretch of the same hall is within habitat's budget, and both agree.
  const Vec3 c{10.3, y, 0.8};
  GeodesicPath hs = (*hq)->Geodesic(a, {c}), ls = (*lq)->Geodesic(a, {c});
  ASSERT_TRUE(hs.reachable);
  EXPECT_EQ(hs.distance_m, ls.distance_m);
  EXPECT_EQ((*hq)->limit_hits(), 1);
}

TEST(HabitatQueryTest, IsNavigableAllowsHabitatsOneCentimetre) {
  testing::NavWorld w = testing::MakeNavWorld(testing::SceneBuilder().Floor(-5, -5, 5, 5).Build());
  const double h = *w.query->FloorHeight({0, 0, 0});
  const double e = EdgeX(*w.query, h);
  ASSERT_GT(e, 4.8);
  ASSERT_LT(e, 4.95);
  EXPECT_TRUE(w.query->IsNavigable({e - 0.005, h, 0}));
  EXPECT_TRUE(w.query->IsNavigable({e + 0.005, h, 0}));  // 5 mm off the edge: habitat says yes
  EXPECT_FALSE(w.query->IsNavigable({e + 0.02, h, 0}));
  EXPECT_TRUE(w.query->IsNavigable({0, h + 0.5, 0}));
  EXPECT_FALSE(w.query->IsNavigable({0, h + 0.6, 0}));
  EXPECT_TRUE(w.query->IsNavigable({0, h + 0.6, 0}, /*max_y_delta_m=*/1.0));
}

TEST(HabitatQueryTest, AGoalOffTheNavmeshFailsTheWholeMultiGoalQuery) {
  // habitat-sim's findPathSetup gives up when any requested end cannot be
  // snapped; otherwise the nearest goal wins.
  testing::NavWorld w = testing::MakeNavWorld(testing::SceneBuilder().Floor(-5, -5, 5, 5).Build());
  const double h = *w.query->FloorHeight({0, 0, 0});
  GeodesicPath two = w.query->Geodesic({-3, h, -3}, {{3, h, -3}, {-3, h, -1}});
  ASSERT_TRUE(two.reachable);
  EXPECT_NEAR(two.distance_m, 2.0, 1e-5);
  EXPECT_EQ(two.goal_index, 1);
  GeodesicPath off = w.query->Geodesic({-3, h, -3}, {{-3, h, -1}, {100, h, 100}});
  EXPECT_FALSE(off.reachable);
  EXPECT_TRUE(std::isinf(off.distance_m));
}

TEST(HabitatQueryTest, IslandRadiusAndDistanceToClosestObstacle) {
  testing::NavWorld w = testing::MakeNavWorld(testing::SceneBuilder().Floor(-5, -3, -1, 3).Build());
  ASSERT_EQ(w.mesh->polygon_count(), 1);
  const double h = *w.query->FloorHeight({-3, 0, 0});
  // One rectangle: its four corners' mean is its centre, radius the half diagonal.
  const Vec3 lo = w.query->SnapPoint({-6, h, -4}).point, hi = w.query->SnapPoint({0, h, 4}).point;
  const double half_diagonal = 0.5 * std::hypot(hi[0] - lo[0], hi[2] - lo[2]);
  EXPECT_NEAR(w.query->IslandRadius({-3, h, 0}), half_diagonal, 1e-5);
  EXPECT_EQ(w.query->IslandRadius({50, h, 50}), 0.0);
  // The nearest boundary, searched within 2 m (which is returned when none is nearer).
  EXPECT_NEAR(w.query->DistanceToClosestObstacle({-3, h, 2}), hi[2] - 2, 1e-4);
  EXPECT_NEAR(w.query->DistanceToClosestObstacle({-1.5, h, 0}), hi[0] + 1.5, 1e-4);
  EXPECT_NEAR(w.query->DistanceToClosestObstacle({-3, h, 0}, 0.5), 0.5, 1e-6);
  EXPECT_TRUE(std::isinf(w.query->DistanceToClosestObstacle({50, h, 50})));
}

TEST(HabitatQueryTest, IslandRadiusIsHabitatsVertexDeviation) {
  // An independent IslandSystem radius: every polygon's vertices (repeated
  // where polygons share them), their mean, the largest distance from it.
  testing::NavWorld w =
      testing::MakeNavWorld(testing::SceneBuilder().Floor(0, 0, 6, 2).Floor(0, 2, 2, 6).Build());
  ASSERT_EQ(w.mesh->island_count(), 1);
  ASSERT_GT(w.mesh->polygon_count(), 1);
  const dtNavMesh* m = w.mesh->detour();
  std::vector<Eigen::Vector3f> verts;
  for (int ti = 0; ti < m->getMaxTiles(); ++ti) {
    const dtMeshTile* t = m->getTile(ti);
    if (!t || !t->header) continue;
    for (int pi = 0; pi < t->header->polyCount; ++pi) {
      const dtPoly& p = t->polys[pi];
      for (int v = 0; v < p.vertCount; ++v) {
        verts.push_back(Eigen::Map<const Eigen::Vector3f>(&t->verts[p.verts[v] * 3]));
      }
    }
  }
  Eigen::Vector3f mean = Eigen::Vector3f::Zero();
  for (const auto& v : verts) mean += v;
  mean /= float(verts.size());
  float expected = 0;
  for (const auto& v : verts) expected = std::max(expected, (v - mean).norm());
  EXPECT_NEAR(w.mesh->IslandRadius(0), expected, 1e-6);
  EXPECT_GT(expected, 2.0f);
}

TEST(HabitatQueryTest, TryStepAsHabitatsWithAndWithoutSliding) {
  // A wall along x at z = -1: the navmesh edge lies near z = -0.85.
  testing::NavWorld w = testing::MakeNavWorld(
      testing::SceneBuilder().Floor(-5, -5, 5, 5).Box({-5, 0, -1.05f}, {5, 2.5f, -0.95f}).Build());
  const Vec3 from = w.query->SnapPoint({0, 0, -0.7}).point;
  const double edge = w.query->SnapPoint({0, from[1], -0.9}).point[2];  // not the far side's
  const double s = 0.25 / std::sqrt(2.0);
  const Vec3 to{from[0] + s, from[1], from[2] - s};
  StepResult slide = w.query->TryStep(from, to, /*sliding=*/true);
  EXPECT_TRUE(slide.collided);
  EXPECT_NEAR(slide.position[2], edge, 1e-4);
  EXPECT_GT(slide.position[0], from[0] + 0.1);  // slid along the wall
  // Without sliding the step stops where it meets the wall, on its own line.
  StepResult stop = w.query->TryStep(from, to, /*sliding=*/false);
  EXPECT_TRUE(stop.collided);
  EXPECT_NEAR(stop.position[2], edge, 1e-4);
  EXPECT_NEAR(stop.position[0] - from[0], from[2] - stop.position[2], 1e-4);
  EXPECT_LT(stop.position[0], slide.position[0]);
  // In the open both land exactly, and are no collision.
  const Vec3 o = w.query->SnapPoint({0, 0, 0}).point;
  for (bool sliding : {true, false}) {
    StepResult open = w.query->TryStep(o, {0.25, o[1], 0}, sliding);
    EXPECT_FALSE(open.collided);
    EXPECT_NEAR(open.position[0], 0.25, 1e-6);
  }
  // The options' allow_sliding is the agent's.
  NavQueryOptions no_slide;
  no_slide.allow_sliding = false;
  auto q = NavQuery::Create(*w.mesh, no_slide);
  ASSERT_OK_R(q);
  EXPECT_NEAR((*q)->TryStep(from, to).position[0], stop.position[0], 1e-6);
}

TEST(HabitatQueryTest, TryStepTowardsAnotherIslandStaysPut) {
  // habitat's tryStep returns the start when the end snaps to another
  // island (agnav once slid to the edge of its own).
  testing::NavWorld w = testing::MakeNavWorld(
      testing::SceneBuilder().Floor(-5, -3, -1, 3).Floor(0, -3, 4, 3).Build());
  ASSERT_EQ(w.mesh->island_count(), 2);
  const Vec3 from = w.query->SnapPoint({-1.2, 0, 0}).point;
  StepResult r = w.query->TryStep(from, {0.0, from[1], 0});
  EXPECT_TRUE(r.collided);
  EXPECT_EQ(r.position, from.cast<float>().cast<double>());
}

}  // namespace
}  // namespace agnav::nav
