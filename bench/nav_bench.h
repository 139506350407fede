// Navmesh figures for `agnav bench render`: bake time and geodesic queries/s.
#pragma once

#include "base/config.h"
#include "base/status.h"
#include "nav/navmesh.h"
#include "nav/query.h"

namespace agnav::bench {

// Times `pairs` geodesic queries between random points of the largest
// island, in habitat mode (geodesic_queries_per_s) against large mode on
// the same pairs (geodesic_queries_per_s_large, habitat_vs_large).
Result<Json> BenchGeodesic(const nav::NavMesh& mesh, int pairs, uint64_t seed);
// Poses for rendering: random points of the largest island (fixed seed).
// NotFound when the navmesh has no walkable area.
Result<std::vector<Vec3>> RandomNavigablePoints(const nav::NavMesh& mesh, int n, uint64_t seed);

}  // namespace agnav::bench
