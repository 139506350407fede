// The navmesh joins what Habitat's joins: ramps and stairs. Regression: the
// climb was derived in double (0.2 / 0.2f = 0.99999998 -> 0 cells), so every
// ramp and staircase baked into separate islands; habitat-sim derives it in
// float (0.2f / 0.2f = 1 cell).
#include <DetourNavMesh.h>
#include <DetourNavMeshBuilder.h>
#include <Recast.h>

#include <cmath>
#include <cstring>

#include "nav/navmesh.h"
#include "nav/query.h"
#include "tests/scene_builder.h"
#include "tests/test_util.h"

namespace agnav::nav {
namespace {

// A 3 m wide strip: a lower floor, a 15 degree ramp of 4 m, an upper floor.
SceneMesh Ramp() {
  const float h = 4 * std::tan(15 * float(M_PI) / 180);
  return testing::SceneBuilder()
      .Floor(0, 0, 4, 3)
      .Quad({4, 0, 0}, {0, 0, 3}, {4, h, 0})
      .Floor(8, 0, 12, 3, h)
      .Build();
}

// A lower floor, 6 steps of 0.17 m risers and 0.3 m treads, an upper landing.
SceneMesh Stairs(int steps = 6) {
  testing::SceneBuilder b;
  b.Floor(0, 0, 3, 3);
  for (int i = 0; i < steps; ++i) {
    const float x = 3 + 0.3f * i, y = 0.17f * i;
    b.Quad({x, y, 3}, {0, 0, -3}, {0, 0.17f, 0});  // riser, facing -x (towards the climber)
    b.Floor(x, 0, x + 0.3f, 3, y + 0.17f);
  }
  const float top = 0.17f * steps, end = 3 + 0.3f * steps;
  b.Floor(end, 0, end + 3, 3, top);
  return b.Build();
}

TEST(ClimbTest, DerivedCellsAreHabitatsAtTheDefaults) {
  const RecastCells c = DerivedCells(NavMeshSettings{});
  EXPECT_EQ(c.walkable_height, 8);   // ceilf(1.5f / 0.2f) = ceilf(7.4999995)
  EXPECT_EQ(c.walkable_climb, 1);    // floorf(0.2f / 0.2f) = 1 (double: 0)
  EXPECT_EQ(c.walkable_radius, 2);   // ceilf(0.1f / 0.05f)
  EXPECT_EQ(c.max_edge_len, 240);    // (int)(12.0f / 0.05f) = 240 (double: 239)
  EXPECT_EQ(c.min_region_area, 400);
  EXPECT_EQ(c.merge_region_area, 400);
  EXPECT_FLOAT_EQ(c.detail_sample_dist, 0.05f * 6.0f);
  EXPECT_FLOAT_EQ(c.detail_sample_max_error, 0.2f * 1.0f);
}

// Each bakes to one island, and the shortest path climbs it.
TEST(ClimbTest, ARampAndAStaircaseBakeToOneIslandThatThePathClimbs) {
  struct Case {
    const char* name;
    SceneMesh mesh;
    Vec3 top;
  };
  const float ramp_top = 4 * std::tan(15 * float(M_PI) / 180);
  for (const Case& k : {Case{"ramp", Ramp(), {11, ramp_top, 1.5}},
                        Case{"stairs", Stairs(), {6.3, 1.02, 1.5}}}) {
    SCOPED_TRACE(k.name);
    auto nm = NavMesh::Bake(k.mesh, NavMeshSettings{});
    ASSERT_OK_R(nm);
    EXPECT_EQ((*nm)->island_count(), 1);
    auto q = NavQuery::Create(**nm);
    ASSERT_OK_R(q);
    const Vec3 bottom = {1, 0, 1.5};
    EXPECT_EQ((*q)->IslandAt(bottom), (*q)->IslandAt(k.top));
    GeodesicPath g = (*q)->Geodesic(bottom, {k.top});
    ASSERT_TRUE(g.reachable);
    EXPECT_LT(g.distance_m, 1.1 * std::hypot(k.top[0] - bottom[0], k.top[1] - bottom[1]));
    double highest = 0;
    for (const Vec3& p : g.points) highest = std::max(highest, p[1]);
    EXPECT_GT(highest, k.top[1] - 0.25);
  }
}

// habitat-sim's pipeline (PathFinder::Impl::build, its settings as floats,
// then removeZeroAreaPolys and saveNavMesh), written out step by step here
// against Recast/Detour directly, bakes the same bytes as agnav.
std::string HabitatPipeline(const SceneMesh& mesh) {
  const float cell_size = 0.05f, cell_height = 0.2f, agent_height = 1.5f, agent_radius = 0.1f;
  const float agent_max_climb = 0.2f, agent_max_slope = 45.0f, region_min = 20, region_merge = 20;
  const float edge_max_len = 12, edge_max_error = 1.3f, verts_per_poly = 6;
  const float detail_sample_dist = 6, detail_sample_max_error = 1;
  const float* verts = mesh.positions.data();
  const int nverts = static_cast<int>(mesh.vertex_count());
  const int ntris = static_cast<int>(mesh.triangle_count());
  const int* tris = reinterpret_cast<const int*>(mesh.indices.data());
  rcConfig cfg{};
  cfg.cs = cell_size;
  cfg.ch = cell_height;
  cfg.walkableSlopeAngle = agent_max_slope;
  cfg.walkableHeight = static_cast<int>(ceilf(agent_height / cfg.ch));
  cfg.walkableClimb = static_cast<int>(floorf(agent_max_climb / cfg.ch));
  cfg.walkableRadius = static_cast<int>(ceilf(agent_radius / cfg.cs));
  cfg.maxEdgeLen = static_cast<int>(edge_max_len / cell_size);
  cfg.maxSimplificationError = edge_max_error;
  cfg.minRegionArea = static_cast<int>(rcSqr(region_min));
  cfg.mergeRegionArea = static_cast<int>(rcSqr(region_merge));
  cfg.maxVertsPerPoly = static_cast<int>(verts_per_poly);
  cfg.detailSampleDist = detail_sample_dist < 0.9f ? 0 : cell_size * detail_sample_dist;
  cfg.detailSampleMaxError = cell_height * detail_sample_max_error;
  float bmin[3] = {1e30f, 1e30f, 1e30f}, bmax[3] = {-1e30f, -1e30f, -1e30f};
  for (int i = 0; i < nverts; ++i) {
    for (int k = 0; k < 3; ++k) {
      bmin[k] = std::min(bmin[k], verts[3 * i + k]);
      bmax[k] = std::max(bmax[k], verts[3 * i + k]);
    }
  }
  rcVcopy(cfg.bmin, bmin);
  rcVcopy(cfg.bmax, bmax);
  rcCalcGridSize(cfg.bmin, cfg.bmax, cfg.cs, &cfg.width, &cfg.height);
  rcContext ctx(false);
  rcHeightfield* solid = rcAllocHeightfield();
  EXPECT_TRUE(rcCreateHeightfield(&ctx, *solid, cfg.width, cfg.height, cfg.bmin, cfg.bmax, cfg.cs,
                                  cfg.ch));
  std::vector<unsigned char> areas(ntris, 0);
  rcMarkWalkableTriangles(&ctx, cfg.walkableSlopeAngle, verts, nverts, tris, ntris, areas.data());
  EXPECT_TRUE(rcRasterizeTriangles(&ctx, verts, nverts, tris, areas.data(), ntris, *solid,
                                   cfg.walkableClimb));
  rcFilterLowHangingWalkableObstacles(&ctx, cfg.walkableClimb, *solid);
  rcFilterLedgeSpans(&ctx, cfg.walkableHeight, cfg.walkableClimb, *solid);
  rcFilterWalkableLowHeightSpans(&ctx, cfg.walkableHeight, *solid);
  rcCompactHeightfield* chf = rcAllocCompactHeightfield();
  EXPECT_TRUE(rcBuildCompactHeightfield(&ctx, cfg.walkableHeight, cfg.walkableClimb, *solid, *chf));
  EXPECT_TRUE(rcErodeWalkableArea(&ctx, cfg.walkableRadius, *chf));
  EXPECT_TRUE(rcBuildDistanceField(&ctx, *chf));
  EXPECT_TRUE(rcBuildRegions(&ctx, *chf, 0, cfg.minRegionArea, cfg.mergeRegionArea));
  rcContourSet* cset = rcAllocContourSet();
  EXPECT_TRUE(rcBuildContours(&ctx, *chf, cfg.maxSimplificationError, cfg.maxEdgeLen, *cset));
  rcPolyMesh* pmesh = rcAllocPolyMesh();
  EXPECT_TRUE(rcBuildPolyMesh(&ctx, *cset, cfg.maxVertsPerPoly, *pmesh));
  rcPolyMeshDetail* dmesh = rcAllocPolyMeshDetail();
  EXPECT_TRUE(rcBuildPolyMeshDetail(&ctx, *pmesh, *chf, cfg.detailSampleDist,
                                    cfg.detailSampleMaxError, *dmesh));
  for (int i = 0; i < pmesh->npolys; ++i) {
    if (pmesh->areas[i] == RC_WALKABLE_AREA) pmesh->areas[i] = 0;  // POLYAREA_GROUND
    if (pmesh->areas[i] == 0) pmesh->flags[i] = 0x01;              // POLYFLAGS_WALK
  }
  dtNavMeshCreateParams p{};
  p.verts = pmesh->verts;
  p.vertCount = pmesh->nverts;
  p.polys = pmesh->polys;
  p.polyAreas = pmesh->areas;
  p.polyFlags = pmesh->flags;
  p.polyCount = pmesh->npolys;
  p.nvp = pmesh->nvp;
  p.detailMeshes = dmesh->meshes;
  p.detailVerts = dmesh->verts;
  p.detailVertsCount = dmesh->nverts;
  p.detailTris = dmesh->tris;
  p.detailTriCount = dmesh->ntris;
  p.walkableHeight = agent_height;
  p.walkableRadius = agent_radius;
  p.walkableClimb = agent_max_climb;
  rcVcopy(p.bmin, pmesh->bmin);
  rcVcopy(p.bmax, pmesh->bmax);
  p.cs = cfg.cs;
  p.ch = cfg.ch;
  p.buildBvTree = true;
  unsigned char* data = nullptr;
  int size = 0;
  EXPECT_TRUE(dtCreateNavMeshData(&p, &data, &size));
  dtNavMesh* nav = dtAllocNavMesh();
  EXPECT_FALSE(dtStatusFailed(nav->init(data, size, DT_TILE_FREE_DATA)));
  // removeZeroAreaPolys: detail-triangle area below 1e-5 -> POLYFLAGS_DISABLED.
  for (int ti = 0; ti < nav->getMaxTiles(); ++ti) {
    const dtMeshTile* t = static_cast<const dtNavMesh*>(nav)->getTile(ti);
    if (!t || !t->header) continue;
    for (int pi = 0; pi < t->header->polyCount; ++pi) {
      const dtPoly* poly = &t->polys[pi];
      const dtPolyDetail* pd = &t->detailMeshes[pi];
      float area = 0;
      for (int j = 0; j < pd->triCount; ++j) {
        const unsigned char* tr = &t->detailTris[(pd->triBase + j) * 4];
        float v[3][3];
        for (int k = 0; k < 3; ++k) {
          const float* src = tr[k] < poly->vertCount
                                 ? &t->verts[poly->verts[tr[k]] * 3]
                                 : &t->detailVerts[(pd->vertBase + tr[k] - poly->vertCount) * 3];
          std::memcpy(v[k], src, sizeof(v[k]));
        }
        const float a[3] = {v[1][0] - v[0][0], v[1][1] - v[0][1], v[1][2] - v[0][2]};
        const float b2[3] = {v[2][0] - v[1][0], v[2][1] - v[1][1], v[2][2] - v[1][2]};
        const float x = a[1] * b2[2] - a[2] * b2[1], y = a[2] * b2[0] - a[0] * b2[2],
                    z = a[0] * b2[1] - a[1] * b2[0];
        area += 0.5f * std::sqrt(x * x + y * y + z * z);
      }
      if (area < 1e-5f) nav->setPolyFlags(nav->encodePolyId(t->salt, ti, pi), 0x04);
    }
  }
  // saveNavMesh: the NavMeshSet header, then each tile with its ref and size.
  struct {
    int magic, version, num_tiles;
    dtNavMeshParams params;
  } header{};
  header.magic = 'M' << 24 | 'S' << 16 | 'E' << 8 | 'T';
  header.version = 1;
  std::memcpy(&header.params, nav->getParams(), sizeof(dtNavMeshParams));
  std::string tiles;
  for (int i = 0; i < nav->getMaxTiles(); ++i) {
    const dtMeshTile* t = static_cast<const dtNavMesh*>(nav)->getTile(i);
    if (!t || !t->header || !t->dataSize) continue;
    ++header.num_tiles;
    struct {
      dtTileRef ref;
      int size;
    } th{nav->getTileRef(t), t->dataSize};
    tiles.append(reinterpret_cast<const char*>(&th), sizeof(th));
    tiles.append(reinterpret_cast<const char*>(t->data), t->dataSize);
  }
  std::string out(reinterpret_cast<const char*>(&header), sizeof(header));
  out += tiles;
  dtFreeNavMesh(nav);
  rcFreeHeightField(solid);
  rcFreeCompactHeightfield(chf);
  rcFreeContourSet(cset);
  rcFreePolyMesh(pmesh);
  rcFreePolyMeshDetail(dmesh);
  return out;
}

TEST(ClimbTest, TheStaircaseBakesByteForByteAsHabitatsPipeline) {
  for (int steps : {6, 9}) {
    const SceneMesh mesh = Stairs(steps);
    auto nm = NavMesh::Bake(mesh, NavMeshSettings{});
    ASSERT_OK_R(nm);
    const std::string ours = (*nm)->ToNavMeshSet(), habitat = HabitatPipeline(mesh);
    EXPECT_EQ(ours.size(), habitat.size()) << steps;
    EXPECT_TRUE(ours == habitat) << steps << " steps: the bytes differ";
  }
}

}  // namespace
}  // namespace agnav::nav
