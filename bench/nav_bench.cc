#include "bench/nav_bench.h"

#include "base/clock.h"

namespace agnav::bench {
Result<std::vector<Vec3>> RandomNavigablePoints(const nav::NavMesh& mesh, int n, uint64_t seed) {
  ASSIGN_OR_RETURN(auto q, nav::NavQuery::Create(mesh));
  std::vector<Vec3> out;
  for (int i = 0; i < n; ++i) {
    ASSIGN_OR_RETURN(Vec3 p, q->RandomPoint(&seed, mesh.LargestIsland()));
    out.push_back(p);
  }
  return out;
}

Result<Json> BenchGeodesic(const nav::NavMesh& mesh, int pairs, uint64_t seed) {
  ASSIGN_OR_RETURN(auto q, nav::NavQuery::Create(mesh));
  ASSIGN_OR_RETURN(std::vector<Vec3> pts, RandomNavigablePoints(mesh, 2 * pairs, seed));
  Stopwatch t;
  int reachable = 0;
  double total = 0;
  for (int i = 0; i < pairs; ++i) {
    nav::GeodesicPath p = q->Geodesic(pts[2 * i], {pts[2 * i + 1]});
    reachable += p.reachable;
    if (p.reachable) total += p.distance_m;
  }
  double s = t.Seconds();
  return Json{{"geodesic_queries_per_s", pairs / std::max(s, 1e-9)},
              {"pairs", pairs},
              {"reachable_fraction", double(reachable) / pairs},
              {"mean_distance_m", reachable ? total / reachable : 0.0}};
}

}  // namespace agnav::bench
