#include "sim/scene_session.h"

#include "ingest/ingest.h"
#include "nav/scene_nav.h"
#include "tests/scene_builder.h"
#include "tests/test_util.h"

namespace agnav::sim {
namespace {

store::ScenePack FloorPack(bool with_navmesh) {
  store::ScenePack pack;
  pack.mesh =
      testing::SceneBuilder().Floor(-3, -3, 3, 3).Box({-3, 0, -3.2f}, {3, 2.5f, -3}).Build();
  if (with_navmesh) {
    nav::SceneNavReport report;
    EXPECT_TRUE(nav::AddNavMesh(nav::SceneNavOptions{}, &pack, &report).ok());
  }
  return pack;
}

TEST(SceneSessionTest, LoadsNavmeshAndRenderSceneOnce) {
  auto s = SceneSession::FromPack(FloorPack(true), "floor", "floor.agscene");
  ASSERT_OK_R(s);
  ASSERT_TRUE((*s)->has_navmesh());
  ASSERT_TRUE((*s)->has_render_scene());
  EXPECT_GT((*s)->memory_bytes(), 0u);
  auto q1 = (*s)->NewQuery();
  auto q2 = (*s)->NewQuery();  // one per thread, over the same navmesh
  ASSERT_OK_R(q1);
  ASSERT_OK_R(q2);
  nav::GeodesicPath p = (*q1)->Geodesic({-2, 0, 0}, {{2, 0, 0}});
  ASSERT_TRUE(p.reachable);
  EXPECT_NEAR(p.distance_m, 4.0, 1e-3);
  // Snapping: 0.3 m above the floor moves 0.3 m (give or take the surface's
  // one-cell offset); 3 m above is refused with the scene and the distance.
  auto up = (*s)->Snap(**q2, Pose{{0, 0.3, 0}, 0.5}, 0.5);
  ASSERT_OK_R(up);
  EXPECT_LT(up->snapped_m, 0.31);
  EXPECT_EQ(up->pose.yaw, 0.5);
  auto far = (*s)->Snap(**q2, Pose{{0, 3.0, 0}, 0}, 0.5);
  ASSERT_FALSE(far.ok());
  EXPECT_NE(far.status().message().find("scene floor"), std::string::npos);
  EXPECT_NE(far.status().message().find("m from the navmesh"), std::string::npos);
}

TEST(SceneSessionTest, MissingNavmeshIsAnErrorUnlessOptional) {
  auto strict = SceneSession::FromPack(FloorPack(false), "bare", "bare.agscene");
  ASSERT_FALSE(strict.ok());
  EXPECT_NE(strict.status().message().find("scene bare"), std::string::npos);
  SceneSessionOptions o;
  o.navmesh_required = false;
  auto lax = SceneSession::FromPack(FloorPack(false), "bare", "bare.agscene", o);
  ASSERT_OK_R(lax);
  EXPECT_FALSE((*lax)->has_navmesh());
  EXPECT_EQ((*lax)->NewQuery().status().code(), Status::Code::kNotFound);
}

TEST(SceneSessionTest, OpensAnIngestedSceneAndNamesAMissingOne) {
  testing::TempDir dir;
  auto ds = store::Dataset::Open(dir / "ds", true);
  ASSERT_OK_R(ds);
  ingest::SceneIngestRequest req;
  req.files = {testing::SharedData("scenes/habitat_simple_room/simple_room.glb")};
  req.scene_id = "simple_room";
  req.import.up = "z";
  ASSERT_OK_R(ingest::IngestScene(ds->get(), req));
  auto s = SceneSession::Open(ds->get(), "simple_room");
  ASSERT_OK_R(s);
  EXPECT_EQ((*s)->render_scene().triangle_count(), 84u);
  auto missing = SceneSession::Open(ds->get(), "nope");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("nope"), std::string::npos);
}

}  // namespace
}  // namespace agnav::sim
