#include "nav/query.h"

#include "nav/detour_util.h"

#include <DetourNavMesh.h>
#include <DetourNavMeshQuery.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace agnav::nav {
namespace {

constexpr int kMaxPathPolys = 4096;
const float kPickExtents[3] = {2.0f, 4.0f, 2.0f};

void ToF(const Vec3& v, float out[3]) {
  for (int k = 0; k < 3; ++k) out[k] = static_cast<float>(v[k]);
}
Vec3 ToD(const float v[3]) { return {v[0], v[1], v[2]}; }
double Dist(const Vec3& a, const Vec3& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

// splitmix64 in [0, 1).
double Uniform(uint64_t* s) {
  uint64_t z = (*s += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return (z >> 11) * (1.0 / 9007199254740992.0);
}

}  // namespace

NavQuery::NavQuery(const NavMesh& mesh) : mesh_(mesh), filter_(std::make_unique<dtQueryFilter>()) {
  filter_->setIncludeFlags(0xffff);
  filter_->setExcludeFlags(0);
}

NavQuery::~NavQuery() { dtFreeNavMeshQuery(query_); }

Result<std::unique_ptr<NavQuery>> NavQuery::Create(const NavMesh& mesh) {
  std::unique_ptr<NavQuery> q(new NavQuery(mesh));
  q->query_ = dtAllocNavMeshQuery();
  if (!q->query_ || dtStatusFailed(q->query_->init(mesh.detour(), 4096))) {
    return Status::Internal("cannot create a Detour query");
  }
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
         std::hypot(s.point[0] - p[0], s.point[2] - p[2]) < 1e-4;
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
  std::vector<dtPolyRef> polys(kMaxPathPolys);
  std::vector<float> straight(3 * kMaxPathPolys);
  for (size_t g = 0; g < goals.size(); ++g) {
    Snap end = SnapPoint(goals[g]);
    // Islands first: a cross-island findPath falls into Detour's slow partial search.
    if (!end.found || mesh_.IslandOfPoly(end.poly) != start_island) continue;
    float s[3], e[3];
    ToF(start.point, s);
    ToF(end.point, e);
    int npolys = 0;
    dtStatus st = query_->findPath(start.poly, end.poly, s, e, filter_.get(), polys.data(), &npolys,
                                   kMaxPathPolys);
    if (dtStatusFailed(st) || npolys == 0 || polys[npolys - 1] != end.poly) continue;
    int nstraight = 0;
    st = query_->findStraightPath(s, e, polys.data(), npolys, straight.data(), nullptr, nullptr,
                                  &nstraight, kMaxPathPolys);
    if (dtStatusFailed(st) || nstraight == 0) continue;
    GeodesicPath path;
    path.reachable = true;
    path.goal_index = static_cast<int>(g);
    for (int i = 0; i < nstraight; ++i) {
      path.points.push_back(ToD(&straight[3 * i]));
      if (i > 0) path.distance_m += Dist(path.points[i - 1], path.points[i]);
    }
    if (path.distance_m < best.distance_m) best = std::move(path);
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
  auto sq = [](const Vec3& a, const Vec3& b) {
    return (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
           (a[2] - b[2]) * (a[2] - b[2]);
  };
  r.collided = sq(r.position, from) + 1e-5 < sq(to, from);
  return r;
}

Vec3 NavQuery::RandomPoint(uint64_t* rng, int island) const {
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
  if (sample_tris_.empty()) return {0, 0, 0};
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
