#include "nav/query.h"

#include "nav/detour_util.h"

#include <DetourNavMesh.h>
#include <DetourNavMeshQuery.h>

#include <Eigen/Core>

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
Eigen::Vector3f ToF(const Vec3& v) { return v.cast<float>(); }

// A Detour path status habitat-sim accepts: exactly DT_SUCCESS, no detail
// bit (out of nodes, partial result, buffer too small).
bool PlainSuccess(dtStatus s) { return s == DT_SUCCESS; }
bool RanOutOfBudget(dtStatus s) {
  return dtStatusDetail(s, DT_OUT_OF_NODES) || dtStatusDetail(s, DT_PARTIAL_RESULT) ||
         dtStatusDetail(s, DT_BUFFER_TOO_SMALL);
}

// habitat-sim's pathLength: the straight path's segment lengths summed in float.
float FloatLength(const float* points, int n) {
  float length = 0;
  for (int i = 1; i < n; ++i) {
    length += (Eigen::Map<const Eigen::Vector3f>(points + 3 * i) -
               Eigen::Map<const Eigen::Vector3f>(points + 3 * (i - 1)))
                  .norm();
  }
  return length;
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

Json NavQueryOptions::ToJson() const {
  return Json{{"query", NameOf<QueryMode>(kQueryModes, mode)}, {"allow_sliding", allow_sliding}};
}

Result<NavQueryOptions> NavQueryOptions::FromConfig(ConfigReader* reader) {
  NavQueryOptions o;
  RETURN_IF_ERROR(reader->GetEnum<QueryMode>("query", kQueryModes, &o.mode));
  RETURN_IF_ERROR(reader->Get("allow_sliding", &o.allow_sliding));
  return o;
}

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
  const bool habitat = options.mode == QueryMode::kHabitat;
  q->options_.max_nodes = habitat ? kHabitatMaxNodes : options.max_nodes;
  q->options_.max_path_polys = habitat ? kHabitatMaxPolys : options.max_path_polys;
  q->query_.reset(dtAllocNavMeshQuery());
  if (!q->query_ || dtStatusFailed(q->query_->init(mesh.detour(), q->options_.max_nodes))) {
    return Status::Internal("cannot create a Detour query");
  }
  // try_step's visited list is habitat's 256 in both modes.
  const int polys = std::max(q->options_.max_path_polys, kHabitatMaxPolys);
  q->path_polys_.resize(polys);
  q->straight_.resize(3 * size_t(polys));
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
  if (!s.found) return false;
  // In float, as habitat-sim compares them.
  const Eigen::Vector3f pf = ToF(p), sf = ToF(s.point);
  if (std::abs(sf[1] - pf[1]) > static_cast<float>(max_y_delta_m)) return false;
  return (Eigen::Vector2f(pf[0], pf[2]) - Eigen::Vector2f(sf[0], sf[2])).norm() <= 1e-2f;
}

int NavQuery::IslandAt(const Vec3& p) const {
  Snap s = SnapPoint(p);
  return s.found ? mesh_.IslandOfPoly(s.poly) : -1;
}

double NavQuery::IslandRadius(const Vec3& p) const {
  const int island = IslandAt(p);
  return island < 0 ? 0.0 : mesh_.IslandRadius(island);
}

double NavQuery::DistanceToClosestObstacle(const Vec3& p, double max_search_radius_m) const {
  return ClosestObstacle(p, max_search_radius_m).distance_m;
}

ObstacleHit NavQuery::ClosestObstacle(const Vec3& p, double max_search_radius_m) const {
  ObstacleHit hit;
  Snap s = SnapPoint(p);
  if (!s.found) return hit;
  float c[3], pos[3] = {0, 0, 0}, normal[3] = {0, 0, 0}, dist = NAN;
  ToF(s.point, c);
  query_->findDistanceToWall(s.poly, c, static_cast<float>(max_search_radius_m), filter_.get(),
                             &dist, pos, normal);
  hit.position = ToD(pos);
  hit.normal = ToD(normal);
  hit.distance_m = dist;
  return hit;
}

Snap NavQuery::SnapPointOnIsland(const Vec3& p, int island) const {
  if (island < 0) return SnapPoint(p);
  Snap best;
  float c[3];
  ToF(p, c);
  dtPolyRef polys[512];
  int n = 0;
  if (dtStatusFailed(query_->queryPolygons(c, kPickExtents, filter_.get(), polys, &n, 512))) {
    return best;
  }
  float best_d = std::numeric_limits<float>::max();
  for (int i = 0; i < n; ++i) {
    if (mesh_.IslandOfPoly(polys[i]) != island) continue;
    float closest[3];
    bool over = false;
    if (dtStatusFailed(query_->closestPointOnPoly(polys[i], c, closest, &over))) continue;
    const dtMeshTile* tile = nullptr;
    const dtPoly* poly = nullptr;
    mesh_.detour()->getTileAndPolyByRefUnsafe(polys[i], &tile, &poly);
    const float climb = tile->header->walkableClimb;
    const float dy = c[1] - closest[1];
    float d = 0;
    if (over) {
      d = std::abs(dy) - climb;
      d = d > 0 ? d * d : 0;
    } else {
      const float dx = c[0] - closest[0], dz = c[2] - closest[2];
      d = dx * dx + dy * dy + dz * dz;
    }
    if (d < best_d) {
      best_d = d;
      best.found = true;
      best.poly = polys[i];
      best.point = ToD(closest);
      best.over_poly = over;
    }
  }
  if (best.found) best.distance_m = Dist(best.point, p);
  return best;
}

std::optional<double> NavQuery::FloorHeight(const Vec3& p) const {
  Snap s = SnapPoint(p);
  if (!s.found || !s.over_poly) return std::nullopt;
  return s.point[1];
}

// One goal's answer (habitat-sim's findPathInternal); its points are in straight_.
struct NavQuery::GoalPath {
  bool found = false, partial = false, hit_limit = false;
  float length = 0;
  int npoints = 0;
};

GeodesicPath NavQuery::Geodesic(const Vec3& from, const std::vector<Vec3>& goals) const {
  GeodesicPath best;
  best.distance_m = std::numeric_limits<double>::infinity();
  const Snap start = SnapPoint(from);
  if (!start.found) return best;
  // habitat-sim's findPathSetup: a goal off the navmesh makes the whole query fail.
  std::vector<Snap>& ends = ends_;  // scratch (the query is per thread)
  ends.resize(goals.size());
  for (size_t g = 0; g < goals.size(); ++g) {
    ends[g] = SnapPoint(goals[g]);
    if (!ends[g].found) return best;
  }
  // MultiGoalShortestPath: goals in order of their straight-line distance,
  // a goal skipped once that bound exceeds the best path found.
  std::vector<size_t>& order = order_;
  std::vector<float>& bound = bound_;
  order.resize(goals.size());
  bound.assign(goals.size(), 0.0f);
  for (size_t g = 0; g < goals.size(); ++g) {
    order[g] = g;
    if (goals.size() > 1) bound[g] = (ToF(goals[g]) - ToF(from)).norm();
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return bound[a] < bound[b]; });
  float best_length = std::numeric_limits<float>::infinity();
  int best_rank = 0;  // 2: a full path, 1: a partial one (large mode), 0: none yet
  for (size_t g : order) {
    if (best_rank == 2 && bound[g] > best_length) continue;
    GoalPath p = PathTo(from, start, goals[g], ends[g]);
    if (p.hit_limit) best.hit_limit = true;
    if (!p.found) continue;
    // A full path beats any partial one; then the shorter wins.
    const int rank = p.partial ? 1 : 2;
    if (rank < best_rank || (rank == best_rank && !(p.length < best_length))) continue;
    best_rank = rank;
    best_length = p.length;
    best.reachable = !p.partial;
    best.partial = p.partial;
    best.goal_index = static_cast<int>(g);
    best.distance_m = p.length;
    best.points.clear();
    for (int i = 0; i < p.npoints; ++i) best.points.push_back(ToD(&straight_[3 * i]));
  }
  if (best.hit_limit) ++limit_hits_;
  return best;
}

NavQuery::GoalPath NavQuery::PathTo(const Vec3& from, const Snap& start, const Vec3& goal,
                                    const Snap& end) const {
  GoalPath out;
  const Eigen::Vector3f path_start = ToF(start.point), path_end = ToF(end.point);
  // The trivial path: habitat compares the snapped points with Eigen's isApprox.
  if (path_start.isApprox(path_end)) {
    std::copy(path_start.data(), path_start.data() + 3, &straight_[0]);
    std::copy(path_end.data(), path_end.data() + 3, &straight_[3]);
    out.found = true;
    out.npoints = 2;
    return out;
  }
  // Islands first: a cross-island findPath falls into Detour's slow partial search.
  const int island = mesh_.IslandOfPoly(start.poly);
  if (island < 0 || mesh_.IslandOfPoly(end.poly) != island) return out;
  dtPolyRef* polys = path_polys_.data();
  const int max_polys = options_.max_path_polys;
  int npolys = 0;
  dtStatus st = query_->findPath(start.poly, end.poly, path_start.data(), path_end.data(),
                                 filter_.get(), polys, &npolys, max_polys);
  if (dtStatusFailed(st) || npolys == 0) return out;
  // Detour says DT_PARTIAL_RESULT when it ran out of nodes; a corridor cut
  // at max_polys ends elsewhere.
  const bool cut = RanOutOfBudget(st) || polys[npolys - 1] != end.poly;
  float s[3], e[3];
  ToF(from, s);
  ToF(goal, e);
  if (options_.mode == QueryMode::kHabitat) {
    if (!PlainSuccess(st)) {
      out.hit_limit = RanOutOfBudget(st);
      return out;
    }
  } else if (cut) {
    out.hit_limit = true;
    out.partial = true;
    // The straight path to the closest point of the last polygon reached.
    float closest[3];
    if (dtStatusFailed(query_->closestPointOnPoly(polys[npolys - 1], e, closest, nullptr))) {
      return out;
    }
    std::copy(closest, closest + 3, e);
  }
  int nstraight = 0;
  st = query_->findStraightPath(s, e, polys, npolys, straight_.data(), nullptr, nullptr, &nstraight,
                                max_polys);
  if (dtStatusFailed(st) || nstraight == 0) return out;
  if (options_.mode == QueryMode::kHabitat && !PlainSuccess(st)) {
    out.hit_limit = RanOutOfBudget(st);
    return out;
  }
  if (RanOutOfBudget(st)) {  // large mode: more corners than max_path_polys, cut short
    out.hit_limit = true;
    out.partial = true;
  }
  out.found = true;
  out.npoints = nstraight;
  out.length = FloatLength(straight_.data(), nstraight);
  return out;
}

StepResult NavQuery::TryStep(const Vec3& from, const Vec3& to, bool sliding) const {
  // habitat-sim's PathFinder::Impl::tryStep, then its agent's collision test.
  StepResult r;
  const Eigen::Vector3f start = ToF(from), end = ToF(to);
  Eigen::Vector3f result = start;
  const Snap s = SnapPoint(from), e = SnapPoint(to);
  const int island = s.found ? mesh_.IslandOfPoly(s.poly) : -1;
  if (s.found && e.found && island >= 0 && mesh_.IslandOfPoly(e.poly) == island) {
    const Eigen::Vector3f path_start = ToF(s.point);
    dtPolyRef* visited = path_polys_.data();
    int nvisited = 0;
    Eigen::Vector3f moved = start;
    if (sliding) {
      query_->moveAlongSurface(s.poly, path_start.data(), end.data(), filter_.get(), moved.data(),
                               visited, &nvisited, kHabitatMaxPolys);
    } else {
      // Along the segment until the first wall it meets (t > 1: none).
      float t = 0, normal[3];
      if (dtStatusSucceed(query_->raycast(s.poly, path_start.data(), end.data(), filter_.get(), &t,
                                          normal, visited, &nvisited, kHabitatMaxPolys))) {
        moved = t > 1 ? end : Eigen::Vector3f(path_start + t * (end - path_start));
      } else {
        nvisited = 0;
      }
    }
    if (nvisited > 0) {
      const dtPolyRef last = visited[nvisited - 1];
      query_->getPolyHeight(last, moved.data(), &moved[1]);
      // An end on an edge shared with another island (an infinitely thin
      // wall) is nudged 0.1 mm towards the centre of the polygon it belongs in.
      const Snap landed = SnapPoint(moved.cast<double>());
      if (!landed.found || mesh_.IslandOfPoly(landed.poly) != island) {
        const dtMeshTile* tile = nullptr;
        const dtPoly* poly = nullptr;
        mesh_.detour()->getTileAndPolyByRefUnsafe(last, &tile, &poly);
        Eigen::Vector3f centre = Eigen::Vector3f::Zero();
        for (int v = 0; v < poly->vertCount; ++v) {
          centre += Eigen::Map<const Eigen::Vector3f>(&tile->verts[poly->verts[v] * 3]);
        }
        centre /= static_cast<float>(poly->vertCount);
        moved += 1e-4f * (centre - moved).normalized();
      }
      result = moved;
    }
  }
  r.position = result.cast<double>();
  r.collided = (result - start).squaredNorm() + 1e-5f < (end - start).squaredNorm();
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
