#include "nav/query.h"

#include "nav/detour_util.h"

#include <DetourNavMesh.h>
#include <DetourNavMeshQuery.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace agnav::nav {
namespace {

const float kPickExtents[3] = {2.0f, 4.0f, 2.0f};

void ToF(const Vec3& v, float out[3]) {
  for (int k = 0; k < 3; ++k) out[k] = static_cast<float>(v[k]);
}
Vec3 ToD(const float v[3]) { return {v[0], v[1], v[2]}; }
double Dist(const Vec3& a, const Vec3& b) { return (a - b).norm(); }

// splitmix64 in [0, 1).
double Uniform(uint64_t* s) {
  uint64_t z = (*s += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return (z >> 11) * (1.0 / 9007199254740992.0);
}

}  // namespace

NavQuery::NavQuery(const NavMesh& mesh, const NavQueryOptions& options)
    : mesh_(mesh), options_(options), filter_(std::make_unique<dtQueryFilter>()) {
  // habitat-sim's filter: walkable polygons only (disabled ones are not).
  filter_->setIncludeFlags(kNavPolyFlagWalk);
  filter_->setExcludeFlags(0);
}

void NavQuery::DetourFree::operator()(dtNavMeshQuery* q) const { dtFreeNavMeshQuery(q); }

NavQuery::~NavQuery() = default;

Result<std::unique_ptr<NavQuery>> NavQuery::Create(const NavMesh& mesh,
                                                   const NavQueryOptions& options) {
  if (options.max_nodes < 1 || options.max_nodes > 65535 || options.max_path_polys < 1 ||
      options.max_path_polys > 65535) {
    return Status::InvalidArgument("max_nodes and max_path_polys must be in [1, 65535]");
  }
  std::unique_ptr<NavQuery> q(new NavQuery(mesh, options));
  q->query_.reset(dtAllocNavMeshQuery());
  if (!q->query_ || dtStatusFailed(q->query_->init(mesh.detour(), options.max_nodes))) {
    return Status::Internal("cannot create a Detour query");
  }
  q->path_polys_.resize(options.max_path_polys);
  q->straight_.resize(3 * size_t(options.max_path_polys));
  return q;
}

Snap NavQuery::SnapPoint(const Vec3& p) const {
  float c[3], nearest[3];
  ToF(p, c);
  Snap s;
  dtPolyRef ref = 0;
  bool over = false;
  if (dtStatusFailed(
          query_->findNearestPoly(c, kPickExtents, filter_.get(), &ref, nearest, &over)) ||
      !ref) {
    return s;
  }
  s.found = true;
  s.poly = ref;
  s.point = ToD(nearest);
  s.distance_m = Dist(s.point, p);
  s.over_poly = over;
  return s;
}

bool NavQuery::IsNavigable(const Vec3& p, double max_y_delta_m) const {
  Snap s = SnapPoint(p);
  if (!s.found || !s.over_poly) return false;
  return std::abs(s.point[1] - p[1]) <= max_y_delta_m &&
         PlanarDistance(s.point, p) < 1e-4;
}

int NavQuery::IslandAt(const Vec3& p) const {
  Snap s = SnapPoint(p);
  return s.found ? mesh_.IslandOfPoly(s.poly) : -1;
}

std::optional<double> NavQuery::FloorHeight(const Vec3& p) const {
  Snap s = SnapPoint(p);
  if (!s.found || !s.over_poly) return std::nullopt;
  return s.point[1];
}

GeodesicPath NavQuery::Geodesic(const Vec3& from, const std::vector<Vec3>& goals) const {
  GeodesicPath best;
  best.distance_m = std::numeric_limits<double>::infinity();
  Snap start = SnapPoint(from);
  if (!start.found) return best;
  int start_island = mesh_.IslandOfPoly(start.poly);
  dtPolyRef* polys = path_polys_.data();
  const int max_polys = options_.max_path_polys;
  for (size_t g = 0; g < goals.size(); ++g) {
    Snap end = SnapPoint(goals[g]);
    // Islands first: a cross-island findPath falls into Detour's slow partial search.
    if (!end.found || mesh_.IslandOfPoly(end.poly) != start_island) continue;
    float s[3], e[3];
    ToF(start.point, s);
    ToF(end.point, e);
    int npolys = 0;
    dtStatus st =
        query_->findPath(start.poly, end.poly, s, e, filter_.get(), polys, &npolys, max_polys);
    if (dtStatusFailed(st) || npolys == 0) continue;
    // Detour says DT_PARTIAL_RESULT when it ran out of nodes; a corridor cut
    // at max_polys ends elsewhere without saying so.
    const bool partial = dtStatusDetail(st, DT_PARTIAL_RESULT) || polys[npolys - 1] != end.poly;
    if (partial) {
      // Straight path to the closest point of the last polygon reached.
      float closest[3];
      if (dtStatusFailed(query_->closestPointOnPoly(polys[npolys - 1], e, closest, nullptr))) {
        continue;
      }
      std::copy(closest, closest + 3, e);
    }
    int nstraight = 0;
    st = query_->findStraightPath(s, e, polys, npolys, straight_.data(), nullptr, nullptr,
                                  &nstraight, max_polys);
    if (dtStatusFailed(st) || nstraight == 0) continue;
    double distance = 0;
    for (int i = 1; i < nstraight; ++i) {
      distance += Dist(ToD(&straight_[3 * (i - 1)]), ToD(&straight_[3 * i]));
    }
    // A full path beats any partial one; then the shorter wins.
    const int rank = partial ? 1 : 2, best_rank = best.reachable ? 2 : (best.partial ? 1 : 0);
    if (rank < best_rank || (rank == best_rank && distance >= best.distance_m)) continue;
    best.reachable = !partial;
    best.partial = partial;
    best.goal_index = static_cast<int>(g);
    best.distance_m = distance;
    best.points.clear();
    for (int i = 0; i < nstraight; ++i) best.points.push_back(ToD(&straight_[3 * i]));
  }
  return best;
}

StepResult NavQuery::TryStep(const Vec3& from, const Vec3& to) const {
  StepResult r;
  r.position = from;
  Snap start = SnapPoint(from);
  if (!start.found) {
    r.collided = true;
    return r;
  }
  float s[3], e[3], result[3];
  ToF(from, s);
  ToF(to, e);
  dtPolyRef visited[16];
  int nvisited = 0;
  if (dtStatusFailed(query_->moveAlongSurface(start.poly, s, e, filter_.get(), result, visited,
                                              &nvisited, 16)) ||
      nvisited == 0) {
    r.collided = true;
    return r;
  }
  // moveAlongSurface keeps the start height; put the end point on the floor.
  float h = 0;
  if (dtStatusSucceed(query_->getPolyHeight(visited[nvisited - 1], result, &h))) result[1] = h;
  r.position = ToD(result);
  r.collided = (r.position - from).squaredNorm() + 1e-5 < (to - from).squaredNorm();
  return r;
}

Result<Vec3> NavQuery::RandomPoint(uint64_t* rng, int island) const {
  // Area-weighted choice of a polygon fan triangle, then a uniform point in it.
  const dtNavMesh* m = mesh_.detour();
  if (sample_island_ != island) {
    sample_tris_.clear();
    double total = 0;
    ForEachGroundPoly(m, [&](const dtMeshTile* t, int, const dtPoly& p, unsigned int ref) {
      if (island >= 0 && mesh_.IslandOfPoly(ref) != island) return;
      const float* v0 = &t->verts[p.verts[0] * 3];
      for (int v = 2; v < p.vertCount; ++v) {
        const float* v1 = &t->verts[p.verts[v - 1] * 3];
        const float* v2 = &t->verts[p.verts[v] * 3];
        total += GroundArea(v0, v1, v2);
        sample_tris_.push_back({v0, v1, v2, total, ref});
      }
    });
    sample_island_ = island;
  }
  if (sample_tris_.empty() || !(sample_tris_.back().cumulative_area > 0)) {
    return Status::NotFound(island < 0 ? std::string("the navmesh has no walkable area")
                                       : "navmesh island " + std::to_string(island) +
                                             " has no walkable area (the mesh has " +
                                             std::to_string(mesh_.island_count()) + " islands)");
  }
  double pick = Uniform(rng) * sample_tris_.back().cumulative_area;
  auto it = std::lower_bound(sample_tris_.begin(), sample_tris_.end(), pick,
                             [](const AreaTri& t, double x) { return t.cumulative_area < x; });
  const AreaTri& chosen = it == sample_tris_.end() ? sample_tris_.back() : *it;
  double r1 = std::sqrt(Uniform(rng)), r2 = Uniform(rng);
  Vec3 p;
  for (int k = 0; k < 3; ++k) {
    p[k] = (1 - r1) * chosen.a[k] + r1 * (1 - r2) * chosen.b[k] + r1 * r2 * chosen.c[k];
  }
  float pf[3], h = 0;
  ToF(p, pf);
  if (dtStatusSucceed(query_->getPolyHeight(chosen.ref, pf, &h))) p[1] = h;
  return p;
}

}  // namespace agnav::nav
