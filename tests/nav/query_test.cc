#include "nav/query.h"

#include <cmath>

#include "tests/nav/world.h"
#include "tests/scene_builder.h"
#include "tests/test_util.h"

namespace agnav::nav {
namespace {

TEST(QueryTest, GeodesicAroundOneWallMatchesTheAnalyticValue) {
  // A wall of half thickness 0.05 from x = -5 (the boundary) to x = 2 along z = 0.
  testing::NavWorld w = testing::MakeNavWorld(testing::SceneBuilder()
                                                  .Floor(-5, -5, 5, 5)
                                                  .Box({-5.5f, 0, -0.05f}, {2, 2.5f, 0.05f})
                                                  .Build());
  Vec3 a{0, 0, -2}, b{0, 0, 2};
  GeodesicPath p = w.query->Geodesic(a, {b});
  ASSERT_TRUE(p.reachable);
  // Around the eroded wall end: corners at (2 + r, +-(0.05 + r)), r = 0.1.
  const double cx = 2.1, cz = 0.15;
  double analytic = 2 * std::hypot(cx, 2 - cz) + 2 * cz;
  EXPECT_NEAR(p.distance_m, analytic, 0.02 * analytic + 0.05) << p.distance_m << " vs " << analytic;
  EXPECT_GE(p.points.size(), 3u);
  // Straight line when nothing is in the way; several goals -> the nearest.
  GeodesicPath q = w.query->Geodesic({-3, 0, -3}, {{3, 0, -3}, {-3, 0, -1}});
  ASSERT_TRUE(q.reachable);
  EXPECT_NEAR(q.distance_m, 2.0, 1e-3);
  EXPECT_EQ(q.goal_index, 1);
}

TEST(QueryTest, UnreachableGoalOnAnotherIslandIsReported) {
  // Two platforms 1 m apart: two islands.
  testing::NavWorld w = testing::MakeNavWorld(
      testing::SceneBuilder().Floor(-5, -3, -1, 3).Floor(0, -3, 4, 3).Build());
  EXPECT_EQ(w.mesh->island_count(), 2);
  EXPECT_NE(w.query->IslandAt({-3, 0, 0}), w.query->IslandAt({2, 0, 0}));
  GeodesicPath p = w.query->Geodesic({-3, 0, 0}, {{2, 0, 0}});
  EXPECT_FALSE(p.reachable);
  EXPECT_TRUE(std::isinf(p.distance_m));
  // Far off every island: snapping finds nothing, still no crash.
  EXPECT_FALSE(w.query->Geodesic({100, 0, 100}, {{2, 0, 0}}).reachable);
}

// Regression: IslandRadius was tested with EXPECT_NEAR(r, 0, 3.0), which
// accepts almost anything. A rectangular platform is one convex polygon; an
// L-shaped floor is several (habitat_query_test.cc checks the radius
// against an independent computation).
TEST(QueryTest, IslandRadiusOfKnownShapes) {
  testing::NavWorld rect =
      testing::MakeNavWorld(testing::SceneBuilder().Floor(-5, -3, -1, 3).Build());
  ASSERT_EQ(rect.mesh->island_count(), 1);
  ASSERT_EQ(rect.mesh->polygon_count(), 1);
  // habitat-sim's radius: the vertices' largest distance from their mean,
  // here the half diagonal of the rectangle eroded by the radius and a cell.
  EXPECT_NEAR(rect.mesh->IslandRadius(0), 0.5 * std::hypot(3.7, 5.7), 0.02);
  EXPECT_NEAR(rect.mesh->IslandArea(0), 3.8 * 5.8, 0.05 * (3.8 + 5.8) * 2);
  testing::NavWorld ell =
      testing::MakeNavWorld(testing::SceneBuilder().Floor(0, 0, 6, 2).Floor(0, 2, 2, 6).Build());
  ASSERT_EQ(ell.mesh->island_count(), 1);
  ASSERT_GT(ell.mesh->polygon_count(), 1);
  double r = ell.mesh->IslandRadius(0);
  // The vertices' mean lies inside the L's bounding box [0, 6]^2, so no
  // vertex is farther from it than the box's diagonal.
  EXPECT_GT(r, 1.0);
  EXPECT_LT(r, std::hypot(6.0, 6.0));
}

// Regression: a path that ran out of Detour's corridor budget was reported
// as unreachable, like a goal on another island.
TEST(QueryTest, PartialPathIsReportedAsPartial) {
  auto mesh = NavMesh::Bake(
      testing::SceneBuilder().Floor(-5, -5, 5, 5).Box({-5.5f, 0, -0.05f}, {2, 2.5f, 0.05f}).Build(),
      NavMeshSettings{});
  ASSERT_OK_R(mesh);
  NavQueryOptions tight;  // large mode's budgets (habitat mode always has habitat's)
  tight.mode = QueryMode::kLarge;
  tight.max_path_polys = 1;
  auto q = NavQuery::Create(**mesh, tight);
  ASSERT_OK_R(q);
  GeodesicPath p = (*q)->Geodesic({0, 0, -2}, {{0, 0, 2}});
  EXPECT_FALSE(p.reachable);
  EXPECT_TRUE(p.partial);
  EXPECT_TRUE(std::isfinite(p.distance_m));
  EXPECT_FALSE(p.points.empty());
  // With the default budget the same query is a full path.
  auto full = NavQuery::Create(**mesh);
  EXPECT_TRUE((*full)->Geodesic({0, 0, -2}, {{0, 0, 2}}).reachable);
}

// Regression: RandomPoint returned (0, 0, 0) for an island with no area.
TEST(QueryTest, RandomPointOfAMissingIslandIsAnError) {
  testing::NavWorld w = testing::MakeNavWorld(testing::SceneBuilder().Floor(-5, -3, -1, 3).Build());
  uint64_t rng = 1;
  auto ok = w.query->RandomPoint(&rng, 0);
  ASSERT_OK_R(ok);
  EXPECT_TRUE(w.query->IsNavigable(*ok));
  auto bad = w.query->RandomPoint(&rng, 5);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), Status::Code::kNotFound);
  EXPECT_NE(bad.status().message().find("island 5"), std::string::npos);
}

TEST(QueryTest, TryStepSlidesAlongAWallAndFlagsTheCollision) {
  // Wall along x at z = -1 (its face at z = -0.95, navmesh edge at z = -0.85).
  testing::NavWorld w = testing::MakeNavWorld(
      testing::SceneBuilder().Floor(-5, -5, 5, 5).Box({-5, 0, -1.05f}, {5, 2.5f, -0.95f}).Build());
  Vec3 from = w.query->SnapPoint({0, 0, -0.7}).point;  // the agent stands on the navmesh
  // Diagonal step into the wall: slides along +x.
  double s = 0.25 / std::sqrt(2.0);
  StepResult r = w.query->TryStep(from, {from[0] + s, from[1], from[2] - s});
  EXPECT_TRUE(r.collided);
  // Stopped at the eroded edge: wall face -0.95 + radius 0.1, plus up to one
  // cell of conservative voxelisation.
  EXPECT_LE(r.position[2], -0.8 + 1e-4);
  EXPECT_GE(r.position[2], -0.85 - 1e-4);
  EXPECT_EQ(r.position[1], from[1]);
  EXPECT_GT(r.position[0], from[0] + 0.1);  // but slid along the wall
  // An open step is not a collision and lands exactly.
  Vec3 o = w.query->SnapPoint({0, 0, 0}).point;
  StepResult open = w.query->TryStep(o, {0.25, o[1], 0});
  EXPECT_FALSE(open.collided);
  EXPECT_NEAR(open.position[0], 0.25, 1e-6);
  EXPECT_NEAR(open.position[2], 0.0, 1e-6);
}

TEST(QueryTest, SnapNavigableAndFloorHeight) {
  testing::NavWorld w =
      testing::MakeNavWorld(testing::SceneBuilder().Floor(-5, -5, 5, 5, 0.3f).Build());
  EXPECT_TRUE(w.query->IsNavigable({0, 0.3, 0}));
  EXPECT_TRUE(w.query->IsNavigable({0, 0.7, 0}));   // within 0.5 m of the surface
  EXPECT_FALSE(w.query->IsNavigable({0, 2.0, 0}));  // 1.7 m above the floor
  EXPECT_FALSE(w.query->IsNavigable({6, 0.3, 0}));  // beside the floor
  Snap s = w.query->SnapPoint({6, 0.3, 0});
  ASSERT_TRUE(s.found);
  EXPECT_NEAR(s.point[0], 4.875, 0.03);  // edge eroded by 0.1 m (+ one cell)
  // Recast's surface lies at most one cell height (0.2 m) above the floor.
  double h = *w.query->FloorHeight({1, 0, 1});
  EXPECT_GE(h, 0.3 - 1e-6);
  EXPECT_LE(h, 0.5 + 1e-6);
  EXPECT_NEAR(s.point[1], h, 1e-6);
  EXPECT_FALSE(w.query->FloorHeight({7, 0, 7}).has_value());
}

}  // namespace
}  // namespace agnav::nav
