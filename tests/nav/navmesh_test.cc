#include "nav/navmesh.h"

#include <DetourNavMesh.h>

#include <cstring>

#include "nav/query.h"
#include "tests/scene_builder.h"
#include "tests/test_util.h"

namespace agnav::nav {
namespace {

SceneMesh TwoRooms() {
  // 10 x 10 m floor with a wall across z = 0 from x = -5 to x = 2 (a gap on the right).
  return testing::SceneBuilder()
      .Floor(-5, -5, 5, 5)
      .Box({-5.5f, 0, -0.05f}, {2, 2.5f, 0.05f})
      .Build();
}

// Regression: NavMesh and NavQuery own Detour handles and were implicitly
// copyable, so a copy freed the handle twice.
static_assert(!std::is_copy_constructible_v<NavMesh> && !std::is_copy_assignable_v<NavMesh>);
static_assert(!std::is_copy_constructible_v<NavQuery> && !std::is_copy_assignable_v<NavQuery>);

TEST(NavMeshTest, BakesWithHabitatDefaults) {
  BakeStats stats;
  auto nm = NavMesh::Bake(TwoRooms(), NavMeshSettings{}, &stats);
  ASSERT_OK_R(nm);
  EXPECT_GT(stats.polygons, 0);
  EXPECT_EQ(stats.grid_width, 210);  // (5.5 + 5) / 0.05 cells over x
  EXPECT_EQ((*nm)->island_count(), 1);
  // The floor eroded by the 0.1 m agent radius (9.8 x 9.8 m) minus the wall
  // strip (7.1 m long, 0.3 m wide after erosion); Recast's conservative
  // voxelisation takes up to one more 0.05 m cell at every edge.
  EXPECT_GT((*nm)->IslandArea(0), 9.7 * 9.7 - 7.2 * 0.4);
  EXPECT_LT((*nm)->IslandArea(0), 9.8 * 9.8 - 7.1 * 0.3);
  EXPECT_NEAR((*nm)->bounds_min()[0], -4.875, 0.03);
  // Recast puts the surface at most one cell height (0.2 m) above the floor.
  EXPECT_GE((*nm)->bounds_max()[1], 0.0);
  EXPECT_LE((*nm)->bounds_max()[1], 0.2 + 1e-6);
}

TEST(NavMeshTest, NavMeshSetRoundTripGivesIdenticalGeodesics) {
  auto nm = NavMesh::Bake(TwoRooms(), NavMeshSettings{});
  ASSERT_OK_R(nm);
  std::string bytes = (*nm)->ToNavMeshSet();
  ASSERT_EQ(bytes.substr(0, 4), std::string("TESM"));  // 'MSET' as a little-endian int
  auto back = NavMesh::FromNavMeshSet(bytes, "x.navmesh");
  ASSERT_OK_R(back);
  EXPECT_EQ((*back)->ToNavMeshSet(), bytes);
  auto q1 = NavQuery::Create(**nm), q2 = NavQuery::Create(**back);
  uint64_t rng = 7;
  for (int i = 0; i < 50; ++i) {
    Vec3 a = *(*q1)->RandomPoint(&rng), b = *(*q1)->RandomPoint(&rng);
    GeodesicPath p1 = (*q1)->Geodesic(a, {b}), p2 = (*q2)->Geodesic(a, {b});
    ASSERT_EQ(p1.reachable, p2.reachable);
    EXPECT_EQ(p1.distance_m, p2.distance_m);  // bit-identical
  }
}

TEST(NavMeshTest, CorruptNavMeshSetIsRefused) {
  auto nm = NavMesh::Bake(TwoRooms(), NavMeshSettings{});
  std::string bytes = (*nm)->ToNavMeshSet();
  EXPECT_NE(NavMesh::FromNavMeshSet(bytes.substr(0, 30), "a.navmesh")
                .status()
                .message()
                .find("a.navmesh"),
            std::string::npos);
  EXPECT_FALSE(NavMesh::FromNavMeshSet(bytes.substr(0, bytes.size() - 100), "b").ok());
  std::string bad_magic = bytes;
  bad_magic[0] = 'X';
  EXPECT_NE(NavMesh::FromNavMeshSet(bad_magic, "c").status().message().find("bad magic"),
            std::string::npos);
  std::string bad_tile = bytes;
  bad_tile[40 + 8] ^= 0x7f;  // the tile data's own magic
  EXPECT_FALSE(NavMesh::FromNavMeshSet(bad_tile, "d").ok());
}

// Regression: Detour's addTile trusts a tile's counts and indices, so a
// .navmesh shipped beside a scan (imported by default) whose counts or
// indices lie read out of bounds. Each lie is refused by name.
TEST(NavMeshTest, ATileWhoseCountsOrIndicesLieIsRefused) {
  auto nm = NavMesh::Bake(TwoRooms(), NavMeshSettings{});
  ASSERT_OK_R(nm);
  const std::string bytes = (*nm)->ToNavMeshSet();
  const size_t tile = 12 + sizeof(dtNavMeshParams) + 8;  // the first tile's data
  dtMeshHeader h;
  std::memcpy(&h, bytes.data() + tile, sizeof(h));
  ASSERT_GT(h.polyCount, 1);
  auto with_header = [&](auto edit) {
    dtMeshHeader changed = h;
    edit(&changed);
    std::string b = bytes;
    std::memcpy(b.data() + tile, &changed, sizeof(changed));
    return NavMesh::FromNavMeshSet(b, "lie.navmesh").status().message();
  };
  EXPECT_NE(with_header([](dtMeshHeader* x) { x->polyCount += 1000; }).find("more bytes"),
            std::string::npos);
  EXPECT_NE(with_header([](dtMeshHeader* x) { x->detailTriCount = -5; }).find("implausible"),
            std::string::npos);
  // A polygon vertex index past the vertices.
  std::string b = bytes;
  const size_t polys = tile + ((sizeof(dtMeshHeader) + 3) & ~size_t(3)) +
                       ((12 * size_t(h.vertCount) + 3) & ~size_t(3));
  dtPoly p;
  std::memcpy(&p, b.data() + polys, sizeof(p));
  p.verts[0] = static_cast<unsigned short>(h.vertCount + 7);
  std::memcpy(b.data() + polys, &p, sizeof(p));
  const std::string why = NavMesh::FromNavMeshSet(b, "lie.navmesh").status().message();
  EXPECT_NE(why.find("lie.navmesh: navmesh: tile 0: a polygon vertex is out of range"),
            std::string::npos)
      << why;
  // The honest file still loads.
  EXPECT_TRUE(NavMesh::FromNavMeshSet(bytes, "honest").ok());
}

TEST(NavMeshTest, SettingsFromConfigRejectUnknownKeys) {
  auto root = ParseYaml("cell_size_m: 0.1\nagent_radius_m: 0.2\n", "nav.yaml");
  ConfigReader r(*root, "nav.yaml");
  auto s = NavMeshSettings::FromConfig(&r);
  ASSERT_OK_R(s);
  EXPECT_EQ(s->cell_size_m, 0.1);
  EXPECT_EQ(s->agent_radius_m, 0.2);
  EXPECT_EQ(s->agent_height_m, 1.5);
  auto bad = ParseYaml("cell_sise_m: 0.1\n", "nav.yaml");
  ConfigReader rb(*bad, "nav.yaml");
  EXPECT_NE(NavMeshSettings::FromConfig(&rb).status().message().find("unknown key 'cell_sise_m'"),
            std::string::npos);
  NavMeshSettings neg;
  neg.agent_max_climb_m = 2.0;
  EXPECT_FALSE(neg.Validate().ok());
}

}  // namespace
}  // namespace agnav::nav
