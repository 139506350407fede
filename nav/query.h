// Navmesh queries: snapping, navigability, geodesic distance and paths,
// islands, floor height, and Habitat's sliding step filter.
//
// Thread safety: one NavQuery per thread over a shared, immutable NavMesh.
#pragma once

#include <array>
#include <limits>
#include <memory>
#include <optional>
#include <vector>

#include "base/config.h"
#include "base/geometry.h"
#include "base/status.h"
#include "nav/navmesh.h"

class dtNavMeshQuery;
class dtQueryFilter;

namespace agnav::nav {

using agnav::Vec3;  // metres, agnav/Habitat frame (+Y up)

struct Snap {
  bool found = false;
  Vec3 point = Vec3::Zero();  // nearest point on the navmesh
  unsigned int poly = 0;
  double distance_m = 0;   // from the query point
  bool over_poly = false;  // the query point's (x, z) lies inside the polygon
};

// How geodesic queries search (the run config's `nav.query`, part of a
// run's identity).
enum class QueryMode {
  // habitat-sim's PathFinder (src/esp/nav/PathFinder.cpp), query for query:
  // a 2048-node A* over a corridor of at most 256 polygons; anything but
  // plain success (a search out of nodes, a corridor or straight path cut
  // at 256) is "no path" (+inf), as habitat answers it.
  kHabitat,
  // The same queries with agnav's larger budgets (max_nodes,
  // max_path_polys): where habitat gives up, a partial path to the closest
  // polygon reached is reported.
  kLarge,
};
inline constexpr EnumName<QueryMode> kQueryModes[] = {{QueryMode::kHabitat, "habitat"},
                                                      {QueryMode::kLarge, "large"}};

// habitat-sim's search budgets (PathFinder::Impl: initNavQuery, MAX_POLYS).
inline constexpr int kHabitatMaxNodes = 2048;
inline constexpr int kHabitatMaxPolys = 256;

// The shortest path to the nearest goal, as habitat-sim's
// MultiGoalShortestPath computes it: the start and every goal are snapped
// within (2, 4, 2) m (no path when any of them is off the navmesh); the
// polygon corridor is searched between the snapped points, and the straight
// path runs from the *requested* start to the *requested* goal (Detour keeps
// a requested point's height where it lies inside its polygon, so a goal
// 0.4 m above the floor is 0.4 m farther up); its length is summed in
// float. Three outcomes: reachable (a full path), partial (`large` mode
// only: the search ran out of budget before reaching any goal, `points` and
// `distance_m` describe the path to the closest polygon reached), or
// neither (off the navmesh, another island, or habitat's budget spent:
// distance +inf, no points).
struct GeodesicPath {
  bool reachable = false;
  bool partial = false;
  bool hit_limit = false;    // a search for some goal ran past its budget (habitat: that goal
                             // had no path; large: a partial path to it)
  double distance_m = 0;     // +inf unless reachable or partial
  std::vector<Vec3> points;  // straight path, (clamped) requested start .. end
  int goal_index = -1;       // which goal the path leads to
};

struct NavQueryOptions {
  QueryMode mode = QueryMode::kHabitat;
  // `large` mode's budgets (habitat mode always uses habitat's).
  int max_nodes = 4096;       // A* node pool of findPath, [1, 65535]
  int max_path_polys = 4096;  // longest polygon corridor kept, [1, 65535]
  // The agent's step filter: habitat-sim's allow_sliding (R2R-CE slides;
  // RxR-CE's config turns it off).
  bool allow_sliding = true;

  Json ToJson() const;  // {"query": "habitat", "allow_sliding": true}: what changes results
  // Reads `query` (habitat | large) and `allow_sliding`; unknown keys are
  // left to the caller's Finish().
  static Result<NavQueryOptions> FromConfig(ConfigReader* reader);
};

// The navmesh boundary nearest a point (habitat-sim's HitRecord).
struct ObstacleHit {
  Vec3 position = Vec3::Zero();  // on the boundary
  Vec3 normal = Vec3::Zero();    // of the boundary edge, towards the point
  double distance_m = std::numeric_limits<double>::infinity();
};

struct StepResult {
  Vec3 position = Vec3::Zero();  // where the agent ends up (on the navmesh)
  bool collided = false;         // the filtered move is shorter than the requested one
};

class NavQuery {
 public:
  // REQUIRES: `mesh` outlives the query.
  static Result<std::unique_ptr<NavQuery>> Create(const NavMesh& mesh,
                                                  const NavQueryOptions& options = {});
  ~NavQuery();
  NavQuery(const NavQuery&) = delete;
  NavQuery& operator=(const NavQuery&) = delete;

  // Nearest navmesh point within a box of half extents (2, 4, 2) m (Habitat's).
  Snap SnapPoint(const Vec3& p) const;
  // habitat-sim's is_navigable: p snaps to a polygon whose height is within
  // `max_y_delta_m` of p's and whose nearest point is within 1 cm of p in
  // (x, z) (so 5 mm outside a polygon's edge is navigable).
  bool IsNavigable(const Vec3& p, double max_y_delta_m = 0.5) const;
  // The geodesic distance from `from` to the nearest of `goals` (see
  // GeodesicPath). Unreachable and partial paths are outcomes, not errors.
  // Allocates only the returned points.
  GeodesicPath Geodesic(const Vec3& from, const std::vector<Vec3>& goals) const;
  // Island id of the polygon under p (-1 when off the navmesh).
  int IslandAt(const Vec3& p) const;
  // habitat-sim's island_radius: the radius (m) of the island p snaps to
  // (the largest distance of its polygons' vertices from their mean); 0
  // when p is off the navmesh.
  double IslandRadius(const Vec3& p) const;
  // habitat-sim's distance_to_closest_obstacle: from p's snapped point to
  // the nearest navmesh boundary (Detour findDistanceToWall), searched
  // within `max_search_radius_m` (which it returns when no wall is nearer);
  // +inf when p is off the navmesh.
  double DistanceToClosestObstacle(const Vec3& p, double max_search_radius_m = 2.0) const;
  // habitat-sim's closest_obstacle_surface_point: where that boundary is
  // (zeros and +inf off the navmesh; the search radius and no position when
  // no wall is nearer, as Detour answers).
  ObstacleHit ClosestObstacle(const Vec3& p, double max_search_radius_m = 2.0) const;
  // The nearest point of island `island` within the (2, 4, 2) m box, by
  // Detour's findNearestPoly measure (over a polygon: height above it past
  // the climb; else the distance); not found when none of it is there.
  // island < 0: SnapPoint.
  Snap SnapPointOnIsland(const Vec3& p, int island) const;
  // Height of the navmesh under (x, z) nearest to y; nullopt when off the mesh.
  std::optional<double> FloorHeight(const Vec3& p) const;
  // habitat-sim's try_step (`sliding`), and an approximation of its
  // try_step_no_sliding: from the snapped `from` towards `to` along the
  // navmesh surface, sliding along walls (Detour moveAlongSurface, exactly
  // habitat's) or, without sliding, stopping where the move first meets a
  // wall (Detour raycast: habitat's own Detour fork adds allowSliding to
  // moveAlongSurface, which Debian's Detour 1.5.1 lacks, so the end point
  // can differ from habitat's); the end put on the floor, and nudged 0.1 mm into its
  // polygon when it landed on an edge another island shares (an infinitely
  // thin wall). `from` is returned unmoved when either point is off the
  // navmesh or they lie on different islands. Collided, as habitat-sim's
  // agent decides it (in float): |end - from|^2 + 1e-5 < |to - from|^2.
  StepResult TryStep(const Vec3& from, const Vec3& to, bool sliding) const;
  // The same with the options' allow_sliding (the agent's step).
  StepResult TryStep(const Vec3& from, const Vec3& to) const {
    return TryStep(from, to, options_.allow_sliding);
  }
  // A random navigable point (uniform over polygon area) of `island` (-1: any); for episode
  // generation. NotFound when the island has no walkable area (or does not exist).
  Result<Vec3> RandomPoint(uint64_t* rng_state, int island = -1) const;

  const NavMesh& mesh() const { return mesh_; }
  const NavQueryOptions& options() const { return options_; }
  // Geodesic calls so far in which a search for some goal ran past its
  // budget (habitat mode: that goal had no path; large mode: a partial one).
  int64_t limit_hits() const { return limit_hits_; }

 private:
  explicit NavQuery(const NavMesh& mesh, const NavQueryOptions& options);
  struct GoalPath;
  // The path from `from` (snapped: `start`) to one goal (snapped: `end`),
  // its points left in straight_.
  GoalPath PathTo(const Vec3& from, const Snap& start, const Vec3& goal, const Snap& end) const;
  struct DetourFree {
    void operator()(dtNavMeshQuery* q) const;
  };
  const NavMesh& mesh_;
  NavQueryOptions options_;
  std::unique_ptr<dtNavMeshQuery, DetourFree> query_;
  // Geodesic's scratch (the query is per thread): polygon corridor and straight path.
  mutable std::vector<unsigned int> path_polys_;
  mutable std::vector<float> straight_;
  mutable int64_t limit_hits_ = 0;
  // Geodesic's per-goal scratch: snapped goals, their order and bounds.
  mutable std::vector<Snap> ends_;
  mutable std::vector<size_t> order_;
  mutable std::vector<float> bound_;
  std::unique_ptr<dtQueryFilter> filter_;
  // RandomPoint's area table of the last island asked for (the query is per thread).
  struct AreaTri {
    const float* a;
    const float* b;
    const float* c;
    double cumulative_area;
    unsigned int ref;
  };
  mutable int sample_island_ = -2;
  mutable std::vector<AreaTri> sample_tris_;
};

}  // namespace agnav::nav
