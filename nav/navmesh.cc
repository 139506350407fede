#include "nav/navmesh.h"

#include <DetourNavMesh.h>
#include <DetourNavMeshBuilder.h>
#include <Recast.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "base/clock.h"
#include "nav/detour_util.h"

namespace agnav::nav {
namespace {

constexpr int kNavMeshSetMagic = 'M' << 24 | 'S' << 16 | 'E' << 8 | 'T';
constexpr int kNavMeshSetVersion = 1;
constexpr unsigned short kPolyFlagDisabled = 0x04;  // habitat-sim's POLYFLAGS_DISABLED
constexpr unsigned char kPolyAreaGround = 0;

struct NavMeshSetHeader {
  int magic;
  int version;
  int num_tiles;
  dtNavMeshParams params;
};
struct NavMeshTileHeader {
  dtTileRef tile_ref;
  int data_size;
};

// RAII for Recast's create/free pairs.
struct RecastArtifacts {
  rcHeightfield* solid = nullptr;
  rcCompactHeightfield* chf = nullptr;
  rcContourSet* cset = nullptr;
  rcPolyMesh* pmesh = nullptr;
  rcPolyMeshDetail* dmesh = nullptr;
  RecastArtifacts() = default;
  RecastArtifacts(const RecastArtifacts&) = delete;
  RecastArtifacts& operator=(const RecastArtifacts&) = delete;
  ~RecastArtifacts() {
    rcFreeHeightField(solid);
    rcFreeCompactHeightfield(chf);
    rcFreeContourSet(cset);
    rcFreePolyMesh(pmesh);
    rcFreePolyMeshDetail(dmesh);
  }
};

rcConfig RecastConfig(const NavMeshSettings& s) {
  // habitat-sim's NavMeshSettings are floats and PathFinder::Impl::build
  // divides them as floats: 0.2f / 0.2f is exactly 1 (one cell of climb),
  // where 0.2 / 0.2f in double is 0.99999998 and floors to 0, which splits
  // every ramp and stair into islands. So every derived count is float here.
  const float cs = static_cast<float>(s.cell_size_m);
  const float ch = static_cast<float>(s.cell_height_m);
  const float height = static_cast<float>(s.agent_height_m);
  const float climb = static_cast<float>(s.agent_max_climb_m);
  const float radius = static_cast<float>(s.agent_radius_m);
  const float edge_len = static_cast<float>(s.edge_max_len);
  const float region_min = static_cast<float>(s.region_min_size);
  const float region_merge = static_cast<float>(s.region_merge_size);
  const float sample_dist = static_cast<float>(s.detail_sample_dist);
  const float sample_error = static_cast<float>(s.detail_sample_max_error);
  rcConfig cfg{};
  cfg.cs = cs;
  cfg.ch = ch;
  cfg.walkableSlopeAngle = static_cast<float>(s.agent_max_slope_deg);
  cfg.walkableHeight = static_cast<int>(ceilf(height / ch));
  cfg.walkableClimb = static_cast<int>(floorf(climb / ch));
  cfg.walkableRadius = static_cast<int>(ceilf(radius / cs));
  cfg.maxEdgeLen = static_cast<int>(edge_len / cs);
  cfg.maxSimplificationError = static_cast<float>(s.edge_max_error);
  cfg.minRegionArea = static_cast<int>(region_min * region_min);
  cfg.mergeRegionArea = static_cast<int>(region_merge * region_merge);
  cfg.maxVertsPerPoly = s.verts_per_poly;
  cfg.detailSampleDist = sample_dist < 0.9f ? 0 : cs * sample_dist;
  cfg.detailSampleMaxError = ch * sample_error;
  return cfg;
}

}  // namespace

RecastCells DerivedCells(const NavMeshSettings& s) {
  const rcConfig c = RecastConfig(s);
  return RecastCells{c.walkableHeight,   c.walkableClimb,       c.walkableRadius,
                     c.maxEdgeLen,       c.minRegionArea,       c.mergeRegionArea,
                     c.detailSampleDist, c.detailSampleMaxError};
}

Status NavMeshSettings::Validate() const {
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v > lo && v <= hi; };
  if (!in(cell_size_m, 0, 1))
    return Status::InvalidArgument("navmesh cell_size_m must be in (0, 1]");
  if (!in(cell_height_m, 0, 1))
    return Status::InvalidArgument("navmesh cell_height_m must be in (0, 1]");
  if (!in(agent_height_m, 0, 10))
    return Status::InvalidArgument("navmesh agent_height_m must be in (0, 10]");
  if (!in(agent_radius_m, -1e-12, 5))
    return Status::InvalidArgument("navmesh agent_radius_m must be in [0, 5]");
  if (!(agent_max_climb_m >= 0 && agent_max_climb_m <= agent_height_m)) {
    return Status::InvalidArgument("navmesh agent_max_climb_m must be in [0, agent_height_m]");
  }
  if (!(agent_max_slope_deg >= 0 && agent_max_slope_deg < 90)) {
    return Status::InvalidArgument("navmesh agent_max_slope_deg must be in [0, 90)");
  }
  if (verts_per_poly < 3 || verts_per_poly > DT_VERTS_PER_POLYGON) {
    return Status::InvalidArgument("navmesh verts_per_poly must be in [3, 6]");
  }
  if (region_min_size < 0 || region_merge_size < 0 || edge_max_len < 0 || edge_max_error < 0 ||
      detail_sample_dist < 0 || detail_sample_max_error < 0) {
    return Status::InvalidArgument("navmesh sizes and errors must be non-negative");
  }
  return Status::Ok();
}

Json NavMeshSettings::ToJson() const {
  return Json{{"cell_size_m", cell_size_m},
              {"cell_height_m", cell_height_m},
              {"agent_height_m", agent_height_m},
              {"agent_radius_m", agent_radius_m},
              {"agent_max_climb_m", agent_max_climb_m},
              {"agent_max_slope_deg", agent_max_slope_deg},
              {"region_min_size", region_min_size},
              {"region_merge_size", region_merge_size},
              {"edge_max_len", edge_max_len},
              {"edge_max_error", edge_max_error},
              {"verts_per_poly", verts_per_poly},
              {"detail_sample_dist", detail_sample_dist},
              {"detail_sample_max_error", detail_sample_max_error},
              {"filter_low_hanging_obstacles", filter_low_hanging_obstacles},
              {"filter_ledge_spans", filter_ledge_spans},
              {"filter_walkable_low_height_spans", filter_walkable_low_height_spans}};
}

Result<NavMeshSettings> NavMeshSettings::FromConfig(ConfigReader* r) {
  NavMeshSettings s;
  RETURN_IF_ERROR(r->Get("cell_size_m", &s.cell_size_m));
  RETURN_IF_ERROR(r->Get("cell_height_m", &s.cell_height_m));
  RETURN_IF_ERROR(r->Get("agent_height_m", &s.agent_height_m));
  RETURN_IF_ERROR(r->Get("agent_radius_m", &s.agent_radius_m));
  RETURN_IF_ERROR(r->Get("agent_max_climb_m", &s.agent_max_climb_m));
  RETURN_IF_ERROR(r->Get("agent_max_slope_deg", &s.agent_max_slope_deg));
  RETURN_IF_ERROR(r->Get("region_min_size", &s.region_min_size));
  RETURN_IF_ERROR(r->Get("region_merge_size", &s.region_merge_size));
  RETURN_IF_ERROR(r->Get("edge_max_len", &s.edge_max_len));
  RETURN_IF_ERROR(r->Get("edge_max_error", &s.edge_max_error));
  RETURN_IF_ERROR(r->Get("verts_per_poly", &s.verts_per_poly));
  RETURN_IF_ERROR(r->Get("detail_sample_dist", &s.detail_sample_dist));
  RETURN_IF_ERROR(r->Get("detail_sample_max_error", &s.detail_sample_max_error));
  RETURN_IF_ERROR(r->Get("filter_low_hanging_obstacles", &s.filter_low_hanging_obstacles));
  RETURN_IF_ERROR(r->Get("filter_ledge_spans", &s.filter_ledge_spans));
  RETURN_IF_ERROR(r->Get("filter_walkable_low_height_spans", &s.filter_walkable_low_height_spans));
  RETURN_IF_ERROR(r->Finish());
  RETURN_IF_ERROR(r->InContext(s.Validate()));
  return s;
}

void NavMesh::DetourFree::operator()(dtNavMesh* m) const { dtFreeNavMesh(m); }

NavMesh::~NavMesh() = default;

int NavMesh::LargestIsland() const {
  int best = island_count() > 0 ? 0 : -1;
  for (int i = 1; i < island_count(); ++i) {
    if (island_area_[i] > island_area_[best]) best = i;
  }
  return best;
}

int NavMesh::polygon_count() const {
  int n = 0;
  const dtNavMesh* m = mesh_.get();
  for (int i = 0; i < m->getMaxTiles(); ++i) {
    const dtMeshTile* t = m->getTile(i);
    if (t && t->header) n += t->header->polyCount;
  }
  return n;
}

std::vector<std::vector<Vec3>> NavMesh::PolygonOutlines() const {
  std::vector<std::vector<Vec3>> out;
  const dtNavMesh* m = mesh_.get();
  for (int i = 0; i < m->getMaxTiles(); ++i) {
    const dtMeshTile* t = m->getTile(i);
    if (!t || !t->header) continue;
    for (int p = 0; p < t->header->polyCount; ++p) {
      const dtPoly& poly = t->polys[p];
      if (poly.getType() == DT_POLYTYPE_OFFMESH_CONNECTION) continue;
      std::vector<Vec3> outline;
      for (int v = 0; v < poly.vertCount; ++v) {
        const float* xyz = &t->verts[3 * poly.verts[v]];
        outline.push_back({xyz[0], xyz[1], xyz[2]});
      }
      out.push_back(std::move(outline));
    }
  }
  return out;
}

Result<std::unique_ptr<NavMesh>> NavMesh::Bake(const SceneMesh& scene, const NavMeshSettings& s,
                                               BakeStats* stats) {
  RETURN_IF_ERROR(s.Validate());
  Stopwatch timer;
  if (scene.triangle_count() == 0)
    return Status::InvalidArgument("navmesh: the scene has no triangles");
  const float* verts = scene.positions.data();
  const int nverts = static_cast<int>(scene.vertex_count());
  const int ntris = static_cast<int>(scene.triangle_count());
  const int* tris = reinterpret_cast<const int*>(scene.indices.data());

  // Step 1: configuration, as habitat-sim derives it from NavMeshSettings.
  rcConfig cfg = RecastConfig(s);
  rcCalcBounds(verts, nverts, cfg.bmin, cfg.bmax);
  rcCalcGridSize(cfg.bmin, cfg.bmax, cfg.cs, &cfg.width, &cfg.height);
  if (static_cast<int64_t>(cfg.width) * cfg.height > 400'000'000) {
    return Status::InvalidArgument("navmesh: grid of " + std::to_string(cfg.width) + " x " +
                                   std::to_string(cfg.height) +
                                   " cells is too large; raise cell_size_m");
  }

  rcContext ctx(false);
  RecastArtifacts a;
  // Step 2: rasterise walkable triangles into a heightfield.
  a.solid = rcAllocHeightfield();
  if (!a.solid || !rcCreateHeightfield(&ctx, *a.solid, cfg.width, cfg.height, cfg.bmin, cfg.bmax,
                                       cfg.cs, cfg.ch)) {
    return Status::Internal("navmesh: cannot allocate the heightfield");
  }
  std::vector<unsigned char> areas(ntris, 0);
  rcMarkWalkableTriangles(&ctx, cfg.walkableSlopeAngle, verts, nverts, tris, ntris, areas.data());
  if (!rcRasterizeTriangles(&ctx, verts, nverts, tris, areas.data(), ntris, *a.solid,
                            cfg.walkableClimb)) {
    return Status::Internal("navmesh: rasterisation failed");
  }
  // Step 3: filter spans the agent cannot stand on.
  if (s.filter_low_hanging_obstacles)
    rcFilterLowHangingWalkableObstacles(&ctx, cfg.walkableClimb, *a.solid);
  if (s.filter_ledge_spans)
    rcFilterLedgeSpans(&ctx, cfg.walkableHeight, cfg.walkableClimb, *a.solid);
  if (s.filter_walkable_low_height_spans)
    rcFilterWalkableLowHeightSpans(&ctx, cfg.walkableHeight, *a.solid);
  // Step 4: compact heightfield, erode by the agent radius, watershed regions.
  a.chf = rcAllocCompactHeightfield();
  if (!a.chf ||
      !rcBuildCompactHeightfield(&ctx, cfg.walkableHeight, cfg.walkableClimb, *a.solid, *a.chf)) {
    return Status::Internal("navmesh: compact heightfield failed");
  }
  if (!rcErodeWalkableArea(&ctx, cfg.walkableRadius, *a.chf) ||
      !rcBuildDistanceField(&ctx, *a.chf) ||
      !rcBuildRegions(&ctx, *a.chf, 0, cfg.minRegionArea, cfg.mergeRegionArea)) {
    return Status::Internal("navmesh: region building failed");
  }
  // Step 5: contours, polygons, detail mesh.
  a.cset = rcAllocContourSet();
  if (!a.cset ||
      !rcBuildContours(&ctx, *a.chf, cfg.maxSimplificationError, cfg.maxEdgeLen, *a.cset)) {
    return Status::Internal("navmesh: contour building failed");
  }
  a.pmesh = rcAllocPolyMesh();
  if (!a.pmesh || !rcBuildPolyMesh(&ctx, *a.cset, cfg.maxVertsPerPoly, *a.pmesh)) {
    return Status::Internal("navmesh: polygon mesh building failed");
  }
  a.dmesh = rcAllocPolyMeshDetail();
  if (!a.dmesh || !rcBuildPolyMeshDetail(&ctx, *a.pmesh, *a.chf, cfg.detailSampleDist,
                                         cfg.detailSampleMaxError, *a.dmesh)) {
    return Status::Internal("navmesh: detail mesh building failed");
  }
  if (a.pmesh->npolys == 0) {
    return Status::InvalidArgument("navmesh: no walkable surface (is the up axis right?)");
  }
  if (a.pmesh->nverts >= 0xffff) {
    return Status::InvalidArgument(
        "navmesh: too many vertices for one Detour tile; raise cell_size_m");
  }
  for (int i = 0; i < a.pmesh->npolys; ++i) {
    if (a.pmesh->areas[i] == RC_WALKABLE_AREA) a.pmesh->areas[i] = kPolyAreaGround;
    a.pmesh->flags[i] = kNavPolyFlagWalk;
  }
  // Step 6: Detour tile data.
  dtNavMeshCreateParams p{};
  p.verts = a.pmesh->verts;
  p.vertCount = a.pmesh->nverts;
  p.polys = a.pmesh->polys;
  p.polyAreas = a.pmesh->areas;
  p.polyFlags = a.pmesh->flags;
  p.polyCount = a.pmesh->npolys;
  p.nvp = a.pmesh->nvp;
  p.detailMeshes = a.dmesh->meshes;
  p.detailVerts = a.dmesh->verts;
  p.detailVertsCount = a.dmesh->nverts;
  p.detailTris = a.dmesh->tris;
  p.detailTriCount = a.dmesh->ntris;
  p.walkableHeight = static_cast<float>(s.agent_height_m);
  p.walkableRadius = static_cast<float>(s.agent_radius_m);
  p.walkableClimb = static_cast<float>(s.agent_max_climb_m);
  rcVcopy(p.bmin, a.pmesh->bmin);
  rcVcopy(p.bmax, a.pmesh->bmax);
  p.cs = cfg.cs;
  p.ch = cfg.ch;
  p.buildBvTree = true;
  unsigned char* data = nullptr;
  int data_size = 0;
  if (!dtCreateNavMeshData(&p, &data, &data_size))
    return Status::Internal("navmesh: dtCreateNavMeshData failed");
  std::unique_ptr<NavMesh> nm(new NavMesh());
  nm->mesh_.reset(dtAllocNavMesh());
  dtNavMeshParams params{};
  rcVcopy(params.orig, a.pmesh->bmin);
  params.tileWidth = a.pmesh->bmax[0] - a.pmesh->bmin[0];
  params.tileHeight = a.pmesh->bmax[2] - a.pmesh->bmin[2];
  params.maxTiles = 1;
  params.maxPolys = a.pmesh->npolys;
  if (dtStatusFailed(nm->mesh_->init(&params)) ||
      dtStatusFailed(nm->mesh_->addTile(data, data_size, DT_TILE_FREE_DATA, 0, nullptr))) {
    dtFree(data);
    return Status::Internal("navmesh: Detour rejected the tile");
  }
  nm->DisableZeroAreaPolys();
  RETURN_IF_ERROR(nm->Index());
  if (stats) {
    stats->seconds = timer.Seconds();
    stats->polygons = a.pmesh->npolys;
    stats->vertices = a.pmesh->nverts;
    stats->grid_width = cfg.width;
    stats->grid_height = cfg.height;
  }
  return nm;
}

namespace {

size_t Align4(size_t n) { return (n + 3) & ~size_t(3); }

// Detour's addTile trusts a tile's counts and indices; a .navmesh from
// outside (MP3D's, beside a scan) must prove them first: the sections its
// header counts fit in its bytes (dtCreateNavMeshData's layout), and every
// index a query follows (polygon vertices and neighbours, detail meshes and
// triangles, BV-tree leaves, off-mesh polygons) points inside them. A
// description of what is wrong, or empty.
std::string TileProblem(const unsigned char* data, size_t size) {
  if (size < sizeof(dtMeshHeader)) return "shorter than its header";
  dtMeshHeader h;
  std::memcpy(&h, data, sizeof(h));
  if (h.magic != DT_NAVMESH_MAGIC || h.version != DT_NAVMESH_VERSION) return "";  // Detour says
  for (int c : {h.vertCount, h.polyCount, h.maxLinkCount, h.detailMeshCount, h.detailVertCount,
                h.detailTriCount, h.bvNodeCount, h.offMeshConCount, h.offMeshBase}) {
    if (c < 0 || c > (1 << 24)) return "implausible counts";
  }
  const size_t header = Align4(sizeof(dtMeshHeader)), verts = Align4(12 * size_t(h.vertCount)),
               polys = Align4(sizeof(dtPoly) * size_t(h.polyCount)),
               links = Align4(sizeof(dtLink) * size_t(h.maxLinkCount)),
               dmeshes = Align4(sizeof(dtPolyDetail) * size_t(h.detailMeshCount)),
               dverts = Align4(12 * size_t(h.detailVertCount)),
               dtris = Align4(4 * size_t(h.detailTriCount)),
               bv = Align4(sizeof(dtBVNode) * size_t(h.bvNodeCount)),
               off = Align4(sizeof(dtOffMeshConnection) * size_t(h.offMeshConCount));
  if (header + verts + polys + links + dmeshes + dverts + dtris + bv + off > size) {
    return "its counts need more bytes than it has";
  }
  if (h.detailMeshCount < h.offMeshBase || h.offMeshBase + h.offMeshConCount > h.polyCount) {
    return "polygon and detail counts disagree";
  }
  dtPoly poly;
  dtPolyDetail pd;
  for (int i = 0; i < h.polyCount; ++i) {
    std::memcpy(&poly, data + header + verts + sizeof(dtPoly) * i, sizeof(poly));
    if (poly.vertCount > DT_VERTS_PER_POLYGON) return "a polygon has too many vertices";
    for (int j = 0; j < poly.vertCount; ++j) {
      if (poly.verts[j] >= h.vertCount) return "a polygon vertex is out of range";
      const unsigned short n = poly.neis[j];
      if (n != 0 && !(n & DT_EXT_LINK) && n > h.polyCount) return "a neighbour is out of range";
    }
    if (i >= h.offMeshBase) continue;  // off-mesh connections have no detail mesh
    std::memcpy(&pd, data + header + verts + polys + links + sizeof(dtPolyDetail) * i, sizeof(pd));
    if (size_t(pd.vertBase) + pd.vertCount > size_t(h.detailVertCount) ||
        size_t(pd.triBase) + pd.triCount > size_t(h.detailTriCount)) {
      return "a detail mesh is out of range";
    }
    const unsigned char* tris = data + header + verts + polys + links + dmeshes + dverts;
    for (unsigned t = 0; t < pd.triCount; ++t) {
      for (int k = 0; k < 3; ++k) {
        if (tris[(pd.triBase + t) * 4 + k] >= poly.vertCount + pd.vertCount) {
          return "a detail triangle is out of range";
        }
      }
    }
  }
  dtBVNode node;
  for (int i = 0; i < h.bvNodeCount; ++i) {
    std::memcpy(
        &node,
        data + header + verts + polys + links + dmeshes + dverts + dtris + sizeof(dtBVNode) * i,
        sizeof(node));
    // Leaves name polygons; an inner node's escape only skips ahead (Detour
    // stops at the end of the tree).
    if (node.i >= h.polyCount) return "a BV-tree leaf is out of range";
  }
  return "";
}

}  // namespace

Result<std::unique_ptr<NavMesh>> NavMesh::FromNavMeshSet(const std::string& b,
                                                         const std::string& origin) {
  if (b.size() < sizeof(NavMeshSetHeader))
    return Status::Corruption(origin + ": navmesh: header truncated");
  NavMeshSetHeader h;
  std::memcpy(&h, b.data(), sizeof(h));
  if (h.magic != kNavMeshSetMagic)
    return Status::Corruption(origin + ": navmesh: bad magic (not a NavMeshSet)");
  if (h.version != kNavMeshSetVersion) {
    return Status::Unsupported(origin + ": navmesh: NavMeshSet version " +
                               std::to_string(h.version));
  }
  if (h.num_tiles < 0 || h.num_tiles > (1 << 16) || h.params.maxTiles < h.num_tiles ||
      h.params.maxTiles <= 0 || h.params.maxPolys <= 0) {
    return Status::Corruption(origin + ": navmesh: implausible header");
  }
  std::unique_ptr<NavMesh> nm(new NavMesh());
  nm->mesh_.reset(dtAllocNavMesh());
  if (dtStatusFailed(nm->mesh_->init(&h.params)))
    return Status::Corruption(origin + ": navmesh: bad params");
  size_t pos = sizeof(h);
  for (int i = 0; i < h.num_tiles; ++i) {
    NavMeshTileHeader th;
    if (pos + sizeof(th) > b.size())
      return Status::Corruption(origin + ": navmesh: tile table truncated");
    std::memcpy(&th, b.data() + pos, sizeof(th));
    pos += sizeof(th);
    if (!th.tile_ref || th.data_size <= 0) break;
    if (pos + static_cast<size_t>(th.data_size) > b.size()) {
      return Status::Corruption(origin + ": navmesh: tile " + std::to_string(i) + " truncated");
    }
    const std::string problem = TileProblem(reinterpret_cast<const unsigned char*>(b.data()) + pos,
                                            static_cast<size_t>(th.data_size));
    if (!problem.empty()) {
      return Status::Corruption(origin + ": navmesh: tile " + std::to_string(i) + ": " + problem);
    }
    unsigned char* data = static_cast<unsigned char*>(dtAlloc(th.data_size, DT_ALLOC_PERM));
    if (!data) return Status::ResourceExhausted(origin + ": navmesh: out of memory");
    std::memcpy(data, b.data() + pos, th.data_size);
    pos += th.data_size;
    if (dtStatusFailed(
            nm->mesh_->addTile(data, th.data_size, DT_TILE_FREE_DATA, th.tile_ref, nullptr))) {
      dtFree(data);
      return Status::Corruption(origin + ": navmesh: tile " + std::to_string(i) +
                                " rejected by Detour");
    }
  }
  nm->DisableZeroAreaPolys();
  RETURN_IF_ERROR(nm->Index().WithContext(origin));
  return nm;
}

namespace {

// habitat-sim's polyArea: the 3-D area of a polygon's detail triangles, a
// float sum of 0.5 (double) x each cross product's float norm.
float PolyArea(const dtMeshTile* t, int pi) {
  const dtPoly& poly = t->polys[pi];
  const dtPolyDetail& pd = t->detailMeshes[pi];
  float area = 0;
  for (int j = 0; j < pd.triCount; ++j) {
    const unsigned char* tri = &t->detailTris[(pd.triBase + j) * 4];
    Eigen::Vector3f v[3];
    for (int k = 0; k < 3; ++k) {
      v[k] = Eigen::Map<const Eigen::Vector3f>(
          tri[k] < poly.vertCount ? &t->verts[poly.verts[tri[k]] * 3]
                                  : &t->detailVerts[(pd.vertBase + (tri[k] - poly.vertCount)) * 3]);
    }
    area += 0.5 * (v[1] - v[0]).cross(v[2] - v[1]).norm();
  }
  return area;
}

}  // namespace

void NavMesh::DisableZeroAreaPolys() {
  // As habitat-sim does when it builds or loads a navmesh: a polygon whose
  // detail triangles have no area (< 1e-5 m^2, compared in double) is
  // flagged disabled (and loses its walk flag), so no query enters it; the
  // walkable ones' areas sum to the navigable area.
  dtNavMesh* m = mesh_.get();
  navigable_area_ = 0;
  for (int ti = 0; ti < m->getMaxTiles(); ++ti) {
    const dtMeshTile* t = static_cast<const dtNavMesh*>(m)->getTile(ti);
    if (!t || !t->header) continue;
    for (int pi = 0; pi < t->header->polyCount; ++pi) {
      const float area = PolyArea(t, pi);
      if (area < 1e-5) {
        m->setPolyFlags(m->encodePolyId(t->salt, ti, pi), kPolyFlagDisabled);
      } else if (t->polys[pi].flags & kNavPolyFlagWalk) {
        navigable_area_ += area;
      }
    }
  }
}

std::string NavMesh::ToNavMeshSet() const {
  NavMeshSetHeader h{};
  h.magic = kNavMeshSetMagic;
  h.version = kNavMeshSetVersion;
  std::memcpy(&h.params, mesh_->getParams(), sizeof(dtNavMeshParams));
  const dtNavMesh* m = mesh_.get();
  for (int i = 0; i < m->getMaxTiles(); ++i) {
    const dtMeshTile* t = m->getTile(i);
    if (t && t->header && t->dataSize) h.num_tiles++;
  }
  std::string out(reinterpret_cast<const char*>(&h), sizeof(h));
  for (int i = 0; i < m->getMaxTiles(); ++i) {
    const dtMeshTile* t = m->getTile(i);
    if (!t || !t->header || !t->dataSize) continue;
    NavMeshTileHeader th{m->getTileRef(t), t->dataSize};
    out.append(reinterpret_cast<const char*>(&th), sizeof(th));
    out.append(reinterpret_cast<const char*>(t->data), t->dataSize);
  }
  return out;
}

int NavMesh::IslandOfPoly(unsigned int ref) const {
  unsigned int salt, it, ip;
  mesh_->decodePolyId(ref, salt, it, ip);
  size_t k = size_t(it) * max_polys_per_tile_ + ip;
  return k < poly_island_.size() ? poly_island_[k] : -1;
}

Status NavMesh::Index() {
  const dtNavMesh* m = mesh_.get();
  max_polys_per_tile_ = 0;
  for (int i = 0; i < m->getMaxTiles(); ++i) {
    const dtMeshTile* t = m->getTile(i);
    if (t && t->header) max_polys_per_tile_ = std::max(max_polys_per_tile_, t->header->polyCount);
  }
  if (max_polys_per_tile_ == 0) return Status::Corruption("navmesh has no polygons");
  poly_island_.assign(size_t(m->getMaxTiles()) * max_polys_per_tile_, -1);
  bmin_ = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
           std::numeric_limits<float>::max()};
  bmax_ = {std::numeric_limits<float>::lowest(), std::numeric_limits<float>::lowest(),
           std::numeric_limits<float>::lowest()};
  ForEachGroundPoly(m, [&](const dtMeshTile* tile, int, const dtPoly& poly, unsigned int) {
    for (int v = 0; v < poly.vertCount; ++v) {
      const float* p = &tile->verts[poly.verts[v] * 3];
      for (int k = 0; k < 3; ++k) {
        bmin_[k] = std::min(bmin_[k], p[k]);
        bmax_[k] = std::max(bmax_[k], p[k]);
      }
    }
  });
  // Islands as habitat-sim's IslandSystem: a flood from every polygon not
  // yet reached, in tile and polygon order (a disabled one too: it may join
  // walkable neighbours that touch only through it), over links to
  // polygons that pass the walk filter.
  for (int ti = 0; ti < m->getMaxTiles(); ++ti) {
    const dtMeshTile* t = m->getTile(ti);
    if (!t || !t->header) continue;
    for (int pi = 0; pi < t->header->polyCount; ++pi) {
      if (poly_island_[size_t(ti) * max_polys_per_tile_ + pi] < 0) {
        FloodIsland(m->getPolyRefBase(t) | static_cast<unsigned int>(pi));
      }
    }
  }
  return Status::Ok();
}

size_t NavMesh::PolyKey(unsigned int ref) const {
  unsigned int salt, it, ip;
  mesh_->decodePolyId(ref, salt, it, ip);
  return size_t(it) * max_polys_per_tile_ + ip;
}

void NavMesh::FloodIsland(unsigned int first) {
  const dtNavMesh* m = mesh_.get();
  const int island = static_cast<int>(island_area_.size());
  poly_island_[PolyKey(first)] = island;
  double area = 0;
  float surface = 0;
  std::vector<Eigen::Vector3f> verts;
  std::vector<unsigned int> stack(1, first);
  while (!stack.empty()) {
    const unsigned int ref = stack.back();
    stack.pop_back();
    const dtMeshTile* t = nullptr;
    const dtPoly* pl = nullptr;
    m->getTileAndPolyByRefUnsafe(ref, &t, &pl);
    const float* v0 = &t->verts[pl->verts[0] * 3];
    const bool walkable = pl->getType() == DT_POLYTYPE_GROUND && (pl->flags & kNavPolyFlagWalk);
    if (walkable) surface += PolyArea(t, static_cast<int>(pl - t->polys));
    for (int v = 0; v < pl->vertCount; ++v) {
      const float* p = &t->verts[pl->verts[v] * 3];
      verts.emplace_back(p[0], p[1], p[2]);
      if (v >= 2 && walkable) area += GroundArea(v0, &t->verts[pl->verts[v - 1] * 3], p);
    }
    for (unsigned int l = pl->firstLink; l != DT_NULL_LINK; l = t->links[l].next) {
      const unsigned int nref = t->links[l].ref;
      const dtMeshTile* nt = nullptr;
      const dtPoly* np = nullptr;
      if (!nref || dtStatusFailed(m->getTileAndPolyByRef(nref, &nt, &np)) ||
          !(np->flags & kNavPolyFlagWalk) || poly_island_[PolyKey(nref)] >= 0) {
        continue;
      }
      poly_island_[PolyKey(nref)] = island;
      stack.push_back(nref);
    }
  }
  island_area_.push_back(area);
  island_surface_area_.push_back(surface);
  island_radius_.push_back(IslandRadiusOf(verts));
}

float NavMesh::IslandRadiusOf(const std::vector<Eigen::Vector3f>& verts) {
  // habitat's: the largest distance of the vertices from their mean, in float.
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  for (const auto& v : verts) centroid += v;
  centroid /= static_cast<float>(verts.size());
  float radius = 0;
  for (const auto& v : verts) radius = std::max(radius, (v - centroid).norm());
  return radius;
}

}  // namespace agnav::nav
