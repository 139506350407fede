// Internal to nav/: walking a Detour navmesh's ground polygons.
#pragma once

#include <DetourNavMesh.h>

#include <cmath>

namespace agnav::nav {

// Calls fn(tile, poly_index, poly, ref) for every walkable ground polygon of
// every tile (one with the walk flag: polygons habitat-sim disables are not).
template <typename Fn>
void ForEachGroundPoly(const dtNavMesh* m, Fn fn) {
  for (int ti = 0; ti < m->getMaxTiles(); ++ti) {
    const dtMeshTile* t = m->getTile(ti);
    if (!t || !t->header) continue;
    for (int pi = 0; pi < t->header->polyCount; ++pi) {
      const dtPoly& p = t->polys[pi];
      if (p.getType() != DT_POLYTYPE_GROUND || !(p.flags & 0x01)) continue;
      fn(t, pi, p, m->getPolyRefBase(t) | static_cast<unsigned int>(pi));
    }
  }
}

// Area of triangle (a, b, c) projected on the ground (x, z) plane, m^2.
inline double GroundArea(const float* a, const float* b, const float* c) {
  return 0.5 * std::abs((b[0] - a[0]) * (c[2] - a[2]) - (c[0] - a[0]) * (b[2] - a[2]));
}

}  // namespace agnav::nav
