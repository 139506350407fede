// Navmesh queries: snapping, navigability, geodesic distance and paths,
// islands, floor height, and Habitat's sliding step filter.
//
// Thread safety: one NavQuery per thread over a shared, immutable NavMesh.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <vector>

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

// The shortest path to the nearest goal. Three outcomes, as Detour reports
// them: reachable (a full path), partial (same island, but the search ran out
// of path or node budget before reaching any goal: `points` and `distance_m`
// then describe the path to the closest polygon reached), or neither
// (off the navmesh or another island: distance +inf, no points).
struct GeodesicPath {
  bool reachable = false;
  bool partial = false;
  double distance_m = 0;     // +inf unless reachable or partial
  std::vector<Vec3> points;  // straight path, start .. end (snapped)
  int goal_index = -1;       // which goal the path leads to
};

struct NavQueryOptions {
  int max_nodes = 4096;       // A* node pool of findPath, [1, 65535]
  int max_path_polys = 4096;  // longest polygon corridor kept, [1, 65535]
};

struct StepResult {
  Vec3 position = Vec3::Zero();        // where the agent ends up (on the navmesh)
  bool collided = false;  // the filtered move is shorter than the requested one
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
  // (x, z) over the navmesh and the floor within `max_y_delta_m` below/above.
  bool IsNavigable(const Vec3& p, double max_y_delta_m = 0.5) const;
  // Geodesic distance from `from` to the nearest of `goals`: Detour path +
  // straight path, segment lengths summed. Unreachable (another island) and
  // partial paths are reported, not errors. Allocates only the returned points.
  GeodesicPath Geodesic(const Vec3& from, const std::vector<Vec3>& goals) const;
  // Island id of the polygon under p (-1 when off the navmesh).
  int IslandAt(const Vec3& p) const;
  // Height of the navmesh under (x, z) nearest to y; nullopt when off the mesh.
  std::optional<double> FloorHeight(const Vec3& p) const;
  // Habitat's step filter: move from `from` towards `to` along the navmesh
  // surface with sliding (Detour moveAlongSurface), then put the result on
  // the floor. Collided when |filtered - from|^2 + 1e-5 < |to - from|^2.
  StepResult TryStep(const Vec3& from, const Vec3& to) const;
  // A random navigable point (uniform over polygon area) of `island` (-1: any); for episode
  // generation. NotFound when the island has no walkable area (or does not exist).
  Result<Vec3> RandomPoint(uint64_t* rng_state, int island = -1) const;

  const NavMesh& mesh() const { return mesh_; }

 private:
  explicit NavQuery(const NavMesh& mesh, const NavQueryOptions& options);
  struct DetourFree {
    void operator()(dtNavMeshQuery* q) const;
  };
  const NavMesh& mesh_;
  NavQueryOptions options_;
  std::unique_ptr<dtNavMeshQuery, DetourFree> query_;
  // Geodesic's scratch (the query is per thread): polygon corridor and straight path.
  mutable std::vector<unsigned int> path_polys_;
  mutable std::vector<float> straight_;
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
