#include "bench/nav_bench.h"

#include "base/clock.h"

#include <cmath>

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
  // Both query modes over the same pairs, in alternating rounds (the
  // machine's noise falls on both alike).
  nav::NavQueryOptions large;
  large.mode = nav::QueryMode::kLarge;
  ASSIGN_OR_RETURN(auto habitat_q, nav::NavQuery::Create(mesh));
  ASSIGN_OR_RETURN(auto large_q, nav::NavQuery::Create(mesh, large));
  ASSIGN_OR_RETURN(std::vector<Vec3> pts, RandomNavigablePoints(mesh, 2 * pairs, seed));
  struct Mode {
    const nav::NavQuery* q;
    double seconds = 0, total = 0;
    int reachable = 0;
    std::vector<double> d;
  } modes[2] = {{habitat_q.get()}, {large_q.get()}};
  constexpr int kRounds = 2;  // x2: each order
  for (int round = 0; round < 2 * kRounds; ++round) {
    for (int k = 0; k < 2; ++k) {
      Mode& m = modes[(round + k) % 2];  // each mode first in every other round
      m.d.assign(pairs, 0);
      Stopwatch t;
      for (int i = 0; i < pairs; ++i)
        m.d[i] = m.q->Geodesic(pts[2 * i], {pts[2 * i + 1]}).distance_m;
      m.seconds += t.Seconds();
    }
  }
  int agree = 0;
  for (Mode& m : modes) {
    for (double d : m.d) {
      if (std::isfinite(d)) {
        ++m.reachable;
        m.total += d;
      }
    }
  }
  for (int i = 0; i < pairs; ++i) agree += modes[0].d[i] == modes[1].d[i];
  auto qps = [&](const Mode& m) { return 2 * kRounds * pairs / std::max(m.seconds, 1e-9); };
  return Json{{"geodesic_queries_per_s", qps(modes[0])},
              {"geodesic_queries_per_s_large", qps(modes[1])},
              {"habitat_vs_large", qps(modes[0]) / qps(modes[1])},
              {"pairs", pairs},
              {"pairs_equal_in_both_modes", agree},
              {"habitat_limit_hits", habitat_q->limit_hits()},
              {"reachable_fraction", double(modes[0].reachable) / pairs},
              {"mean_distance_m", modes[0].reachable ? modes[0].total / modes[0].reachable : 0.0}};
}

}  // namespace agnav::bench
